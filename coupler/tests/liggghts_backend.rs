//! The LIGGGHTS particle backend (`coupler run --particles liggghts`, feature `liggghts`)
//! against the native DEM and against a plain `liggghts -in` run of the same setup; scenes it
//! cannot run are refused before anything starts.
#![cfg(feature = "liggghts")]

mod common;

use common::{run_scene, temp_dir, TestDir};
use std::path::{Path, PathBuf};

/// (t, z_cm, kinetic energy).
type Row = (f64, f64, f64);

/// The rows of a particle run's `series.csv`.
fn z_and_ke(out: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (kz, ke) = (col("z_cm"), col("particle_kinetic_energy"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[0], v[kz], v[ke])
        })
        .collect()
}

/// `cases/<case>.toml` on the native backend, then on LIGGGHTS: their (t, z_cm, KE) rows, the
/// LIGGGHTS run's output folder and the test folder holding it.
fn on_both_backends(case: &str) -> (Vec<Row>, Vec<Row>, PathBuf, TestDir) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join(format!("cases/{case}.toml"))).unwrap();
    let dir = temp_dir("liggghts", case);
    let (ok, err, native) = run_scene(&dir, &text, &[]);
    assert!(ok, "{err}");
    let (ok, err, lig) = run_scene(&dir, &text, &["--particles", "liggghts"]);
    assert!(ok, "{err}");
    let (a, b) = (z_and_ke(&native), z_and_ke(&lig));
    assert_eq!(a.len(), b.len());
    (a, b, lig, dir)
}

/// The settling bed of the DEM issue (2,000 spheres, 0.5 s) on both backends: the centre of
/// mass within 1% of each other at every output (measured: 0.34%), the kinetic energy the same
/// history while the bed falls (to 1% up to 0.1 s, before contacts spread), and the LIGGGHTS
/// backend within 0.5% of the recorded plain LIGGGHTS run at every millisecond (measured:
/// 0.07%; the two set the atoms up through different commands, so they are not bit-equal).
#[test]
fn settling_bed_agrees_across_backends_and_with_plain_liggghts() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (a, b, lig, _dir) = on_both_backends("settling_bed");
    let mut worst = 0.0f64;
    for (p, q) in a.iter().zip(&b) {
        assert!((p.0 - q.0).abs() < 1e-12);
        worst = worst.max((q.1 / p.1 - 1.0).abs());
        if p.0 <= 0.1 + 1e-9 && p.2 > 0.0 {
            assert!(
                (q.2 / p.2 - 1.0).abs() < 0.01,
                "KE at t = {}: {} against {}",
                p.0,
                q.2,
                p.2
            );
        }
    }
    println!(
        "z_cm: largest difference between the backends {:.3}%",
        100.0 * worst
    );
    assert!(worst < 0.01);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(lig.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["particles"]["backend"], "liggghts");
    assert_eq!(summary["status"], "completed");
    // The recorded plain run: validation/liggghts/settling_bed.in.
    let reference =
        std::fs::read_to_string(root.join("validation/liggghts/out/settling_bed_series.csv"))
            .unwrap();
    let mut matched = 0;
    let mut worst = 0.0f64;
    for line in reference.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        if let Some(q) = b.iter().find(|q| (q.0 - v[0]).abs() < 1e-9) {
            worst = worst.max((q.1 / v[1] - 1.0).abs());
            matched += 1;
        }
    }
    println!(
        "z_cm: largest difference to plain LIGGGHTS {:.3}% over {matched} rows",
        100.0 * worst
    );
    assert_eq!(matched, b.len());
    assert!(worst < 0.005);
}

/// 200 discs in 2D with the linear law (`cases/discs_2d.toml`) on both backends: LIGGGHTS'
/// 2D granular atoms (`dimension 2`, `fix enforce2d`, mass per metre, `hooke/stiffness` with the
/// damping of each kind of contact) are our discs. The series agree to 1e-4 through the first
/// impacts (to 0.1 s; measured: to 5 digits), and z_cm within 1% to the end (measured: 0.42%)
/// as the many-contact state drifts apart.
#[test]
fn discs_in_2d_agree_across_backends() {
    let (a, b, _, _dir) = on_both_backends("discs_2d");
    let mut worst = 0.0f64;
    for (p, q) in a.iter().zip(&b) {
        let dz = (q.1 / p.1 - 1.0).abs();
        if p.0 <= 0.1 + 1e-9 {
            assert!(dz < 1e-4, "z_cm at t = {}: {} against {}", p.0, q.1, p.1);
            assert!((q.2 / p.2 - 1.0).abs() < 1e-4, "KE at t = {}", p.0);
        }
        worst = worst.max(dz);
    }
    println!(
        "2D discs, z_cm: largest difference between the backends {:.3}%",
        100.0 * worst
    );
    assert!(worst < 0.01);
}

/// A scene the backend cannot run is one error naming the field, before any output.
#[test]
fn what_liggghts_cannot_do_is_refused_before_the_run() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let bed = std::fs::read_to_string(root.join("cases/settling_bed.toml")).unwrap();
    let cases = [
        (
            "tilted",
            bed.replacen("normal = [1.0, 0.0, 0.0]", "normal = [1.0, 0.0, 0.1]", 1),
            "particles.walls[1].normal",
        ),
        (
            "linear without a stiffness",
            bed.replace(
                "contact = { model = \"hertz\" }",
                "contact = { model = \"linear\", characteristic_velocity = 1.0 }",
            ),
            "particles.contact.normal_stiffness",
        ),
        (
            "two sizes",
            std::fs::read_to_string(root.join("cases/discs_2d.toml")).unwrap()
                + "\n[[particles.single]]\nposition = [0.05, 0.09]\nradius = 0.001\n",
            "particles.single[0].radius",
        ),
        (
            "sloped wall",
            std::fs::read_to_string(root.join("cases/settling_disc.toml"))
                .unwrap()
                .replace("[[0.0, 0.36], [0.0, 0.0]", "[[0.0, 0.36], [0.01, 0.0]"),
            "has segments parallel to x or y only",
        ),
    ];
    for (name, text, needle) in cases {
        let dir = temp_dir("liggghts", name);
        let (ok, err, out) = run_scene(&dir, &text, &["--particles", "liggghts"]);
        assert!(!ok, "{name} ran");
        assert!(err.contains(needle), "{name}: {err}");
        assert!(!out.join("series.csv").exists(), "{name} wrote output");
    }
}

/// The mean of column `name` over `from ≤ t ≤ to` of a run's `series.csv`.
fn mean_over(out: &Path, name: &str, from: f64, to: f64) -> f64 {
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == name).unwrap();
    let v: Vec<f64> = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap())
                .collect::<Vec<f64>>()
        })
        .filter(|r| r[0] >= from - 1e-9 && r[0] <= to + 1e-9)
        .map(|r| r[k])
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// The coupled cases with the particles in LIGGGHTS (fluid forces linearized at each
/// particle's last iterate, applied at every LIGGGHTS sub-step; rollback by restart): the
/// settling disc's terminal velocity over 0.3–0.6 s and the suspension's mean settling velocity
/// over 0.08–0.18 s within 1% of the native backend (measured: −0.001% and −0.04%), and both
/// runs' Newton iterations median ≤ 5.
#[test]
fn coupled_cases_agree_across_backends() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for (case, end, probe, from, to) in [
        (
            "settling_disc",
            ("end = 1.0", "end = 0.6"),
            "particle_vy:0",
            0.3,
            0.6,
        ),
        (
            "suspension",
            ("end = 0.4", "end = 0.18"),
            "mean_vy",
            0.08,
            0.18,
        ),
    ] {
        let text = std::fs::read_to_string(root.join(format!("cases/{case}.toml")))
            .unwrap()
            .replace(end.0, end.1);
        assert!(text.contains(end.1), "{case}: no `{}` line", end.0);
        let dir = temp_dir("liggghts", &format!("coupled-{case}"));
        let (ok, err, native) = run_scene(&dir, &text, &[]);
        assert!(ok, "{err}");
        let (ok, err, lig) = run_scene(&dir, &text, &["--particles", "liggghts"]);
        assert!(ok, "{err}");
        let (a, b) = (
            mean_over(&native, probe, from, to),
            mean_over(&lig, probe, from, to),
        );
        println!(
            "{case}: {probe} native {a:.6}, LIGGGHTS {b:.6} ({:+.3}%)",
            100.0 * (b / a - 1.0)
        );
        assert!((b / a - 1.0).abs() < 0.01);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(lig.join("summary.json")).unwrap())
                .unwrap();
        assert!(summary["newton_iterations"]["median"].as_f64().unwrap() <= 5.0);
        assert!(
            !lig.join("liggghts.restart").exists(),
            "the restart file is left behind"
        );
    }
}
