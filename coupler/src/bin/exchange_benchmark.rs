//! Round-trip latency of one fluid–particle exchange over iceoryx2 shared memory, between two
//! processes, for 1e2, 1e4 and 1e6 particles: the fluid end sends a `Fields` message, the
//! particle end answers with a `State` message without computing anything, with as many values
//! per particle as the 2D coupling sends with the default closure, away from the free surface
//! (5 out, 7 back). Prints median and 90th percentile in µs.
//!
//! `cargo run --release -p coupler --bin exchange_benchmark [-- --rounds 200]`

use coupler::exchange::shm::ShmEnd;
use coupler::exchange::{Header, Kind, Side, Transport};
use std::time::{Duration, Instant};

const SIZES: [usize; 3] = [100, 10_000, 1_000_000];

/// Values per particle out (`Fields` for the consistent closure: fluid velocity, n_f, ∇p) and
/// back (`State`: position, velocity, drag, drag coefficient), as the 2D coupling sends them.
const FIELDS: usize = 5;
const STATE: usize = 7;

fn echo(run_id: &str) -> Result<(), Box<dyn std::error::Error>> {
    let mut end = ShmEnd::open(run_id, Side::Particles, 1 << 20, Duration::from_secs(30))?;
    let mut buf = Vec::new();
    let mut reply = Vec::new();
    loop {
        let h = end.receive(Duration::from_secs(60), &mut buf)?;
        match h.kind() {
            Some(Kind::Shutdown) => {
                end.send(Header::new(Kind::Ack, 0, 0), &[])?;
                return Ok(());
            }
            _ => {
                let n = h.records as usize;
                reply.resize(n * STATE, 0.5);
                end.send(Header::new(Kind::State, n, STATE), &reply)?;
            }
        }
    }
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() == 3 && args[1] == "--echo" {
        return echo(&args[2]);
    }
    let rounds: usize = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|i| args.get(i + 1))
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(200);
    let run_id = format!("exchange-bench-{}", std::process::id());
    let mut peer = std::process::Command::new(std::env::current_exe()?)
        .args(["--echo", &run_id])
        .spawn()?;
    let mut end = ShmEnd::open(&run_id, Side::Fluid, 1 << 20, Duration::from_secs(30))?;
    let mut buf = Vec::new();
    println!("round trip of one exchange (Fields out, State back), {rounds} rounds each:");
    println!(
        "| particles | payload out + back | median µs | p90 µs | memcpy of the same bytes, µs |"
    );
    println!("|---|---|---|---|---|");
    for n in SIZES {
        let data = vec![0.25; n * FIELDS];
        let rounds = if n >= 1_000_000 {
            rounds.min(50)
        } else {
            rounds
        };
        let mut times = Vec::with_capacity(rounds);
        for k in 0..rounds + 5 {
            let t0 = Instant::now();
            end.send(Header::new(Kind::Fields, n, FIELDS), &data)?;
            let h = end.receive(Duration::from_secs(30), &mut buf)?;
            let dt = t0.elapsed().as_secs_f64() * 1e6;
            assert_eq!(h.records as usize, n);
            if k >= 5 {
                times.push(dt);
            }
        }
        // Baseline: writing and reading the same bytes once each in this process.
        let t0 = Instant::now();
        let mut copy = data.clone();
        let mut back = vec![0.5; n * STATE];
        copy[0] += back[1];
        back[0] += copy[1];
        let memcpy = t0.elapsed().as_secs_f64() * 1e6;
        std::hint::black_box((&copy, &back));
        let bytes = n * (FIELDS + STATE) * 8;
        println!(
            "| {n} | {:.2} MB | {:.1} | {:.1} | {memcpy:.1} |",
            bytes as f64 / 1e6,
            percentile(&mut times, 0.5),
            percentile(&mut times, 0.9)
        );
    }
    end.send(Header::new(Kind::Shutdown, 0, 0), &[])?;
    end.receive(Duration::from_secs(30), &mut buf)?;
    peer.wait()?;
    Ok(())
}
