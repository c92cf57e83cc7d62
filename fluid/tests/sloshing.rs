//! A sloshing tank: water 0.5 m deep in a tank 1 m wide, released from a surface tilted by
//! ±0.05 m (the first mode and its odd harmonics), at h = 0.025 m for 4 s (3.4 periods).
//!
//! Its level goes up and down both walls, so it tests what the dam break hardly does: how the
//! remesh keeps the volume where a free surface moves along a steep wall. The wall rules drop a
//! contact triangle of about h²/2 as the level falls past a wall node and take a smaller one back
//! as it rises, and a calm surface has no triangle across it for the volume control to add: the
//! run loses 1.6% by 4 s without `remesh.volume_surface_correction`, which gives what the
//! remeshes have lost beyond h² (or 0.05% of the water where that is less) back by moving the
//! free surface out.

use fluid::config::{FluidConfig, WallConfig};
use fluid::FluidSolver;

/// What a run of [`slosh`] records at every step.
struct Run {
    t: Vec<f64>,
    /// x of the fluid's centroid less the tank's middle, m.
    xc: Vec<f64>,
    /// Volume, m², from t = 0.
    volume: Vec<f64>,
    /// The sloshing energy at t = 0 (kinetic plus potential above the rest state of the same
    /// volume, J per m), its changes in the remeshes and in the solves over the run, and of the
    /// remeshes' those where the surface correction acted and those where only the volume
    /// control's triangles did.
    energy: [f64; 5],
    /// The least and the largest sloshing energy over the run, J per m.
    energy_range: (f64, f64),
    /// The remeshes where the surface correction acted.
    corrections: usize,
}

/// The tank to `t_end`, with `extra` appended to the fluid table.
fn slosh(extra: &str, t_end: f64) -> Run {
    let cfg: FluidConfig = toml::from_str(&format!(
        "density = 1000.0\nviscosity = 1e-3\nbulk_modulus = 2.2e9\nspacing = 0.025\n\
         regions = [{{ polygon = {{ vertices = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.45], [0.0, 0.55]] }} }}]\n\
         [solver]\ndt_max = 0.005\n{extra}"
    ))
    .unwrap();
    let walls = vec![WallConfig {
        polyline: vec![[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
        velocity: [0.0, 0.0],
        condition: Default::default(),
        opening: None,
    }];
    let mut s = FluidSolver::new(cfg, &walls, [0.0, -9.81]).unwrap();
    // At rest a volume V fills the tank 1 m wide to the height V: potential energy ρ g V²/2.
    let above_rest = |e: f64, v: f64| e - 1000.0 * 9.81 * 0.5 * v * v;
    let energy_of =
        |s: &FluidSolver| above_rest(s.kinetic_energy() + s.potential_energy(), s.mesh_volume());
    let e0 = energy_of(&s);
    let mut run = Run {
        t: vec![],
        xc: vec![],
        volume: vec![s.volume()],
        energy: [e0, 0.0, 0.0, 0.0, 0.0],
        energy_range: (e0, e0),
        corrections: 0,
    };
    let mut last = run.energy[0];
    while s.t < t_end - 1e-12 {
        let r = s.step(t_end - s.t).unwrap();
        assert!(r.converged);
        let after_remesh = above_rest(r.energy_after_remesh, r.volume_after_remesh);
        let now = energy_of(&s);
        run.energy[1] += after_remesh - last;
        if r.changes.surface_correction != 0.0 {
            run.energy[3] += after_remesh - last;
            run.corrections += 1;
        } else if r.changes.control.added + r.changes.control.removed > 0 {
            run.energy[4] += after_remesh - last;
        }
        run.energy[2] += now - after_remesh;
        last = now;
        run.energy_range = (run.energy_range.0.min(now), run.energy_range.1.max(now));
        let (mut area, mut moment) = (0.0, 0.0);
        for e in &s.mesh.elements {
            let p = e.map(|i| s.nodes.x[i as usize]);
            let a = 0.5 * (p[1] - p[0]).perp(&(p[2] - p[0]));
            area += a;
            moment += a * (p[0].x + p[1].x + p[2].x) / 3.0;
        }
        run.t.push(s.t);
        run.xc.push(moment / area - 0.5);
        run.volume.push(s.volume());
    }
    let [e0, remesh, solve, corrected, controlled] = run.energy;
    println!(
        "sloshing energy at the end {:.3} E0: the remeshes changed it by {:+.3} E0 ({:+.3} E0 in \
         those with a surface correction, {:+.3} E0 in the others where the volume control \
         acted), the solves by {:+.3} E0; over the run from {:.3} to {:.3} E0; {} surface \
         corrections",
        1.0 + (remesh + solve) / e0,
        remesh / e0,
        corrected / e0,
        controlled / e0,
        solve / e0,
        run.energy_range.0 / e0,
        run.energy_range.1 / e0,
        run.corrections
    );
    run
}

#[test]
fn a_sloshing_tank_keeps_its_volume_and_the_period_of_linear_theory() {
    let Run { t, xc, volume, .. } = slosh("", 4.0);
    let v0 = volume[0];
    let error = volume
        .iter()
        .map(|v| (v / v0 - 1.0).abs())
        .fold(0.0, f64::max);
    // The period from the zero crossings of the centroid's sway.
    let crossings: Vec<f64> = (1..xc.len())
        .filter(|&i| (xc[i - 1] > 0.0) != (xc[i] > 0.0))
        .map(|i| t[i - 1] + xc[i - 1] / (xc[i - 1] - xc[i]) * (t[i] - t[i - 1]))
        .collect();
    let period =
        2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    // Linear theory, first mode: ω² = g k tanh(k H), k = π / L. The finite amplitude (k A = 0.16)
    // lengthens it by 0.2% (Tadjbakhsh & Keller 1960).
    let k = std::f64::consts::PI;
    let expected = 2.0 * std::f64::consts::PI / (9.81 * k * (0.5 * k).tanh()).sqrt();
    println!(
        "volume error {:.3}% (h²/V = {:.3}%), period {period:.4} s against {expected:.4} s ({:+.2}%), {} crossings",
        100.0 * error,
        100.0 * 0.025f64.powi(2) / v0,
        100.0 * (period / expected - 1.0),
        crossings.len()
    );
    // After every remesh the remeshes' drift is within h² or, where that is less, 0.05% of the
    // water (h² is 0.128% of it here), unless the correction's limits stop it (a shift above
    // 0.1 h, an element inverted, a wall crossed), and the solves keep the volume to about
    // 1e-7: 0.048% measured, 1.59% without the correction. This checks that the correction
    // acts whenever it should.
    let limit = (0.025f64.powi(2) / v0).min(5e-4);
    assert!(error < limit + 1e-5, "volume error {error}");
    // Measured −1.75% at h = 0.025 and −1.1% at h = 0.0125 (validation/README.md, "Sloshing").
    assert!((period / expected - 1.0).abs() < 0.03, "period {period}");
}

/// The same run without `volume_surface_correction`, for its figures in validation/README.md
/// (`cargo test --release -p fluid --test sloshing -- --ignored --nocapture`).
#[test]
#[ignore]
fn without_the_surface_correction() {
    let run = slosh("[remesh]\nvolume_surface_correction = false", 4.0);
    let v0 = run.volume[0];
    let error = run
        .volume
        .iter()
        .map(|v| (v / v0 - 1.0).abs())
        .fold(0.0, f64::max);
    println!("volume error {:.3}%", 100.0 * error);
}
