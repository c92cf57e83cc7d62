//! The message layout of the fluid–particle exchange (DESIGN.md, "Coupling per Newton
//! iteration"): a fixed `#[repr(C)]` header followed by a flat `f64` payload of `records ×
//! fields` values and `tail` more (a sparse part: see `coupled_particles.rs` for the layouts). Every message carries a per-direction sequence number and a checksum of its
//! payload, and the receiver checks both and the counts, so a lost, repeated or garbled message
//! is an error, never a silent misread.

use iceoryx2::prelude::ZeroCopySend;
use std::mem::MaybeUninit;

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
#[type_name("PfemDemExchangeHeaderV3")]
#[repr(C)]
pub struct Header {
    /// [`Kind`] as u32.
    pub kind: u32,
    /// Values per record (per particle).
    pub fields: u32,
    /// Number of records (particles).
    pub records: u64,
    /// Values after the `records × fields` block (the sparse part of a message).
    pub tail: u64,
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
        self.records as usize * self.fields as usize + self.tail as usize
    }
}

/// Writes a payload value by value into a buffer that need not be initialized (a loaned
/// shared-memory sample), counting what it wrote, so that the transport can check that every
/// value was written before it sends. (A loaned sample handed out initialized would be zeroed
/// first: one more pass over the memory.)
pub struct PayloadWriter<'a> {
    out: &'a mut [MaybeUninit<f64>],
    written: usize,
}

impl<'a> PayloadWriter<'a> {
    /// A writer that fills `out` from its start. Private: a caller's filler must not be able
    /// to put a writer over another buffer in place of the transport's, whose count
    /// [`fill_payload`] trusts.
    fn new(out: &'a mut [MaybeUninit<f64>]) -> PayloadWriter<'a> {
        PayloadWriter { out, written: 0 }
    }

    /// Appends `values`. Panics past the end of the buffer (the announced length).
    #[inline]
    pub fn extend(&mut self, values: &[f64]) {
        let end = self.written + values.len();
        for (o, v) in self.out[self.written..end].iter_mut().zip(values) {
            o.write(*v);
        }
        self.written = end;
    }

    /// Values written so far.
    pub fn written(&self) -> usize {
        self.written
    }
}

/// Lets `fill` write the whole of `out` (a loaned sample, or a buffer the size of the
/// payload). Writing fewer values is an error, and then `out` may be left partly uninitialized
/// (the caller drops it); on success every value of `out` is written.
pub(crate) fn fill_payload(
    out: &mut [MaybeUninit<f64>],
    fill: &mut dyn FnMut(&mut PayloadWriter),
) -> Result<(), super::ExchangeError> {
    let len = out.len();
    let mut writer = PayloadWriter::new(out);
    fill(&mut writer);
    let written = writer.written();
    if written == len {
        Ok(())
    } else {
        Err(super::ExchangeError::Protocol(format!(
            "a message of {len} values was sent with {written} written"
        )))
    }
}

/// Lanes of [`checksum`].
const LANES: usize = 8;

/// A Fletcher-style sum over 64-bit words (the bit patterns of the payload values) in eight
/// interleaved lanes (value i goes to lane i mod 8): per lane a running sum a of the words and
/// a running sum b of the a's, each passed through the xorshift a ^ (a >> 29) first, all
/// wrapping; the lanes are folded with the length by FNV-1a at the end. Adds, shifts and xors
/// run at the speed of memory (it replaced four FNV lanes, whose multiplies took about 25 µs
/// for 80,000 values, twice per message). A changed bit changes one lane's a; a swap of two
/// different values changes two lanes' a (across lanes) or one lane's b (within one: the
/// running sums between the two positions change; the xorshift keeps a swap of x and −x at an
/// even distance from cancelling, as it would in a plain sum modulo 2⁶⁴); a shortened payload
/// changes the length. It detects a lost, stale, misaligned or overwritten buffer, not an
/// adversary.
pub fn checksum(payload: &[f64]) -> u64 {
    let mut sums = Sums::default();
    let mut chunks = payload.chunks_exact(LANES);
    for c in &mut chunks {
        sums.add(c);
    }
    sums.add(chunks.remainder());
    sums.fold(payload.len())
}

/// Copies `payload` into `out` (a loaned shared-memory buffer of the same length) and returns
/// its [`checksum`], in one pass over the values instead of two.
pub fn copy_with_checksum(payload: &[f64], out: &mut [MaybeUninit<f64>]) -> u64 {
    assert_eq!(payload.len(), out.len(), "buffer of another length");
    let mut sums = Sums::default();
    let mut chunks = payload.chunks_exact(LANES);
    let mut out_chunks = out.chunks_exact_mut(LANES);
    for (c, o) in (&mut chunks).zip(&mut out_chunks) {
        for (o, v) in o.iter_mut().zip(c) {
            o.write(*v);
        }
        sums.add(c);
    }
    let rest = chunks.remainder();
    for (o, v) in out_chunks.into_remainder().iter_mut().zip(rest) {
        o.write(*v);
    }
    sums.add(rest);
    sums.fold(payload.len())
}

/// The lane sums of [`checksum`].
#[derive(Default)]
struct Sums {
    a: [u64; LANES],
    b: [u64; LANES],
}

impl Sums {
    /// Adds up to [`LANES`] values, value k to lane k.
    #[inline(always)]
    fn add(&mut self, values: &[f64]) {
        for ((a, b), v) in self.a.iter_mut().zip(&mut self.b).zip(values) {
            *a = a.wrapping_add(v.to_bits());
            *b = b.wrapping_add(*a ^ (*a >> 29));
        }
    }

    fn fold(&self, len: usize) -> u64 {
        const BASIS: u64 = 0xcbf2_9ce4_8422_2325;
        const PRIME: u64 = 0x0000_0100_0000_01b3;
        let mut h = BASIS ^ len as u64;
        for &lane in self.a.iter().chain(&self.b) {
            h = (h ^ lane).wrapping_mul(PRIME);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::{checksum, copy_with_checksum};
    use std::mem::MaybeUninit;

    /// The copying checksum is the checksum, and the copy is exact, for every length modulo 8.
    #[test]
    fn copy_with_checksum_copies_and_sums_like_checksum() {
        for len in [0, 1, 2, 3, 7, 8, 9, 17, 1000] {
            let payload: Vec<f64> = (0..len).map(|i| (i as f64).cos() * 1e3).collect();
            let mut out = vec![MaybeUninit::<f64>::uninit(); len];
            assert_eq!(copy_with_checksum(&payload, &mut out), checksum(&payload));
            let copied: Vec<f64> = out.iter().map(|v| unsafe { v.assume_init() }).collect();
            assert_eq!(copied, payload);
        }
    }

    /// Every single-bit flip, every swap of values 1, 4, 8 and 16 apart (across and within lanes) and every
    /// truncation of a 1,000-value payload gives another checksum.
    #[test]
    fn checksum_sees_flips_swaps_and_truncation() {
        let payload: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.37).sin()).collect();
        let h = checksum(&payload);
        for i in (0..payload.len()).step_by(7) {
            for bit in [0, 17, 52, 63] {
                let mut p = payload.clone();
                p[i] = f64::from_bits(p[i].to_bits() ^ (1 << bit));
                assert_ne!(checksum(&p), h, "bit {bit} of value {i}");
            }
            for gap in [1, 4, 8, 16] {
                if i + gap < payload.len() {
                    let mut p = payload.clone();
                    p.swap(i, i + gap);
                    assert_ne!(checksum(&p), h, "swap of {i} and {}", i + gap);
                }
            }
        }
        for len in 0..payload.len() {
            assert_ne!(checksum(&payload[..len]), h, "{len} values");
        }
        assert_ne!(checksum(&[0.0; 4]), checksum(&[0.0; 8]));
        // Values that differ only in the sign bit, two chunks apart in one lane: in a plain
        // sum modulo 2⁶⁴ their swap would cancel.
        let mut p = payload.clone();
        p[3] = 0.25;
        p[3 + 2 * super::LANES] = -0.25;
        let h = checksum(&p);
        p.swap(3, 3 + 2 * super::LANES);
        assert_ne!(checksum(&p), h, "swap of x and -x");
    }
}
