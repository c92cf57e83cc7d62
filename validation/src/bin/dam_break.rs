//! Compares a dam-break run with Martin & Moyce (1952) and plots it.
//!
//! Usage: `cargo run --release -p validation --bin dam_break -- OUT_DIR [--a 0.146] [--g 9.81]`
//! Writes `OUT_DIR/martin_moyce.json`, `OUT_DIR/front.png` and `OUT_DIR/height.png`.

use anyhow::Result;
use clap::Parser;
use std::path::PathBuf;
use validation::dam_break::{errors, Curves, Setup};
use validation::plot::{lines, Curve};
use validation::{read_reference, workspace_root, Series};

#[derive(Parser)]
struct Args {
    /// Output folder of a dam-break run (with series.csv).
    out: PathBuf,
    /// Column width a, m.
    #[arg(long, default_value_t = 0.146)]
    a: f64,
    /// Gravity, m/s².
    #[arg(long, default_value_t = 9.81)]
    g: f64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let series = Series::read(&args.out.join("series.csv"))?;
    let curves = Curves::from_series(
        &series,
        Setup {
            a: args.a,
            g: args.g,
        },
    )?;
    let reference = workspace_root().join("validation/reference");
    let e = errors(&curves, &reference)?;
    std::fs::write(
        args.out.join("martin_moyce.json"),
        serde_json::to_string_pretty(&e)? + "\n",
    )?;
    println!("{}", serde_json::to_string_pretty(&e)?);

    let front = read_reference(&reference.join("martin_moyce_1952_surge_front_a2.25in_n2eq2.csv"))?;
    let height =
        read_reference(&reference.join("martin_moyce_1952_residual_height_a2.25in_n2eq2.csv"))?;
    let sim: Vec<(f64, f64)> = curves
        .t_front
        .iter()
        .copied()
        .zip(curves.z.iter().copied())
        .filter(|p| p.0 <= 4.0)
        .collect();
    let shifted: Vec<(f64, f64)> = sim.iter().map(|&(t, z)| (t + e.best_shift, z)).collect();
    let shift_label = format!("PFEM shifted by {:.3} in T", e.best_shift);
    lines(
        &args.out.join("front.png"),
        "Dam break: surge front",
        "T = t sqrt(2g/a)",
        "Z = x_front / a",
        &[
            Curve {
                label: "PFEM",
                points: sim,
                markers: false,
            },
            Curve {
                label: &shift_label,
                points: shifted,
                markers: false,
            },
            Curve {
                label: "Martin & Moyce (1952), Table 2",
                points: front,
                markers: true,
            },
        ],
        false,
    )?;
    let hs: Vec<(f64, f64)> = curves
        .tau
        .iter()
        .copied()
        .zip(curves.height.iter().copied())
        .filter(|p| p.0 <= 8.0 && p.1.is_finite())
        .collect();
    lines(
        &args.out.join("height.png"),
        "Dam break: residual column height",
        "tau = t sqrt(g/a)",
        "H / 2a",
        &[
            Curve {
                label: "PFEM",
                points: hs,
                markers: false,
            },
            Curve {
                label: "Martin & Moyce (1952), Table 6",
                points: height,
                markers: true,
            },
        ],
        false,
    )?;
    Ok(())
}
