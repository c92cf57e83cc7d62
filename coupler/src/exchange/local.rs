//! The in-process transport: the same protocol over a pair of channels, for tests that run
//! both solvers in one process.

use super::{ExchangeError, Header, Sequencer, Side, Transport};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::time::Duration;

/// One end of an in-process exchange.
pub struct LocalEnd {
    side: Side,
    tx: Sender<(Header, Vec<f64>)>,
    rx: Receiver<(Header, Vec<f64>)>,
    seq: Sequencer,
}

/// A connected pair: (fluid end, particle end).
pub fn pair() -> (LocalEnd, LocalEnd) {
    let (a_tx, a_rx) = channel();
    let (b_tx, b_rx) = channel();
    (
        LocalEnd {
            side: Side::Fluid,
            tx: a_tx,
            rx: b_rx,
            seq: Sequencer::default(),
        },
        LocalEnd {
            side: Side::Particles,
            tx: b_tx,
            rx: a_rx,
            seq: Sequencer::default(),
        },
    )
}

impl Transport for LocalEnd {
    fn send(&mut self, header: Header, payload: &[f64]) -> Result<(), ExchangeError> {
        let header = self.seq.stamp(header, super::protocol::checksum(payload));
        self.tx
            .send((header, payload.to_vec()))
            .map_err(|_| ExchangeError::PeerGone {
                peer: self.side.peer().name(),
            })
    }

    fn receive_with(
        &mut self,
        timeout: Duration,
        read: &mut dyn FnMut(&Header, &[f64]),
    ) -> Result<Header, ExchangeError> {
        let (header, data) = self.rx.recv_timeout(timeout).map_err(|e| match e {
            RecvTimeoutError::Timeout => ExchangeError::Timeout {
                peer: self.side.peer().name(),
                seconds: timeout.as_secs_f64(),
                waiting_for: "the next message".into(),
            },
            RecvTimeoutError::Disconnected => ExchangeError::PeerGone {
                peer: self.side.peer().name(),
            },
        })?;
        self.seq.check(&header, &data)?;
        read(&header, &data);
        Ok(header)
    }
}
