//! The exchange transports: lossless, in order, with counts and checksums checked.

use coupler::exchange::{local, shm::ShmEnd, Header, Kind, Side, Transport};
use std::time::Duration;

/// The fluid end sends messages of growing size, some with a tail after the records; the
/// particle end answers each with the payload transformed, written in place (`send_with`);
/// both check every value bit for bit. The fluid announces each answer as expected soon
/// (the polling window of the shared-memory transport).
fn ping_pong<P: Transport>(
    mut fluid: impl Transport,
    particles: impl FnOnce() -> P + Send + 'static,
) {
    // The particle end is made in its thread (iceoryx2 ports are not `Send`).
    let echo = std::thread::spawn(move || {
        let mut particles = particles();
        let mut buf = Vec::new();
        loop {
            let h = particles
                .receive(Duration::from_secs(10), &mut buf)
                .unwrap();
            if h.kind() == Some(Kind::Shutdown) {
                particles.send(Header::new(Kind::Ack, 0, 0), &[]).unwrap();
                return;
            }
            let mut r = Header::new(Kind::State, h.records as usize, h.fields as usize);
            r.step = h.step;
            r.tail = h.tail;
            particles
                .send_with(r, buf.len(), &mut |out| {
                    for v in &buf {
                        out.extend(&[-v]);
                    }
                })
                .unwrap();
        }
    });
    let mut buf = Vec::new();
    for (step, records) in [0usize, 1, 7, 100, 10_000, 3, 100_000]
        .into_iter()
        .enumerate()
    {
        let tail = 4 * (step % 2);
        let data: Vec<f64> = (0..records * 7 + tail)
            .map(|i| (i as f64).sin() * 1e3 + f64::EPSILON * i as f64)
            .collect();
        let mut h = Header::new(Kind::Fields, records, 7);
        h.step = step as u64;
        h.tail = tail as u64;
        fluid.send(h, &data).unwrap();
        fluid.expect_answer_in(Duration::from_millis(1));
        let r = fluid.receive(Duration::from_secs(10), &mut buf).unwrap();
        assert_eq!(r.kind(), Some(Kind::State));
        assert_eq!(r.step, step as u64);
        assert_eq!(r.tail, tail as u64);
        assert_eq!(buf.len(), data.len());
        assert!(buf
            .iter()
            .zip(&data)
            .all(|(a, b)| a.to_bits() == (-b).to_bits()));
    }
    fluid.send(Header::new(Kind::Shutdown, 0, 0), &[]).unwrap();
    assert_eq!(
        fluid
            .receive(Duration::from_secs(10), &mut buf)
            .unwrap()
            .kind(),
        Some(Kind::Ack)
    );
    echo.join().unwrap();
}

/// A `send_with` whose filler writes fewer values than announced sends nothing and is an
/// error; the next message goes through.
fn short_fill_is_an_error(mut a: impl Transport, mut b: impl Transport) {
    let h = Header::new(Kind::Fields, 3, 2);
    let err = a
        .send_with(h, 6, &mut |out| out.extend(&[1.0, 2.0, 3.0]))
        .unwrap_err();
    assert!(
        err.to_string().contains("6 values was sent with 3 written"),
        "{err}"
    );
    a.send_with(h, 6, &mut |out| out.extend(&[1.0; 6])).unwrap();
    let mut buf = Vec::new();
    let r = b.receive(Duration::from_secs(10), &mut buf).unwrap();
    assert_eq!((r.sequence, buf), (1, vec![1.0; 6]));
}

#[test]
fn short_fill_is_an_error_on_both_transports() {
    let (f, p) = local::pair();
    short_fill_is_an_error(f, p);
    let run = format!("test-short-fill-{}", std::process::id());
    let f = ShmEnd::open(&run, Side::Fluid, 1024, Duration::from_secs(10)).unwrap();
    let p = ShmEnd::open(&run, Side::Particles, 1024, Duration::from_secs(10)).unwrap();
    short_fill_is_an_error(f, p);
}

#[test]
fn local_transport_is_lossless() {
    let (f, p) = local::pair();
    ping_pong(f, move || p);
}

#[test]
fn shared_memory_transport_is_lossless() {
    let run = format!("test-exchange-{}", std::process::id());
    let f = ShmEnd::open(&run, Side::Fluid, 1024, Duration::from_secs(10)).unwrap();
    ping_pong(f, move || {
        ShmEnd::open(&run, Side::Particles, 1024, Duration::from_secs(10)).unwrap()
    });
}

#[test]
fn a_silent_peer_is_a_timeout_not_a_hang() {
    let (mut f, _p) = local::pair();
    let mut buf = Vec::new();
    let t = std::time::Instant::now();
    let e = f.receive(Duration::from_millis(200), &mut buf).unwrap_err();
    assert!(
        e.to_string()
            .contains("no message from the particle process"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(1));
}
