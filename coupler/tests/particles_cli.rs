//! Particle-only scenes through the coupler: bad input is refused before any output exists,
//! and a run gives the same series.csv bit for bit, whatever the thread count.

mod common;

use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> common::TestDir {
    common::temp_dir("dem", name)
}

/// A small settling bed: 5 × 5 × 3 spheres in a 25 mm box.
const BED: &str = r#"
name = "small_bed"
dimension = 3
gravity = [0.0, 0.0, -9.81]
[time]
end = 0.05
step = 1e-3
output_interval = 0.025
[particles]
contact = { model = "hertz" }
dt = 1e-5
enclosed = true
[[particles.materials]]
name = "glass"
density = 2500.0
youngs_modulus = 5e6
poisson_ratio = 0.3
restitution = 0.5
friction = 0.5
[[particles.lattice]]
first = [0.0025, 0.0025, 0.01]
spacing = 0.005
counts = [5, 5, 3]
radius = 0.002
jitter = [0.0003, 0.0003, 0.0]
seed = 11
[[particles.walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[particles.walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
[[particles.walls]]
kind = "plane"
point = [0.025, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
[[particles.walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
[[particles.walls]]
kind = "plane"
point = [0.0, 0.025, 0.0]
normal = [0.0, -1.0, 0.0]
[[particles.probes]]
kind = "z_cm"
[[particles.probes]]
kind = "particle"
id = 7
quantity = "vz"
"#;

fn run(dir: &Path, text: &str, threads: usize) -> (bool, String, PathBuf) {
    common::run_scene(dir, text, &["--threads", &threads.to_string()])
}

#[test]
fn bad_particle_scenes_are_refused_naming_the_field() {
    let cases = [
        (
            "overlap",
            BED.replace("spacing = 0.005", "spacing = 0.0035"),
            "particles.overlap_tolerance",
        ),
        (
            "radius",
            BED.replace("radius = 0.002", "radius = 0.0"),
            "particles.lattice[0].radius",
        ),
        (
            "density",
            BED.replace("density = 2500.0", "density = -1.0"),
            "particles.materials[0].density",
        ),
        (
            "unstable dt",
            BED.replace("dt = 1e-5", "dt = 1e-4"),
            "particles.dt",
        ),
        (
            "not enclosed",
            BED.replace("point = [0.025, 0.0, 0.0]", "point = [0.02, 0.0, 0.0]"),
            "particles.enclosed",
        ),
        (
            "hertz in 2D",
            BED.replace("dimension = 3", "dimension = 2")
                .replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]"),
            "particles.contact.model",
        ),
        (
            "unknown field",
            BED.replace("friction = 0.5", "friction = 0.5\nfriciton = 0.4"),
            "friciton",
        ),
        (
            "a stiffness given to hertz",
            BED.replace(
                "contact = { model = \"hertz\" }",
                "contact = { model = \"hertz\", normal_stiffness = 1e5 }",
            ),
            "normal_stiffness",
        ),
        (
            "an impact speed for discs",
            BED.replace("dimension = 3", "dimension = 2")
                .replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]")
                .replace(
                    "contact = { model = \"hertz\" }",
                    "contact = { model = \"linear\", characteristic_velocity = 1.0 }",
                ),
            "particles.contact.characteristic_velocity",
        ),
        (
            "both stiffnesses",
            BED.replace(
                "contact = { model = \"hertz\" }",
                "contact = { model = \"linear\", normal_stiffness = 1e5, characteristic_velocity = 1.0 }",
            ),
            "particles.contact.characteristic_velocity",
        ),
        (
            "wrong gravity",
            BED.replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]"),
            "gravity",
        ),
        (
            "probe of a missing particle",
            BED.replace("id = 7", "id = 700"),
            "particles.probes[1].id",
        ),
    ];
    for (what, text, field) in cases {
        let dir = temp_dir(&what.replace(' ', "_"));
        let (ok, err, out) = run(&dir, &text, 1);
        assert!(!ok, "{what}: the run should fail");
        assert!(
            err.contains(field),
            "{what}: the message should name {field:?}, got: {err}"
        );
        assert_eq!(err.matches("error:").count(), 1, "{what}: {err}");
        assert!(!out.exists(), "{what}: no output may be written");
    }
}

#[test]
fn a_particle_run_is_bit_identical_across_runs_and_thread_counts() {
    let dir = temp_dir("repro");
    let (ok, err, out1) = run(&dir, BED, 1);
    assert!(ok, "{err}");
    let first = std::fs::read_to_string(out1.join("series.csv")).unwrap();
    assert!(first.starts_with("t,dt,newton_iterations,fluid_volume,fluid_kinetic_energy,particle_kinetic_energy,z_cm,particle_vz:7\n"));
    assert_eq!(first.lines().count(), 51);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out1.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["dimension"], 3);
    assert_eq!(summary["particles"]["count"], 75);
    assert_eq!(summary["particles"]["dem_steps"], 5000);
    assert!(out1.join("particles.pvd").exists());
    assert!(out1.join("vtk/particles_00002.vtp").exists());
    // The bed has fallen (from 1.5 cm) and touches the floor.
    let z = summary["probes"]["z_cm"].as_f64().unwrap();
    assert!(z < 0.01, "z_cm {z}");
    let (ok, err, again) = run(&dir, BED, 1);
    assert!(ok, "{err}");
    assert_eq!(
        std::fs::read_to_string(again.join("series.csv")).unwrap(),
        first
    );
    let (ok, err, two) = run(&dir, BED, 2);
    assert!(ok, "{err}");
    assert_eq!(
        std::fs::read_to_string(two.join("series.csv")).unwrap(),
        first,
        "two threads must give the same series as one"
    );
}
