//! The fluid side of the fluid–particle coupling (Sections 2–4 and 9 of the paper):
//!
//! - [`Locator`]: which fluid element holds a point, with its shape-function values;
//! - [`fields_at`]: fluid velocity, pressure gradient and n_f at a particle centre (what the
//!   particles need for drag and buoyancy), the gradient recovered at the nodes
//!   ([`pressure_gradients`]) so that it is continuous;
//! - [`node_volumes`]: the representative volume V_j of each node (Fig. 2): a third of the area
//!   of every element around it;
//! - [`particles_to_nodes`]: n_f per node (Eq. 2) and f^pf = −f^fp per node (Eq. 18);
//! - [`Coupling`]: what the Newton loop calls in Steps 5–7 of every iteration.
//!
//! A particle's volume and drag go to the three nodes of the element that holds its centre, in
//! proportion to the shape functions there. For a particle sitting on a node this is Eq. (2) and
//! Eq. (18) exactly (all of it counts for that node's volume); elsewhere it spreads the particle
//! smoothly instead of switching it from one node to the next as it moves. A particle crossing
//! the free surface counts with the part of its volume below the surface, and its drag goes to
//! the element where it reads the fluid (the nearest surface point when its centre is out of
//! the water), so that n_f and f^pf change smoothly as it enters or leaves the water.

use crate::mesh::{signed_area, Mesh};
use crate::nodes::{Nodes, Vec2};
use crate::FluidError;

/// A bucket grid of element bounding boxes for point location on the current configuration.
pub struct Locator {
    origin: Vec2,
    cell: f64,
    dims: (usize, usize),
    start: Vec<u32>,
    elements: Vec<u32>,
}

impl Locator {
    /// The grid for the elements of `mesh` at the node positions `nodes.x`.
    pub fn new(nodes: &Nodes, mesh: &Mesh) -> Locator {
        let x = &nodes.x;
        let (mut lo, mut hi) = (Vec2::repeat(f64::INFINITY), Vec2::repeat(f64::NEG_INFINITY));
        let mut area = 0.0;
        for e in &mesh.elements {
            for &i in e {
                lo = lo.inf(&x[i as usize]);
                hi = hi.sup(&x[i as usize]);
            }
            area += signed_area(x, e).abs();
        }
        if mesh.elements.is_empty() {
            return Locator {
                origin: Vec2::zeros(),
                cell: 1.0,
                dims: (1, 1),
                start: vec![0, 0],
                elements: Vec::new(),
            };
        }
        let cell = (2.0 * area / mesh.elements.len() as f64).sqrt().max(1e-12);
        let dims = (
            ((hi.x - lo.x) / cell) as usize + 1,
            ((hi.y - lo.y) / cell) as usize + 1,
        );
        let index = |p: Vec2| {
            (
                (((p.x - lo.x) / cell) as usize).min(dims.0 - 1),
                (((p.y - lo.y) / cell) as usize).min(dims.1 - 1),
            )
        };
        let boxes: Vec<((usize, usize), (usize, usize))> = mesh
            .elements
            .iter()
            .map(|e| {
                let p = e.map(|i| x[i as usize]);
                let (a, b) = (p[0].inf(&p[1]).inf(&p[2]), p[0].sup(&p[1]).sup(&p[2]));
                (index(a), index(b))
            })
            .collect();
        let mut count = vec![0u32; dims.0 * dims.1 + 1];
        for &((x0, y0), (x1, y1)) in &boxes {
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    count[cy * dims.0 + cx + 1] += 1;
                }
            }
        }
        for c in 0..dims.0 * dims.1 {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut elements = vec![0u32; count[dims.0 * dims.1] as usize];
        for (e, &((x0, y0), (x1, y1))) in boxes.iter().enumerate() {
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    let c = cy * dims.0 + cx;
                    elements[fill[c] as usize] = e as u32;
                    fill[c] += 1;
                }
            }
        }
        Locator {
            origin: lo,
            cell,
            dims,
            start: count,
            elements,
        }
    }

    /// [`Locator::locate`], trying element `hint` first (where the point was last time: a
    /// particle moves little between Newton iterations); updates the hint.
    pub fn locate_near(
        &self,
        nodes: &Nodes,
        mesh: &Mesh,
        p: Vec2,
        hint: &mut u32,
    ) -> Option<(usize, [f64; 3])> {
        if let Some(el) = mesh.elements.get(*hint as usize) {
            if let Some(n) = shape_functions(nodes, el, p) {
                return Some((*hint as usize, n));
            }
        }
        let found = self.locate(nodes, mesh, p);
        *hint = found.map_or(u32::MAX, |(e, _)| e as u32);
        found
    }

    /// The element holding `p` and the shape-function values N_a(p) of its nodes, or `None`
    /// if `p` is outside the fluid.
    pub fn locate(&self, nodes: &Nodes, mesh: &Mesh, p: Vec2) -> Option<(usize, [f64; 3])> {
        let fx = (p.x - self.origin.x) / self.cell;
        let fy = (p.y - self.origin.y) / self.cell;
        if !(fx >= 0.0 && fy >= 0.0) || fx as usize >= self.dims.0 || fy as usize >= self.dims.1 {
            return None;
        }
        let c = fy as usize * self.dims.0 + fx as usize;
        for &e in &self.elements[self.start[c] as usize..self.start[c + 1] as usize] {
            if let Some(n) = shape_functions(nodes, &mesh.elements[e as usize], p) {
                return Some((e as usize, n));
            }
        }
        None
    }
}

/// The shape functions of triangle `el` at `p`, if `p` is inside it.
#[inline]
fn shape_functions(nodes: &Nodes, el: &[u32; 3], p: Vec2) -> Option<[f64; 3]> {
    let [a, b, c] = el.map(|i| nodes.x[i as usize]);
    let area2 = (b - a).perp(&(c - a));
    let l0 = (b - p).perp(&(c - p)) / area2;
    let l1 = (c - p).perp(&(a - p)) / area2;
    let l2 = 1.0 - l0 - l1;
    let tol = -1e-12;
    (l0 >= tol && l1 >= tol && l2 >= tol).then_some([l0, l1, l2])
}

/// The fluid seen by a particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldsAt {
    /// Fluid velocity, m/s.
    pub velocity: Vec2,
    /// Pressure gradient, Pa/m (pressure positive in tension: ∇p points up in water at rest).
    pub grad_p: Vec2,
    /// Fluid volume fraction.
    pub n_f: f64,
}

/// The pressure gradient recovered at the nodes: at each node, the area-weighted mean of the
/// (constant) gradients of the P1 elements around it (0 at a node in no element).
///
/// Why: the gradient of P1 pressure jumps from element to element, so a particle that ends a
/// step on one side of an element edge gets another buoyancy than on the other side, and the
/// fluid–particle iteration can swing between the two for good (measured on
/// `particles_into_water`: single particles alternating between two end positions 0.07 mm
/// apart, across an edge, for 20 iterations). Interpolated from the nodes, ∇p is continuous,
/// and exact wherever the pressure is linear (water at rest).
pub fn pressure_gradients(nodes: &Nodes, mesh: &Mesh, out: &mut Vec<Vec2>) {
    out.clear();
    out.resize(nodes.len(), Vec2::zeros());
    let mut weight = vec![0.0; nodes.len()];
    for el in &mesh.elements {
        let [a, b, c] = el.map(|i| nodes.x[i as usize]);
        let [pa, pb, pc] = el.map(|i| nodes.p[i as usize]);
        let area2 = (b - a).perp(&(c - a));
        // ∇N_a = perp(opposite edge) / 2A.
        let grad = |e1: Vec2, e2: Vec2| Vec2::new(e1.y - e2.y, e2.x - e1.x) / area2;
        let g = grad(b, c) * pa + grad(c, a) * pb + grad(a, b) * pc;
        for &i in el {
            out[i as usize] += g * area2.abs();
            weight[i as usize] += area2.abs();
        }
    }
    for (g, w) in out.iter_mut().zip(&weight) {
        if *w > 0.0 {
            *g /= *w;
        }
    }
}

/// Velocity, pressure gradient (from the recovered nodal gradients `grad_p` of
/// [`pressure_gradients`]) and n_f in element `e` at shape functions `n`.
pub fn fields_at(nodes: &Nodes, mesh: &Mesh, grad_p: &[Vec2], e: usize, n: [f64; 3]) -> FieldsAt {
    let el = mesh.elements[e];
    let mut velocity = Vec2::zeros();
    let mut gradient = Vec2::zeros();
    let mut n_f = 0.0;
    for k in 0..3 {
        let j = el[k] as usize;
        velocity += nodes.v[j] * n[k];
        gradient += grad_p[j] * n[k];
        n_f += nodes.n_f[j] * n[k];
    }
    FieldsAt {
        velocity,
        grad_p: gradient,
        n_f,
    }
}

/// The free surface seen by particles that touch it.
pub struct Surface {
    /// Free-surface edges (a, b, element), a → b with the fluid on the left.
    edges: Vec<(Vec2, Vec2, usize)>,
}

impl Surface {
    /// The free-surface edges of `mesh` at the current positions.
    pub fn new(nodes: &Nodes, mesh: &Mesh) -> Surface {
        Surface {
            edges: mesh
                .free_surface
                .iter()
                .map(|e| {
                    (
                        nodes.x[e.a as usize],
                        nodes.x[e.b as usize],
                        e.element as usize,
                    )
                })
                .collect(),
        }
    }

    /// The free surface as a particle at `p` sees it, and where it reads the fluid. A centre in
    /// an element (`located`) away from the free surface is in the fluid. Within `reach` of the
    /// surface (a radius plus how far the particle may move in the step), the nearest
    /// free-surface edge is taken as flat: the particle gets it as a half-plane, so that it can
    /// measure how much of itself is below the water at every sub-step (buoyancy and drag then
    /// fade in and out as it crosses the surface, where it crosses it). A centre outside the
    /// fluid reads the fluid at the closest point of that edge. `None`: out of reach.
    pub fn seen_from(
        &self,
        nodes: &Nodes,
        mesh: &Mesh,
        p: Vec2,
        reach: f64,
        located: Option<(usize, [f64; 3])>,
    ) -> Option<SurfaceSeen> {
        let in_fluid = |(element, weights): (usize, [f64; 3])| SurfaceSeen {
            element,
            weights,
            normal: Vec2::zeros(),
            offset: f64::INFINITY,
        };
        if let Some((e, _)) = located {
            let near_surface = mesh.elements[e]
                .iter()
                .any(|&i| mesh.on_surface[i as usize]);
            if !near_surface {
                return located.map(in_fluid);
            }
        }
        // The nearest free-surface edge.
        let mut best: Option<(f64, Vec2, Vec2, usize)> = None;
        for &(a, b, e) in &self.edges {
            let ab = b - a;
            let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            let q = a + ab * t;
            let dist = (p - q).norm();
            if best.is_none_or(|(d, ..)| dist < d) {
                best = Some((dist, q, ab, e));
            }
        }
        let Some((dist, q, ab, e)) = best else {
            return located.map(in_fluid);
        };
        if dist >= reach {
            return located.map(in_fluid);
        }
        // Out of the fluid, through the nearest point q (across the edge, fluid on its left,
        // when the centre is on it).
        let normal = if dist > 0.0 {
            if located.is_some() {
                (q - p) / dist
            } else {
                (p - q) / dist
            }
        } else {
            Vec2::new(ab.y, -ab.x) / ab.norm()
        };
        let (element, weights) = match located {
            Some(l) => l,
            None => {
                // Shape functions at the edge point q (on the element's boundary).
                let el = mesh.elements[e];
                let [a, b, c] = el.map(|i| nodes.x[i as usize]);
                let area2 = (b - a).perp(&(c - a));
                let l0 = (b - q).perp(&(c - q)) / area2;
                let l1 = (c - q).perp(&(a - q)) / area2;
                (e, [l0, l1, 1.0 - l0 - l1])
            }
        };
        Some(SurfaceSeen {
            element,
            weights,
            normal,
            offset: normal.dot(&q),
        })
    }
}

/// What [`Surface::seen_from`] returns: where to read the fluid, and the free surface as the
/// half-plane {x : normal·x ≤ offset} of fluid (a point x lies `offset − normal·x` below the
/// surface). In the fluid away from the surface: normal 0, offset +∞.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceSeen {
    /// Element to read the fluid in.
    pub element: usize,
    /// Shape functions of the reading point in it.
    pub weights: [f64; 3],
    /// Outward unit normal of the surface (0 away from it).
    pub normal: Vec2,
    /// normal · (a point of the surface), m (+∞ away from it).
    pub offset: f64,
}

/// Share of a disc of radius `r` below a flat surface when its centre lies `depth` below it
/// (negative: above): the area of the segment below the chord over π r². The particle process
/// scales its fluid forces by the same share (`particles::Space::submerged_fraction`, the same
/// formula: the two crates do not depend on each other).
pub fn disc_submerged_fraction(depth: f64, r: f64) -> f64 {
    if depth >= r {
        return 1.0;
    }
    if depth <= -r {
        return 0.0;
    }
    let d = depth.abs();
    let segment =
        (r * r * (d / r).acos() - d * (r * r - d * d).sqrt()) / (std::f64::consts::PI * r * r);
    if depth >= 0.0 {
        1.0 - segment
    } else {
        segment
    }
}

/// V_j: a third of the area of every element around node j (0 for a node in no element).
pub fn node_volumes(nodes: &Nodes, mesh: &Mesh, volumes: &mut Vec<f64>) {
    volumes.clear();
    volumes.resize(nodes.len(), 0.0);
    for e in &mesh.elements {
        let third = signed_area(&nodes.x, e).abs() / 3.0;
        for &i in e {
            volumes[i as usize] += third;
        }
    }
}

/// A particle as the fluid needs it: where it is, its volume, the drag on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleSample {
    /// Centre, m.
    pub x: Vec2,
    /// Volume Ω (area per unit thickness), m².
    pub volume: f64,
    /// Drag force F^d on the particle (fluid → particle), N/m, averaged over the step.
    pub drag: Vec2,
    /// Derivative of that mean drag with respect to the fluid velocity held over the step,
    /// N s/m² (the particle side's [`Nodes::drag_points`] entry; 0 for no tangent).
    pub beta: f64,
}

/// Moves particle volume from nodes fuller than `max_solid` of their volume to their mesh
/// neighbours with room, in proportion to the room, over a few sweeps: where particles crowd
/// into a small node (a cloud entering at the free surface, a bed against a wall) their volume
/// is spread over the nodes around instead of being lost to a cap, so that Σ_j (1 − n_f) V_j
/// stays the particles' volume and the mixture expands by exactly that.
fn spill_over(mesh: &Mesh, volumes: &[f64], solid: &mut [f64], max_solid: f64) {
    let n = volumes.len();
    let over = |j: usize, s: &[f64]| s[j] - max_solid * volumes[j];
    if !(0..n).any(|j| over(j, solid) > 0.0) {
        return;
    }
    // Node neighbours through the elements (CSR, duplicates harmless).
    let mut start = vec![0usize; n + 1];
    for e in &mesh.elements {
        for &i in e {
            start[i as usize + 1] += 2;
        }
    }
    for j in 0..n {
        start[j + 1] += start[j];
    }
    let mut fill = start.clone();
    let mut adjacent = vec![0u32; start[n]];
    for e in &mesh.elements {
        for k in 0..3 {
            let i = e[k] as usize;
            for m in 1..3 {
                adjacent[fill[i]] = e[(k + m) % 3];
                fill[i] += 1;
            }
        }
    }
    for _sweep in 0..20 {
        let mut moved = false;
        for j in 0..n {
            let excess = over(j, solid);
            if excess <= 0.0 {
                continue;
            }
            let neighbours = &adjacent[start[j]..start[j + 1]];
            let room: f64 = neighbours
                .iter()
                .map(|&i| (-over(i as usize, solid)).max(0.0))
                .sum();
            if room <= 0.0 {
                continue;
            }
            let share = (excess / room).min(1.0);
            let mut given = 0.0;
            for &i in neighbours {
                let r = (-over(i as usize, solid)).max(0.0);
                let g = r * share;
                solid[i as usize] += g;
                given += g;
            }
            solid[j] -= given;
            moved = true;
        }
        if !moved {
            break;
        }
    }
}

/// What [`particles_to_nodes`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Distribution {
    /// Particles outside the fluid (they exchange nothing).
    pub outside: usize,
    /// Nodes whose n_f was raised to the floor.
    pub limited: usize,
}

/// n_f = 1 − (particle volume at the node) / V_j (Eq. 2) and f^pf = −(drag at the node) / V_j
/// (Eq. 18, with Step 7's sign), each particle shared among the nodes of the element where it
/// reads the fluid ([`Surface::seen_from`]) by the shape functions, with the part of its volume
/// below the free surface. `hints` holds each particle's element of the last call (see
/// [`Locator::locate_near`]). [`Nodes::drag_points`] gets each particle's drag tangent.
///
/// n_f stays at or above `min_fraction`: where particles crowd into the small volume of a
/// free-surface node (a cloud entering the water), Eq. 2 on the mesh's resolution gives
/// values no packing has, down to zero. The excess is first spread to neighbouring nodes
/// (`spill_over`); only where the whole neighbourhood is full is n_f held at the limit, and
/// that is reported (`Distribution::limited`, counted in `summary.json`), not silent.
#[allow(clippy::too_many_arguments)]
pub fn particles_to_nodes(
    nodes: &mut Nodes,
    mesh: &Mesh,
    locator: &Locator,
    surface: &Surface,
    particles: &[ParticleSample],
    volumes: &[f64],
    hints: &mut [u32],
    min_fraction: f64,
) -> Result<Distribution, FluidError> {
    let n = nodes.len();
    let mut solid = vec![0.0; n];
    let mut drag = vec![Vec2::zeros(); n];
    let mut outside = 0;
    let mut limited = 0;
    nodes.drag_points.clear();
    for (p, hint) in particles.iter().zip(hints.iter_mut()) {
        let located = locator.locate_near(nodes, mesh, p.x, hint);
        let radius = (p.volume / std::f64::consts::PI).sqrt();
        match surface.seen_from(nodes, mesh, p.x, radius, located) {
            Some(s) => {
                let wet = if s.offset == f64::INFINITY {
                    p.volume
                } else {
                    p.volume * disc_submerged_fraction(s.offset - s.normal.dot(&p.x), radius)
                };
                for k in 0..3 {
                    let j = mesh.elements[s.element][k] as usize;
                    solid[j] += s.weights[k] * wet;
                    drag[j] += p.drag * s.weights[k];
                }
                if p.beta > 0.0 {
                    nodes.drag_points.push(crate::nodes::DragPoint {
                        element: s.element as u32,
                        weights: s.weights,
                        beta: p.beta,
                    });
                }
            }
            None => outside += 1,
        }
    }
    spill_over(mesh, volumes, &mut solid, 1.0 - min_fraction);
    for j in 0..n {
        if volumes[j] > 0.0 {
            let mut n_f = 1.0 - solid[j] / volumes[j];
            if !n_f.is_finite() {
                return Err(FluidError::Coupling(format!(
                    "non-finite fluid fraction at node {j} ({:.4}, {:.4})",
                    nodes.x[j].x, nodes.x[j].y
                )));
            }
            if n_f < min_fraction * (1.0 - 1e-12) {
                n_f = min_fraction;
                limited += 1;
            }
            nodes.n_f[j] = n_f;
            nodes.f_pf[j] = -drag[j] / volumes[j];
        } else {
            nodes.n_f[j] = 1.0;
            nodes.f_pf[j] = Vec2::zeros();
        }
    }
    Ok(Distribution { outside, limited })
}

/// What the Newton loop tells the coupling about the current iteration.
#[derive(Debug, Clone, Copy)]
pub struct Iteration {
    /// Step number n (0-based).
    pub step: u64,
    /// Iteration k (1-based).
    pub k: usize,
    /// t^n, s.
    pub t: f64,
    /// Δt of the attempt, s.
    pub dt: f64,
}

/// The first iterate of n_f for a coupled step: n_f(tⁿ) continued at the last step's rate of
/// change ([`Nodes::n_f_rate`]), n_f = n_f(tⁿ) exp(rate Δt), at most 1. Starting from n_f(tⁿ)
/// instead tells the first solve that the particles stand still: in a settling suspension its
/// fluid velocity came out at 15% of the converged one, and the second iteration had to undo
/// it (median 6 iterations per step on `cases/suspension.toml`, 5 with this guess).
pub fn predict_fluid_fraction(nodes: &mut Nodes, dt: f64) {
    for i in 0..nodes.len() {
        if nodes.n_f_rate[i] != 0.0 {
            nodes.n_f[i] = (nodes.n_f_old[i] * (nodes.n_f_rate[i] * dt).exp()).min(1.0);
        }
    }
}

/// The particle side of the coupled step, seen from the fluid (Steps 5–7 of Section 9).
pub trait Coupling {
    /// Before the first iteration of a step attempt (`it.k` = 0), on the mesh of this step: n_f
    /// at tⁿ (`nodes.n_f_old`) and the first guess of n_f and f^pf. By default they stay as
    /// they are (as the last step left them, or as a test prescribed them).
    fn predict(
        &mut self,
        _it: Iteration,
        _nodes: &mut Nodes,
        _mesh: &Mesh,
    ) -> Result<(), FluidError> {
        Ok(())
    }
    /// After Steps 1–4 of an iteration: exchange with the particles and set `nodes.n_f` and
    /// `nodes.f_pf`. Returns the relative change of the exchanged fields since the previous
    /// iteration, which Step 8 requires to be below the velocity tolerance too.
    fn iterate(&mut self, it: Iteration, nodes: &mut Nodes, mesh: &Mesh)
        -> Result<f64, FluidError>;
    /// The step converged and is accepted at t^{n+1} = t^n + Δt: the particles commit.
    fn accept(&mut self, it: Iteration) -> Result<(), FluidError>;
    /// The attempt was rejected (to be redone with a smaller Δt): the particles return to t^n,
    /// and the coupling fields of the nodes to their values at t^n.
    fn reject(&mut self, it: Iteration, nodes: &mut Nodes) -> Result<(), FluidError>;
}

/// No particles: the fields stay as they are.
pub struct NoCoupling;

impl Coupling for NoCoupling {
    fn iterate(&mut self, _: Iteration, _: &mut Nodes, _: &Mesh) -> Result<f64, FluidError> {
        Ok(0.0)
    }
    fn accept(&mut self, _: Iteration) -> Result<(), FluidError> {
        Ok(())
    }
    fn reject(&mut self, _: Iteration, _: &mut Nodes) -> Result<(), FluidError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nodes::NodeKind;

    /// A 4 × 4 lattice of fluid nodes triangulated into 18 triangles, 3 m × 3 m.
    fn square() -> (Nodes, Mesh) {
        let mut nodes = Nodes::default();
        for j in 0..4 {
            for i in 0..4 {
                nodes.push(
                    Vec2::new(i as f64, j as f64),
                    Vec2::zeros(),
                    0.0,
                    NodeKind::Fluid,
                );
            }
        }
        let mut elements = Vec::new();
        for j in 0..3u32 {
            for i in 0..3u32 {
                let a = j * 4 + i;
                elements.push([a, a + 1, a + 5]);
                elements.push([a, a + 5, a + 4]);
            }
        }
        let mesh = Mesh::from_elements(&nodes, elements);
        (nodes, mesh)
    }

    /// The recovered gradient is exact for a linear pressure, at every node and between them.
    #[test]
    fn recovered_pressure_gradient_is_exact_for_a_linear_pressure() {
        let (mut nodes, mesh) = square();
        for i in 0..nodes.len() {
            nodes.p[i] = 3.0 + 2.0 * nodes.x[i].x - 9810.0 * nodes.x[i].y;
        }
        let mut g = Vec::new();
        pressure_gradients(&nodes, &mesh, &mut g);
        assert!(g
            .iter()
            .all(|g| (g - Vec2::new(2.0, -9810.0)).norm() < 1e-9));
        let f = fields_at(&nodes, &mesh, &g, 4, [0.2, 0.3, 0.5]);
        assert!((f.grad_p - Vec2::new(2.0, -9810.0)).norm() < 1e-9);
    }

    /// A particle leaving the water through the top of the square counts with the part of it
    /// still below the surface: its volume goes out smoothly, not at once when its centre
    /// leaves the mesh, and its drag stays with the fluid as long as it touches the water.
    #[test]
    fn a_particle_crossing_the_surface_counts_with_its_wet_part() {
        let (mut nodes, mesh) = square();
        let (locator, surface) = (Locator::new(&nodes, &mesh), Surface::new(&nodes, &mesh));
        let mut volumes = Vec::new();
        node_volumes(&nodes, &mesh, &mut volumes);
        let r: f64 = 0.1;
        let mut solid_at = |y: f64| {
            let p = ParticleSample {
                x: Vec2::new(1.5, y),
                volume: std::f64::consts::PI * r * r,
                drag: Vec2::new(0.0, 1.0),
                beta: 1.0,
            };
            let mut hints = vec![u32::MAX];
            particles_to_nodes(
                &mut nodes,
                &mesh,
                &locator,
                &surface,
                &[p],
                &volumes,
                &mut hints,
                0.2,
            )
            .unwrap();
            let solid: f64 = (0..nodes.len())
                .map(|j| (1.0 - nodes.n_f[j]) * volumes[j])
                .sum();
            let force: f64 = (0..nodes.len()).map(|j| nodes.f_pf[j].y * volumes[j]).sum();
            (solid / p.volume, force)
        };
        // The top of the square is y = 3. Half a radius below it, all but the segment beyond a
        // chord at r/2: 1 − (acos ½ − ½ √¾)/π.
        let segment = ((0.5f64).acos() - 0.5 * 0.75f64.sqrt()) / std::f64::consts::PI;
        for (y, share) in [
            (2.8, 1.0),
            (3.0 - 0.5 * r, 1.0 - segment),
            (3.0, 0.5),
            (3.0 + 0.5 * r, segment),
            (3.0 + 1.5 * r, 0.0),
        ] {
            let (solid, force) = solid_at(y);
            let force_expected = if y < 3.0 + r { -1.0 } else { 0.0 };
            assert!(
                (solid - share).abs() < 1e-12,
                "y = {y}: {solid} against {share}"
            );
            assert!((force - force_expected).abs() < 1e-12, "y = {y}: {force}");
        }
    }

    /// Eq. 2 and Eq. 18 as distributed here conserve what they distribute: the solid volume
    /// Σ (1 − n_f) V_j is the particles' volume and Σ f^pf V_j is minus their drag, also when
    /// particles crowd into one node and spill over to its neighbours.
    #[test]
    fn particle_volume_and_drag_are_conserved_by_the_distribution() {
        let (mut nodes, mesh) = square();
        let locator = Locator::new(&nodes, &mesh);
        let surface = Surface::new(&nodes, &mesh);
        let mut volumes = Vec::new();
        node_volumes(&nodes, &mesh, &mut volumes);
        assert!((volumes.iter().sum::<f64>() - 9.0).abs() < 1e-12);
        // 40 particles crowded near (1.1, 1.2), each 0.02 m² with a drag of (0.3, −0.1) N.
        let particles: Vec<ParticleSample> = (0..40)
            .map(|k| ParticleSample {
                x: Vec2::new(1.1 + 0.01 * (k % 5) as f64, 1.2 + 0.01 * (k / 5) as f64),
                volume: 0.02,
                drag: Vec2::new(0.3, -0.1),
                beta: 1.0,
            })
            .collect();
        let mut hints = vec![u32::MAX; particles.len()];
        let d = particles_to_nodes(
            &mut nodes, &mesh, &locator, &surface, &particles, &volumes, &mut hints, 0.2,
        )
        .unwrap();
        assert_eq!(
            d,
            Distribution {
                outside: 0,
                limited: 0
            }
        );
        let solid: f64 = (0..nodes.len())
            .map(|j| (1.0 - nodes.n_f[j]) * volumes[j])
            .sum();
        let force: Vec2 = (0..nodes.len()).map(|j| nodes.f_pf[j] * volumes[j]).sum();
        // 0.8 m² of particles: more than the 0.8 × V of the node they crowd into, so some spilt.
        assert!((solid - 0.8).abs() < 1e-12, "{solid}");
        assert!((force - Vec2::new(-12.0, 4.0)).norm() < 1e-12, "{force}");
        assert!(nodes.n_f.iter().all(|&n| n >= 0.2 - 1e-12));
    }
}
