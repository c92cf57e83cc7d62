//! What the coupling needs of the LIGGGHTS backend (feature `liggghts`), checked through its
//! library. (One LIGGGHTS instance at a time: one test runs the checks in turn.)
//! - Rollback: after `save`, every `restore` and advance repeats the same advance bit for bit,
//!   contact and wall histories included, for spheres (Hertz) and discs (linear law). (A
//!   restore that restored nothing would advance on from the end of the last attempt and
//!   differ.)
//! - Fluid forces: a disc under F = β (u − v) + b relaxes to its terminal velocity as the
//!   analytic solution does, also after a restore.
#![cfg(feature = "liggghts")]

use particles::liggghts::{LiggghtsDem, LinearFluidForce};
use particles::{DemConfig, Plane, Space, Space3};

mod common;

/// The scene's `[particles]` table with the glass of the DEM cross-checks.
fn config(text: &str) -> DemConfig {
    common::config(&format!("{text}{}", common::GLASS))
}

/// 3D: 27 spheres dropped in a heap onto a floor between two walls (many contacts, sliding).
const SPHERES: &str = r#"
contact = { model = "hertz" }
dt = 1e-5
skin = 0.001
[[lattice]]
first = [0.0045, 0.0045, 0.004]
spacing = 0.0047
counts = [3, 3, 3]
radius = 0.002
jitter = [0.0003, 0.0003, 0.0]
seed = 7
[[walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
"#;

/// 2D: 30 discs with the linear law, the same kind of heap.
const DISCS: &str = r#"
contact = { model = "linear", normal_stiffness = 1e4 }
dt = 1e-5
skin = 0.001
[[lattice]]
first = [0.0045, 0.004]
spacing = 0.0047
counts = [6, 5]
radius = 0.002
jitter = [0.0003, 0.0003]
seed = 7
[[walls]]
kind = "plane"
point = [0.0, 0.0]
normal = [0.0, 1.0]
[[walls]]
kind = "plane"
point = [0.0, 0.0]
normal = [1.0, 0.0]
"#;

/// Positions, velocities and spins, as bits.
fn state<S: Space>(dem: &particles::Dem<S>) -> Vec<u64> {
    let p = dem.particles();
    (0..p.len())
        .flat_map(|i| {
            S::to_xyz(p.x[i])
                .into_iter()
                .chain(S::to_xyz(p.v[i]))
                .chain(S::angular_to_xyz(p.w[i]))
        })
        .map(f64::to_bits)
        .collect()
}

fn rollback_repeats<S: Space>(text: &str, gravity: &[f64], name: &str) {
    let cfg = config(text);
    let mut dem = cfg.build::<S>(gravity).unwrap();
    let dir = std::env::temp_dir().join(format!("liggghts-rollback-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut lig = LiggghtsDem::new(&cfg, &dem, &dir.join("log"), false).unwrap();
    // Let the heap land first, so the saved state has contacts with shear history.
    lig.advance_to(&mut dem, 0.03).unwrap();
    let at_save = state(&dem);
    lig.save(&dir.join("restart")).unwrap();
    // As the coupling does: every attempt of a step starts from the restore.
    lig.restore().unwrap();
    lig.advance_to(&mut dem, 0.04).unwrap();
    let first = state(&dem);
    assert_ne!(
        first, at_save,
        "{name}: the particles must move after the save"
    );
    for attempt in 1..3 {
        lig.restore().unwrap();
        lig.advance_to(&mut dem, 0.04).unwrap();
        assert!(
            state(&dem) == first,
            "{name}: attempt {attempt} after the restore differs"
        );
        assert!((dem.time() - 0.04).abs() < 1e-12);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// One glass disc (r = 1 mm) in still water under gravity, with F = β (0 − v) + b, b its
/// buoyancy ρ_f V g: m dv/dt = −β v + b + m g, so v(t) = v_∞ (1 − e^(−t/τ)) with
/// v_∞ = (b + m g)/β and τ = m/β. Measured against it at 0.05 s and, after a save at 0.05 s,
/// each time at 0.1 s (about 3τ) after a restore, to 1e-3 (velocity Verlet with the force of
/// the sub-step's start: an error of order Δt/τ = 3e-4; measured 6.5e-5 and 2.4e-5).
fn fluid_force_gives_the_relaxation() {
    let cfg = config(
        r#"
contact = { model = "linear", normal_stiffness = 1e4 }
dt = 1e-5
[[single]]
position = [0.05, 0.05]
radius = 0.001
"#,
    );
    let g = 9.81;
    let mut dem = cfg.build::<Plane>(&[0.0, -g]).unwrap();
    let dir = std::env::temp_dir().join(format!("liggghts-fluid-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut lig = LiggghtsDem::new(&cfg, &dem, &dir.join("log"), true).unwrap();
    let (m, volume) = (dem.particles().mass[0], std::f64::consts::PI * 1e-6);
    let (beta, b) = (0.23, 1000.0 * volume * g);
    let force = LinearFluidForce {
        beta,
        velocity: [0.0; 3],
        rest: [0.0, b, 0.0],
    };
    let exact = |t: f64| (b - m * g) / beta * (1.0 - (-t * beta / m).exp());
    lig.set_fluid_forces(&[force]).unwrap();
    lig.advance_to(&mut dem, 0.05).unwrap();
    // Also before any restore: the forces written before the first advance act in it.
    let v = dem.particles().v[0].y;
    assert!((v / exact(0.05) - 1.0).abs() < 1e-3, "{v} at 0.05 s");
    lig.save(&dir.join("restart")).unwrap();
    for attempt in 0..2 {
        lig.restore().unwrap();
        lig.set_fluid_forces(&[force]).unwrap();
        lig.advance_to(&mut dem, 0.1).unwrap();
        let v = dem.particles().v[0];
        let e = exact(0.1);
        println!("attempt {attempt}: v_y = {:.6e}, exact {e:.6e}", v.y);
        assert!((v.y / e - 1.0).abs() < 1e-3, "{} against {e}", v.y);
        assert_eq!(v.x, 0.0);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sphere in free fall, advanced in outer steps of 2 and of 1.5 DEM steps in turn: each
/// advance ends exactly on its time (two shortened steps for 1.5), and velocity Verlet is exact
/// under constant gravity,
/// so v = −g t and z = z₀ − ½ g t² to round-off at every outer step. (A new `timestep`
/// reaches the integrator only through a run's setup: without it the shortened steps moved
/// the sphere by the old Δt, 2.5e-7 relative off in z.)
fn free_fall_ends_each_advance_on_time() {
    let cfg = config(
        r#"
contact = { model = "hertz" }
dt = 1e-5
[[single]]
position = [0.5, 0.5, 1.0]
radius = 0.002
"#,
    );
    let g = 9.81;
    let mut dem = cfg.build::<Space3>(&[0.0, 0.0, -g]).unwrap();
    let dir = std::env::temp_dir().join(format!("liggghts-fall-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut lig = LiggghtsDem::new(&cfg, &dem, &dir.join("log"), false).unwrap();
    let mut t = 0.0;
    for k in 0..400 {
        // Outer steps of 2 DEM steps and of 1.5, in turn: Δt changes at every advance.
        t += if k % 2 == 0 { 2e-5 } else { 1.5e-5 };
        lig.advance_to(&mut dem, t).unwrap();
        let (x, v) = (dem.particles().x[0], dem.particles().v[0]);
        assert!((v.z + g * t).abs() < 1e-12, "v_z = {} at t = {t}", v.z);
        assert!(
            (x.z - (1.0 - 0.5 * g * t * t)).abs() < 1e-12,
            "z = {} at t = {t}",
            x.z
        );
        assert!((dem.time() - t).abs() < 1e-15);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn what_the_coupling_needs_of_liggghts() {
    free_fall_ends_each_advance_on_time();
    rollback_repeats::<Space3>(SPHERES, &[0.0, 0.0, -9.81], "spheres");
    rollback_repeats::<Plane>(DISCS, &[0.0, -9.81], "discs");
    fluid_force_gives_the_relaxation();
}
