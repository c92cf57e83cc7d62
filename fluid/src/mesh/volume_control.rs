//! Volume control of the remesh. The alpha shape decides which Delaunay triangles are fluid by a
//! sharp threshold on the circumradius, so triangles near the threshold at the free surface flip
//! in and out from one remesh to the next, and each flip creates or destroys fluid volume: a jet
//! that stretches past α h loses its triangles, a fold of the surface or a falling drop that
//! comes within α h of the bulk gains the gap between them, the tip of a surge gains the wedge
//! under its nose. Measured on the dam break at h = a/40 with the alpha shape alone: +2.9% by
//! T = 4, then −5% by T = 8 as the jet breaks up, single remeshes up to 0.23%
//! (validation/README.md).
//!
//! Which of those near-threshold triangles are fluid is a numerical choice, not physics, so the
//! remesh makes it such that the volume is kept. After the alpha shape, if the fluid volume differs
//! from the target by more than a tolerance:
//! - a loss is made up by adding Delaunay triangles across the free surface with a circumradius
//!   up to `max_radius` (above α h), those of the previous mesh first, then the smallest; when
//!   none is left and volume is still missing, up to `reach_radius` (where a plunging wave or a
//!   film leaving a wall opens gaps wider than `max_radius`);
//! - a gain is given back by removing fluid triangles on the free surface, those new in this mesh
//!   first, then the largest; a removal never leaves a fluid node without an element.
//!
//! Only triangles of three fluid nodes are added or removed: where the fluid touches a wall
//! stays the alpha shape's decision with its wall rules. A triangle is taken only if its area
//! brings the mesh closer to its target, so what is left is usually below the area of one boundary
//! triangle. A triangle that takes in a drop (re-attaches it to the bulk) also raises the target
//! by the drop's volume, which the next pass makes up; counting the drop's volume against the
//! triangle instead (measured) kept drops from re-attaching, left the plunging wave of the dam
//! break short of triangles, and gave single remeshes of 0.22%. What is left is more than a
//! triangle where none qualifies (none within `max_radius`, or every removal would leave a node
//! in no element); the caller carries it over to the next remesh's target.
//!
//! The caller's target (`FluidSolver::remesh`) is the volume of the fluid before the remesh (the
//! old mesh at the new positions plus what the drops carry), less what left the container in
//! this remesh, less what earlier remeshes left over. A fluid node in no element (a drop, flying
//! ballistically) carries its nodal volume from the last mesh it was in, and gives it back when
//! it re-enters the mesh, so a jet that breaks up into drops, and drops that rain back, conserve
//! volume. A drop removed for coming too close to another node or to a wall gives its volume to
//! the mesh as a whole (the control makes it up where it can), not to the node it met.
//!
//! What the triangles cannot make up accumulates in the caller's drift. Beyond h² (or 0.05% of
//! the water where that is less), the caller
//! moves the free surface out (or in) along its normal by one common distance to give it back
//! ([`displace_surface`], `remesh.volume_surface_correction`).

use super::alpha_shape::free_surface_edges;
use super::{circumradius, signed_area, Mesh};
use crate::nodes::{Nodes, Vec2, WallSegment};

/// The target and limits of the volume control.
#[derive(Debug, Clone, Copy)]
pub struct VolumeControl<'a> {
    /// The volume the remesh keeps, of the mesh and the drops together, m² per unit thickness.
    pub target: f64,
    /// A difference at most this large is left alone, m².
    pub tolerance: f64,
    /// The largest circumradius of a triangle added, m.
    pub max_radius: f64,
    /// The largest circumradius of a triangle added once none up to `max_radius` is left, m
    /// (at least `max_radius`).
    pub reach_radius: f64,
    /// The elements of the previous mesh in the current node numbering, each sorted, and sorted.
    pub previous: &'a [[u32; 3]],
    /// Per node, the volume it carries if it is in no element of the mesh built (a drop): its
    /// nodal volume in the previous mesh, or what it already carried; nodes past the end carry 0.
    /// The mesh's own target is `target` less what the drops carry.
    pub drops: &'a [f64],
}

impl VolumeControl<'_> {
    /// The volume the elements `fluid` must have: the target less the drops' volume.
    fn mesh_target(&self, nodes: &Nodes, fluid: &[[u32; 3]]) -> f64 {
        let mut in_mesh = vec![false; nodes.len()];
        for t in fluid {
            for &n in t {
                in_mesh[n as usize] = true;
            }
        }
        let drops: f64 = (0..nodes.len())
            .filter(|&i| nodes.is_fluid(i) && !in_mesh[i])
            .map(|i| self.drops.get(i).copied().unwrap_or(0.0))
            .sum();
        self.target - drops
    }
}

/// What the volume control did in one mesh build.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ControlReport {
    /// Fluid volume of the alpha shape before the control, m².
    pub alpha_shape_volume: f64,
    /// Triangles added.
    pub added: usize,
    /// Triangles removed.
    pub removed: usize,
}

/// Passes over the boundary; each pass sees the boundary the previous one left.
const MAX_PASSES: usize = 8;

fn sorted(t: &[u32; 3]) -> [u32; 3] {
    let mut s = *t;
    s.sort_unstable();
    s
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The free-surface edges of `fluid` as sorted node pairs, sorted.
fn surface_edges(nodes: &Nodes, fluid: &[[u32; 3]]) -> Vec<(u32, u32)> {
    // `free_surface_edges` yields them in the order of their sorted node pairs.
    free_surface_edges(nodes, fluid)
        .iter()
        .map(|e| key(e.a, e.b))
        .collect()
}

fn edges_of(t: &[u32; 3]) -> [(u32, u32); 3] {
    [key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])]
}

/// Adjusts `fluid` (counter-clockwise triangles) towards `control.target` with the
/// triangles of `pool` (counter-clockwise Delaunay triangles that passed every rule of the alpha
/// shape except the circumradius), as the module documentation says.
pub fn control_volume(
    nodes: &Nodes,
    pool: &[[u32; 3]],
    fluid: &mut Vec<[u32; 3]>,
    control: &VolumeControl,
) -> ControlReport {
    let x = &nodes.x;
    let mut volume: f64 = fluid.iter().map(|t| signed_area(x, t)).sum();
    let mut report = ControlReport {
        alpha_shape_volume: volume,
        ..Default::default()
    };
    let was_fluid = |t: &[u32; 3]| control.previous.binary_search(&sorted(t)).is_ok();
    let all_fluid = |t: &[u32; 3]| t.iter().all(|&n| nodes.is_fluid(n as usize));
    let radius = |t: &[u32; 3]| circumradius(x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
    let mut max_radius = control.max_radius;
    for _ in 0..MAX_PASSES {
        let excess = volume - control.mesh_target(nodes, fluid);
        if excess.abs() <= control.tolerance {
            break;
        }
        let surface = surface_edges(nodes, fluid);
        let on_surface = |e: (u32, u32)| surface.binary_search(&e).is_ok();
        let before = (report.added, report.removed);
        if excess < 0.0 {
            // Candidates: pool triangles across a free-surface edge, old ones first, then by R.
            let mut in_fluid: Vec<[u32; 3]> = fluid.iter().map(sorted).collect();
            in_fluid.sort_unstable();
            let mut candidates: Vec<(bool, f64, [u32; 3])> = pool
                .iter()
                .filter(|t| {
                    all_fluid(t)
                        && edges_of(t).iter().any(|&e| on_surface(e))
                        && in_fluid.binary_search(&sorted(t)).is_err()
                })
                .filter_map(|t| {
                    let r = radius(t);
                    (r <= max_radius).then_some((!was_fluid(t), r, *t))
                })
                .collect();
            candidates.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
            // A triangle that takes in a drop counts by its area here; the drop's volume goes
            // back to the mesh's target, which the next pass sees.
            let mut missing = -excess;
            for (_, _, t) in candidates {
                if missing <= control.tolerance {
                    break;
                }
                let area = signed_area(x, &t);
                if area < 2.0 * missing {
                    fluid.push(t);
                    missing -= area;
                    volume += area;
                    report.added += 1;
                }
            }
        } else {
            // Candidates: fluid triangles with a free-surface edge, new ones first, then by −R.
            let mut elements_of = vec![0u32; nodes.len()];
            for t in fluid.iter() {
                for &n in t {
                    elements_of[n as usize] += 1;
                }
            }
            let mut candidates: Vec<(bool, f64, usize)> = fluid
                .iter()
                .enumerate()
                .filter(|(_, t)| all_fluid(t) && edges_of(t).iter().any(|&e| on_surface(e)))
                .map(|(i, t)| (was_fluid(t), -radius(t), i))
                .collect();
            candidates.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
            let mut extra = excess;
            let mut removed = vec![false; fluid.len()];
            for (_, _, i) in candidates {
                if extra <= control.tolerance {
                    break;
                }
                let t = fluid[i];
                let area = signed_area(x, &t);
                let isolates = t
                    .iter()
                    .any(|&n| nodes.is_fluid(n as usize) && elements_of[n as usize] == 1);
                if area < 2.0 * extra && !isolates {
                    removed[i] = true;
                    for &n in &t {
                        elements_of[n as usize] -= 1;
                    }
                    extra -= area;
                    volume -= area;
                    report.removed += 1;
                }
            }
            let mut k = 0;
            fluid.retain(|_| {
                k += 1;
                !removed[k - 1]
            });
        }
        if (report.added, report.removed) == before {
            if excess < 0.0 && max_radius < control.reach_radius {
                max_radius = control.reach_radius;
                continue;
            }
            break;
        }
    }
    if report.added + report.removed > 0 {
        fluid.sort_unstable();
    }
    report
}

/// Moves the free-surface fluid nodes of `mesh` along the surface's outward normal by one
/// common distance δ so that the mesh's volume changes by `change` (m², per unit thickness),
/// with |δ| at most `max_shift`; returns the change made. The caller (`FluidSolver::remesh`)
/// uses it where the remeshes have drifted from the volume by more than the triangles of the
/// control can make up: a calm surface has no triangle across it to add or remove, and the
/// wall rules' triangles at a steep wall are not the control's to choose, so a level that goes
/// up and down a wall loses what the wall rules drop as it falls and do not take back as it
/// rises (measured on a sloshing tank: 1.2% in 3.4 periods, validation/README.md, "Sloshing
/// tank").
///
/// A node's normal is the length-weighted mean of the outward normals of its free-surface
/// edges; wall nodes stay. The volume is linear in δ to first order, with slope
/// Σ_edges ∫ (moved normal)·n_edge ds; the shift is taken from that slope and corrected once by
/// the change measured. Nothing moves (0 is returned) if the surface has no fluid node to move,
/// or a shift would invert an element or take a node across one of the `walls`. The wall nodes
/// stay, so the surface edge beside a wall tilts by the shift.
pub fn displace_surface(
    nodes: &mut Nodes,
    mesh: &Mesh,
    walls: &[WallSegment],
    change: f64,
    max_shift: f64,
) -> f64 {
    // Each free-surface edge's ends and outward normal (to the right of a → b) scaled by its
    // length.
    let edges: Vec<(usize, usize, Vec2)> = mesh
        .free_surface
        .iter()
        .map(|s| {
            let (a, b) = (s.a as usize, s.b as usize);
            let e = nodes.x[b] - nodes.x[a];
            (a, b, Vec2::new(e.y, -e.x))
        })
        .collect();
    let mut normal = vec![Vec2::zeros(); nodes.len()];
    for &(a, b, out) in &edges {
        normal[a] += out;
        normal[b] += out;
    }
    for (i, m) in normal.iter_mut().enumerate() {
        let len = m.norm();
        *m = if nodes.is_fluid(i) && len > 0.0 {
            *m / len
        } else {
            Vec2::zeros()
        };
    }
    let slope: f64 = edges
        .iter()
        .map(|&(a, b, out)| 0.5 * (normal[a] + normal[b]).dot(&out))
        .sum();
    if slope <= 0.0 || change == 0.0 {
        return 0.0;
    }
    let v0 = mesh.volume(&nodes.x);
    let home: Vec<Vec2> = nodes.x.clone();
    let place = |nodes: &mut Nodes, shift: f64| -> Option<f64> {
        for (i, m) in normal.iter().enumerate() {
            nodes.x[i] = home[i] + m * shift;
        }
        let inverted = mesh
            .elements
            .iter()
            .any(|e| signed_area(&nodes.x, e) <= 0.0);
        let crossed = (0..normal.len()).any(|i| {
            normal[i] != Vec2::zeros() && walls.iter().any(|w| w.crossed_by(home[i], nodes.x[i]))
        });
        (!inverted && !crossed).then(|| mesh.volume(&nodes.x) - v0)
    };
    let clamp = |d: f64| d.clamp(-max_shift, max_shift);
    let first = clamp(change / slope);
    let made = place(nodes, first).and_then(|made| {
        let shift = if made != 0.0 {
            clamp(first * change / made)
        } else {
            first
        };
        place(nodes, shift)
    });
    made.unwrap_or_else(|| {
        nodes.x.copy_from_slice(&home);
        0.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::nodes::{NodeKind, Vec2};

    /// A (0, 0) and B (2.2, 0) with C (1.1, 1.9) above (ABC nearly equilateral, R = 1.27) and
    /// D (1.1, −0.9) below (ABD: R = 1.12); Delaunay has both. With h = 1 and α = 1.2 the alpha
    /// shape keeps ABD only.
    fn cloud() -> Nodes {
        let mut n = Nodes::default();
        for (x, y) in [(0.0, 0.0), (2.2, 0.0), (1.1, 1.9), (1.1, -0.9)] {
            n.push(Vec2::new(x, y), Vec2::zeros(), 0.0, NodeKind::Fluid);
        }
        n
    }

    const ABC: f64 = 0.5 * 2.2 * 1.9;
    const ABD: f64 = 0.5 * 2.2 * 0.9;

    fn control(target: f64, previous: &[[u32; 3]]) -> VolumeControl<'_> {
        VolumeControl {
            target,
            tolerance: 1e-12,
            max_radius: 1.5,
            reach_radius: 1.5,
            previous,
            drops: &[],
        }
    }

    /// A layer 1 deep on a floor of three wall nodes, in four triangles; its free surface is
    /// the top and the two sides.
    fn layer() -> (Nodes, Mesh) {
        let mut n = Nodes::default();
        for x in [0.0, 1.0, 2.0] {
            n.push(Vec2::new(x, 0.0), Vec2::zeros(), 0.0, NodeKind::Wall(0));
        }
        for x in [0.0, 1.0, 2.0] {
            n.push(Vec2::new(x, 1.0), Vec2::zeros(), 0.0, NodeKind::Fluid);
        }
        let mesh = Mesh::from_elements(&n, vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]]);
        (n, mesh)
    }

    #[test]
    fn the_surface_moves_out_by_one_distance_to_give_back_a_volume() {
        let (mut n, mesh) = layer();
        let v0 = mesh.volume(&n.x);
        assert!((v0 - 2.0).abs() < 1e-12);
        let home = n.x.clone();
        let made = displace_surface(&mut n, &mesh, &[], 0.05, 0.1);
        let v = mesh.volume(&n.x);
        // The volume is quadratic in the shift, and the secant step through zero leaves part of
        // the quadratic term: 4e-5 of the change for this shift of 0.021, a fiftieth of
        // the layer's height at h = 1 (a remesh's shift is at most 0.1 h, usually a few 0.01 h).
        assert!((made - 0.05).abs() < 1e-4 * 0.05, "made {made}");
        assert!((v - v0 - made).abs() < 1e-12);
        let moved: Vec<f64> = (0..6).map(|i| (n.x[i] - home[i]).norm()).collect();
        assert_eq!(&moved[..3], &[0.0; 3], "wall nodes stay");
        for d in &moved[3..] {
            assert!((d - moved[4]).abs() < 1e-12, "one distance: {moved:?}");
        }
        // The top node moves straight up (its two edges are level), the corner nodes along the
        // bisector. To first order each top edge gains δ (1 + 1/√2)/2 per unit length and each
        // side, whose wall end stays, δ/(2√2): δ = 0.05 / (1 + √2), 0.6% above the shift made
        // (the corners' second-order gain).
        assert!((n.x[4] - home[4]).x.abs() < 1e-12 && n.x[4].y > 1.0);
        let first_order = 0.05 / (1.0 + 2f64.sqrt());
        assert!(
            (moved[4] - first_order).abs() < 0.01 * first_order,
            "{}",
            moved[4]
        );
        // A shift larger than the limit is cut to it, and a volume taken out moves it in.
        let (mut n, mesh) = layer();
        let made = displace_surface(&mut n, &mesh, &[], -0.05, 1e-3);
        assert!((n.x[4].y - (1.0 - 1e-3)).abs() < 1e-12);
        assert!(made < 0.0 && made > -0.05);
    }

    #[test]
    fn a_lost_triangle_is_added_back_up_to_the_largest_radius() {
        let n = cloud();
        let alone = Mesh::build(&n, 1.0, 1.2, None, None, None);
        assert!((alone.volume(&n.x) - ABD).abs() < 1e-12);
        // The old mesh had both triangles: the control keeps the volume by adding ABC back.
        let previous = [[0, 1, 2], [0, 1, 3]];
        let kept = Mesh::build(
            &n,
            1.0,
            1.2,
            None,
            None,
            Some(&control(ABC + ABD, &previous)),
        );
        assert!((kept.volume(&n.x) - (ABC + ABD)).abs() < 1e-12);
        assert_eq!(kept.control.added, 1);
        // A triangle beyond `max_radius` is added only within the reach, once nothing closer is
        // left.
        let mut tight = control(ABC + ABD, &previous);
        tight.max_radius = 1.25;
        tight.reach_radius = 1.25;
        let m = Mesh::build(&n, 1.0, 1.2, None, None, Some(&tight));
        assert!((m.volume(&n.x) - ABD).abs() < 1e-12);
        tight.reach_radius = 1.3;
        let m = Mesh::build(&n, 1.0, 1.2, None, None, Some(&tight));
        assert!((m.volume(&n.x) - (ABC + ABD)).abs() < 1e-12);
    }

    #[test]
    fn a_triangle_is_removed_only_if_no_node_is_left_without_an_element() {
        // α = 1.4 keeps both triangles; a target of ABD alone would remove ABC, but C would be
        // left in no element, so it stays.
        let n = cloud();
        let m = Mesh::build(&n, 1.0, 1.4, None, None, Some(&control(ABD, &[])));
        assert_eq!(m.elements.len(), 2);
        assert_eq!(m.control.removed, 0);
    }
}
