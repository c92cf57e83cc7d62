//! Hindered settling: the mean settling velocity of a homogeneous suspension against what the
//! drag closure predicts, for two volume fractions and two closures (`cases/suspension.toml`).
//!
//! The prediction: in a closed tank the volume flux is zero, n_f v_f + (1 − n_f) v_p = 0, so
//! the superficial slip n_f (v_f − v_p) equals −v_p; the pressure gradient carries the mixture's
//! weight, so with Ω∇p buoyancy the drag on a particle is n_f Ω (ρ_p − ρ_f) g. The consistent
//! closure F_d = f_d0 n_f^(−χ) then gives ½ ρ_f C_d 2r v_p² n_f^(−χ) = π r² n_f (ρ_p − ρ_f) g; the
//! paper-literal one, f_d0 n_f^(−(χ+1)), has n_f² on the right.

mod common;

use particles::fluid_forces::{cd_cylinder, di_felice_chi};
use std::path::Path;
use std::process::Command;

fn predicted(n_f: f64, literal: bool) -> f64 {
    let (r, rho_p, rho_f, mu, g) = (0.001, 2500.0, 1000.0, 1e-3, 9.81);
    let mut v: f64 = 0.1;
    for _ in 0..200 {
        let re = rho_f * 2.0 * r * v / mu;
        let rhs = std::f64::consts::PI * r * r * n_f.powi(1 + literal as i32) * (rho_p - rho_f) * g;
        v = (rhs / (0.5 * rho_f * cd_cylinder(re) * 2.0 * r * n_f.powf(-di_felice_chi(re)))).sqrt();
    }
    v
}

/// Runs the suspension with `counts` discs per side and `closure`; returns the mean settling
/// velocity and mean n_f over 0.08–0.18 s (after the start, before the bottom layer lands).
/// (mean settling velocity, mean n_f at the particles, summary.json, the run's folder: kept
/// if the caller's checks fail).
fn settle(counts: usize, closure: &str) -> (f64, f64, serde_json::Value, common::TestDir) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let spacing = 0.1 / counts as f64;
    let text = std::fs::read_to_string(root.join("cases/suspension.toml"))
        .unwrap()
        .replace("end = 0.4", "end = 0.18")
        .replace(
            "counts = [22, 22]",
            &format!("counts = [{counts}, {counts}]"),
        )
        .replace("spacing = 0.004545", &format!("spacing = {spacing}"))
        .replace(
            "first = [0.00227, 0.03]",
            &format!("first = [{}, 0.03]", spacing / 2.0),
        )
        .replace("drag = \"consistent\"", &format!("drag = \"{closure}\""));
    let dir = common::temp_dir("hindered", &format!("{counts}-{closure}"));
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_coupler"))
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(dir.join("scene.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = series.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (kv, kn) = (col("mean_vy"), col("mean_fluid_fraction"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .filter(|r: &Vec<f64>| r[0] >= 0.08 - 1e-9)
        .collect();
    let n = rows.len() as f64;
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (
        -rows.iter().map(|r| r[kv]).sum::<f64>() / n,
        rows.iter().map(|r| r[kn]).sum::<f64>() / n,
        summary,
        dir,
    )
}

#[test]
fn hindered_settling_matches_the_closure_it_uses() {
    for counts in [22, 18] {
        for (closure, literal) in [("consistent", false), ("paper_literal", true)] {
            let (v, n_f, summary, _dir) = settle(counts, closure);
            let momentum = &summary["momentum"];
            let expect = predicted(n_f, literal);
            println!(
                "{counts}x{counts} discs, {closure}: n_f = {n_f:.4}, settling {v:.5} m/s, closure predicts {expect:.5} ({:+.2}%); single disc {:.5}",
                100.0 * (v / expect - 1.0),
                predicted(1.0, false)
            );
            assert!((v / expect - 1.0).abs() < 0.03);
            // Check 3, momentum: in the closed tank, fluid plus particles change momentum only
            // by gravity and the walls. What is left, against the particles' weight impulse
            // (the momentum the coupling passes to the fluid, and the fluid to the floor):
            let total = momentum["residual_relative_to_particle_weight"]
                .as_f64()
                .unwrap();
            let solves = momentum["residual_without_remesh_relative_to_particle_weight"]
                .as_f64()
                .unwrap();
            println!(
                "  momentum residual {:.3}% of the particles' weight impulse ({:.3}% without the remeshes)",
                100.0 * total,
                100.0 * solves
            );
            assert!(total < 0.01, "momentum residual {total}");
            // The water's own volume ∫ n_f dV: at t = 0 the mesh's area less the discs' (Eq. 2
            // distributes each disc's whole volume over the nodes), and in the closed tank it
            // changes only as much as the mesh's area does.
            let (water, mesh) = (&summary["water_volume"], &summary["fluid_volume"]);
            let discs = (counts * counts) as f64 * std::f64::consts::PI * 0.001f64.powi(2); // r = 1 mm
            let w0 = water["initial"].as_f64().unwrap();
            let a0 = mesh["initial"].as_f64().unwrap();
            assert!(
                (w0 - (a0 - discs)).abs() < 1e-12 * a0,
                "{w0} against {}",
                a0 - discs
            );
            let change = water["max_relative_change"].as_f64().unwrap();
            println!("  water volume: largest change {:.3}%", 100.0 * change);
            assert!(change < 0.01, "water volume change {change}");
        }
    }
}
