//! Compares a dam-break run with Martin & Moyce (1952) and plots it.
//!
//! Usage: `cargo run --release -p validation --bin dam_break -- OUT_DIR [--a 0.146] [--g 9.81]
//! [--code PFEM]`
//! Writes `OUT_DIR/martin_moyce.json`, `OUT_DIR/front.png` and `OUT_DIR/height.png`.
//!
//! The errors are those of the front, `front_x` (the main body's last node); when the
//! run also has the column `front_x_deep` (a `front_x` probe with a `min_depth`, as in
//! `cases/dam_break.toml`), its errors are reported next to them and it is plotted too.

use anyhow::Result;
use clap::Parser;
use std::path::PathBuf;
use validation::dam_break::{errors, Curves, Setup};
use validation::plot::{lines, Curve};
use validation::{read_reference, workspace_root, Series};

/// The column of the deep front, when the scene has it.
const DEEP: &str = "front_x_deep";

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
    /// The code that wrote the series, for the plots' legends (a peer's run is compared the same
    /// way: `validation/scripts/openfoam_dam_break.py`).
    #[arg(long, default_value = "PFEM")]
    code: String,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let series = Series::read(&args.out.join("series.csv"))?;
    let setup = Setup {
        a: args.a,
        g: args.g,
    };
    let curves = Curves::from_series(&series, setup)?;
    let reference = workspace_root().join("validation/reference");
    let e = errors(&curves, &reference)?;
    let deep = if series.columns.iter().any(|c| c == DEEP) {
        let c = Curves::from_series_with_front(&series, setup, DEEP)?;
        let e = errors(&c, &reference)?;
        Some((c, e))
    } else {
        None
    };
    let mut report = serde_json::json!({ "front_x": e });
    if let Some((_, e)) = &deep {
        report[DEEP] = serde_json::to_value(e)?;
    }
    std::fs::write(
        args.out.join("martin_moyce.json"),
        serde_json::to_string_pretty(&report)? + "\n",
    )?;
    println!("{}", serde_json::to_string_pretty(&report)?);

    let front = read_reference(&reference.join("martin_moyce_1952_surge_front_a2.25in_n2eq2.csv"))?;
    let height =
        read_reference(&reference.join("martin_moyce_1952_residual_height_a2.25in_n2eq2.csv"))?;
    let front_curve = |c: &Curves| -> Vec<(f64, f64)> {
        c.t_front
            .iter()
            .copied()
            .zip(c.z.iter().copied())
            .filter(|p| p.0 <= 4.0)
            .collect()
    };
    let sim = front_curve(&curves);
    let shifted: Vec<(f64, f64)> = sim.iter().map(|&(t, z)| (t + e.best_shift, z)).collect();
    let code = &args.code;
    let shift_label = format!("{code} shifted by {:.3} in T", e.best_shift);
    let front_label = format!("{code} (front_x: the main body's last point)");
    let deep_label = format!("{code} (front_x_deep: where the body is min_depth deep)");
    let mut plotted = vec![
        Curve {
            label: &front_label,
            points: sim,
            markers: false,
        },
        Curve {
            label: &shift_label,
            points: shifted,
            markers: false,
        },
    ];
    if let Some((c, _)) = &deep {
        plotted.push(Curve {
            label: &deep_label,
            points: front_curve(c),
            markers: false,
        });
    }
    plotted.push(Curve {
        label: "Martin & Moyce (1952), Table 2",
        points: front,
        markers: true,
    });
    lines(
        &args.out.join("front.png"),
        "Dam break: surge front",
        "T = t sqrt(2g/a)",
        "Z = x_front / a",
        &plotted,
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
                label: code,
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
