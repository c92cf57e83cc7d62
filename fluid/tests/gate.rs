//! A wall that opens (`WallConfig::opening`): the dam break's column held by a gate at x = a,
//! the gate lifted out of the water from the floor. Coarse (a/20) and short; the gate at the
//! full resolution against Martin & Moyce is `validation/README.md`'s "A gate that does not
//! carry the water".

use fluid::config::{FluidConfig, Opening, WallConfig};
use fluid::nodes::NodeKind;
use fluid::probes::FluidProbe;
use fluid::FluidSolver;

const A: f64 = 0.146;
const N: f64 = 20.0;
const G: f64 = 9.81;

/// The dam break at a/20, with a gate at x = a opening as `opening` says (none: released at
/// t = 0), listed after the tank's walls.
fn dam_break(opening: Option<Opening>) -> FluidSolver {
    dam_break_with(opening, false)
}

/// [`dam_break`], with the gate listed before the tank's walls if `gate_first`.
fn dam_break_with(opening: Option<Opening>, gate_first: bool) -> FluidSolver {
    let cfg: FluidConfig = toml::from_str(&format!(
        "density = 1000.0\nviscosity = 1e-3\nbulk_modulus = 2.2e9\nspacing = {}\nregions = [{{ rectangle = {{ min = [0.0, 0.0], max = [{A}, {}] }} }}]\n[solver]\ndt_max = 0.002\n",
        A / N,
        2.0 * A
    ))
    .unwrap();
    let wall = |polyline, opening| WallConfig {
        polyline,
        velocity: [0.0, 0.0],
        condition: Default::default(),
        opening,
    };
    let mut walls = vec![wall(
        vec![
            [0.0, 3.0 * A],
            [0.0, 0.0],
            [4.0 * A, 0.0],
            [4.0 * A, 3.0 * A],
        ],
        None,
    )];
    if opening.is_some() {
        let gate = wall(vec![[A, 0.0], [A, 3.0 * A]], opening);
        if gate_first {
            walls.insert(0, gate);
        } else {
            walls.push(gate);
        }
    }
    FluidSolver::new(cfg, &walls, [0.0, -G]).unwrap()
}

/// The front where the body is a/10 deep, /a.
fn deep_front(s: &FluidSolver) -> f64 {
    let probe = FluidProbe::FrontX {
        name: "front_x_deep".into(),
        origin: 0.0,
        min_depth: 0.1 * A,
    };
    probe.evaluate(&s.nodes, &s.mesh) / A
}

/// Steps to `t`; returns the nodes node management removed for being too close to a wall, and
/// the gate's nodes freed (become fluid) and removed (dry).
fn run_to(s: &mut FluidSolver, t: f64, v0: f64, max_dv: &mut f64) -> [usize; 3] {
    let mut counts = [0; 3];
    while s.t < t - 1e-12 {
        let r = s.step(t - s.t).unwrap();
        *max_dv = max_dv.max(((r.volume - v0) / v0).abs());
        counts[0] += r.changes.removed_wall;
        counts[1] += r.changes.opened_freed;
        counts[2] += r.changes.opened_removed;
    }
    counts
}

/// The nodes of wall `w` (the gate is wall 1 in [`dam_break`]).
fn wall_nodes(s: &FluidSolver, w: u16) -> usize {
    s.nodes
        .kind
        .iter()
        .filter(|k| **k == NodeKind::Wall(w))
        .count()
}

fn gate_nodes(s: &FluidSolver) -> usize {
    wall_nodes(s, 1)
}

/// Held by the gate, the column stays at rest (speeds below the hydrostatic check's
/// 1e-3 √(g H)). Lifted out of the water within 0.1 ms, at the start of a step, the gate
/// releases it as if it were released at once: 0.1 s after the release (T = 1.16) the front
/// a/10 deep is where the instant release has it. The two runs differ in the pressure they
/// start from (hydrostatic behind the gate; the released column's at t = 0 without it) and in
/// their steps, and so does the instant release with another step: its front at 0.1 s is
/// 1.662, 1.617, 1.641 and 1.590 a with dt_max = 1, 1.5, 2 and 2.5 ms (measured, a/20, with the
/// coupler, whose output times cut some steps; this test's own loop gives 1.642 at 2 ms). The
/// bound is half that range, 0.036 a (measured with the gate: 0.024 a, 1.617 against 1.642). The water beside the
/// gate keeps its volume: the nodes the gate leaves under water become fluid nodes, and the
/// volume changes by no more than the dam break's bound for one remesh (0.1%).
#[test]
fn a_gate_lifted_at_once_releases_the_column_as_at_once() {
    let release = 0.05;
    let mut instant = dam_break(None);
    let (v0, mut dv_instant) = (instant.volume(), 0.0);
    let instant_counts = run_to(&mut instant, 0.1, v0, &mut dv_instant);

    // Through the whole gate (0.44 m) in 0.1 ms, at the start of the step from t = release.
    let mut gated = dam_break(Some(Opening {
        speed: 1e4,
        start: release - 1e-4,
    }));
    let (v0, mut dv_gated) = (gated.volume(), 0.0);
    let closed = gate_nodes(&gated);
    run_to(&mut gated, release, v0, &mut dv_gated);
    let speed = (0..gated.nodes.len())
        .filter(|&i| gated.nodes.is_fluid(i))
        .map(|i| gated.nodes.v[i].norm())
        .fold(0.0, f64::max);
    let bound = 1e-3 * (G * 2.0 * A).sqrt();
    assert!(
        speed < bound,
        "behind the closed gate the water moves at {speed:.2e} m/s (bound {bound:.2e})"
    );
    assert_eq!(
        gate_nodes(&gated),
        closed,
        "the gate opened before its start"
    );
    let counts = run_to(&mut gated, release + 0.1, v0, &mut dv_gated);
    assert_eq!(instant_counts[1..], [0, 0]);
    assert_eq!(counts[1] + counts[2], closed, "every gate node leaves once");
    assert_eq!(
        counts[1],
        (2.0 * N).round() as usize,
        "the gate's nodes beside the column (h, 2h, ... 2a) become fluid nodes"
    );
    assert_eq!(gate_nodes(&gated), 0, "the gate is out of the water");

    let (z_instant, z_gated) = (deep_front(&instant), deep_front(&gated));
    assert!(
        z_instant > 1.3,
        "the column has collapsed by T = 1.16 (Z = {z_instant:.3})"
    );
    assert!(
        (z_gated - z_instant).abs() < 0.036,
        "front a/10 deep 0.1 s after the release: {z_gated:.3} a with the gate, {z_instant:.3} a without"
    );
    for (dv, what) in [(dv_instant, "without"), (dv_gated, "with")] {
        assert!(
            dv < 1e-3,
            "volume changed by {:.3}% {what} the gate",
            100.0 * dv
        );
    }
}

/// A gate lifted slowly (1 m/s from t = 0, 0.1 m by t = 0.1 s) gives up its segments before
/// node management measures distances to the walls, and frees each node under water once its
/// edge is `remesh.wall_distance` h past it, so node management, which removes fluid nodes
/// closer than that to a wall, does not remove a freed node again. With the segments clipped
/// after node management and no margin (the first version of the gate), all 13 freed nodes
/// were removed again here (and 57 nodes for nearness to a wall over the a/40 dam break to T = 3
/// with a gate at 1 m/s, against 10 without it). Here every gate node the edge has passed is
/// under water and becomes a fluid node, at most two nodes go for nearness to a wall, and the
/// volume changes by less than 0.1%. The two (measured) are not freed gate nodes: they are
/// nodes of the nose landing on the dry floor 0.01–0.02 m past the gate, at about 1.1 m/s. With
/// `remesh.wetting_any_node` (the default) a node over dry floor joins a triangle with it only
/// within 0.5 h, and the next steps bring it within the 0.3 h of removal; the instant release
/// loses 3 such nodes by 0.1 s (none with the option off, and then one here: the gate's edge
/// is a wall's end, and the water runs past it).
#[test]
fn a_slow_gate_frees_the_nodes_beside_it_for_good() {
    let mut gated = dam_break(Some(Opening {
        speed: 1.0,
        start: 0.0,
    }));
    let closed = gate_nodes(&gated);
    let (v0, mut dv) = (gated.volume(), 0.0);
    let [removed_wall, freed, removed_dry] = run_to(&mut gated, 0.1, v0, &mut dv);
    let gone = closed - gate_nodes(&gated);
    let h = A / N;
    // Nodes at h, 2h, ... up the gate; the edge at 0.1 m, less the margin of 0.3 h.
    let passed = ((0.1 - 0.3 * h) / h).floor() as usize;
    assert_eq!(gone, passed, "gate nodes the edge has passed");
    assert_eq!((freed, removed_dry), (passed, 0), "all of them under water");
    assert!(
        removed_wall <= 2,
        "{removed_wall} nodes removed for nearness to a wall"
    );
    assert!(dv < 1e-3, "volume changed by {:.3}%", 100.0 * dv);
}

/// Listed first, the gate owns the node at its foot, which is also the floor's (seeding gives a
/// shared node to the first wall). The gate's opening leaves it: the floor stays whole, with as
/// many wall edges along y = 0 as before.
#[test]
fn a_gate_listed_before_the_floor_leaves_the_floor_whole() {
    let opening = Some(Opening {
        speed: 1e4,
        start: 0.0,
    });
    let floor_edges = |s: &FluidSolver| {
        let n = &s.nodes;
        n.wall_edges
            .iter()
            .filter(|&&(a, b)| n.x[a as usize].y == 0.0 && n.x[b as usize].y == 0.0)
            .count()
    };
    let mut s = dam_break_with(opening, true);
    let before = floor_edges(&s);
    let (v0, mut dv) = (s.volume(), 0.0);
    run_to(&mut s, 0.01, v0, &mut dv);
    assert_eq!(wall_nodes(&s, 0), 1, "the gate keeps only its foot");
    assert_eq!(floor_edges(&s), before);
}
