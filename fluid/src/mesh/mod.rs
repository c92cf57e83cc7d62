//! The finite element mesh of the fluid domain, rebuilt from the point cloud every step
//! (Section 10.1): Delaunay triangulation of all nodes, the alpha-shape filter that decides which
//! triangles are fluid, the free-surface edges, and node management.

pub mod alpha_shape;
pub mod delaunay;
pub mod node_management;
pub mod record;
pub mod volume_control;
pub mod wall_contact;

use crate::nodes::{Nodes, Vec2};
pub use volume_control::{ControlReport, VolumeControl};

/// An edge of the free surface (Neumann boundary Γ_t): a boundary edge of the fluid elements
/// that is not a wall edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SurfaceEdge {
    /// First node, in the counter-clockwise order of `element` (the outward normal is to the right
    /// of a → b).
    pub a: u32,
    /// Second node.
    pub b: u32,
    /// The fluid element the edge belongs to.
    pub element: u32,
}

/// The fluid mesh of one epoch: counter-clockwise 3-node triangles over node indices.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    /// Fluid elements, counter-clockwise.
    pub elements: Vec<[u32; 3]>,
    /// Free-surface edges.
    pub free_surface: Vec<SurfaceEdge>,
    /// Per node: does it belong to at least one fluid element?
    pub in_mesh: Vec<bool>,
    /// Per node: is it on the free surface?
    pub on_surface: Vec<bool>,
    /// Wall segments (pairs of neighbouring wall nodes, sorted) that are edges of fluid elements:
    /// the wetted part of the walls.
    pub wetted: Vec<(u32, u32)>,
    /// What the volume control changed in the alpha shape (zeros without it).
    pub control: ControlReport,
}

/// What the alpha shape's wall rules take from the previous mesh (see [`alpha_shape`]): a dry
/// floor-like segment is wetted only when a free-surface fluid node comes within `distance` of
/// it, and a steep segment that was wet keeps its contact triangles within `hysteresis`.
#[derive(Debug, Clone, Copy)]
pub struct Wetting<'a> {
    /// Wall segments wetted in the previous mesh.
    pub previously_wetted: &'a [(u32, u32)],
    /// Largest distance, m, of a free-surface node from a dry floor-like wall segment that wets
    /// it; `None`: the alpha shape wets any segment it reaches.
    pub distance: Option<f64>,
    /// How far, as a fraction of the edge the rule measures along, a contact triangle at a
    /// steep wall that was wet may fail the projection test and stay fluid; 0 for none.
    pub hysteresis: f64,
    /// `distance` holds for every fluid node of a triangle on dry wall, not only for free-surface
    /// ones (`remesh.wetting_any_node`).
    pub any_node: bool,
    /// Per node: was it in an element of the previous mesh? With `any_node` such a wall node is
    /// not dry, though no segment of it was wet. Nodes past the end were not.
    pub previously_in_mesh: &'a [bool],
}

impl Mesh {
    /// The fluid bodies: elements connected through shared fluid nodes, and with `through_walls`
    /// through shared wall nodes too (then the bodies are the blocks of the solver's matrices:
    /// elements of different bodies share no unknown). Returns the body of every element,
    /// numbered 0, 1, … in the order of each body's first element, and the number of bodies.
    pub fn bodies(&self, nodes: &Nodes, through_walls: bool) -> (Vec<usize>, usize) {
        let ne = self.elements.len();
        let mut parent: Vec<usize> = (0..ne).collect();
        fn find(p: &mut [usize], mut i: usize) -> usize {
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        let mut owner = vec![usize::MAX; nodes.len()];
        for (e, el) in self.elements.iter().enumerate() {
            for &n in el {
                let n = n as usize;
                if !through_walls && !nodes.is_fluid(n) {
                    continue;
                }
                if owner[n] == usize::MAX {
                    owner[n] = e;
                } else {
                    let (ra, rb) = (find(&mut parent, owner[n]), find(&mut parent, e));
                    if ra != rb {
                        parent[ra.max(rb)] = ra.min(rb);
                    }
                }
            }
        }
        let mut label = vec![usize::MAX; ne];
        let mut body = vec![0; ne];
        let mut count = 0;
        for e in 0..ne {
            let r = find(&mut parent, e);
            if label[r] == usize::MAX {
                label[r] = count;
                count += 1;
            }
            body[e] = label[r];
        }
        (body, count)
    }

    /// Builds the mesh of the cloud: Delaunay, then the alpha shape (`up` is the unit vector
    /// against gravity, if any), then the volume control if given.
    pub fn build(
        nodes: &Nodes,
        h: f64,
        alpha: f64,
        up: Option<Vec2>,
        wetting: Option<Wetting>,
        control: Option<&VolumeControl>,
    ) -> Mesh {
        let triangles = delaunay::triangulate(&nodes.x);
        let pool_radius = control.map_or(alpha * h, |c| c.reach_radius.max(alpha * h));
        let (mut elements, pool) = alpha_shape::fluid_triangles_and_pool(
            nodes,
            &triangles,
            alpha * h,
            pool_radius,
            up,
            wetting,
        );
        let report = control.map_or_else(ControlReport::default, |c| {
            volume_control::control_volume(nodes, &pool, &mut elements, c)
        });
        let mut mesh = Mesh::from_elements(nodes, elements);
        mesh.control = report;
        mesh
    }

    /// Completes a mesh from its elements: node membership and free-surface edges.
    pub fn from_elements(nodes: &Nodes, elements: Vec<[u32; 3]>) -> Mesh {
        let mut in_mesh = vec![false; nodes.len()];
        for e in &elements {
            for &n in e {
                in_mesh[n as usize] = true;
            }
        }
        let free_surface = alpha_shape::free_surface_edges(nodes, &elements);
        let mut on_surface = vec![false; nodes.len()];
        for s in &free_surface {
            on_surface[s.a as usize] = true;
            on_surface[s.b as usize] = true;
        }
        let mut wetted: Vec<(u32, u32)> = elements
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .filter(|&(a, b)| nodes.is_wall_edge(a, b))
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        wetted.sort_unstable();
        wetted.dedup();
        Mesh {
            elements,
            free_surface,
            in_mesh,
            on_surface,
            wetted,
            control: ControlReport::default(),
        }
    }

    /// Total area of the fluid elements at positions `x` (m² per unit thickness).
    pub fn volume(&self, x: &[Vec2]) -> f64 {
        self.elements.iter().map(|e| signed_area(x, e)).sum()
    }
}

/// Signed area of triangle `e` at positions `x` (positive when counter-clockwise).
#[inline]
pub fn signed_area(x: &[Vec2], e: &[u32; 3]) -> f64 {
    let (a, b, c) = (x[e[0] as usize], x[e[1] as usize], x[e[2] as usize]);
    0.5 * (b - a).perp(&(c - a))
}

/// Circumradius of the triangle (a, b, c); infinite for a degenerate one.
#[inline]
pub fn circumradius(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    let (la, lb, lc) = ((b - c).norm(), (c - a).norm(), (a - b).norm());
    let twice_area = (b - a).perp(&(c - a)).abs();
    if twice_area == 0.0 {
        f64::INFINITY
    } else {
        la * lb * lc / (2.0 * twice_area)
    }
}
