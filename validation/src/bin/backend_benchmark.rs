//! Wall time of the two particle backends side by side on the same scenes: the coupler runs
//! each with `--particles native` and `--particles liggghts`, alternately, `--rounds` times
//! each, one thread each. Prints per scene the medians of the run's wall time, of its `dem`
//! phase and of its `exchange` phase (a share of the wall time; coupled scenes), and the ratios
//! LIGGGHTS over native.
//!
//! `cargo build --release --features coupler/liggghts &&
//!  cargo run --release -p validation --bin backend_benchmark --
//!  [--scenes cases/settling_bed.toml,cases/suspension.toml,cases/suspension_10k.toml] [--rounds 3]`

use anyhow::{bail, Result};
use clap::Parser;
use std::path::PathBuf;
use std::process::Command;
use validation::{median, workspace_root};

#[derive(Parser)]
struct Args {
    /// Scenes that the LIGGGHTS backend runs.
    #[arg(
        long,
        value_delimiter = ',',
        default_values_t = [
            "cases/settling_bed.toml".to_string(),
            "cases/suspension.toml".to_string(),
            "cases/suspension_10k.toml".to_string(),
        ]
    )]
    scenes: Vec<String>,
    /// Runs per backend and scene.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Output folder.
    #[arg(long, default_value = "out/backend_benchmark")]
    out: PathBuf,
}

/// (wall, dem, exchange) seconds of one run.
type Run = (f64, f64, f64);

fn main() -> Result<()> {
    let args = Args::parse();
    let coupler = validation::coupler_binary()?;
    let backends = ["native", "liggghts"];
    println!(
        "{} rounds per backend and scene, alternating, one thread; medians:",
        args.rounds
    );
    println!("| scene | backend | wall s | dem s | exchange | LIGGGHTS / native (wall, dem) |");
    println!("|---|---|---|---|---|---|");
    for scene in &args.scenes {
        let path = PathBuf::from(scene);
        let path = if path.is_absolute() {
            path
        } else {
            workspace_root().join(path)
        };
        let name = path
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy());
        let mut runs: Vec<Vec<Run>> = vec![Vec::new(); backends.len()];
        for round in 0..args.rounds {
            for (b, backend) in backends.iter().enumerate() {
                let out = args.out.join(format!("{name}_{backend}_{round}"));
                let status = Command::new(&coupler)
                    .args(["run", "--quiet", "--particles", backend, "--out"])
                    .arg(&out)
                    .arg(&path)
                    .status()?;
                if !status.success() {
                    bail!("{scene}: the {backend} run failed (is the coupler built with `--features coupler/liggghts`?)");
                }
                let s: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json"))?)?;
                let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
                runs[b].push((
                    f(&s["wall_seconds"]),
                    f(&s["phase_seconds"]["dem"]),
                    f(&s["phase_seconds"]["exchange"]),
                ));
            }
        }
        let m: Vec<Run> = runs
            .iter()
            .map(|r| {
                let column = |k: fn(&Run) -> f64| median(r.iter().map(k).collect());
                (column(|r| r.0), column(|r| r.1), column(|r| r.2))
            })
            .collect();
        for (b, backend) in backends.iter().enumerate() {
            let ratio = if b == 1 {
                format!("{:.2}, {:.2}", m[1].0 / m[0].0, m[1].1 / m[0].1)
            } else {
                String::new()
            };
            println!(
                "| {name} | {backend} | {:.2} | {:.2} | {:.2}% | {ratio} |",
                m[b].0,
                m[b].1,
                100.0 * m[b].2 / m[b].0
            );
        }
    }
    Ok(())
}
