//! Where a free surface meets a steep wall (`remesh.wall_contact_tracking`).
//!
//! The fluid touches a wall only at wall nodes. A free surface whose level at a wall lies between
//! two wall nodes therefore cannot be level in the mesh. The alpha shape's boundary runs to the
//! wall node below the level or to the one above it (the wall rules of [`super::alpha_shape`]
//! pick one), so the surface edge beside the wall is tilted by up to half a wall spacing. Its
//! weight then drives a current along the tilt that never stops. Measured on the hydrostatic
//! tank at h = 0.05 m with the water 0.2–0.4 h below or above a wall node: speeds up to
//! 0.4–0.8 m/s, where issue 2 allows 3.1e-3 m/s for a tank at rest.
//!
//! A wall node on a straight steep run of a wall at rest may be anywhere on that run: the wall
//! is the same. So before each mesh build the contact node slides along its run to the level
//! of the fluid node beside it, and every other such node goes back to where it was seeded
//! (so nothing drifts over a run). The contact node of a surface is the wall node with a
//! free-surface edge to a fluid node, its segment below wet and its segment above dry. If the
//! level has passed halfway to the next wall node, that neighbour becomes the contact. A
//! node slides at most halfway to each neighbour, so the nodes keep their order (two contacts
//! of different surfaces on one wall may meet at the midpoint between them). Without gravity
//! nothing slides (there is no level). Wet and dry are judged per wall segment, not per side:
//! a thin wall with water on both sides has its node follow one side's level (the first
//! surface edge met), and a node shared by two walls slides only if the first is at rest.
//!
//! The contact node then stands exactly level with the surface node beside it. That is the
//! tank's corner when the surface is level with a wall node, and the wall rules already decide
//! it stably (the hysteresis at steep walls, and the spike test that drops the triangle above).
//! When the contact passes to the node above, the segment between them is passed to the wall
//! rules as wet.
//!
//! Only the wall nodes move, along their wall. The fluid's volume bookkeeping is unchanged:
//! the volume control's target is taken before they move, so the sliver a contact node adds or
//! removes is made up like any other remesh change.
//!
//! Off by default. A tank at rest whose regions' corners lie on its walls does not need it:
//! the seeding puts a wall node there (`nodes::wall_node_positions`). On the dam break at a/40
//! (five runs, cfl 0.9–1.1) the front where the body is a/10 deep ran 4.3–6.7% slower than the
//! experiment, where the five runs without it were within −2.4 … +1.8%. The largest Newton
//! count was 8–20, the counts above 8 all after T = 8. From a/40 on, the mean fronts at T = 2
//! stayed within the runs' spread (at a/10 and a/20 they moved by more). Which of the two is
//! nearer the converged solution was not settled (validation/README.md, "Walls out of step").

use super::Mesh;
use crate::nodes::{Nodes, Vec2};

/// A wall node that can slide along its wall.
#[derive(Debug, Clone, Copy)]
struct Slide {
    /// Its neighbour along the wall below it (along gravity).
    below: u32,
    /// Its neighbour above it.
    above: u32,
    /// Unit vector along the wall, upwards.
    dir: Vec2,
}

/// The wall nodes that can slide, and where they were seeded.
#[derive(Debug, Clone, Default)]
pub struct ContactTracker {
    /// Seeded position of every wall node (wall nodes come first in the cloud).
    home: Vec<Vec2>,
    /// Per wall node: how it slides, if it can.
    slides: Vec<Option<Slide>>,
    /// Unit vector against gravity.
    up: Vec2,
}

impl ContactTracker {
    /// The tracker of the seeded cloud `nodes`; `fixed(w)` tells whether wall `w` is at rest, `up`
    /// is the unit vector against gravity. A wall node can slide when its wall is at rest and
    /// it lies between two neighbours along the wall on a straight line more than 45° from
    /// horizontal.
    pub fn new(nodes: &Nodes, fixed: impl Fn(u16) -> bool, up: Vec2) -> Self {
        let n_wall = (0..nodes.len()).take_while(|&i| !nodes.is_fluid(i)).count();
        let home = nodes.x[..n_wall].to_vec();
        let neighbours = nodes.wall_neighbours();
        let slides = (0..n_wall)
            .map(|i| {
                let crate::nodes::NodeKind::Wall(w) = nodes.kind[i] else {
                    return None;
                };
                let [p, q] = neighbours[i][..] else {
                    return None;
                };
                let (xp, xq, xi) = (home[p as usize], home[q as usize], home[i]);
                let (below, above) = if xp.dot(&up) <= xq.dot(&up) {
                    (p, q)
                } else {
                    (q, p)
                };
                let (lo, hi) = (home[below as usize], home[above as usize]);
                let straight = (xq - xp).perp(&(xi - xp)).abs() <= 1e-9 * (hi - lo).norm_squared();
                let dir = (hi - lo).normalize();
                let steep = super::alpha_shape::is_steep(lo, hi, up);
                let between = (xi - xp).dot(&(xq - xp)) > 0.0 && (xi - xq).dot(&(xp - xq)) > 0.0;
                (fixed(w) && straight && steep && between).then_some(Slide { below, above, dir })
            })
            .collect();
        Self { home, slides, up }
    }

    /// Does any wall node slide?
    pub fn is_empty(&self) -> bool {
        self.slides.iter().all(Option::is_none)
    }

    /// Places the wall nodes for the next mesh build, from the free surface of `mesh` (the
    /// current mesh, in the numbering of `nodes`): each contact node level with the fluid node
    /// beside it, every other sliding node at home. A fluid node farther than `reach` from the
    /// wall is not taken as beside it. Returns the wall segments, sorted, that the contact
    /// climbed onto (to be taken as wet by the wall rules); `moved` tells whether any node moved.
    pub fn place(&self, nodes: &mut Nodes, mesh: &Mesh, reach: f64) -> (Vec<(u32, u32)>, bool) {
        let key = |a: u32, b: u32| (a.min(b), a.max(b));
        let wet = |a: u32, b: u32| mesh.wetted.binary_search(&key(a, b)).is_ok();
        let height = |i: u32| self.home[i as usize].dot(&self.up);
        let mut target: Vec<Option<Vec2>> = vec![None; self.home.len()];
        let mut climbed = Vec::new();
        for s in &mesh.free_surface {
            let (w, f) = match (nodes.is_fluid(s.a as usize), nodes.is_fluid(s.b as usize)) {
                (false, true) => (s.a, s.b),
                (true, false) => (s.b, s.a),
                _ => continue,
            };
            let Some(slide) = self.slides.get(w as usize).copied().flatten() else {
                continue;
            };
            if !wet(slide.below, w) || wet(w, slide.above) {
                continue;
            }
            let xf = nodes.x[f as usize];
            if (xf - self.home[w as usize]).perp(&slide.dir).abs() > reach {
                continue;
            }
            let level = xf.dot(&self.up);
            // The contact: this node, or the neighbour the level has passed halfway to.
            let mut contact = w;
            if level > 0.5 * (height(w) + height(slide.above)) {
                if self.slides[slide.above as usize].is_some() {
                    contact = slide.above;
                    climbed.push(key(w, slide.above));
                }
            } else if level < 0.5 * (height(w) + height(slide.below))
                && self.slides[slide.below as usize].is_some()
            {
                contact = slide.below;
            }
            let c = contact as usize;
            let cs = self.slides[c].expect("the contact is a sliding node");
            if target[c].is_some() {
                continue;
            }
            let lo = 0.5 * (height(contact) + height(cs.below));
            let hi = 0.5 * (height(contact) + height(cs.above));
            let rise = level.clamp(lo, hi) - height(contact);
            target[c] = Some(self.home[c] + cs.dir * (rise / cs.dir.dot(&self.up)));
        }
        let mut moved = false;
        for (i, slide) in self.slides.iter().enumerate() {
            if slide.is_some() {
                let x = target[i].unwrap_or(self.home[i]);
                moved |= nodes.x[i] != x;
                nodes.x[i] = x;
            }
        }
        climbed.sort_unstable();
        climbed.dedup();
        (climbed, moved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nodes::NodeKind;

    const UP: Vec2 = Vec2::new(0.0, 1.0);

    /// A left wall x = 0 from y = 4 down to a floor y = 0 to x = 4 (nodes 1 apart: the wall
    /// node at height k is node 4 − k), and fluid on x = 1, 2, 3 at y = 1, 2 and `surface`.
    fn tank(surface: f64) -> Nodes {
        let mut n = Nodes::default();
        let pts = [
            (0, 4),
            (0, 3),
            (0, 2),
            (0, 1),
            (0, 0),
            (1, 0),
            (2, 0),
            (3, 0),
            (4, 0),
        ];
        for (x, y) in pts {
            n.push(
                Vec2::new(x as f64, y as f64),
                Vec2::zeros(),
                0.0,
                NodeKind::Wall(0),
            );
        }
        n.wall_edges = (0..pts.len() as u32 - 1).map(|k| (k, k + 1)).collect();
        for y in [1.0, 2.0, surface] {
            for x in [1.0, 2.0, 3.0] {
                n.push(Vec2::new(x, y), Vec2::zeros(), 0.0, NodeKind::Fluid);
            }
        }
        n
    }

    fn mesh(n: &Nodes) -> Mesh {
        Mesh::build(n, 1.0, 1.2, Some(UP), None, None)
    }

    /// [`tank`] with its surface at `surface`, its mesh, which wall segments that mesh wets
    /// (checked: `wet` is, `dry` is not), and a tracker for walls at rest.
    fn tank_meshed(
        surface: f64,
        wet: (u32, u32),
        dry: (u32, u32),
    ) -> (Nodes, Mesh, ContactTracker) {
        let n = tank(surface);
        let m = mesh(&n);
        assert!(m.wetted.contains(&wet) && !m.wetted.contains(&dry));
        let tracker = ContactTracker::new(&n, |_| true, UP);
        (n, m, tracker)
    }

    #[test]
    fn the_contact_node_slides_to_the_level_of_the_surface_beside_it() {
        // Surface at 2.8: the alpha shape runs the boundary up to the wall node at 3 (node 1).
        let (mut n, m, tracker) = tank_meshed(2.8, (1, 2), (0, 1));
        // Only the three wall nodes between wall nodes on the straight wall slide.
        let sliding: Vec<usize> = (0..9).filter(|&i| tracker.slides[i].is_some()).collect();
        assert_eq!(sliding, vec![1, 2, 3]);
        let (climbed, moved) = tracker.place(&mut n, &m, 1.5);
        assert!(moved && climbed.is_empty());
        assert!((n.x[1] - Vec2::new(0.0, 2.8)).norm() < 1e-12, "{}", n.x[1]);
        assert_eq!((n.x[2], n.x[3]), (Vec2::new(0.0, 2.0), Vec2::new(0.0, 1.0)));
        // The mesh on the moved node is level: no triangle above the surface.
        let level = mesh(&n);
        let top = level
            .elements
            .iter()
            .flatten()
            .map(|&i| n.x[i as usize].y)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((top - 2.8).abs() < 1e-12);
        // 3 × 2.8 of water, and the wedge on the floor beyond the last column (area 1/2).
        assert!((level.volume(&n.x) - (3.0 * 2.8 + 0.5)).abs() < 1e-9);
    }

    #[test]
    fn the_contact_passes_to_the_next_node_past_halfway() {
        // Surface at 2.4: the boundary runs to the wall node at 2 (node 2); then the surface
        // rises to 2.6 before the next mesh.
        let (mut n, m, tracker) = tank_meshed(2.4, (2, 3), (1, 2));
        for i in 15..18 {
            n.x[i].y = 2.6;
        }
        let (climbed, _) = tracker.place(&mut n, &m, 1.5);
        assert_eq!(climbed, vec![(1, 2)]);
        assert!((n.x[1] - Vec2::new(0.0, 2.6)).norm() < 1e-12, "{}", n.x[1]);
        assert_eq!(n.x[2], Vec2::new(0.0, 2.0));
        // Falling back to 2.45 before the next mesh: below halfway again, the contact passes
        // back to node 2 and node 1 goes home.
        let m = mesh(&n);
        assert!(m.wetted.contains(&(1, 2)) && !m.wetted.contains(&(0, 1)));
        for i in 15..18 {
            n.x[i].y = 2.45;
        }
        let (climbed, _) = tracker.place(&mut n, &m, 1.5);
        assert!(climbed.is_empty());
        assert!((n.x[2] - Vec2::new(0.0, 2.45)).norm() < 1e-12, "{}", n.x[2]);
        assert_eq!(n.x[1], Vec2::new(0.0, 3.0));
    }

    #[test]
    fn walls_that_move_or_surfaces_far_from_the_wall_keep_the_nodes_home() {
        let mut n = tank(2.8);
        let m = mesh(&n);
        let moving = ContactTracker::new(&n, |_| false, UP);
        assert!(moving.is_empty());
        let tracker = ContactTracker::new(&n, |_| true, UP);
        let (_, moved) = tracker.place(&mut n, &m, 0.5);
        assert!(!moved);
        assert_eq!(n.x[1], Vec2::new(0.0, 3.0));
    }
}
