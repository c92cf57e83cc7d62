//! The coupler binary as a user meets it: bad scenes are refused before any output exists, a
//! run writes the output contract, and the same scene gives the same series bit for bit.

mod common;

use common::{assert_whole_rows, coupler, kill_worker_after};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> common::TestDir {
    common::temp_dir("test", name)
}

const TANK: &str = r#"
name = "small_tank"
gravity = [0.0, -9.81]
[time]
end = 0.2
output_interval = 0.1
[fluid]
density = 1000.0
viscosity = 1.0e-3
bulk_modulus = 2.2e9
spacing = 0.1
regions = [{ rectangle = { min = [0.0, 0.0], max = [1.0, 0.5] } }]
[fluid.solver]
dt_max = 0.02
[[walls]]
polyline = [[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
[[probes]]
name = "bottom_pressure"
kind = "pressure"
point = [0.5, 0.0]
"#;

/// `coupler run --quiet [extra] --out DIR/out DIR/<scene>`: (success, standard error).
fn run_file(dir: &Path, scene: &str, extra: &[&str]) -> (bool, String) {
    let o = coupler()
        .args(["run", "--quiet"])
        .args(extra)
        .arg("--out")
        .arg(dir.join("out"))
        .arg(dir.join(scene))
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Runs `coupler run` on scene text; returns (success, stderr, output dir).
fn run_scene(dir: &Path, text: &str) -> (bool, String, PathBuf) {
    common::run_scene(dir, text, &[])
}

#[test]
fn bad_scenes_give_one_clear_error_naming_the_field_and_write_nothing() {
    let cases = [
        (
            "negative density",
            TANK.replace("density = 1000.0", "density = -1000.0"),
            "fluid.density",
        ),
        (
            "zero spacing",
            TANK.replace("spacing = 0.1", "spacing = 0.0"),
            "fluid.spacing",
        ),
        (
            "unknown field",
            TANK.replace("viscosity = 1.0e-3", "viscosity = 1.0e-3\nvsicosity = 2.0"),
            "vsicosity",
        ),
        (
            "NaN",
            TANK.replace("bulk_modulus = 2.2e9", "bulk_modulus = nan"),
            "fluid.bulk_modulus",
        ),
        (
            "fluid outside every wall",
            TANK.replace(
                "max = [1.0, 0.5]",
                "max = [1.0, 0.5] } }, { rectangle = { min = [5.0, 5.0], max = [6.0, 6.0]",
            ),
            "fluid.regions[1]",
        ),
        (
            "overlapping walls",
            TANK.replace(
                "[1.0, 0.0], [1.0, 1.0]]",
                "[1.0, 0.0], [1.0, 1.0]]\n[[walls]]\npolyline = [[0.5, 0.0], [0.8, 0.0]]",
            ),
            "walls",
        ),
        (
            "volume control radius below alpha",
            TANK.replace(
                "viscosity = 1.0e-3",
                "viscosity = 1.0e-3\nremesh = { volume_control_radius = 1.1 }",
            ),
            "fluid.remesh.volume_control_radius",
        ),
        (
            "volume control reach below its radius",
            TANK.replace(
                "viscosity = 1.0e-3",
                "viscosity = 1.0e-3\nremesh = { volume_control_reach = 1.2 }",
            ),
            "fluid.remesh.volume_control_reach",
        ),
        (
            "volume control reach NaN",
            TANK.replace(
                "viscosity = 1.0e-3",
                "viscosity = 1.0e-3\nremesh = { volume_control_reach = nan }",
            ),
            "fluid.remesh.volume_control_reach",
        ),
        (
            "wall-contact hysteresis of a whole edge",
            TANK.replace(
                "viscosity = 1.0e-3",
                "viscosity = 1.0e-3\nremesh = { wall_contact_hysteresis = 1.0 }",
            ),
            "fluid.remesh.wall_contact_hysteresis",
        ),
        (
            "wetting distance within the wall distance",
            TANK.replace(
                "viscosity = 1.0e-3",
                "viscosity = 1.0e-3\nremesh = { wetting_distance = 0.25 }",
            ),
            "fluid.remesh.wetting_distance",
        ),
        (
            "pressure probe beside the tank",
            TANK.replace("point = [0.5, 0.0]", "point = [5.0, 0.0]"),
            "probes[0].point",
        ),
        (
            "volume-neutral surface with the staggered scheme",
            TANK.replace("[fluid.solver]", "[fluid.solver]\nscheme = \"staggered\""),
            "fluid.solver.volume_neutral_surface",
        ),
        (
            "negative front depth",
            TANK.replace(
                "point = [0.5, 0.0]",
                "point = [0.5, 0.0]\n[[probes]]\nname = \"front\"\nkind = \"front_x\"\nmin_depth = -0.01",
            ),
            "probes[1].min_depth",
        ),
        (
            "gate opening at zero speed",
            TANK.replace(
                "[1.0, 0.0], [1.0, 1.0]]",
                "[1.0, 0.0], [1.0, 1.0]]\n[[walls]]\npolyline = [[0.5, 0.5], [0.5, 1.0]]\nopening = { speed = 0.0 }",
            ),
            "walls[1].opening.speed",
        ),
        (
            "gate that moves and opens",
            TANK.replace(
                "[1.0, 0.0], [1.0, 1.0]]",
                "[1.0, 0.0], [1.0, 1.0]]\n[[walls]]\npolyline = [[0.5, 0.5], [0.5, 1.0]]\nvelocity = [0.0, 1.0]\nopening = { speed = 1.0 }",
            ),
            "walls[1].opening",
        ),
        (
            "gate with wall-contact tracking",
            TANK.replace(
                "[1.0, 0.0], [1.0, 1.0]]",
                "[1.0, 0.0], [1.0, 1.0]]\n[[walls]]\npolyline = [[0.5, 0.5], [0.5, 1.0]]\nopening = { speed = 1.0 }",
            )
            .replace(
                "viscosity = 1.0e-3",
                "viscosity = 1.0e-3\nremesh = { wall_contact_tracking = true }",
            ),
            "walls[1].opening",
        ),
        ("missing file", String::new(), "cannot read scene file"),
    ];
    for (what, text, field) in cases {
        let dir = temp_dir(&what.replace(' ', "_"));
        let (ok, err, out) = if what == "missing file" {
            let (ok, err) = run_file(&dir, "nope.toml", &[]);
            (ok, err, dir.join("out"))
        } else {
            run_scene(&dir, &text)
        };
        assert!(!ok, "{what}: the run should fail");
        assert!(
            err.contains(field),
            "{what}: the message should name {field:?}, got: {err}"
        );
        assert_eq!(
            err.matches("error:").count(),
            1,
            "{what}: one error expected, got: {err}"
        );
        assert!(!out.exists(), "{what}: no output may be written");
    }
}

#[test]
fn a_run_writes_the_output_contract_and_is_reproducible() {
    let dir = temp_dir("repro");
    let (ok, err, out) = run_scene(&dir, TANK);
    assert!(ok, "{err}");
    let first = std::fs::read(out.join("series.csv")).unwrap();
    let header = String::from_utf8_lossy(&first)
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert_eq!(header, "t,dt,newton_iterations,fluid_volume,fluid_kinetic_energy,particle_kinetic_energy,bottom_pressure");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["dimension"], 2);
    for key in ["remesh", "assemble", "solve", "dem", "exchange", "output"] {
        assert!(
            summary["phase_seconds"][key].is_number(),
            "phase_seconds.{key}"
        );
    }
    // ρ g H = 4905 Pa at the floor of the 0.5 m deep tank (coarse mesh, 1%).
    let p = summary["probes"]["bottom_pressure"].as_f64().unwrap();
    assert!((p + 4905.0).abs() < 49.0, "bottom pressure {p}");
    assert!(out.join("fluid.pvd").exists());
    assert!(out.join("vtk/fluid_00000.vtu").exists());
    assert!(out.join("vtk/fluid_00002.vtu").exists());
    let (ok, err, _) = run_scene(&dir, TANK);
    assert!(ok, "{err}");
    let second = std::fs::read(out.join("series.csv")).unwrap();
    assert!(
        first == second,
        "two runs of the same scene must give the same series.csv"
    );
}

#[test]
fn step_frames_add_frames_without_changing_the_run() {
    let dir = temp_dir("step_frames");
    let (ok, err, out) = run_scene(&dir, TANK);
    assert!(ok, "{err}");
    let plain = std::fs::read(out.join("series.csv")).unwrap();
    // Steps of 0.02 s: the window holds the steps ending at 0.04, 0.06 and 0.08 s, none on a
    // multiple of 0.03, so a step shortened for a frame would show in the series.
    let with = TANK.replace("end = 0.2", "end = 0.2\nstep_frames = [0.03, 0.09]");
    let (ok, err, out) = run_scene(&dir, &with);
    assert!(ok, "{err}");
    assert!(
        std::fs::read(out.join("series.csv")).unwrap() == plain,
        "step frames must not change the run"
    );
    let pvd = std::fs::read_to_string(out.join("fluid.pvd")).unwrap();
    // Frames at 0, 0.1 and 0.2 s from output_interval, and three steps in the window.
    assert_eq!(pvd.matches("<DataSet").count(), 6, "{pvd}");
    assert!(out.join("vtk/fluid_00005.vtu").exists());
    // Run again into the same folder with fewer frames: none of the six is left beside the
    // three new ones, and a file the run did not write stays.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let (ok, err, out) = run_scene(&dir, TANK);
    assert!(ok, "{err}");
    let frames = std::fs::read_dir(out.join("vtk")).unwrap().count();
    assert_eq!(frames, 3, "frames of the previous run left behind");
    assert!(out.join("notes.txt").exists());
    let bad = TANK.replace("end = 0.2", "end = 0.2\nstep_frames = [0.09, 0.03]");
    let (ok, err, _) = run_scene(&dir, &bad);
    assert!(!ok && err.contains("time.step_frames"), "{err}");
    // A particle-only scene has no fluid frames to write.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/bounce.toml");
    let bounce = std::fs::read_to_string(path).unwrap();
    let dry = bounce.replacen("[time]", "[time]\nstep_frames = [0.0, 0.01]", 1);
    let (ok, err, _) = run_scene(&dir, &dry);
    assert!(!ok && err.contains("time.step_frames"), "{err}");
}

#[test]
fn killing_the_fluid_process_is_reported_and_leaves_readable_output() {
    let dir = temp_dir("kill");
    let k = kill_worker_after(&dir, &TANK.replace("end = 0.2", "end = 1000.0"), "fluid", 3);
    assert!(!k.success);
    assert!(
        k.waited.as_secs_f64() < 2.0,
        "reported after {:?}",
        k.waited
    );
    assert!(k.stderr.contains("fluid process failed"), "{}", k.stderr);
    // What was written so far stays readable: a header and whole rows.
    assert_whole_rows(&k.out, 2);
}

/// A particle solver that does not exist, or one asked for a scene without particles, is one
/// error naming the flag, before any output.
#[test]
fn an_unknown_or_needless_particle_backend_is_an_error() {
    let dir = temp_dir("backend");
    std::fs::write(dir.join("scene.toml"), TANK).unwrap();
    for (backend, message) in [
        ("yade", "--particles must be native or liggghts"),
        ("liggghts", "no `[particles]` table"),
    ] {
        let (ok, err) = run_file(&dir, "scene.toml", &["--particles", backend]);
        assert!(!ok);
        assert!(err.contains(message), "{backend}: {err}");
        assert!(!dir.join("out").exists());
    }
}

/// An output path that is a file is one error saying so, and the file is left as it was.
#[test]
fn an_output_path_that_is_a_file_is_an_error() {
    let dir = temp_dir("out_is_a_file");
    std::fs::write(dir.join("scene.toml"), TANK).unwrap();
    std::fs::write(dir.join("out"), "mine").unwrap();
    let (ok, err) = run_file(&dir, "scene.toml", &[]);
    assert!(!ok);
    assert!(err.contains("is a file, not a folder"), "{err}");
    assert_eq!(std::fs::read_to_string(dir.join("out")).unwrap(), "mine");
}
