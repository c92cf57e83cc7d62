//! The alpha-shape method (Section 10.1; Edelsbrunner & Mücke): a Delaunay triangle belongs to
//! the fluid domain when its circumradius is at most α·h. Triangles made only of wall nodes are
//! never fluid (they lie along or outside the walls).
//!
//! One more rule concerns the wall nodes above a free surface. A triangle made of two wall
//! nodes and one free-surface fluid node lying *below* (along gravity) the middle of that wall
//! edge is a spike of "fluid" climbing the wall above the free surface: the alpha criterion alone
//! keeps it, and it then carries weight that no pressure gradient holds, so a tank at rest would
//! never come to rest and the spike would flicker in and out of the domain (a volume jump of h²/2
//! per wall each time). Such triangles are not fluid. The same triangle under a thin layer on a
//! floor (fluid node above the wall edge) is kept. Known limitation: the rule looks at gravity,
//! not at the wall's fluid side, so fluid does not wet a lid or an overhang from below (its wall
//! triangles are dropped and the node is eventually removed at `remesh.wall_distance`).
//!
//! Wetting (`remesh.wetting_distance`): the triangles of two wall nodes and a fluid node have a
//! fixed base, so their incompressibility holds the fluid node's height: the bottom layer of a
//! spreading flow cannot thin below about one spacing, and each time the front tip passes a floor
//! node the next alpha shape would add a new such triangle (about h·y/2 of volume from nowhere;
//! measured as the main volume gain of the dam break). A floor-like wall segment (within 45° of
//! horizontal) that was dry in the previous mesh is therefore wetted only by a free-surface fluid
//! node within `wetting_distance · h` of it.
//!
//! The test above is for free-surface nodes of the alpha triangles, and those include the
//! triangles that reach down to the dry floor ahead of a surge's nose: the nose's lowest fluid
//! node is then inside them, not on their free surface, and wets the segment under it at any
//! height (measured on the dam break at a/40 and a/80: its floor triangles average 0.37–0.47 h²
//! with the fluid node 0.74–0.94 h up). With `remesh.wetting_any_node` the distance holds for
//! every fluid node of a triangle on dry wall, and a dry wall node (in no element and no wet
//! segment of the previous mesh, and on no steep segment) is wetted only by a triangle with a
//! fluid node within the distance (validation/README.md, "The wetting rule's gap").
//!
//! Hysteresis at steep walls (`remesh.wall_contact_hysteresis`): where a free surface meets a
//! vertical wall level with a wall node, the projection tests above are decided by a hair. The
//! fluid node beside the top wall node projects onto the end of the wall edge below it, or the
//! wall node onto the end of the fluid edge beside it, so a drift of a few thousandths of h turns a
//! wetted triangle of about h²/2 into a dry one and back (measured: `cases/settling_disc.toml`, 5
//! spacings across, ended 2.3% short of its water (3.2% at most) from such jumps, up to 1.6% in
//! one remesh). A contact
//! triangle at a steep wall (more than 45° from horizontal) whose wall segment was wet in the
//! previous mesh (for a single wall node: one of its steep segments) is therefore kept while its
//! projection falls outside the edge by less than the hysteresis, as a fraction of the edge
//! length; a dry one must project within it. The spike test stays exact: with the same margin
//! on it, the water of the dam break's draining column hung on the left wall up to 2.5 h above
//! the strict rule's (residual-height RMS 0.023 against 0.016). Floor-like segments get no
//! margin: there it keeps the one-node film at a dam break's front attached longer (measured:
//! front up to 28% ahead of the experiment, against 22%). A triangle with a single wall node
//! gets it when one of that node's steep segments was wet, so at a corner node between a floor
//! and a wet wall it applies on the floor's side too (one node per corner).
//!
//! Conversely, a triangle of three wall nodes is fluid when it shares an edge that is not a wall
//! segment with a fluid triangle: it fills a concave corner of the container (the corner square
//! of a tank splits into two triangles either way; without this rule which half is fluid is
//! decided by a Delaunay tie, and the volume flickers by h²/2 from step to step). A triangle
//! inside a wall body touches the fluid only across wall segments and stays excluded.

use super::{circumradius, signed_area, SurfaceEdge};
use crate::nodes::{Nodes, Vec2};

/// The Delaunay triangles that pass the alpha criterion `R ≤ max_radius`, are not all-wall, and
/// are not wall spikes above the free surface (`up` is the unit vector against gravity, `None`
/// without gravity).
pub fn fluid_triangles(
    nodes: &Nodes,
    triangles: &[[u32; 3]],
    max_radius: f64,
    up: Option<Vec2>,
    wetting: Option<super::Wetting>,
) -> Vec<[u32; 3]> {
    fluid_triangles_and_pool(nodes, triangles, max_radius, max_radius, up, wetting).0
}

/// [`fluid_triangles`], and the pool of the volume control: the triangles with
/// `max_radius < R ≤ pool_radius` that would be fluid by every other rule (judged against the
/// free surface of the fluid triangles).
pub fn fluid_triangles_and_pool(
    nodes: &Nodes,
    triangles: &[[u32; 3]],
    max_radius: f64,
    pool_radius: f64,
    up: Option<Vec2>,
    wetting: Option<super::Wetting>,
) -> (Vec<[u32; 3]>, Vec<[u32; 3]>) {
    let x = &nodes.x;
    let min_area = 1e-10 * max_radius * max_radius;
    let mut alpha = Vec::new();
    let mut pool = Vec::new();
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        if !(nodes.is_fluid(a) || nodes.is_fluid(b) || nodes.is_fluid(c))
            || signed_area(x, t) <= min_area
        {
            continue;
        }
        let r = circumradius(x[a], x[b], x[c]);
        if r <= max_radius {
            alpha.push(*t);
        } else if r <= pool_radius {
            pool.push(*t);
        }
    }
    let Some(up) = up else {
        let mut fluid = alpha;
        fill_wall_corners(nodes, triangles, max_radius, &mut fluid);
        return (fluid, pool);
    };
    let mut surface = vec![false; nodes.len()];
    for s in free_surface_edges(nodes, &alpha) {
        surface[s.a as usize] = true;
        surface[s.b as usize] = true;
    }
    // Wall nodes (seeded first) with a steep segment wet in the previous mesh, and with any.
    let mut wet_steep = vec![false; nodes.len()];
    let mut wet = vec![false; nodes.len()];
    for &(a, b) in wetting.map_or(&[][..], |w| w.previously_wetted) {
        let (a, b) = (a as usize, b as usize);
        (wet[a], wet[b]) = (true, true);
        if is_steep(x[a], x[b], up) {
            (wet_steep[a], wet_steep[b]) = (true, true);
        }
    }
    // A wall node the fluid touched only at the node (its triangles there had one wall node)
    // is not dry either: the flow over it already covers it.
    let previously_in_mesh = wetting.map_or(&[][..], |w| w.previously_in_mesh);
    for (i, &touched) in previously_in_mesh.iter().enumerate().take(nodes.len()) {
        wet[i] |= touched && !nodes.is_fluid(i);
    }
    // The wetting distance is the floor's: a wall node with a steep segment is never dry for
    // it, so a level rising up a wall wets it as without `wetting_any_node` (held to 0.5 h, the
    // fluid node beside a wall, about h from it, could not climb it: a sloshing tank's period
    // came out 27% short).
    if wetting.is_some_and(|w| w.any_node) {
        for &(a, b) in &nodes.wall_edges {
            let (a, b) = (a as usize, b as usize);
            if is_steep(x[a], x[b], up) {
                (wet[a], wet[b]) = (true, true);
            }
        }
    }
    let rules = WallRules {
        surface: &surface,
        wet_steep: &wet_steep,
        wet: &wet,
        up,
        tol: 1e-9 * max_radius,
        wetting,
    };
    let wetted = |t: &[u32; 3]| wall_contact_is_wetted(nodes, &rules, t);
    let mut fluid: Vec<[u32; 3]> = alpha.into_iter().filter(|t| wetted(t)).collect();
    pool.retain(|t| wetted(t));
    fill_wall_corners(nodes, triangles, max_radius, &mut fluid);
    (fluid, pool)
}

/// Adds the all-wall Delaunay triangles that share a non-wall-segment edge with a fluid triangle.
fn fill_wall_corners(
    nodes: &Nodes,
    triangles: &[[u32; 3]],
    max_radius: f64,
    fluid: &mut Vec<[u32; 3]>,
) {
    let x = &nodes.x;
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut fluid_edges: Vec<(u32, u32)> = fluid
        .iter()
        .flat_map(|t| [key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])])
        .collect();
    fluid_edges.sort_unstable();
    let min_area = 1e-10 * max_radius * max_radius;
    let mut added = false;
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        if nodes.is_fluid(a) || nodes.is_fluid(b) || nodes.is_fluid(c) {
            continue;
        }
        if signed_area(x, t) <= min_area || circumradius(x[a], x[b], x[c]) > max_radius {
            continue;
        }
        let touches = [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
            .iter()
            .any(|&(p, q)| {
                !nodes.is_wall_edge(p, q) && fluid_edges.binary_search(&key(p, q)).is_ok()
            });
        if touches {
            fluid.push(*t);
            added = true;
        }
    }
    if added {
        fluid.sort_unstable();
    }
}

/// Is the segment a → b more than 45° from horizontal?
pub(super) fn is_steep(a: Vec2, b: Vec2, up: Vec2) -> bool {
    (b - a).normalize().dot(&up).abs() >= std::f64::consts::FRAC_1_SQRT_2
}

/// What [`wall_contact_is_wetted`] judges a triangle against.
struct WallRules<'a> {
    /// Per node: on the free surface of the alpha triangles?
    surface: &'a [bool],
    /// Per node: a wall node with a steep segment wet in the previous mesh?
    wet_steep: &'a [bool],
    /// Per node: a wall node with a segment wet in the previous mesh, or in an element of it,
    /// or (with `wetting_any_node`) with a steep segment: not dry for the wetting distance?
    wet: &'a [bool],
    /// Unit vector against gravity.
    up: Vec2,
    /// Height tolerance of the spike test, m.
    tol: f64,
    wetting: Option<super::Wetting<'a>>,
}

/// For a triangle with one or two wall nodes whose fluid nodes are all on the free surface:
/// does the wall part lie opposite the fluid part (a fluid node over the wall edge, or the wall
/// node under the fluid edge)? If not, the triangle spans dry wall ahead of a front or above a
/// free surface, and the alpha shape would "wet" it before any fluid arrives (measured: a steady
/// volume gain at the toe of a dam break). With two wall nodes, the fluid node must also not lie
/// below the middle of the wall edge (the wall spike above a free surface). At a steep wall that
/// was wet the projection allows the hysteresis (module documentation).
fn wall_contact_is_wetted(nodes: &Nodes, rules: &WallRules, t: &[u32; 3]) -> bool {
    let (x, surface, up, wetting) = (&nodes.x, rules.surface, rules.up, rules.wetting);
    let hysteresis = wetting.map_or(0.0, |w| w.hysteresis);
    let idx = t.map(|i| i as usize);
    // The fluid nodes first, then the wall nodes (no allocation: this runs for every triangle).
    let mut sorted = idx;
    sorted.sort_by_key(|&i| !nodes.is_fluid(i));
    let n_fluid = sorted.iter().filter(|&&i| nodes.is_fluid(i)).count();
    let (fluid, walls) = sorted.split_at(n_fluid);
    if walls.is_empty() {
        return true;
    }
    if let Some(d) = wetting.filter(|w| w.any_node).and_then(|w| w.distance) {
        if !wets_dry_wall_within(nodes, rules, fluid, walls, d) {
            return false;
        }
    }
    if fluid.iter().any(|&f| !surface[f]) {
        return true;
    }
    // Does p project onto the segment a → b, extended by `margin` of its length at both ends?
    let projects_within = |p: Vec2, a: Vec2, b: Vec2, margin: f64| {
        let e = b - a;
        let s = (p - a).dot(&e) / e.norm_squared();
        (-1e-6 - margin..=1.0 + 1e-6 + margin).contains(&s)
    };
    match (fluid, walls) {
        ([f], [w0, w1]) => {
            let (a, b) = (x[*w0], x[*w1]);
            let mid = 0.5 * (a + b);
            let margin = if is_steep(a, b, up) && segment_was_wet(rules, *w0, *w1) {
                hysteresis
            } else {
                0.0
            };
            projects_within(x[*f], a, b, margin)
                && (x[*f] - mid).dot(&up) > rules.tol
                && !dry_floor_out_of_reach(nodes, rules, *f, *w0, *w1)
        }
        ([f0, f1], [w]) => {
            let margin = if rules.wet_steep[*w] { hysteresis } else { 0.0 };
            projects_within(x[*w], x[*f0], x[*f1], margin)
        }
        _ => true,
    }
}

/// Was the wall segment of nodes `w0`, `w1` wet in the previous mesh?
fn segment_was_wet(rules: &WallRules, w0: usize, w1: usize) -> bool {
    let edge = (w0.min(w1) as u32, w0.max(w1) as u32);
    rules
        .wetting
        .is_some_and(|w| w.previously_wetted.binary_search(&edge).is_ok())
}

/// The wetting rule for the triangle of fluid node `f` on wall segment `w0`–`w1`: is the segment
/// floor-like, dry in the previous mesh, and further from `f` than the wetting distance?
fn dry_floor_out_of_reach(
    nodes: &Nodes,
    rules: &WallRules,
    f: usize,
    w0: usize,
    w1: usize,
) -> bool {
    let (a, b) = (nodes.x[w0], nodes.x[w1]);
    !is_steep(a, b, rules.up)
        && !segment_was_wet(rules, w0, w1)
        && rules
            .wetting
            .and_then(|w| w.distance)
            .is_some_and(|d| crate::nodes::WallSegment { a, b, wall: 0 }.distance(nodes.x[f]) > d)
}

/// `remesh.wetting_any_node`, for a triangle of `fluid` and `walls` nodes whatever its fluid
/// nodes: false if it lies on dry wall that no fluid node of it is within `distance` of. Dry wall
/// is a floor-like wall segment that was not wet in the previous mesh, or a wall node with no
/// steep segment in no element and no wet segment of it (`WallRules::wet`; without the
/// elements, a floor node that the flow touched only at the node was dry, and its triangles,
/// their fluid nodes about 0.7 h away, left the fluid under running water). Two wall nodes that
/// are not one segment (the diagonal of a tank's corner, or nodes of two walls) are judged node
/// by node: each dry one must be within `distance` of the fluid node. (Judged as a segment, the
/// corner's diagonal, 0.71 h from the fluid node over it, was dry floor out of reach, and the
/// corner's two triangles left the fluid: the dam break lost h² at its back corner in the first
/// steps.)
fn wets_dry_wall_within(
    nodes: &Nodes,
    rules: &WallRules,
    fluid: &[usize],
    walls: &[usize],
    distance: f64,
) -> bool {
    let x = &nodes.x;
    // Wall node `w` is not dry, or one of the fluid nodes is within the distance of it.
    let reached =
        |w: usize| rules.wet[w] || fluid.iter().any(|&f| (x[f] - x[w]).norm() <= distance);
    match (fluid, walls) {
        ([f], [w0, w1]) if nodes.is_wall_edge(*w0 as u32, *w1 as u32) => {
            !dry_floor_out_of_reach(nodes, rules, *f, *w0, *w1)
        }
        ([_], [w0, w1]) => reached(*w0) && reached(*w1),
        ([_, _], [w]) => reached(*w),
        _ => true,
    }
}

/// Edges of exactly one element that are not wall segments (two neighbouring wall nodes): the
/// free surface.
/// Sorted, so the result does not depend on hashing.
pub fn free_surface_edges(nodes: &Nodes, elements: &[[u32; 3]]) -> Vec<SurfaceEdge> {
    let mut edges: Vec<(u32, u32, u32, bool)> = Vec::with_capacity(3 * elements.len());
    for (e, t) in elements.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), e as u32, a < b));
        }
    }
    edges.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        if j == i + 1 {
            let (lo, hi, e, forward) = edges[i];
            let wall_edge = !nodes.is_fluid(lo as usize)
                && !nodes.is_fluid(hi as usize)
                && nodes.is_wall_edge(lo, hi);
            if !wall_edge {
                let (a, b) = if forward { (lo, hi) } else { (hi, lo) };
                out.push(SurfaceEdge { a, b, element: e });
            }
        }
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use crate::mesh::Mesh;
    use crate::nodes::{NodeKind, Nodes, Vec2};

    const UP: Option<Vec2> = Some(Vec2::new(0.0, 1.0));

    /// A wall polyline of nodes at the given points (neighbours recorded as wall edges).
    fn wall(nodes: &mut Nodes, pts: &[(f64, f64)]) {
        let first = nodes.len() as u32;
        for &(x, y) in pts {
            nodes.push(Vec2::new(x, y), Vec2::zeros(), 0.0, NodeKind::Wall(0));
        }
        for k in 0..pts.len() as u32 - 1 {
            nodes.wall_edges.push((first + k, first + k + 1));
        }
    }

    fn fluid(nodes: &mut Nodes, x: f64, y: f64) {
        nodes.push(Vec2::new(x, y), Vec2::zeros(), 0.0, NodeKind::Fluid);
    }

    /// The mesh of `n` (h = 1, α = 1.2) after one whose wetted wall segments were
    /// `previously_wetted`, with a wetting distance of 0.5 and the given hysteresis.
    fn build_after(n: &Nodes, previously_wetted: &[(u32, u32)], hysteresis: f64) -> Mesh {
        build_wetting(n, previously_wetted, hysteresis, false)
    }

    /// The same with `remesh.wetting_any_node` as given.
    fn build_wetting(
        n: &Nodes,
        previously_wetted: &[(u32, u32)],
        hysteresis: f64,
        any_node: bool,
    ) -> Mesh {
        build_touched(n, previously_wetted, hysteresis, any_node, &[])
    }

    /// The same with the nodes that were in an element of the previous mesh.
    fn build_touched(
        n: &Nodes,
        previously_wetted: &[(u32, u32)],
        hysteresis: f64,
        any_node: bool,
        previously_in_mesh: &[bool],
    ) -> Mesh {
        let wetting = crate::mesh::Wetting {
            previously_wetted,
            distance: Some(0.5),
            hysteresis,
            any_node,
            previously_in_mesh,
        };
        Mesh::build(n, 1.0, 1.2, UP, Some(wetting), None)
    }

    /// Tank corner: left wall x = 0 up to y = 3, floor y = 0; fluid on the unit lattice
    /// 1 ≤ x ≤ 3, 1 ≤ y ≤ 2 (plus x = 1..3 on y = 1, 2), free surface at y = 2.
    fn corner_tank() -> Nodes {
        let mut n = Nodes::default();
        wall(
            &mut n,
            &[
                (0.0, 3.0),
                (0.0, 2.0),
                (0.0, 1.0),
                (0.0, 0.0),
                (1.0, 0.0),
                (2.0, 0.0),
                (3.0, 0.0),
            ],
        );
        for y in [1.0, 2.0] {
            for x in [1.0, 2.0, 3.0] {
                fluid(&mut n, x, y);
            }
        }
        n
    }

    #[test]
    fn wall_spike_above_a_free_surface_is_not_fluid() {
        let n = corner_tank();
        let m = Mesh::build(&n, 1.0, 1.2, UP, None, None);
        for e in &m.elements {
            let c = e.iter().map(|&i| n.x[i as usize]).sum::<Vec2>() / 3.0;
            assert!(
                c.y < 2.0,
                "element with centroid {c:?} lies above the free surface y = 2"
            );
        }
    }

    #[test]
    fn tank_corner_is_fluid_whichever_diagonal_delaunay_picks() {
        // The fluid covers the rectangle [0, 3] x [0, 2]: 6 m², corner included. Moving a floor
        // node by ±1e-9 makes Delaunay pick either diagonal of the corner square.
        for eps in [1e-9, -1e-9] {
            let mut n = corner_tank();
            n.x[4].y += eps; // floor node (1, 0)
            let m = Mesh::build(&n, 1.0, 1.2, UP, None, None);
            assert!(
                (m.volume(&n.x) - 6.0).abs() < 1e-6,
                "volume {} with eps {eps}",
                m.volume(&n.x)
            );
        }
    }

    #[test]
    fn a_dry_floor_segment_is_wetted_only_by_a_close_surface_node() {
        // Floor 0, 1, 2; a fluid node over segment (1, 2) at height y; segment (0, 1) was wet.
        for (y, wetted) in [(0.8, false), (0.4, true)] {
            let mut n = Nodes::default();
            wall(&mut n, &[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
            fluid(&mut n, 1.5, y);
            let m = build_after(&n, &[(0, 1)], 0.0);
            assert_eq!(
                m.wetted.contains(&(1, 2)),
                wetted,
                "fluid node at height {y}"
            );
        }
    }

    #[test]
    fn a_surrounded_node_wets_a_dry_floor_segment_at_any_height_unless_any_node() {
        // Floor 0..4 wet but for segment (1, 2); fluid rows at y = 0.8 and 1.6. The node over
        // (1, 2) at height 0.8 h is inside the alpha triangles, not on their free surface, so
        // the surface rule lets it wet the segment; `wetting_any_node` holds it to 0.5 h.
        let mut n = Nodes::default();
        wall(
            &mut n,
            &[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (4.0, 0.0)],
        );
        for x in [0.5, 1.5, 2.5, 3.5] {
            fluid(&mut n, x, 0.8);
        }
        for x in [1.0, 2.0, 3.0] {
            fluid(&mut n, x, 1.6);
        }
        let wet = [(0, 1), (2, 3), (3, 4)];
        let before = build_wetting(&n, &wet, 0.0, false);
        let after = build_wetting(&n, &wet, 0.0, true);
        assert!(before.wetted.contains(&(1, 2)));
        assert!(!after.wetted.contains(&(1, 2)));
        // The segment's triangle is all the difference: 1 × 0.8 / 2.
        let lost = before.volume(&n.x) - after.volume(&n.x);
        assert!((lost - 0.4).abs() < 1e-12, "{lost}");
    }

    #[test]
    fn with_any_node_a_wet_tank_corner_stays_fluid_whichever_diagonal_delaunay_picks() {
        // The corner square's diagonal joins a left-wall node and a floor node: not a wall
        // segment, so not dry floor, though the fluid node over it is 0.71 h away.
        let wet = [(1, 2), (2, 3), (3, 4), (4, 5), (5, 6)];
        for eps in [1e-9, -1e-9] {
            let mut n = corner_tank();
            n.x[4].y += eps; // floor node (1, 0)
            let m = build_wetting(&n, &wet, 0.0, true);
            assert!(
                (m.volume(&n.x) - 6.0).abs() < 1e-6,
                "volume {} with eps {eps}",
                m.volume(&n.x)
            );
        }
    }

    #[test]
    fn with_any_node_a_floor_node_the_fluid_touched_is_not_dry() {
        // Floor 0, 1, 2, no segment wet; fluid nodes at (0.3, 0.7) and (1.7, 0.7), and one above
        // them, so the triangle on floor node 1 has its fluid nodes 0.99 h from it. Dry, node 1
        // is wetted only within 0.5 h; in an element of the previous mesh, it is not dry.
        let mut n = Nodes::default();
        wall(&mut n, &[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
        for (x, y) in [(0.3, 0.7), (1.7, 0.7), (1.0, 1.4)] {
            fluid(&mut n, x, y);
        }
        let on_node_1 = |m: &Mesh| {
            m.elements
                .iter()
                .any(|e| e.contains(&1) && e.iter().filter(|&&i| i >= 3).count() == 2)
        };
        let default = build_touched(&n, &[], 0.0, false, &[]);
        let dry = build_touched(&n, &[], 0.0, true, &[]);
        let touched = build_touched(&n, &[], 0.0, true, &[false, true, false]);
        assert!(on_node_1(&default), "{:?}", default.elements);
        assert!(!on_node_1(&dry), "{:?}", dry.elements);
        assert!(on_node_1(&touched), "{:?}", touched.elements);
    }

    #[test]
    fn with_any_node_a_level_rising_up_a_steep_wall_still_wets_it() {
        // Left wall x = 0, nodes at y = 0..3, none wet or in a previous element; a column of
        // fluid nodes 0.9 h from it. The triangle of wall node (0, 2) and the fluid nodes at
        // y = 1.5 and 2.5 (1.03 h from it) is the level climbing the wall: kept as by default.
        let mut n = Nodes::default();
        wall(&mut n, &[(0.0, 0.0), (0.0, 1.0), (0.0, 2.0), (0.0, 3.0)]);
        for y in [0.5, 1.5, 2.5] {
            fluid(&mut n, 0.9, y);
        }
        let climbs = |m: &Mesh| {
            m.elements
                .iter()
                .any(|e| e.contains(&2) && e.iter().filter(|&&i| i >= 4).count() == 2)
        };
        assert!(climbs(&build_touched(&n, &[], 0.0, false, &[])));
        assert!(climbs(&build_touched(&n, &[], 0.0, true, &[])));
    }

    #[test]
    fn a_wet_steep_wall_keeps_its_contact_triangle_within_the_hysteresis() {
        // Floor (-1, 0) … (1, 0), right wall x = 1 up to y = 3; fluid at x = -1, 0 on y = 1 and
        // the surface node beside the wall's node (1, 2) at (0.1, 2.05): it projects onto the
        // wall edge (1, 1)–(1, 2) at 1.05 of its length, so the triangle of that edge and the
        // node (area 0.45) fails the strict projection test by 5% of the edge.
        let mut n = Nodes::default();
        let pts = [
            (-1.0, 0.0),
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (1.0, 3.0),
        ];
        wall(&mut n, &pts);
        for (x, y) in [(-1.0, 1.0), (0.0, 1.0), (-1.0, 2.0), (0.1, 2.05)] {
            fluid(&mut n, x, y);
        }
        let edge = (3u32, 4u32);
        let wet = [edge];
        let build = |previously_wetted: &[(u32, u32)], hysteresis| {
            build_after(&n, previously_wetted, hysteresis)
        };
        // Wet before and within the hysteresis: kept.
        let kept = build(&wet, 0.25);
        assert!(kept.wetted.contains(&edge));
        // Dry before, or no hysteresis: the strict test drops it, 0.45 less fluid.
        for m in [build(&[], 0.25), build(&wet, 0.0)] {
            assert!(!m.wetted.contains(&edge));
            assert!((kept.volume(&n.x) - m.volume(&n.x) - 0.45).abs() < 1e-12);
        }
        // A lone surface node beside the wet wall edge (1, 0)–(1, 1): kept up to 1.25 of the
        // edge, dropped beyond; and below the edge's middle dropped however little (the spike
        // test has no margin).
        for (y, kept) in [(1.2, true), (1.3, false), (0.45, false), (0.55, true)] {
            let mut n = Nodes::default();
            wall(&mut n, &[(1.0, 0.0), (1.0, 1.0)]);
            fluid(&mut n, 0.3, y);
            let m = build_after(&n, &[(0, 1)], 0.25);
            assert_eq!(
                m.elements.len(),
                usize::from(kept),
                "fluid node at height {y}"
            );
        }
    }

    #[test]
    fn a_wall_node_of_a_wet_steep_segment_keeps_its_triangle_within_the_hysteresis() {
        // Wall x = 1 from y = 0 to 3; the surface edge from (0.1, 1.15) up to (-0.9, 1.85) slopes
        // down towards the wall, whose node (1, 2) projects onto it at -0.205 of its length.
        let mut n = Nodes::default();
        wall(&mut n, &[(1.0, 0.0), (1.0, 1.0), (1.0, 2.0), (1.0, 3.0)]);
        fluid(&mut n, 0.1, 1.15);
        fluid(&mut n, -0.9, 1.85);
        let has_corner = |previously_wetted: &[(u32, u32)], hysteresis| {
            let m = build_after(&n, previously_wetted, hysteresis);
            m.elements.iter().any(|e| {
                let mut s = *e;
                s.sort_unstable();
                s == [2, 4, 5]
            })
        };
        assert!(has_corner(&[(1, 2)], 0.25));
        assert!(!has_corner(&[(1, 2)], 0.0));
        assert!(!has_corner(&[], 0.25));
        assert!(!has_corner(&[(1, 2)], 0.2));
    }

    #[test]
    fn a_floor_gets_no_hysteresis() {
        // Floor 0, 1, 2 and a fluid node at (2.1, 0.4), beyond the end of the wet segment
        // (1, 2) by 10% of its length: dropped with or without hysteresis.
        let mut n = Nodes::default();
        wall(&mut n, &[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
        fluid(&mut n, 2.1, 0.4);
        assert!(build_after(&n, &[(1, 2)], 0.25).elements.is_empty());
    }

    #[test]
    fn dry_floor_ahead_of_a_front_is_not_wetted() {
        // A single fluid node at (0.4, 0.8) above a floor 0, 1, 2: the triangle (1, 2, F) would
        // wet the floor between 1 and 2, ahead of the fluid; only (0, 1, F) is fluid.
        let mut n = Nodes::default();
        wall(&mut n, &[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
        fluid(&mut n, 0.4, 0.8);
        let m = Mesh::build(&n, 1.0, 1.2, UP, None, None);
        assert_eq!(m.elements.len(), 1);
        assert!((m.volume(&n.x) - 0.4).abs() < 1e-12);
    }
}
