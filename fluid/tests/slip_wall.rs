//! A slip wall exerts no shear, so the water's velocity along it is continuous up to the wall:
//! the sliding wall nodes move with the water beside them.
//! - The dam break's draining column at a/20 beside a slip left wall, to t = 0.15 s, where the
//!   water along the wall speeds up as it falls (so a sliding node that kept its own velocity
//!   from step to step, as a point fixed in space, would miss the convective part of its
//!   acceleration and fall behind).
//! - A slip wall moving along itself (a gate lifted at 2 m/s beside the column): it does not
//!   set the water beside it moving, so its sliding nodes, which start with the water at rest,
//!   stay with the water, not with the gate.

use fluid::config::{FluidConfig, WallCondition, WallConfig};
use fluid::FluidSolver;

const A: f64 = 0.146;
const H: f64 = A / 20.0;

/// The dam break's column at a/20 with a slip left wall, or, with `gate_speed`, with a slip gate
/// at x = a lifted along itself at that speed (m/s) and the tank's walls no-slip.
fn column_with_slip(gate_speed: Option<f64>) -> FluidSolver {
    let cfg: FluidConfig = toml::from_str(&format!(
        "density = 1000.0\nviscosity = 1e-3\nbulk_modulus = 2.2e9\nspacing = {H}\nregions = [{{ rectangle = {{ min = [0.0, 0.0], max = [{A}, {}] }} }}]\n[solver]\ndt_max = 0.002\n",
        2.0 * A
    ))
    .unwrap();
    let wall = |polyline, condition, vy| WallConfig {
        polyline,
        velocity: [0.0, vy],
        condition,
        opening: None,
    };
    let floor_and_right = vec![[0.0, 0.0], [4.0 * A, 0.0], [4.0 * A, 3.0 * A]];
    let walls = match gate_speed {
        None => vec![
            wall(vec![[0.0, 3.0 * A], [0.0, 0.0]], WallCondition::Slip, 0.0),
            wall(floor_and_right, WallCondition::NoSlip, 0.0),
        ],
        Some(v) => vec![
            wall(
                vec![
                    [0.0, 3.0 * A],
                    [0.0, 0.0],
                    [4.0 * A, 0.0],
                    [4.0 * A, 3.0 * A],
                ],
                WallCondition::NoSlip,
                0.0,
            ),
            wall(vec![[A, 0.0], [A, 3.0 * A]], WallCondition::Slip, v),
        ],
    };
    FluidSolver::new(cfg, &walls, [0.0, -9.81]).unwrap()
}

#[test]
fn sliding_wall_nodes_move_with_the_water_beside_them() {
    let mut s = column_with_slip(None);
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

#[test]
fn a_slip_gate_lifted_along_itself_leaves_the_water_beside_it() {
    let gate_speed = 2.0;
    let mut s = column_with_slip(Some(gate_speed));
    while s.t < 0.02 - 1e-12 {
        assert!(s.step(0.02 - s.t).unwrap().converged);
    }
    let x = &s.nodes.x;
    // The gate's sliding nodes in the water, each against the mean vertical velocity of the
    // fluid nodes within 1.5 h of the gate on the column's side and h of its height. The nodes
    // at the ends of the sliding stretch (the gate's lowest node in the water, beside the
    // opening, and the one where the column's surface meets it) keep the gate's velocity (the
    // slip rule) and pull their neighbours: up to 0.34 m/s within 3 h of them. Those within 3 h
    // of the ends are left out.
    let sliding: Vec<usize> = (0..s.nodes.slip.len())
        .filter(|&i| {
            s.nodes.slip_tangent(i).is_some()
                && (x[i].x - A).abs() < 1e-9
                && s.mesh.in_mesh[i]
                && !s.mesh.on_surface[i]
        })
        .collect();
    let lowest = sliding.iter().map(|&i| x[i].y).fold(f64::MAX, f64::min);
    let highest = sliding.iter().map(|&i| x[i].y).fold(f64::MIN, f64::max);
    let mut differences = Vec::new();
    for &i in &sliding {
        if x[i].y < lowest + 3.0 * H || x[i].y > highest - 3.0 * H {
            continue;
        }
        let beside: Vec<f64> = (0..s.nodes.len())
            .filter(|&j| {
                s.nodes.is_fluid(j)
                    && x[j].x < A
                    && x[j].x > A - 1.5 * H
                    && (x[j].y - x[i].y).abs() < H
            })
            .map(|j| s.nodes.v[j].y)
            .collect();
        if beside.is_empty() {
            continue;
        }
        let water = beside.iter().sum::<f64>() / beside.len() as f64;
        differences.push(s.nodes.v[i].y - water);
    }
    let n = differences.len() as f64;
    let mean = differences.iter().sum::<f64>() / n;
    let largest = differences.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
    println!("{n} sliding gate nodes: v - v_water mean {mean:+.4} m/s, largest {largest:.4} m/s");
    assert!(differences.len() >= 10, "{n} sliding gate nodes compared");
    // The gate moves at 2 m/s; a sliding node that started with the gate's velocity moves with
    // the gate (mean difference about 1.9 m/s), one that stands for the water with the water.
    assert!(mean.abs() < 0.01 * gate_speed, "mean difference {mean} m/s");
    assert!(
        largest < 0.05 * gate_speed,
        "largest difference {largest} m/s"
    );
}
