//! The message layout of the fluid–particle exchange (DESIGN.md, "Coupling per Newton
//! iteration"): a fixed `#[repr(C)]` header followed by a flat `f64` payload of `records ×
//! fields` values. Every message carries a per-direction sequence number and a checksum of its
//! payload, and the receiver checks both and the counts, so a lost, repeated or garbled message
//! is an error, never a silent misread.

use iceoryx2::prelude::ZeroCopySend;

/// What a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Kind {
    /// Fluid → particles at start: the run begins (records = 0). Answered by `State`.
    Begin = 1,
    /// Fluid → particles, every Newton iteration: fluid fields at the particle centres.
    Fields = 2,
    /// Particles → fluid: the particle state and forces after advancing to t^{n+1}.
    State = 3,
    /// Fluid → particles: the step converged; make t^{n+1} the committed state. Answered by
    /// `Ack`.
    Commit = 4,
    /// Fluid → particles: the fluid rejected the step attempt; the particles stay at t^n.
    /// Answered by `Ack`.
    Rollback = 5,
    /// Particles → fluid: acknowledgement of `Commit`, `Rollback` or `Shutdown`.
    Ack = 6,
    /// Fluid → particles: the run ends. Answered by `Ack`.
    Shutdown = 7,
}

impl Kind {
    /// The kind of a raw header value.
    pub fn from_u32(k: u32) -> Option<Kind> {
        Some(match k {
            1 => Kind::Begin,
            2 => Kind::Fields,
            3 => Kind::State,
            4 => Kind::Commit,
            5 => Kind::Rollback,
            6 => Kind::Ack,
            7 => Kind::Shutdown,
            _ => return None,
        })
    }
}

/// `Commit` flag: write a VTK frame of the particles at the committed time.
pub const FLAG_FRAME: u64 = 1;

/// The header in front of every payload.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("PfemDemExchangeHeaderV2")]
#[repr(C)]
pub struct Header {
    /// [`Kind`] as u32.
    pub kind: u32,
    /// Values per record (per particle).
    pub fields: u32,
    /// Number of records (particles).
    pub records: u64,
    /// Time step number n (the step from t^n to t^{n+1}).
    pub step: u64,
    /// Newton iteration k within the step (1-based; 0 outside the loop).
    pub iteration: u64,
    /// Bit flags: [`FLAG_FRAME`] on a `Commit` asks for a VTK frame.
    pub flags: u64,
    /// Per-direction message counter, from 1; set by the transport.
    pub sequence: u64,
    /// t^n, s.
    pub time: f64,
    /// Δt of the step, s.
    pub dt: f64,
    /// [`checksum`] of the payload; set by the transport.
    pub checksum: u64,
}

impl Header {
    /// A header of `kind` for `records` records of `fields` values.
    pub fn new(kind: Kind, records: usize, fields: usize) -> Header {
        Header {
            kind: kind as u32,
            fields: fields as u32,
            records: records as u64,
            ..Header::default()
        }
    }

    /// The kind, if valid.
    pub fn kind(&self) -> Option<Kind> {
        Kind::from_u32(self.kind)
    }

    /// Number of payload values the header announces.
    pub fn payload_len(&self) -> usize {
        self.records as usize * self.fields as usize
    }
}

/// FNV-1a over 64-bit words (the bit patterns of the payload values): one multiply per value,
/// so a million-value payload costs about a millisecond. It detects a lost, stale or
/// overwritten buffer, not an adversary.
pub fn checksum(payload: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in payload {
        h = (h ^ v.to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
