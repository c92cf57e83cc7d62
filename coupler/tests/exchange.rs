//! The exchange transports: lossless, in order, with counts and checksums checked.

use coupler::exchange::{local, shm::ShmEnd, Header, Kind, Side, Transport};
use std::time::Duration;

/// The fluid end sends messages of growing size; the particle end answers each with the
/// payload transformed, written in place (`send_with`); both check every value bit for bit.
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
            particles
                .send_with(r, buf.len(), &mut |out| {
                    for (o, v) in out.iter_mut().zip(&buf) {
                        *o = -v;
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
        let data: Vec<f64> = (0..records * 7)
            .map(|i| (i as f64).sin() * 1e3 + f64::EPSILON * i as f64)
            .collect();
        let mut h = Header::new(Kind::Fields, records, 7);
        h.step = step as u64;
        fluid.send(h, &data).unwrap();
        let r = fluid.receive(Duration::from_secs(10), &mut buf).unwrap();
        assert_eq!(r.kind(), Some(Kind::State));
        assert_eq!(r.step, step as u64);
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
