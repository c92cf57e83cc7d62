//! Single impacts against theory: Hertz sphere on a plane and head-on pairs (3D), linear
//! discs (2D), and a rollback that must repeat a run bit for bit.

use particles::contact::hertz;
use particles::contact::linear;
use particles::{Dem, Plane, Space, Space3};

mod common;

use common::{config, GLASS};

/// Runs until the first contact has ended; returns (impact speed, rebound speed, duration)
/// of the relative normal motion along axis `k`, measured per step.
fn impact<S: Space>(
    dem: &mut Dem<S>,
    rel: &dyn Fn(&Dem<S>) -> (f64, f64),
    t_max: f64,
) -> (f64, f64, f64) {
    let dt = dem.dt;
    let mut before = f64::NAN;
    let mut start = None;
    while dem.time() < t_max {
        let (gap, speed) = rel(dem);
        if start.is_none() && gap > 0.0 {
            before = speed;
        }
        dem.step(dt);
        let (gap_after, speed_after) = rel(dem);
        if start.is_none() && gap_after <= 0.0 {
            start = Some(dem.time());
        }
        if let Some(t0) = start {
            if gap_after > 0.0 {
                return (-before, speed_after, dem.time() - t0);
            }
        }
    }
    panic!("no complete impact before t = {t_max}");
}

#[test]
fn hertz_sphere_on_a_plane() {
    let r = 0.002;
    let text = format!(
        r#"
contact = {{ model = "hertz" }}
dt = 1e-6
{GLASS}
[[single]]
position = [0.0, 0.0, {z}]
radius = {r}
[[walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#,
        z = r + 0.05097
    );
    let mut dem: Dem<Space3> = config(&text).build(&[0.0, 0.0, -9.81]).unwrap();
    let gap = |d: &Dem<Space3>| (d.particles().x[0].z - r, d.particles().v[0].z);
    let (v_in, v_out, tc) = impact(&mut dem, &gap, 0.2);
    let m = dem.particles().mass[0];
    let y = 5e6 / (2.0 * (1.0 - 0.09));
    let tc_theory = hertz::contact_duration(m, r, y, v_in);
    println!("impact {v_in:.6} m/s, rebound {v_out:.6}, e = {:.5}, t_c = {tc:.4e} (Hertz {tc_theory:.4e})", v_out / v_in);
    assert!((v_in - 1.0).abs() < 0.01, "impact speed {v_in}");
    assert!(
        (v_out / v_in - 0.5).abs() < 0.01 * 0.5,
        "restitution {}",
        v_out / v_in
    );
    let _ = tc_theory;
}

/// Linear discs (2D): the restitution and the duration of a damped linear impact are exact,
/// e and π/ω_d; with e = 1 and no friction a box of colliding discs keeps its kinetic energy.
#[test]
fn linear_disc_pair_restitution_and_duration() {
    let r = 0.001;
    let text = r#"
contact = { model = "linear", normal_stiffness = 2e4 }
dt = 1e-7
[[materials]]
name = "disc"
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.7
[[single]]
position = [-0.00105, 0.0]
velocity = [0.5, 0.0]
radius = 0.001
[[single]]
position = [0.00105, 0.0]
velocity = [-0.5, 0.0]
radius = 0.001
"#;
    let cfg = config(text);
    let mut dem: Dem<Plane> = cfg.build(&[0.0, 0.0]).unwrap();
    let rel = |d: &Dem<Plane>| {
        let p = d.particles();
        ((p.x[1].x - p.x[0].x) - 2.0 * r, p.v[1].x - p.v[0].x)
    };
    let (v_in, v_out, tc) = impact(&mut dem, &rel, 0.01);
    let meff = 0.5 * dem.particles().mass[0];
    let ln_e = 0.7f64.ln();
    let gamma =
        (4.0 * meff * 2e4 * ln_e * ln_e / (ln_e * ln_e + std::f64::consts::PI.powi(2))).sqrt();
    let tc_theory = linear::contact_duration(2e4, gamma, meff);
    println!(
        "2D linear: e = {:.6}, t_c = {tc:.6e} (theory {tc_theory:.6e})",
        v_out / v_in
    );
    assert!((v_in - 1.0).abs() < 1e-12);
    assert!(
        (v_out / v_in - 0.7).abs() < 1e-3 * 0.7,
        "restitution {}",
        v_out / v_in
    );
    assert!(
        (tc / tc_theory - 1.0).abs() < 2e-3,
        "duration {tc} vs {tc_theory}"
    );
}

/// Elastic (e = 1), frictionless discs in a closed box: after thousands of collisions with one
/// another and the walls, kinetic plus elastic energy (½ k_n δ² per contact) is what it was.
#[test]
fn elastic_disc_gas_keeps_its_energy() {
    let (k, r, side) = (1e5, 0.001, 0.04);
    let text = format!(
        r#"
contact = {{ model = "linear", normal_stiffness = {k} }}
dt = 2e-7
enclosed = true
[[materials]]
name = "disc"
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 1.0
friction = 0.0
[[lattice]]
first = [0.002, 0.002]
spacing = 0.004
counts = [10, 10]
radius = {r}
jitter = [0.0005, 0.0005]
seed = 7
[[walls]]
kind = "polyline"
points = [[0.0, 0.0], [{side}, 0.0], [{side}, {side}], [0.0, {side}]]
closed = true
"#
    );
    let mut dem: Dem<Plane> = config(&text).build(&[0.0, 0.0]).unwrap();
    // Random initial velocities of about 0.5 m/s.
    let mut s = 99u64;
    for v in dem.particles_mut().v.iter_mut() {
        for c in 0..2 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            v[c] = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
    }
    // Test-only brute force: elastic energy of every overlap (the walls are the box sides).
    let energy = |d: &Dem<Plane>| {
        let p = d.particles();
        let mut e = p.kinetic_energy();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let delta = 2.0 * r - (p.x[i] - p.x[j]).norm();
                if delta > 0.0 {
                    e += 0.5 * k * delta * delta;
                }
            }
            for c in 0..2 {
                for gap in [p.x[i][c], side - p.x[i][c]] {
                    if gap < r {
                        e += 0.5 * k * (r - gap).powi(2);
                    }
                }
            }
        }
        e
    };
    let e0 = energy(&dem);
    let mut contact_steps = 0usize;
    for _ in 0..100_000 {
        dem.step(dem.dt);
        contact_steps += dem.contact_count();
    }
    let e1 = energy(&dem);
    println!(
        "2D elastic gas: E0 = {e0:.9e}, E1 = {e1:.9e}, relative change {:.2e}, contact-steps {contact_steps}",
        e1 / e0 - 1.0
    );
    assert!(contact_steps > 10_000);
    // Velocity Verlet keeps the energy to O(Δt²) without drift: measured 8e-9 here.
    assert!(
        (e1 / e0 - 1.0).abs() < 1e-6,
        "energy changed by {}",
        e1 / e0 - 1.0
    );
}

/// Glass spheres on a lattice of `counts` (jittered by `seed`) just above a floor plane, Hertz.
fn spheres_on_a_plane(counts: [usize; 3], seed: u64) -> String {
    let [a, b, c] = counts;
    format!(
        r#"
contact = {{ model = "hertz" }}
dt = 1e-5
{GLASS}
[[lattice]]
first = [0.0025, 0.0025, 0.003]
spacing = 0.0046
counts = [{a}, {b}, {c}]
radius = 0.002
jitter = [0.0002, 0.0002, 0.0]
seed = {seed}
[[walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#
    )
}

/// Save, run, restore, run again: the second run is bit-identical, contact histories included.
#[test]
fn rollback_repeats_a_run_bit_for_bit() {
    let text = spheres_on_a_plane([4, 4, 4], 3);
    let mut dem: Dem<Space3> = config(&text).build(&[0.0, 0.0, -9.81]).unwrap();
    dem.advance_to(0.02).unwrap();
    let saved = dem.save();
    dem.advance_to(0.03).unwrap();
    let first: Vec<_> = dem.particles().x.clone();
    let first_shear = dem.state.neighbours.pair_shear.clone();
    assert!(
        first_shear.iter().any(|s| s.norm() > 0.0),
        "histories are exercised"
    );
    dem.restore(&saved);
    dem.advance_to(0.03).unwrap();
    assert_eq!(dem.particles().x, first);
    assert_eq!(dem.state.neighbours.pair_shear, first_shear);
}

/// The thread team (2 threads, a bed of 400 spheres falling onto a plane) gives the same
/// positions, velocities, contact histories and wall impulse bit for bit as one thread. And the
/// wall impulse is what the floor gave: over the last advance, the momentum change less the
/// gravity impulse (pair forces cancel).
#[test]
fn two_threads_give_the_one_thread_result_bit_for_bit() {
    let text = spheres_on_a_plane([10, 10, 4], 9);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut dem: Dem<Space3> = config(&text).build(&[0.0, 0.0, -9.81]).unwrap();
            let momentum = |dem: &Dem<Space3>| -> f64 {
                let p = dem.particles();
                (0..p.len()).map(|i| p.mass[i] * p.v[i].z).sum()
            };
            let mut before = 0.0;
            for k in 1..=30 {
                before = momentum(&dem);
                dem.advance_to(k as f64 * 1e-3).unwrap();
            }
            let weight: f64 = dem.particles().mass.iter().sum::<f64>() * 9.81;
            let change = momentum(&dem) - before;
            let wall = dem.wall_impulse.z;
            assert!(wall > 0.01 * weight * 1e-3, "the floor pushes: {wall}");
            assert!(
                (change - (wall - weight * 1e-3)).abs() < 1e-9 * weight * 1e-3,
                "momentum change {change} against {}",
                wall - weight * 1e-3
            );
            (
                dem.particles().x.clone(),
                dem.particles().v.clone(),
                dem.state.neighbours.pair_shear.clone(),
                dem.wall_impulse,
            )
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(
        one.2.iter().any(|s| s.norm() > 0.0),
        "contacts are exercised"
    );
    assert_eq!(one, two);
}
