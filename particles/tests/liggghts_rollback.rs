//! Rollback with the LIGGGHTS backend (feature `liggghts`): after `save`, every `restore` and
//! advance repeats the same advance bit for bit, contact and wall histories included, for
//! spheres (Hertz) and discs (linear law). (A restore that restored nothing would advance on
//! from the end of the last attempt and differ.) This is what the coupling's rollback to
//! tⁿ at every Newton iteration needs. (One LIGGGHTS instance at a time: one test.)
#![cfg(feature = "liggghts")]

use particles::liggghts::LiggghtsDem;
use particles::{DemConfig, Plane, Space, Space3};

/// The scene's `[particles]` table with the glass of the DEM cross-checks.
fn config(text: &str) -> DemConfig {
    toml::from_str(&format!("{text}{GLASS}")).expect("test scene parses")
}

const GLASS: &str = r#"
[[materials]]
name = "glass"
density = 2500.0
youngs_modulus = 5e6
poisson_ratio = 0.3
restitution = 0.5
friction = 0.5
"#;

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
    let mut lig = LiggghtsDem::new(&cfg, &dem, &dir.join("log")).unwrap();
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

#[test]
fn a_restore_repeats_the_advance_bit_for_bit() {
    rollback_repeats::<Space3>(SPHERES, &[0.0, 0.0, -9.81], "spheres");
    rollback_repeats::<Plane>(DISCS, &[0.0, -9.81], "discs");
}
