//! The fluid–particle exchange: the message layout ([`protocol`]) and two transports with the
//! same behaviour, shared memory between processes ([`shm`], iceoryx2) and a channel within
//! one process ([`local`], for tests). Both ends speak strictly in turn (every message from the
//! fluid is answered before the next is sent), so at most one message is in flight per
//! direction and nothing can be overwritten; every wait has a deadline.

pub mod local;
pub mod protocol;
pub mod shm;

pub use protocol::{Header, Kind, PayloadWriter};
use std::time::Duration;
use thiserror::Error;

/// What can go wrong in an exchange.
#[derive(Debug, Error)]
pub enum ExchangeError {
    /// The peer did not answer in time.
    #[error("no message from the {peer} process within {seconds} s (waiting for {waiting_for})")]
    Timeout {
        /// Which process.
        peer: &'static str,
        /// The deadline, s.
        seconds: f64,
        /// What was expected.
        waiting_for: String,
    },
    /// The peer went away.
    #[error("the {peer} process is gone")]
    PeerGone {
        /// Which process.
        peer: &'static str,
    },
    /// A message that breaks the protocol.
    #[error("protocol error: {0}")]
    Protocol(String),
    /// The shared-memory layer failed.
    #[error("shared memory (iceoryx2): {0}")]
    Ipc(String),
}

/// How a side waits for its peer's answer over shared memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wait {
    /// Poll (yielding the core between polls) until the answer comes: no wake-up latency, but
    /// the waiting side keeps its core busy. For a machine with a core per process, like an MPI
    /// rank's busy poll.
    Poll,
    /// Poll briefly, then sleep in the kernel until notified, polling again around an answer
    /// the caller expects ([`Transport::expect_answer_in`]).
    #[default]
    Sleep,
}

impl Wait {
    /// `poll` or `sleep`.
    pub fn name(self) -> &'static str {
        match self {
            Wait::Poll => "poll",
            Wait::Sleep => "sleep",
        }
    }

    /// From its [`name`](Wait::name).
    pub fn from_name(name: &str) -> Option<Wait> {
        match name {
            "poll" => Some(Wait::Poll),
            "sleep" => Some(Wait::Sleep),
            _ => None,
        }
    }
}

/// Which side of the exchange an end is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The fluid process.
    Fluid,
    /// The particle process.
    Particles,
}

impl Side {
    /// The other side.
    pub fn peer(self) -> Side {
        match self {
            Side::Fluid => Side::Particles,
            Side::Particles => Side::Fluid,
        }
    }

    /// Name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Side::Fluid => "fluid",
            Side::Particles => "particle",
        }
    }
}

/// One end of the exchange.
pub trait Transport {
    /// Sends a message; the transport sets `sequence` and `checksum`.
    fn send(&mut self, header: Header, payload: &[f64]) -> Result<(), ExchangeError>;
    /// Sends a message of `len` values that `fill` writes where they go (into shared memory,
    /// without a copy); the transport sets `sequence` and `checksum`. Writing other than `len`
    /// values is an error (nothing is sent).
    fn send_with(
        &mut self,
        header: Header,
        len: usize,
        fill: &mut dyn FnMut(&mut PayloadWriter),
    ) -> Result<(), ExchangeError> {
        let mut payload = Vec::with_capacity(len);
        protocol::fill_payload(&mut payload.spare_capacity_mut()[..len], fill)?;
        // SAFETY: `fill_payload` succeeded: all `len` values are written.
        unsafe { payload.set_len(len) };
        self.send(header, &payload)
    }
    /// A hint that the answer to the next message is expected in about `after` from its
    /// sending. The shared-memory transport polls around that time instead of sleeping
    /// through it, so the answer is read when it lands, without the wake-up of a sleeping
    /// process (about 50 µs on the sender's side and 80 µs on the receiver's on this
    /// machine). Without a hint, or away from it, a waiting side sleeps.
    fn expect_answer_in(&mut self, _after: Duration) {}

    /// How this end waits, if it is a shared-memory end.
    fn wait_policy(&self) -> Option<Wait> {
        None
    }

    /// Waits at most `timeout` for the next message and hands its checked payload to `read`
    /// where it lies (in shared memory, without a copy).
    fn receive_with(
        &mut self,
        timeout: Duration,
        read: &mut dyn FnMut(&Header, &[f64]),
    ) -> Result<Header, ExchangeError>;

    /// Waits at most `timeout` for the next message and copies its payload into `payload`.
    fn receive(
        &mut self,
        timeout: Duration,
        payload: &mut Vec<f64>,
    ) -> Result<Header, ExchangeError> {
        self.receive_with(timeout, &mut |_, data| {
            payload.clear();
            payload.extend_from_slice(data);
        })
    }
}

/// Sequence and checksum bookkeeping shared by the transports.
#[derive(Debug, Default)]
pub(crate) struct Sequencer {
    sent: u64,
    received: u64,
}

impl Sequencer {
    /// Stamps an outgoing header with the next sequence number and the payload's checksum.
    pub(crate) fn stamp(&mut self, mut header: Header, checksum: u64) -> Header {
        self.sent += 1;
        header.sequence = self.sent;
        header.checksum = checksum;
        header
    }

    /// Checks an incoming message.
    pub(crate) fn check(&mut self, header: &Header, payload: &[f64]) -> Result<(), ExchangeError> {
        self.received += 1;
        if header.sequence != self.received {
            return Err(ExchangeError::Protocol(format!(
                "message {} arrived when {} was expected (a message was lost or repeated)",
                header.sequence, self.received
            )));
        }
        if header.kind().is_none() {
            return Err(ExchangeError::Protocol(format!(
                "unknown message kind {}",
                header.kind
            )));
        }
        if payload.len() != header.payload_len() {
            return Err(ExchangeError::Protocol(format!(
                "message {} announces {} × {} + {} values but carries {}",
                header.sequence,
                header.records,
                header.fields,
                header.tail,
                payload.len()
            )));
        }
        if protocol::checksum(payload) != header.checksum {
            return Err(ExchangeError::Protocol(format!(
                "message {} fails its checksum",
                header.sequence
            )));
        }
        Ok(())
    }
}
