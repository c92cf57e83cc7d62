//! The point cloud: fluid and wall nodes as structure-of-arrays.
//!
//! A node index is valid only within one mesh epoch: node management (Section 10.1, removal and
//! insertion) renumbers nodes, always at one known point of the step ([`Nodes::retain`]).
//! Each array has one entry per node; with 8-byte floats a node costs about 100 bytes.

use crate::config::{FluidConfig, InitialPressure, Region, WallCondition, WallConfig};
use crate::error::FluidError;
use nalgebra::Vector2;

/// 2D vector of f64.
pub type Vec2 = Vector2<f64>;

/// What a node is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    /// A fluid (material) node: velocity and pressure unknowns, moves with the flow.
    Fluid,
    /// A node of wall `index` of the scene: prescribed velocity, pressure unknown when it
    /// belongs to a fluid element.
    Wall(u16),
}

/// One particle's drag tangent: the particle reads the fluid velocity u(x_p) = Σ N_k u_k in
/// `element` with the shape-function values `weights`, and its drag on the fluid changes by
/// −`beta` δu(x_p) when that velocity changes by δu. Spread back by the same shape functions
/// (Eq. 18), it gives the Newton matrix β N_a N_b between the element's nodes a and b: the
/// consistent form, whose row sums are the lumped nodal β. A Newton correction varies from
/// node to node, and the lumped diagonal overstates the drag's response to it: over the
/// iterations of `particles_into_water.toml` the particles returned a median 0.66 (quartiles
/// 0.42–0.96) of the change of drag that the lumped form predicts, and 1.12 (0.67–1.57) of what
/// the consistent form predicts; with the lumped form that run took 5.39 iterations per step,
/// with this one 5.04.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragPoint {
    /// Element of the current mesh.
    pub element: u32,
    /// Shape-function values at the particle centre.
    pub weights: [f64; 3],
    /// d(drag)/d(fluid velocity) of the particle (over the step), N s/m² per unit thickness.
    pub beta: f64,
}

/// The cloud of nodes.
#[derive(Debug, Clone, Default)]
pub struct Nodes {
    /// Positions at the current time, m.
    pub x: Vec<Vec2>,
    /// Velocities, m/s.
    pub v: Vec<Vec2>,
    /// Pressures, Pa, positive in tension (paper's convention, Eq. 4).
    pub p: Vec<f64>,
    /// Fluid or wall.
    pub kind: Vec<NodeKind>,
    /// Fluid volume fraction n_f at t^{n+1} (Eq. 2); 1 without particles. Set by the coupling.
    pub n_f: Vec<f64>,
    /// Fluid volume fraction at t^n, for D n_f/Dt in the mass balance (Eq. 8/24).
    pub n_f_old: Vec<f64>,
    /// D(ln n_f)/Dt over the last committed step, 1/s: the first Newton iteration of the next
    /// step starts from n_f = n_f(tⁿ) exp(rate Δt) instead of n_f(tⁿ), so that the mass balance
    /// of its first solve already sees the particles moving (a settling suspension's backflow).
    /// Only the starting guess depends on it, not the converged step.
    pub n_f_rate: Vec<f64>,
    /// Particle-to-fluid force per unit volume f^pf at the node, N/m³ (Eq. 1, Eq. 18 with the sign
    /// of Step 7). Set by the coupling.
    pub f_pf: Vec<Vec2>,
    /// The particles' drag tangent on the current mesh: where each particle reads the fluid
    /// and the derivative of its drag with respect to that fluid velocity. Not node data (one
    /// entry per particle in the fluid); the Newton matrix assembles it (see [`DragPoint`]).
    /// Set by the coupling, cleared by every remesh (its element indices are the mesh's);
    /// empty without particles.
    pub drag_points: Vec<DragPoint>,
    /// The fluid volume a node carries while it is in no element (a drop flying ballistically),
    /// m² per unit thickness: its nodal volume in the last mesh it belonged to. 0 for a node in
    /// the mesh; given back to the mesh when the node re-enters it (see `mesh::volume_control`).
    pub carried_volume: Vec<f64>,
    /// Pairs (lo, hi) of wall nodes that are neighbours along a wall polyline, sorted. Wall
    /// nodes are seeded first; only a wall that opens loses nodes ([`Nodes::retain`]), so
    /// without one their indices stay valid for the whole run.
    pub wall_edges: Vec<(u32, u32)>,
    /// Per wall node (wall nodes are the first nodes, see `wall_edges`): the unit tangent of
    /// the wall when the node slides along it (`condition = "slip"`, a node inside a straight
    /// stretch of the wall), `None` when its velocity is the wall's. A sliding node has one
    /// velocity unknown s, v = v_wall + s t, and its position follows the wall, not v: the
    /// wall node is where the fluid meets the wall, not a material point of the fluid.
    pub slip: Vec<Option<Vec2>>,
}

impl Nodes {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Appends a node.
    pub fn push(&mut self, x: Vec2, v: Vec2, p: f64, kind: NodeKind) {
        self.x.push(x);
        self.v.push(v);
        self.p.push(p);
        self.kind.push(kind);
        self.n_f.push(1.0);
        self.n_f_old.push(1.0);
        self.n_f_rate.push(0.0);
        self.f_pf.push(Vec2::zeros());
        self.carried_volume.push(0.0);
    }

    /// Is node `i` a fluid node?
    #[inline]
    pub fn is_fluid(&self, i: usize) -> bool {
        self.kind[i] == NodeKind::Fluid
    }

    /// The wall's tangent along which node `i` slides, if it is a wall node that slides.
    #[inline]
    pub fn slip_tangent(&self, i: usize) -> Option<Vec2> {
        self.slip.get(i).copied().flatten()
    }

    /// Are wall nodes `a` and `b` neighbours along a wall?
    pub fn is_wall_edge(&self, a: u32, b: u32) -> bool {
        self.wall_edges.binary_search(&(a.min(b), a.max(b))).is_ok()
    }

    /// Per wall node: its neighbours along the walls (from `wall_edges`).
    pub fn wall_neighbours(&self) -> Vec<Vec<u32>> {
        let n_wall = (0..self.len()).take_while(|&i| !self.is_fluid(i)).count();
        let mut neighbours = vec![Vec::new(); n_wall];
        for &(a, b) in &self.wall_edges {
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
        neighbours
    }

    /// After an accepted step: the velocity of the water that is now at each sliding wall node.
    ///
    /// A sliding node stays on its wall while the water slides past it, so the velocity it
    /// solved for belongs to water that has moved on by s Δt along the wall, and the water now
    /// at the node came from s Δt upstream. Its new relative velocity s is read there, linearly
    /// between the sliding nodes along the wall (walking on past a neighbour when s Δt is
    /// longer than the edge, and stopping at the last sliding node of the stretch: a corner,
    /// the node where the surface meets the wall, or a dry node keeps the wall's velocity and
    /// is not water's). Without this remap the node's inertia would be that of a point fixed in
    /// space, ρ ∂v/∂t instead of ρ Dv/Dt: the convective part (v·∇)v would be missing, and
    /// where the water speeds up along the wall the sliding nodes fall behind it (measured on
    /// the dam break's draining column with a slip side wall: 47–90% of the water's speed
    /// beside them at t = 0.1–0.2 s, 99–100% with the remap; `validation/README.md`, "A slip
    /// wall's nodes and the water passing them"). The remap comes after the step's momentum
    /// report, so a step report books what it changes with the next remesh.
    ///
    /// `sliding[i]` is wall node i's tangent if it slid in this step's mesh
    /// ([`crate::fic::assembly::DofMap::sliding`]); `wall_velocity` is indexed by wall.
    pub fn carry_sliding_velocities(
        &mut self,
        sliding: &[Option<Vec2>],
        wall_velocity: &[Vec2],
        dt: f64,
    ) {
        let n_wall = sliding.len();
        if sliding.iter().all(Option::is_none) {
            return;
        }
        // A sliding node lies inside a straight stretch and has two neighbours (where walls
        // meet, a node with more does not slide, and the walk below neither starts from it
        // nor enters it).
        let neighbours = self.wall_neighbours();
        let wall_of = |kind: NodeKind| match kind {
            NodeKind::Wall(w) => w as usize,
            NodeKind::Fluid => unreachable!("wall nodes come first"),
        };
        // The velocities just solved (the loop below overwrites them).
        let solved = self.v[..n_wall].to_vec();
        for i in 0..n_wall {
            let Some(t) = sliding[i] else { continue };
            let wall = wall_velocity[wall_of(self.kind[i])];
            // The velocity along t relative to node i's wall, at sliding node j.
            let along = |j: usize| t.dot(&(solved[j] - wall));
            let s = along(i);
            // Upstream: against the slide.
            let up = -t * s.signum();
            let (mut cur, mut left) = (i, s.abs() * dt);
            let value = loop {
                let next = neighbours[cur].iter().copied().find(|&j| {
                    sliding[j as usize].is_some()
                        && (self.x[j as usize] - self.x[cur]).dot(&up) > 0.0
                });
                let Some(j) = next.map(|j| j as usize) else {
                    break along(cur);
                };
                let d = (self.x[j] - self.x[cur]).norm();
                if left <= d {
                    break along(cur) + (along(j) - along(cur)) * (left / d);
                }
                left -= d;
                cur = j;
            };
            self.v[i] = wall + t * value;
        }
    }

    /// Keeps the nodes whose `keep` entry is true, in order, then appends each node of `freed`
    /// (wall nodes that `keep` drops) as a fluid node where it stands, with its velocity,
    /// pressure and coupling fields. The one place where nodes are deleted; [`renumbering`]
    /// gives the new index of every old one. A wall node goes only when its wall has opened past
    /// it ([`crate::config::Opening`]): its wall edges go with it, and the others are renumbered.
    /// Returns, when wall nodes went, the new index of each old node as a wall node
    /// (`renumbering(keep, &[])`: a freed node is no longer one), for other lists of wall-node
    /// pairs ([`renumber_pairs`]).
    pub fn retain(&mut self, keep: &[bool], freed: &[usize]) -> Option<Vec<Option<u32>>> {
        debug_assert!(freed.iter().all(|&i| !keep[i] && !self.is_fluid(i)));
        let n_wall = self.slip.len();
        let walls = keep[..n_wall]
            .iter()
            .any(|k| !k)
            .then(|| renumbering(keep, &[]));
        if let Some(new) = &walls {
            self.wall_edges = renumber_pairs(&self.wall_edges, new);
            filter(&mut self.slip, &keep[..n_wall]);
        }
        // The freed nodes' copies go at the end, and are kept.
        let extended: Vec<bool>;
        let keep = if freed.is_empty() {
            keep
        } else {
            for &i in freed {
                self.push(self.x[i], self.v[i], self.p[i], NodeKind::Fluid);
                let copy = self.len() - 1;
                self.n_f[copy] = self.n_f[i];
                self.n_f_old[copy] = self.n_f_old[i];
                self.n_f_rate[copy] = self.n_f_rate[i];
                self.f_pf[copy] = self.f_pf[i];
            }
            extended = keep
                .iter()
                .copied()
                .chain(freed.iter().map(|_| true))
                .collect();
            &extended
        };
        fn filter<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            v.retain(|_| *k.next().unwrap());
        }
        filter(&mut self.x, keep);
        filter(&mut self.v, keep);
        filter(&mut self.p, keep);
        filter(&mut self.kind, keep);
        filter(&mut self.n_f, keep);
        filter(&mut self.n_f_old, keep);
        filter(&mut self.n_f_rate, keep);
        filter(&mut self.f_pf, keep);
        filter(&mut self.carried_volume, keep);
        walls
    }

    /// Number of fluid nodes.
    pub fn fluid_count(&self) -> usize {
        self.kind.iter().filter(|k| **k == NodeKind::Fluid).count()
    }
}

/// The index after [`Nodes::retain`]`(keep, freed)` of every node before it: `None` for a node
/// removed, the kept ones renumbered in order, then the freed ones at the end in their order.
pub fn renumbering(keep: &[bool], freed: &[usize]) -> Vec<Option<u32>> {
    let mut out = Vec::with_capacity(keep.len());
    let mut next = 0u32;
    for &k in keep {
        out.push(k.then_some(next));
        next += u32::from(k);
    }
    for &i in freed {
        out[i] = Some(next);
        next += 1;
    }
    out
}

/// Sorted pairs of node indices in the numbering `new` (of [`renumbering`]), without those with
/// a removed node; still sorted, since the numbering is increasing over kept nodes.
pub fn renumber_pairs(pairs: &[(u32, u32)], new: &[Option<u32>]) -> Vec<(u32, u32)> {
    pairs
        .iter()
        .filter_map(|&(a, b)| Some((new[a as usize]?, new[b as usize]?)))
        .collect()
}

/// A straight piece of a wall, for distance and crossing tests.
#[derive(Debug, Clone, Copy)]
pub struct WallSegment {
    /// Start point.
    pub a: Vec2,
    /// End point.
    pub b: Vec2,
    /// Index of the wall in the scene.
    pub wall: u16,
}

impl WallSegment {
    /// Distance from `x` to the segment.
    pub fn distance(&self, x: Vec2) -> f64 {
        let d = self.b - self.a;
        let s = ((x - self.a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
        (x - (self.a + d * s)).norm()
    }

    /// Unit vector from the closest point of the segment towards `x` (zero if `x` is on it).
    pub fn normal_towards(&self, x: Vec2) -> Vec2 {
        let d = self.b - self.a;
        let s = ((x - self.a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
        let r = x - (self.a + d * s);
        let n = r.norm();
        if n > 0.0 {
            r / n
        } else {
            Vec2::zeros()
        }
    }

    /// Does the path from `p` to `q` cross the segment (proper crossing)?
    pub fn crossed_by(&self, p: Vec2, q: Vec2) -> bool {
        let cross = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp(&(b - o));
        let d1 = cross(self.a, self.b, p);
        let d2 = cross(self.a, self.b, q);
        let d3 = cross(p, q, self.a);
        let d4 = cross(p, q, self.b);
        d1 * d2 < 0.0 && d3 * d4 < 0.0
    }
}

/// The wall segments of a scene.
pub fn wall_segments(walls: &[WallConfig]) -> Vec<WallSegment> {
    let mut out = Vec::new();
    for (w, wall) in walls.iter().enumerate() {
        for seg in wall.polyline.windows(2) {
            out.push(WallSegment {
                a: Vec2::new(seg[0][0], seg[0][1]),
                b: Vec2::new(seg[1][0], seg[1][1]),
                wall: w as u16,
            });
        }
    }
    out
}

/// Seeds the initial cloud: wall nodes along every wall polyline at spacing ≈ h and in step
/// with the fluid regions ([`wall_node_positions`]), then fluid
/// nodes on a lattice of spacing h in every region (skipping lattice points on a wall or already
/// taken by an earlier region), with the initial pressure of the scene.
pub fn seed(cfg: &FluidConfig, walls: &[WallConfig], gravity: Vec2) -> Result<Nodes, FluidError> {
    let h = cfg.spacing;
    let mut nodes = Nodes::default();
    let mut grid = PointHash::new(h);
    let region_vertices: Vec<Vec2> = cfg.regions.iter().flat_map(region_vertices).collect();
    for (w, wall) in walls.iter().enumerate() {
        let v = Vec2::new(wall.velocity[0], wall.velocity[1]);
        let mut previous: Option<usize> = None;
        for seg in wall.polyline.windows(2) {
            let a = Vec2::new(seg[0][0], seg[0][1]);
            let b = Vec2::new(seg[1][0], seg[1][1]);
            for x in wall_node_positions(a, b, &region_vertices, h) {
                let existing = grid.nearest_within(&nodes.x, x, 0.25 * h);
                let slides = wall.condition == WallCondition::Slip;
                let tangent = (b - a).normalize();
                let index = match existing {
                    Some(i) => {
                        // A node of two segments (a polyline's vertex, or where two walls
                        // meet) slides only where both slide along the same line.
                        let straight = |t: Vec2| t.perp(&tangent).abs() < 1e-9;
                        if !slides || !nodes.slip[i].is_some_and(straight) {
                            nodes.slip[i] = None;
                        }
                        i
                    }
                    None => {
                        grid.insert(x, nodes.len());
                        nodes.push(x, v, 0.0, NodeKind::Wall(w as u16));
                        nodes.slip.push(slides.then_some(tangent));
                        nodes.len() - 1
                    }
                };
                if let Some(p) = previous {
                    if p != index {
                        nodes
                            .wall_edges
                            .push((p.min(index) as u32, p.max(index) as u32));
                    }
                }
                previous = Some(index);
            }
        }
    }
    nodes.wall_edges.sort_unstable();
    nodes.wall_edges.dedup();
    // A sliding node's velocity is that of the water at the wall, which starts at rest: of its
    // wall's velocity it keeps only the part normal to the wall. (A slip wall moving along
    // itself exerts no shear, so it does not set the water beside it moving.)
    for i in 0..nodes.slip.len() {
        if let Some(t) = nodes.slip[i] {
            let v = nodes.v[i];
            nodes.v[i] = v - t * t.dot(&v);
        }
    }
    let segments = wall_segments(walls);
    let (lo, hi) = bounding_box(nodes.x.iter());
    let g = gravity.norm();
    let up = if g > 0.0 {
        -gravity / g
    } else {
        Vec2::new(0.0, 1.0)
    };
    for (r, region) in cfg.regions.iter().enumerate() {
        let (lattice, top) = region_lattice(region, h, up);
        let before = nodes.len();
        for x in lattice {
            if segments.iter().any(|s| s.distance(x) < 0.5 * h) {
                continue;
            }
            if grid.any_within(&nodes.x, x, 0.5 * h) {
                continue;
            }
            let p = match cfg.initial_pressure {
                InitialPressure::Hydrostatic => -cfg.density * g * (top - x.dot(&up)),
                InitialPressure::Zero => 0.0,
            };
            grid.insert(x, nodes.len());
            nodes.push(x, Vec2::zeros(), p, NodeKind::Fluid);
        }
        if nodes.len() == before {
            return Err(FluidError::InvalidField {
                field: format!("fluid.regions[{r}]"),
                reason:
                    "the region holds no fluid node (it is covered by walls or by earlier regions)"
                        .into(),
            });
        }
        if !walls.is_empty() {
            let outside = nodes.x[before..]
                .iter()
                .any(|x| x.x < lo.x - h || x.y < lo.y - h || x.x > hi.x + h || x.y > hi.y + h);
            if outside {
                return Err(FluidError::InvalidField {
                    field: format!("fluid.regions[{r}]"),
                    reason: format!(
                        "fluid lies outside every wall (walls span [{:.4}, {:.4}] x [{:.4}, {:.4}] m)",
                        lo.x, hi.x, lo.y, hi.y
                    ),
                });
            }
        }
    }
    Ok(nodes)
}

/// The nodes of the wall segment a → b, from a to b: at spacing ≈ h, and in step with the fluid
/// regions, i.e. with a node wherever a region's vertex lies on the segment (within h/2 of it
/// and more than h/2 from its ends), so that the free surface of water at rest meets a wall at
/// a wall node and a region's lattice rows (or columns) meet the wall at its nodes. Each piece
/// between such nodes is divided evenly. Where the even division of the whole segment already
/// has a node there (a wall whose length is a multiple of h), it is used unchanged.
///
/// Why: a free surface that meets a wall between two wall nodes cannot be level in the mesh
/// (the alpha shape's boundary runs through a wall node, above it or below it), and the tilted
/// surface beside the wall drives a current toward it that never stops: the surface node beside
/// the wall slides into it (0.10–0.15 m/s, traced on a tank at rest at h = 0.05 m with walls
/// 1.23 m high), is removed at `remesh.wall_distance`, and the next one follows. Measured on
/// the hydrostatic tank with walls 1.51 m high instead of 1.5 m (h = 0.025 m): speeds up to
/// 0.48 m/s, where issue 2 allows 3.1e-3 m/s for a tank at rest (validation/README.md, "Walls
/// out of step").
pub fn wall_node_positions(a: Vec2, b: Vec2, region_vertices: &[Vec2], h: f64) -> Vec<Vec2> {
    let e = b - a;
    let len = e.norm();
    let pieces = |l: f64| (l / h).round().max(1.0);
    let n = pieces(len);
    let segment = WallSegment { a, b, wall: 0 };
    let mut breaks: Vec<f64> = region_vertices
        .iter()
        .filter(|&&p| segment.distance(p) < 0.5 * h)
        .map(|&p| (p - a).dot(&e) / (len * len))
        .filter(|&s| s * len > 0.5 * h && (1.0 - s) * len > 0.5 * h)
        .collect();
    // All on the even division: keep it (a break that is, among others that are not, stays a
    // break, or the pieces around the others would move its node).
    if breaks
        .iter()
        .all(|&s| ((s * n).round() - s * n).abs() * len / n <= 1e-6 * h)
    {
        breaks.clear();
    }
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|later, kept| (*later - *kept) * len < 0.5 * h);
    let ends: Vec<f64> = std::iter::once(0.0)
        .chain(breaks)
        .chain(std::iter::once(1.0))
        .collect();
    let mut out = vec![a];
    for piece in ends.windows(2) {
        let (s0, s1) = (piece[0], piece[1]);
        let m = pieces((s1 - s0) * len) as usize;
        for k in 1..=m {
            out.push(a + e * (s0 + (s1 - s0) * (k as f64 / m as f64)));
        }
    }
    out
}

/// The vertices of a fluid region's outline.
fn region_vertices(region: &Region) -> Vec<Vec2> {
    match region {
        Region::Rectangle { min, max } => vec![
            Vec2::new(min[0], min[1]),
            Vec2::new(max[0], min[1]),
            Vec2::new(max[0], max[1]),
            Vec2::new(min[0], max[1]),
        ],
        Region::Polygon { vertices } => vertices.iter().map(|v| Vec2::new(v[0], v[1])).collect(),
    }
}

/// The smallest axis-aligned box holding `pts` (lower, upper corner).
pub(crate) fn bounding_box<'a>(pts: impl Iterator<Item = &'a Vec2>) -> (Vec2, Vec2) {
    let mut lo = Vec2::repeat(f64::INFINITY);
    let mut hi = Vec2::repeat(f64::NEG_INFINITY);
    for p in pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}

/// Lattice points of a region at spacing ≈ h, and the region's highest point along `up`.
fn region_lattice(region: &Region, h: f64, up: Vec2) -> (Vec<Vec2>, f64) {
    let verts = region_vertices(region);
    let top = verts
        .iter()
        .map(|v| v.dot(&up))
        .fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = bounding_box(verts.iter());
    let nx = ((hi.x - lo.x) / h).round().max(1.0) as usize;
    let ny = ((hi.y - lo.y) / h).round().max(1.0) as usize;
    let (hx, hy) = ((hi.x - lo.x) / nx as f64, (hi.y - lo.y) / ny as f64);
    let mut pts = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            let x = Vec2::new(lo.x + i as f64 * hx, lo.y + j as f64 * hy);
            if matches!(region, Region::Rectangle { .. }) || inside_or_on(&verts, x, 1e-9 * h) {
                pts.push(x);
            }
        }
    }
    (pts, top)
}

/// Point in polygon (even-odd), counting points within `tol` of an edge as inside.
fn inside_or_on(poly: &[Vec2], x: Vec2, tol: f64) -> bool {
    let n = poly.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let seg = WallSegment { a, b, wall: 0 };
        if seg.distance(x) <= tol {
            return true;
        }
        if (a.y > x.y) != (b.y > x.y) {
            let xc = a.x + (x.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if x.x < xc {
                inside = !inside;
            }
        }
    }
    inside
}

/// A uniform hash grid of point indices for "is there a point within r" queries during seeding
/// and node management; O(1) per query for r ≤ cell size.
pub struct PointHash {
    cell: f64,
    map: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl PointHash {
    /// An empty grid with square cells of side `cell`.
    pub fn new(cell: f64) -> Self {
        Self {
            cell,
            map: std::collections::HashMap::new(),
        }
    }

    fn key(&self, x: Vec2) -> (i64, i64) {
        (
            (x.x / self.cell).floor() as i64,
            (x.y / self.cell).floor() as i64,
        )
    }

    /// Records point `index` at position `x`.
    pub fn insert(&mut self, x: Vec2, index: usize) {
        let k = self.key(x);
        self.map.entry(k).or_default().push(index);
    }

    /// Forgets point `index` recorded at position `x`.
    pub fn remove(&mut self, x: Vec2, index: usize) {
        let k = self.key(x);
        if let Some(list) = self.map.get_mut(&k) {
            list.retain(|&i| i != index);
        }
    }

    /// Calls `f` with every recorded index in the 3 × 3 cells around `x`.
    pub fn for_each_near(&self, x: Vec2, mut f: impl FnMut(usize)) {
        let (kx, ky) = self.key(x);
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(list) = self.map.get(&(kx + dx, ky + dy)) {
                    list.iter().for_each(|&i| f(i));
                }
            }
        }
    }

    /// Is any recorded point within `r` (≤ cell size) of `x`? `pos` maps indices to positions.
    pub fn any_within(&self, pos: &[Vec2], x: Vec2, r: f64) -> bool {
        let mut found = false;
        self.for_each_near(x, |i| found |= (pos[i] - x).norm() < r);
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertical slip wall of five nodes one unit apart, the ends not sliding, the water
    /// falling faster higher up (v = −(1 + y)): each sliding node takes the velocity found
    /// s Δt upstream, linearly between nodes, and stops at the end of the sliding stretch.
    #[test]
    fn a_sliding_node_takes_the_velocity_of_the_water_upstream() {
        let mut n = Nodes::default();
        for k in 0..5 {
            let y = k as f64;
            n.push(
                Vec2::new(0.0, y),
                Vec2::new(0.0, -(1.0 + y)),
                0.0,
                NodeKind::Wall(0),
            );
        }
        n.wall_edges = vec![(0, 1), (1, 2), (2, 3), (3, 4)];
        let up = Vec2::new(0.0, 1.0);
        // Node 2's tangent points the other way: its s is along its own tangent.
        let sliding = [None, Some(up), Some(-up), Some(up), None];
        n.carry_sliding_velocities(&sliding, &[Vec2::zeros()], 0.25);
        let vy: Vec<f64> = n.v.iter().map(|v| v.y).collect();
        // Node 1 (v = −2) reads 0.5 up, node 2 (v = −3; s = +3 along its tangent) 0.75 up:
        // the profile there. Node 3 (v = −4) would read 1.0 up, at node 4, which does not
        // slide: it keeps its own.
        let expected = [-1.0, -2.5, -3.75, -4.0, -5.0];
        for (k, (&got, want)) in vy.iter().zip(expected).enumerate() {
            assert!((got - want).abs() < 1e-12, "node {k}: {got} against {want}");
        }
        assert!(n.v.iter().all(|v| v.x == 0.0));
        // A step that carries the water past the next node walks on along the wall.
        let mut n2 = n.clone();
        for (k, v) in n2.v.iter_mut().enumerate() {
            *v = Vec2::new(0.0, -(1.0 + k as f64));
        }
        n2.carry_sliding_velocities(&sliding, &[Vec2::zeros()], 0.5);
        // Node 1: 1.0 up, at node 2 (−3); node 2: 1.5 up, past node 3 to the stretch's end (−4).
        assert!((n2.v[1].y + 3.0).abs() < 1e-12 && (n2.v[2].y + 4.0).abs() < 1e-12);
        // A wall moving at v_w = −1 along itself: s is relative to it, and so is the distance
        // upstream. Node 1 (s = −1) reads 0.25 up (v = −2.25), node 2 (s = −2) 0.5 up (−3.5).
        let mut n3 = n2.clone();
        for (k, v) in n3.v.iter_mut().enumerate() {
            *v = Vec2::new(0.0, -(1.0 + k as f64));
        }
        n3.carry_sliding_velocities(&sliding, &[Vec2::new(0.0, -1.0)], 0.25);
        assert!((n3.v[1].y + 2.25).abs() < 1e-12, "{}", n3.v[1].y);
        assert!((n3.v[2].y + 3.5).abs() < 1e-12, "{}", n3.v[2].y);
        assert!((n3.v[3].y + 4.0).abs() < 1e-12, "{}", n3.v[3].y);
    }

    #[test]
    fn slip_wall_nodes_slide_along_straight_stretches_only() {
        use crate::config::{WallCondition, WallConfig};
        let cfg: FluidConfig = toml::from_str(
            "density = 1000.0\nviscosity = 1e-3\nbulk_modulus = 2.2e9\nspacing = 0.5\n\
             regions = [{ rectangle = { min = [0.5, 0.5], max = [1.5, 1.0] } }]",
        )
        .unwrap();
        let wall = |polyline: Vec<[f64; 2]>, condition| WallConfig {
            polyline,
            velocity: [0.0, 0.0],
            condition,
            opening: None,
        };
        let tangent = |walls: &[WallConfig], x: [f64; 2]| {
            let n = seed(&cfg, walls, Vec2::new(0.0, -9.81)).unwrap();
            let i = (0..n.len())
                .find(|&i| (n.x[i] - Vec2::new(x[0], x[1])).norm() < 1e-12)
                .unwrap();
            n.slip_tangent(i)
        };
        let slip = WallCondition::Slip;
        // One polyline: a corner keeps the wall's velocity, a vertex between collinear segments
        // and the end of the polyline slide.
        let tank = [wall(
            vec![[0.0, 2.0], [0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
            slip,
        )];
        assert_eq!(tangent(&tank, [0.0, 0.0]), None);
        assert_eq!(tangent(&tank, [0.0, 1.0]), Some(Vec2::new(0.0, -1.0)));
        assert_eq!(tangent(&tank, [1.0, 0.0]), Some(Vec2::new(1.0, 0.0)));
        assert_eq!(tangent(&tank, [2.0, 0.0]), Some(Vec2::new(1.0, 0.0)));
        // Two walls meeting on a line: the node they share slides only if both slide.
        // (A third wall, apart, gives the walls' box the height of the water.)
        let two = |c| {
            [
                wall(vec![[0.0, 0.0], [1.0, 0.0]], slip),
                wall(vec![[1.0, 0.0], [2.0, 0.0]], c),
                wall(vec![[3.0, 0.0], [3.0, 2.0]], WallCondition::NoSlip),
            ]
        };
        assert_eq!(tangent(&two(slip), [1.0, 0.0]), Some(Vec2::new(1.0, 0.0)));
        assert_eq!(tangent(&two(WallCondition::NoSlip), [1.0, 0.0]), None);
        assert_eq!(
            tangent(&two(WallCondition::NoSlip), [0.5, 0.0]),
            Some(Vec2::new(1.0, 0.0))
        );
        assert_eq!(tangent(&two(WallCondition::NoSlip), [1.5, 0.0]), None);
    }

    #[test]
    fn a_freed_wall_node_becomes_a_fluid_node_and_the_wall_edges_follow() {
        // Wall nodes 0-1-2-3 in a chain (node 3 slides), fluid nodes 4 and 5; node 1 is freed,
        // node 4 removed.
        let mut n = Nodes::default();
        for i in 0..4 {
            n.push(
                Vec2::new(i as f64, 0.0),
                Vec2::zeros(),
                0.0,
                NodeKind::Wall(0),
            );
            n.slip.push((i == 3).then_some(Vec2::new(1.0, 0.0)));
        }
        n.push(
            Vec2::new(0.5, 1.0),
            Vec2::new(1.0, 0.0),
            -5.0,
            NodeKind::Fluid,
        );
        n.push(
            Vec2::new(1.5, 1.0),
            Vec2::new(2.0, 0.0),
            -6.0,
            NodeKind::Fluid,
        );
        n.wall_edges = vec![(0, 1), (1, 2), (2, 3)];
        n.p[1] = -7.0;
        n.n_f[1] = 0.8;
        let keep = [true, false, true, true, false, true];
        assert_eq!(
            renumbering(&keep, &[1]),
            [Some(0), Some(4), Some(1), Some(2), None, Some(3)]
        );
        n.retain(&keep, &[1]);
        assert_eq!(n.len(), 5);
        assert_eq!(n.wall_edges, [(1, 2)]);
        assert_eq!(n.slip, [None, None, Some(Vec2::new(1.0, 0.0))]);
        assert_eq!(n.kind[4], NodeKind::Fluid);
        assert_eq!((n.x[4], n.p[4], n.n_f[4]), (Vec2::new(1.0, 0.0), -7.0, 0.8));
        assert_eq!(
            (n.x[3], n.v[3], n.p[3]),
            (Vec2::new(1.5, 1.0), Vec2::new(2.0, 0.0), -6.0)
        );
    }

    #[test]
    fn wall_nodes_fall_where_a_region_corner_lies_on_the_wall() {
        // A wall from 1.51 m down to the floor beside water 1 m deep, h = 0.05: the even
        // division (30 pieces of 0.050333 m) would put no node at the surface.
        let h = 0.05;
        let (a, b) = (Vec2::new(0.0, 1.51), Vec2::new(0.0, 0.0));
        let corners = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
        ];
        let mut with_surface = corners.to_vec();
        with_surface.push(Vec2::new(0.0, 1.0));
        let x = wall_node_positions(a, b, &with_surface, h);
        assert_eq!((x[0], *x.last().unwrap()), (a, b));
        // 0.51 m above the surface in 10 pieces, 1 m below it in 20: the rows of the lattice.
        assert_eq!(x.len(), 31);
        assert!((x[10].y - 1.0).abs() < 1e-12);
        for (k, p) in x[10..].iter().enumerate() {
            assert!((p.y - (1.0 - k as f64 * h)).abs() < 1e-12, "node {k}: {p}");
        }
        for w in x[..11].windows(2) {
            assert!((w[0].y - w[1].y - 0.051).abs() < 1e-12);
        }
        // Without a corner on the wall the division is even.
        let even = wall_node_positions(a, b, &corners, h);
        assert_eq!(even.len(), 31);
        assert!((even[10].y - 1.51 * 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_corner_on_the_even_division_keeps_its_node_beside_one_that_is_not() {
        // Wall 1.51 m → 0 at h = 0.05 (even nodes 0.050333 apart): a corner at 0.755 m falls
        // on an even node, one at 1.0 m does not; both get a node.
        let h = 0.05;
        let (a, b) = (Vec2::new(0.0, 1.51), Vec2::new(0.0, 0.0));
        let x = wall_node_positions(a, b, &[Vec2::new(0.0, 0.755), Vec2::new(0.0, 1.0)], h);
        for y in [0.755, 1.0] {
            let nearest = x
                .iter()
                .map(|p| (p.y - y).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 1e-12, "no node at {y}: nearest {nearest}");
        }
    }

    #[test]
    fn walls_already_in_step_keep_their_even_division_bit_for_bit() {
        // A wall 1.5 m high at h = 0.025 has a node at 1 m: nothing is split, so the scenes of
        // before keep their seeds (and their series) exactly.
        let h = 0.025;
        let (a, b) = (Vec2::new(0.0, 1.5), Vec2::new(0.0, 0.0));
        let x = wall_node_positions(a, b, &[Vec2::new(0.0, 1.0)], h);
        let even: Vec<Vec2> = (0..=60).map(|k| a + (b - a) * (k as f64 / 60.0)).collect();
        assert_eq!(x, even);
    }

    #[test]
    fn corners_near_a_wall_end_or_off_the_wall_do_not_split_it() {
        let h = 0.1;
        let (a, b) = (Vec2::new(0.0, 0.0), Vec2::new(1.05, 0.0));
        // 0.03 from the end, and 0.2 beside the wall: both ignored.
        let x = wall_node_positions(a, b, &[Vec2::new(1.02, 0.0), Vec2::new(0.55, 0.2)], h);
        assert_eq!(x.len(), 12);
        for w in x.windows(2) {
            assert!((w[1].x - w[0].x - 1.05 / 11.0).abs() < 1e-12);
        }
    }
}
