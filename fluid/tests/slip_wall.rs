//! A slip wall exerts no shear, so the water's velocity along it is continuous up to the wall:
//! the sliding wall nodes move with the water beside them. The dam break's draining column at
//! a/20 beside a slip left wall, to t = 0.15 s, where the water along the wall speeds up as it
//! falls (so a sliding node that kept its own velocity from step to step, as a point fixed in
//! space, would miss the convective part of its acceleration and fall behind).

use fluid::config::{FluidConfig, WallCondition, WallConfig};
use fluid::FluidSolver;

const A: f64 = 0.146;
const H: f64 = A / 20.0;

fn column_beside_a_slip_wall() -> FluidSolver {
    let cfg: FluidConfig = toml::from_str(&format!(
        "density = 1000.0\nviscosity = 1e-3\nbulk_modulus = 2.2e9\nspacing = {H}\nregions = [{{ rectangle = {{ min = [0.0, 0.0], max = [{A}, {}] }} }}]\n[solver]\ndt_max = 0.002\n",
        2.0 * A
    ))
    .unwrap();
    let wall = |polyline, condition| WallConfig {
        polyline,
        velocity: [0.0, 0.0],
        condition,
        opening: None,
    };
    let walls = vec![
        wall(vec![[0.0, 3.0 * A], [0.0, 0.0]], WallCondition::Slip),
        wall(
            vec![[0.0, 0.0], [4.0 * A, 0.0], [4.0 * A, 3.0 * A]],
            WallCondition::NoSlip,
        ),
    ];
    FluidSolver::new(cfg, &walls, [0.0, -9.81]).unwrap()
}

#[test]
fn sliding_wall_nodes_move_with_the_water_beside_them() {
    let mut s = column_beside_a_slip_wall();
    while s.t < 0.15 - 1e-12 {
        assert!(s.step(0.15 - s.t).unwrap().converged);
    }
    let x = &s.nodes.x;
    let top = (0..s.nodes.len())
        .filter(|&i| s.nodes.is_fluid(i) && x[i].x < 3.0 * H)
        .map(|i| x[i].y)
        .fold(f64::MIN, f64::max);
    // Each sliding node of the left wall from 0.2 a up to 3 h below the surface, against the
    // mean vertical velocity of the fluid nodes within 3 h of the wall and h of its height.
    let mut ratios = Vec::new();
    for i in 0..s.nodes.slip.len() {
        if s.nodes.slip_tangent(i).is_none() || x[i].x > 1e-9 {
            continue;
        }
        if x[i].y < 0.2 * A || x[i].y > top - 3.0 * H {
            continue;
        }
        let beside: Vec<f64> = (0..s.nodes.len())
            .filter(|&j| s.nodes.is_fluid(j) && x[j].x < 3.0 * H && (x[j].y - x[i].y).abs() < H)
            .map(|j| s.nodes.v[j].y)
            .collect();
        let water = beside.iter().sum::<f64>() / beside.len() as f64;
        ratios.push(s.nodes.v[i].y / water);
    }
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    let lowest = ratios.iter().copied().fold(f64::MAX, f64::min);
    println!(
        "{} sliding nodes: v/v_water mean {mean:.3}, lowest {lowest:.3}",
        ratios.len()
    );
    assert!(
        ratios.len() >= 10,
        "{} sliding nodes compared",
        ratios.len()
    );
    assert!((mean - 1.0).abs() < 0.05, "mean ratio {mean}");
    assert!(lowest > 0.85, "lowest ratio {lowest}");
}
