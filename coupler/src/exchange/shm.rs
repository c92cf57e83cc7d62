//! The shared-memory transport (iceoryx2 0.10): one publish–subscribe service of `[f64]` with
//! the [`Header`] as user header per direction, each paired with an event service so that a
//! waiting side sleeps in the kernel instead of spinning. Service names start with the run id,
//! so parallel runs never meet. A dead peer is not announced by iceoryx2: a waiting side cleans
//! up dead nodes about once a second and reports the peer gone when its publisher disappears,
//! and otherwise gives up at its deadline.

use super::protocol::PayloadWriter;
use super::{protocol, ExchangeError, Header, Sequencer, Side, Transport, Wait};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2_bb_posix::file_descriptor_set::{FileDescriptorSet, FileEvent};
use std::time::{Duration, Instant};

type Pub = Publisher<ipc::Service, [f64], Header>;
type Sub = Subscriber<ipc::Service, [f64], Header>;
type Factory = PubSubFactory<ipc::Service, [f64], Header>;

/// How long a waiting side polls for the answer (yielding the core between polls) before it
/// sleeps on the event. An answer that comes within this time is read at once instead of after
/// a wake-up: the round trip of 100 particles went from 79 to 4 µs (`exchange_benchmark`). The
/// particle side waits this short for the fluid's next iteration (about 1 ms of work there); a
/// fluid waiting for a DEM advance polls for the first 2 ms of it, then sleeps until shortly
/// before the advance is expected to end, and polls again around that time (below).
const POLL_BEFORE_SLEEP: Duration = Duration::from_millis(2);

/// Around an expected answer ([`Transport::expect_answer_in`]), a waiting side polls from this
/// share of the expected time before it (at least [`POLL_LEAD_MIN`])… Reading the answer
/// while polling saves both wake-ups: on `suspension_10k.toml` the notify that woke the
/// sleeping fluid took about 55 µs and the fluid read the answer about 80 µs after it; while
/// polling, 3 µs and none. The DEM advances of that scene met the window 55–66 times out of 76.
const POLL_LEAD: f64 = 0.05;
const POLL_LEAD_MIN: Duration = Duration::from_micros(500);
/// …to this share after it (at least [`POLL_LAG_MIN`]), then sleeps on the event again.
const POLL_LAG: f64 = 0.1;
const POLL_LAG_MIN: Duration = Duration::from_millis(1);

/// The service names of a run: (fluid → particles, particles → fluid).
pub fn service_names(run_id: &str) -> (String, String) {
    (
        format!("{run_id}/fluid_to_particles"),
        format!("{run_id}/particles_to_fluid"),
    )
}

/// One end of a shared-memory exchange.
pub struct ShmEnd {
    side: Side,
    node: Node<ipc::Service>,
    outgoing: Factory,
    incoming: Factory,
    publisher: Pub,
    subscriber: Sub,
    notifier: Notifier<ipc::Service>,
    listener: Listener<ipc::Service>,
    seq: Sequencer,
    connect_timeout: Duration,
    peer_seen: bool,
    /// The polling window of the next wait, from the hint (start, end after the wait begins).
    window: Option<(Duration, Duration)>,
    wait: Wait,
}

fn ipc<E: std::fmt::Debug>(what: &str) -> impl Fn(E) -> ExchangeError + '_ {
    move |e| ExchangeError::Ipc(format!("{what}: {e:?}"))
}

impl ShmEnd {
    /// Opens this side's end of run `run_id`'s exchange. `records_hint` sizes the first
    /// buffers (they grow by powers of two). A first `send` waits at most `connect_timeout`
    /// for the peer to subscribe.
    pub fn open(
        run_id: &str,
        side: Side,
        values_hint: usize,
        connect_timeout: Duration,
    ) -> Result<ShmEnd, ExchangeError> {
        // iceoryx2 warns about its missing config file otherwise.
        set_log_level(LogLevel::Error);
        let node = NodeBuilder::new()
            .create::<ipc::Service>()
            .map_err(ipc("creating the node"))?;
        // Resources left by processes of crashed earlier runs.
        let _ = node.try_cleanup_dead_nodes();
        let (f2p, p2f) = service_names(run_id);
        let (out_name, in_name) = match side {
            Side::Fluid => (f2p, p2f),
            Side::Particles => (p2f, f2p),
        };
        let pubsub = |name: &str| -> Result<Factory, ExchangeError> {
            let service_name: ServiceName = name.try_into().map_err(ipc("service name"))?;
            node.service_builder(&service_name)
                .publish_subscribe::<[f64]>()
                .user_header::<Header>()
                .enable_safe_overflow(false)
                .subscriber_max_buffer_size(4)
                .history_size(0)
                .max_publishers(1)
                .max_subscribers(1)
                .open_or_create()
                .map_err(ipc("opening the service"))
        };
        let event = |name: &str| {
            let service_name: ServiceName = name.try_into().map_err(ipc("service name"))?;
            node.service_builder(&service_name)
                .event()
                .open_or_create()
                .map_err(ipc("opening the event service"))
        };
        let outgoing = pubsub(&out_name)?;
        let incoming = pubsub(&in_name)?;
        let publisher = outgoing
            .publisher_builder()
            .initial_max_slice_len(values_hint.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(ipc("creating the publisher"))?;
        let subscriber = incoming
            .subscriber_builder()
            .create()
            .map_err(ipc("creating the subscriber"))?;
        let notifier = event(&out_name)?
            .notifier_builder()
            .create()
            .map_err(ipc("creating the notifier"))?;
        let listener = event(&in_name)?
            .listener_builder()
            .create()
            .map_err(ipc("creating the listener"))?;
        Ok(ShmEnd {
            side,
            node,
            outgoing,
            incoming,
            publisher,
            subscriber,
            notifier,
            listener,
            seq: Sequencer::default(),
            connect_timeout,
            peer_seen: false,
            window: None,
            wait: Wait::Sleep,
        })
    }

    fn peer(&self) -> &'static str {
        self.side.peer().name()
    }

    /// How this end waits for answers (default [`Wait::Sleep`]).
    pub fn set_wait(&mut self, wait: Wait) {
        self.wait = wait;
    }
}

impl ShmEnd {
    /// Sleeps until the peer notifies or `wait` has passed, then takes the notifications.
    /// `select` on the listener's socket, not `Listener::timed_wait`: that sets the socket's
    /// receive timeout, which Linux counts in scheduler ticks, and overslept by 1–8 ms here,
    /// past the polling window of an expected answer.
    fn sleep_until_event(&self, wait: Duration) -> Result<(), ExchangeError> {
        let set = FileDescriptorSet::new();
        let _attached = set
            .add(&self.listener)
            .map_err(ipc("watching the listener"))?;
        set.timed_wait(wait, FileEvent::Read, |_| {})
            .map_err(ipc("waiting for an event"))?;
        self.listener
            .try_wait(|_| {})
            .map_err(ipc("taking the events"))?;
        Ok(())
    }

    /// A sample sent before the peer subscribed is lost: waits for the subscription.
    fn wait_for_subscriber(&mut self) -> Result<(), ExchangeError> {
        let start = Instant::now();
        while self.outgoing.dynamic_config().number_of_subscribers() == 0 {
            if self.peer_seen {
                return Err(ExchangeError::PeerGone { peer: self.peer() });
            }
            if start.elapsed() > self.connect_timeout {
                return Err(ExchangeError::Timeout {
                    peer: self.peer(),
                    seconds: self.connect_timeout.as_secs_f64(),
                    waiting_for: "it to connect".into(),
                });
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        self.peer_seen = true;
        Ok(())
    }
}

impl Transport for ShmEnd {
    fn send(&mut self, header: Header, payload: &[f64]) -> Result<(), ExchangeError> {
        self.wait_for_subscriber()?;
        let mut sample = self
            .publisher
            .loan_slice_uninit(payload.len())
            .map_err(ipc("loaning a sample"))?;
        let checksum = protocol::copy_with_checksum(payload, sample.payload_mut());
        *sample.user_header_mut() = self.seq.stamp(header, checksum);
        // SAFETY: `copy_with_checksum` wrote every value of the payload.
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(ipc("sending"))?;
        self.notifier.notify().map_err(ipc("notifying"))?;
        Ok(())
    }

    fn send_with(
        &mut self,
        header: Header,
        len: usize,
        fill: &mut dyn FnMut(&mut PayloadWriter),
    ) -> Result<(), ExchangeError> {
        self.wait_for_subscriber()?;
        let mut sample = self
            .publisher
            .loan_slice_uninit(len)
            .map_err(ipc("loaning a sample"))?;
        protocol::fill_payload(sample.payload_mut(), fill)?;
        // SAFETY: `fill_payload` succeeded: all `len` values are written.
        let mut sample = unsafe { sample.assume_init() };
        let checksum = protocol::checksum(sample.payload());
        *sample.user_header_mut() = self.seq.stamp(header, checksum);
        sample.send().map_err(ipc("sending"))?;
        self.notifier.notify().map_err(ipc("notifying"))?;
        Ok(())
    }

    fn wait_policy(&self) -> Option<Wait> {
        Some(self.wait)
    }

    fn expect_answer_in(&mut self, after: Duration) {
        let lead = after.mul_f64(POLL_LEAD).max(POLL_LEAD_MIN);
        let lag = after.mul_f64(POLL_LAG).max(POLL_LAG_MIN);
        self.window = Some((after.saturating_sub(lead), after + lag));
    }

    fn receive_with(
        &mut self,
        timeout: Duration,
        read: &mut dyn FnMut(&Header, &[f64]),
    ) -> Result<Header, ExchangeError> {
        let window = self.window.take();
        let start = Instant::now();
        let mut last_cleanup = start;
        loop {
            if let Some(sample) = self.subscriber.receive().map_err(ipc("receiving"))? {
                let header = *sample.user_header();
                self.seq.check(&header, sample.payload())?;
                read(&header, sample.payload());
                self.peer_seen = true;
                // The notification of a sample read while polling would wake the next sleep for
                // nothing, and a side that only polls would pile them up in the socket.
                self.listener
                    .try_wait(|_| {})
                    .map_err(ipc("taking the events"))?;
                return Ok(header);
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Err(ExchangeError::Timeout {
                    peer: self.peer(),
                    seconds: timeout.as_secs_f64(),
                    waiting_for: "its next message".into(),
                });
            }
            if last_cleanup.elapsed() > Duration::from_secs(1) {
                last_cleanup = Instant::now();
                let _ = self.node.try_cleanup_dead_nodes();
                if self.peer_seen && self.incoming.dynamic_config().number_of_publishers() == 0 {
                    return Err(ExchangeError::PeerGone { peer: self.peer() });
                }
            }
            let in_window = window.is_some_and(|(from, to)| elapsed >= from && elapsed < to);
            if self.wait == Wait::Poll || elapsed < POLL_BEFORE_SLEEP || in_window {
                std::thread::yield_now();
                continue;
            }
            let mut wait = (timeout - elapsed).min(Duration::from_millis(250));
            if let Some((from, _)) = window.filter(|&(from, _)| elapsed < from) {
                wait = wait.min(from - elapsed);
            }
            self.sleep_until_event(wait)?;
        }
    }
}

/// Removes the shared-memory resources of dead iceoryx2 nodes (crashed workers of this or an
/// earlier run). Best effort: a failure to clean is not an error of the run.
pub fn cleanup_stale() {
    set_log_level(LogLevel::Error);
    if let Ok(node) = NodeBuilder::new().create::<ipc::Service>() {
        let _ = node.try_cleanup_dead_nodes();
    }
}

/// Number of iceoryx2 nodes on this machine whose process died without cleaning up (their
/// shared memory would be left behind).
pub fn dead_nodes() -> usize {
    set_log_level(LogLevel::Error);
    let mut dead = 0;
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if matches!(state, NodeState::Dead(_)) {
            dead += 1;
        }
        CallbackProgression::Continue
    });
    dead
}
