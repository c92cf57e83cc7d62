//! A sloshing tank: water 0.5 m deep in a tank 1 m wide, released from a surface tilted by
//! ±0.05 m (the first mode and its odd harmonics), at h = 0.025 m for 4 s (3.4 periods).
//!
//! Its level goes up and down both walls, so it tests what the dam break hardly does: how the
//! remesh keeps the volume where a free surface moves along a steep wall. The wall rules drop a
//! contact triangle of about h²/2 as the level falls past a wall node and take a smaller one back
//! as it rises, and a calm surface has no triangle across it for the volume control to add: the
//! run lost 1.16% by 4 s before `remesh.volume_surface_correction` (1.9% by 6 s), which gives
//! what the remeshes have lost beyond h² back by moving the free surface out.

use fluid::config::{FluidConfig, WallConfig};
use fluid::FluidSolver;

/// x of the fluid's centroid less the tank's middle, m, and the volume, m², at every step to
/// `t_end`, with `extra` appended to the fluid table.
fn slosh(extra: &str, t_end: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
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
    }];
    let mut s = FluidSolver::new(cfg, &walls, [0.0, -9.81]).unwrap();
    let (mut t, mut xc, mut volume) = (vec![], vec![], vec![s.volume()]);
    while s.t < t_end - 1e-12 {
        assert!(s.step(t_end - s.t).unwrap().converged);
        let (mut area, mut moment) = (0.0, 0.0);
        for e in &s.mesh.elements {
            let p = e.map(|i| s.nodes.x[i as usize]);
            let a = 0.5 * (p[1] - p[0]).perp(&(p[2] - p[0]));
            area += a;
            moment += a * (p[0].x + p[1].x + p[2].x) / 3.0;
        }
        t.push(s.t);
        xc.push(moment / area - 0.5);
        volume.push(s.volume());
    }
    (t, xc, volume)
}

#[test]
fn a_sloshing_tank_keeps_its_volume_and_the_period_of_linear_theory() {
    let (t, xc, volume) = slosh("", 4.0);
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
    // After every remesh the remeshes' drift is within h² (0.128% of the water here) unless the
    // correction's limits stop it (a shift above 0.1 h, an element inverted, a wall crossed),
    // and the solves keep the volume to about 1e-7: 0.125% measured, 1.16% without the
    // correction. This checks that the correction acts whenever it should.
    assert!(error < 0.025f64.powi(2) / v0 + 1e-5, "volume error {error}");
    // Measured −1.5% at h = 0.025 and −1.1% at h = 0.0125 (validation/README.md, "Sloshing").
    assert!((period / expected - 1.0).abs() < 0.03, "period {period}");
}
