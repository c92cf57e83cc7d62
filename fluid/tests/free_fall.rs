//! A square of water in free fall (no walls): the exact solution is a rigid translation with
//! p = 0 and a constant volume. With Box 1's free-surface terms of f_p (ρ Dv_n/Dt on Γ_t, solved
//! implicitly) the FIC scheme reproduces it; without them the surface pressure is off by about
//! ρ g h/2 (±36 Pa here) and the volume drifts (+0.03% in 0.2 s).

use fluid::config::FluidConfig;
use fluid::FluidSolver;

#[test]
fn free_fall_with_free_surface_terms_is_a_rigid_translation() {
    let cfg: FluidConfig = toml::from_str(
        "density = 1000.0\nviscosity = 1e-3\nbulk_modulus = 2.2e9\nspacing = 0.05\n\
         regions = [{ rectangle = { min = [0.0, 0.0], max = [0.5, 0.5] } }]\n\
         initial_pressure = \"zero\"\n[solver]\ndt_max = 0.005\nfree_surface_terms = true\n",
    )
    .unwrap();
    let mut s = FluidSolver::new(cfg, &[], [0.0, -9.81]).unwrap();
    let v0 = s.volume();
    let mut iterations = 0;
    while s.t < 0.2 - 1e-9 {
        let r = s.step(0.2 - s.t).unwrap();
        assert!(r.converged);
        iterations += r.iterations;
    }
    let p_max = s.nodes.p.iter().map(|p| p.abs()).fold(0.0, f64::max);
    let dv = s.volume() / v0 - 1.0;
    let v_err = s
        .nodes
        .v
        .iter()
        .map(|v| (v.y + 9.81 * s.t).abs() + v.x.abs())
        .fold(0.0, f64::max);
    println!("|p| ≤ {p_max:.2e} Pa, volume change {dv:.2e}, velocity error {v_err:.2e} m/s, {iterations} iterations");
    assert!(p_max < 1e-3 * 1000.0 * 9.81 * 0.05);
    assert!(dv.abs() < 1e-9);
    assert!(v_err < 1e-9);
    assert!(iterations <= 3 * 40);
}
