//! Work-precision of the coupled settling disc (`cases/settling_disc.toml`): wall time
//! against the terminal-velocity error over fluid spacings h (as multiples of the disc
//! diameter d = 2 mm), the error measured against the Sucker–Brauer correlation the drag law
//! uses (0.19962 m/s), over 0.3–0.6 s.
//!
//! `cargo build --release && cargo run --release -p validation --bin settling_work_precision --
//!  [--spacings 0.02,0.01,0.005] [--out out/settling_work_precision]`
//! Writes `settling_work_precision.csv` and `.png`.

use anyhow::{bail, Context, Result};
use clap::Parser;
use std::path::PathBuf;
use std::process::Command;
use validation::plot::{lines, Curve};
use validation::{workspace_root, Series};

#[derive(Parser)]
struct Args {
    /// Fluid spacings h, m.
    #[arg(long, value_delimiter = ',', default_values_t = [0.02, 0.01, 0.005])]
    spacings: Vec<f64>,
    /// Output folder.
    #[arg(long, default_value = "out/settling_work_precision")]
    out: PathBuf,
}

/// The correlation's terminal velocity of the case's disc.
fn correlation() -> f64 {
    particles::fluid_forces::disc_terminal_velocity(0.001, 2500.0, 1000.0, 1e-3, 9.81)
}

fn main() -> Result<()> {
    let args = Args::parse();
    let coupler = validation::coupler_binary()?;
    std::fs::create_dir_all(&args.out)?;
    let base = std::fs::read_to_string(workspace_root().join("cases/settling_disc.toml"))?;
    let u_ref = correlation();
    let mut csv = String::from(
        "spacing,h_over_d,wall_seconds,terminal_velocity,relative_error,newton_median\n",
    );
    let mut points = Vec::new();
    let spacing_line = base
        .lines()
        .find(|l| l.starts_with("spacing = "))
        .context("the case has no `spacing = ` line")?
        .to_string();
    if !base.contains("end = 1.0") {
        bail!("the case has no `end = 1.0` line");
    }
    for &h in &args.spacings {
        let text = base
            .replace(&spacing_line, &format!("spacing = {h}"))
            .replace("end = 1.0", "end = 0.6");
        let dir = args.out.join(format!("h{h}"));
        std::fs::create_dir_all(&dir)?;
        std::fs::write(dir.join("scene.toml"), text)?;
        let status = Command::new(&coupler)
            .args(["run", "--quiet", "--out"])
            .arg(dir.join("out"))
            .arg(dir.join("scene.toml"))
            .status()?;
        if !status.success() {
            bail!("the run with h = {h} failed");
        }
        let series = Series::read(&dir.join("out/series.csv"))?;
        let (t, v) = (series.column("t")?, series.column("particle_vy:0")?);
        let late: Vec<f64> = t
            .iter()
            .zip(&v)
            .filter(|(t, _)| **t >= 0.3)
            .map(|(_, v)| -v)
            .collect();
        let u = late.iter().sum::<f64>() / late.len() as f64;
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json"))?)?;
        let wall = summary["wall_seconds"].as_f64().unwrap_or(f64::NAN);
        let err = u / u_ref - 1.0;
        csv.push_str(&format!(
            "{h},{},{wall:.3},{u:.6},{err:.5},{}\n",
            h / 0.002,
            summary["newton_iterations"]["median"]
        ));
        points.push((wall, err.abs()));
        println!(
            "h = {h} m ({} d): u = {u:.5} m/s ({:+.2}%), {wall:.2} s",
            h / 0.002,
            100.0 * err
        );
    }
    std::fs::write(args.out.join("settling_work_precision.csv"), &csv)?;
    lines(
        &args.out.join("settling_work_precision.png"),
        "Settling disc: wall time against terminal-velocity error",
        "wall time, s",
        "|u / u_correlation - 1|",
        &[Curve {
            label: "coupled PFEM-DEM",
            points,
            markers: true,
        }],
        false,
    )?;
    Ok(())
}
