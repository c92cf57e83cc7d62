//! Wall time of the two particle backends side by side on the same scene: the coupler runs it
//! with `--particles native` and `--particles liggghts`, alternately, `--rounds` times each,
//! one thread each. Prints the medians of the run's wall time and of its `dem` phase, the
//! particle steps per second of the `dem` phase, and the ratios (LIGGGHTS over native).
//!
//! `cargo build --release --features coupler/liggghts &&
//!  cargo run --release -p validation --bin backend_benchmark -- [--scene cases/settling_bed.toml] [--rounds 3]`

use anyhow::{bail, Result};
use clap::Parser;
use std::path::PathBuf;
use std::process::Command;
use validation::{median, workspace_root};

#[derive(Parser)]
struct Args {
    /// Scene (a dry 3D scene the LIGGGHTS backend runs).
    #[arg(long, default_value = "cases/settling_bed.toml")]
    scene: PathBuf,
    /// Runs per backend.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Output folder.
    #[arg(long, default_value = "out/backend_benchmark")]
    out: PathBuf,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let coupler = validation::coupler_binary()?;
    let scene = if args.scene.is_absolute() {
        args.scene.clone()
    } else {
        workspace_root().join(&args.scene)
    };
    let backends = ["native", "liggghts"];
    // (wall, dem, particle steps per second) per backend.
    let mut runs: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); backends.len()];
    for round in 0..args.rounds {
        for (b, backend) in backends.iter().enumerate() {
            let out = args.out.join(format!("{backend}_{round}"));
            let status = Command::new(&coupler)
                .args(["run", "--quiet", "--particles", backend, "--out"])
                .arg(&out)
                .arg(&scene)
                .status()?;
            if !status.success() {
                bail!("the {backend} run failed (is the coupler built with `--features coupler/liggghts`?)");
            }
            let s: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json"))?)?;
            let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
            runs[b].push((
                f(&s["wall_seconds"]),
                f(&s["phase_seconds"]["dem"]),
                f(&s["particles"]["particle_steps_per_second"]),
            ));
        }
    }
    println!(
        "{} ({} rounds each, alternating, one thread):",
        args.scene.display(),
        args.rounds
    );
    println!("| backend | wall s (median) | dem s (median) | particle steps/s of dem |");
    println!("|---|---|---|---|");
    let mut medians = Vec::new();
    for (b, backend) in backends.iter().enumerate() {
        let column = |k: fn(&(f64, f64, f64)) -> f64| median(runs[b].iter().map(k).collect());
        let m = (column(|r| r.0), column(|r| r.1), column(|r| r.2));
        println!("| {backend} | {:.2} | {:.2} | {:.3e} |", m.0, m.1, m.2);
        medians.push(m);
    }
    println!(
        "LIGGGHTS / native: wall {:.2}, dem {:.2}",
        medians[1].0 / medians[0].0,
        medians[1].1 / medians[0].1
    );
    Ok(())
}
