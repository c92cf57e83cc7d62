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
//! floor (fluid node above the wall edge) is kept.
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
) -> Vec<[u32; 3]> {
    let x = &nodes.x;
    let min_area = 1e-10 * max_radius * max_radius;
    let alpha: Vec<[u32; 3]> = triangles
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| i as usize);
            if !(nodes.is_fluid(a) || nodes.is_fluid(b) || nodes.is_fluid(c)) {
                return false;
            }
            signed_area(x, t) > min_area && circumradius(x[a], x[b], x[c]) <= max_radius
        })
        .copied()
        .collect();
    let Some(up) = up else { return alpha };
    let mut surface = vec![false; nodes.len()];
    for s in free_surface_edges(nodes, &alpha) {
        surface[s.a as usize] = true;
        surface[s.b as usize] = true;
    }
    let tol = 1e-9 * max_radius;
    let mut fluid: Vec<[u32; 3]> = alpha
        .into_iter()
        .filter(|t| wall_contact_is_wetted(nodes, &surface, t, up, tol))
        .collect();
    fill_wall_corners(nodes, triangles, max_radius, &mut fluid);
    fluid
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

/// For a triangle with one or two wall nodes whose fluid nodes are all on the free surface:
/// does the wall part lie opposite the fluid part (a fluid node over the wall edge, or the wall
/// node under the fluid edge)? If not, the triangle spans dry wall ahead of a front or above a
/// free surface, and the alpha shape would "wet" it before any fluid arrives (measured: a steady
/// volume gain at the toe of a dam break). With two wall nodes, the fluid node must also not lie
/// below the middle of the wall edge (the wall spike above a free surface).
fn wall_contact_is_wetted(
    nodes: &Nodes,
    surface: &[bool],
    t: &[u32; 3],
    up: Vec2,
    tol: f64,
) -> bool {
    let x = &nodes.x;
    let idx = t.map(|i| i as usize);
    let fluid: Vec<usize> = idx.iter().copied().filter(|&i| nodes.is_fluid(i)).collect();
    let walls: Vec<usize> = idx
        .iter()
        .copied()
        .filter(|&i| !nodes.is_fluid(i))
        .collect();
    if walls.is_empty() || fluid.iter().any(|&f| !surface[f]) {
        return true;
    }
    let projects_within = |p: Vec2, a: Vec2, b: Vec2| {
        let e = b - a;
        let s = (p - a).dot(&e) / e.norm_squared();
        (-1e-6..=1.0 + 1e-6).contains(&s)
    };
    match (fluid.as_slice(), walls.as_slice()) {
        ([f], [w0, w1]) => {
            let mid = 0.5 * (x[*w0] + x[*w1]);
            projects_within(x[*f], x[*w0], x[*w1]) && (x[*f] - mid).dot(&up) > tol
        }
        ([f0, f1], [w]) => projects_within(x[*w], x[*f0], x[*f1]),
        _ => true,
    }
}

/// Edges of exactly one element whose two nodes are not both wall nodes: the free surface.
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
            let wall_edge = !nodes.is_fluid(lo as usize) && !nodes.is_fluid(hi as usize);
            if !wall_edge {
                let (a, b) = if forward { (lo, hi) } else { (hi, lo) };
                out.push(SurfaceEdge { a, b, element: e });
            }
        }
        i = j;
    }
    out
}
