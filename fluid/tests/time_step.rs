//! Remark 9's convective limit, both ways of taking it over the mesh (`courant`): on a block whose
//! left half is squeezed to half its width (small elements) and whose nodes move faster to the
//! right, `"global"` is the smallest l^e of the mesh over the largest nodal speed, as printed,
//! and `"per_element"` the smallest l^e / |v|_e, larger here because the small elements are slow.

use fluid::config::FluidConfig;
use fluid::FluidSolver;

fn square(courant: &str) -> FluidSolver {
    let cfg: FluidConfig = toml::from_str(&format!(
        "density = 1000.0\nviscosity = 1e-3\nbulk_modulus = 2.2e9\nspacing = 0.05\n\
         regions = [{{ rectangle = {{ min = [0.0, 0.0], max = [0.5, 0.5] }} }}]\n\
         [solver]\ndt_max = 10.0\ncfl = 0.8\ncourant = \"{courant}\"\n"
    ))
    .unwrap();
    let mut s = FluidSolver::new(cfg, &[], [0.0, -9.81]).unwrap();
    // Squeeze x < 0.25 to half its width (a monotone map: no element inverts), then set the
    // speed from 0.1 m/s at the left edge to 2.1 m/s at the right one.
    for i in 0..s.nodes.len() {
        let x = s.nodes.x[i].x;
        let squeezed = if x < 0.25 { 0.5 * x } else { x - 0.125 };
        s.nodes.x[i].x = squeezed;
        s.nodes.v[i] = nalgebra::Vector2::new(0.1 + 2.0 / 0.375 * squeezed, 0.0);
    }
    s
}

#[test]
fn remark_9_limit_global_and_per_element() {
    let (global, local) = (square("global"), square("per_element"));
    let s = &global;
    let l = |e: &[u32; 3]| {
        let [a, b, c] = e.map(|i| s.nodes.x[i as usize]);
        2.0 * (0.5 * (b - a).perp(&(c - a)).abs()).sqrt()
    };
    let speed = |e: &[u32; 3]| {
        e.iter()
            .map(|&i| s.nodes.v[i as usize].norm())
            .fold(0.0, f64::max)
    };
    let elements = &s.mesh.elements;
    assert!(!elements.is_empty());
    let l_min = elements.iter().map(l).fold(f64::INFINITY, f64::min);
    let v_max = elements.iter().map(speed).fold(0.0, f64::max);
    let per_element = elements
        .iter()
        .map(|e| l(e) / speed(e))
        .fold(f64::INFINITY, f64::min);
    let (dt_global, dt_local) = (global.time_step(), local.time_step());
    println!("global {dt_global:.6e} s, per element {dt_local:.6e} s");
    assert!((dt_global / (0.8 * l_min / v_max) - 1.0).abs() < 1e-12);
    assert!((dt_local / (0.8 * per_element) - 1.0).abs() < 1e-12);
    // The smallest elements are on the slow side: the paper's step is set by them and the
    // fastest node together, the per-element step by the fast side's larger elements.
    assert!(dt_local > 1.3 * dt_global);
}
