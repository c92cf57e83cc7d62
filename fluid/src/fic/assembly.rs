//! Assembly of the iteration matrices and residual vectors of Section 9 on a 2D mesh.
//!
//! Following Remark 5, H_v, H_p and the momentum residual r̄_m are evaluated on the geometry at
//! tⁿ ([`StepGeometry`]), while the force vectors f_v and f_p are evaluated on the current
//! configuration ⁿ⁺¹x^k. Residuals are computed element by element (matrix-free); only the two
//! iteration matrices are assembled.

use super::element::Simplex;
use crate::linear::LowerTriplets;
use crate::mesh::{Mesh, SurfaceEdge};
use crate::nodes::{DragPoint, Nodes, Vec2};

/// A 3-node triangle.
pub type Triangle = Simplex<2, 3>;

/// Material constants that enter the element matrices.
#[derive(Debug, Clone, Copy)]
pub struct Material {
    /// Density ρ, kg/m³.
    pub density: f64,
    /// Viscosity μ, Pa·s.
    pub viscosity: f64,
    /// Bulk modulus κ, Pa.
    pub bulk_modulus: f64,
}

/// Numbering of the unknowns of one mesh epoch.
#[derive(Debug, Clone, Default)]
pub struct DofMap {
    /// First velocity unknown of each node (2 per fluid node in the mesh, 1 per sliding wall
    /// node in the mesh), or `NONE`. Read a node's components with [`DofMap::component`].
    pub velocity: Vec<u32>,
    /// Per node with one velocity unknown: the wall's tangent t along which it slides
    /// (v = v_wall + s t); `None` for the others.
    pub slide: Vec<Option<Vec2>>,
    /// Pressure unknown of each node in the mesh (fluid and wall), or `NONE`.
    pub pressure: Vec<u32>,
    /// Number of velocity unknowns.
    pub n_velocity: usize,
    /// Number of pressure unknowns.
    pub n_pressure: usize,
}

/// Marks a node without that unknown.
pub const NONE: u32 = u32::MAX;

impl DofMap {
    /// Numbers the unknowns: velocities of fluid nodes in the mesh (two each) and of sliding
    /// wall nodes in the mesh (one each, along the wall; the other wall velocities are
    /// prescribed), pressures of all nodes in the mesh.
    ///
    /// A sliding wall node on the free surface (where the surface meets the wall) keeps the
    /// wall's velocity. A sliding node does not move with its velocity, so the flux of its
    /// tangential velocity through a free-surface edge would change the volume in the mass
    /// balance but not in the mesh: measured on the dam break with a sliding floor, where the
    /// front's contact node ran ahead of the water that way, the solves lost 0.21–0.25% of the
    /// volume to T = 3. Elsewhere a sliding node's edges on the boundary are wall edges, through
    /// which its velocity carries nothing.
    pub fn new(nodes: &Nodes, mesh: &Mesh) -> Self {
        let mut d = DofMap {
            velocity: vec![NONE; nodes.len()],
            slide: vec![None; nodes.len()],
            pressure: vec![NONE; nodes.len()],
            ..Default::default()
        };
        for i in 0..nodes.len() {
            if mesh.in_mesh[i] {
                d.pressure[i] = d.n_pressure as u32;
                d.n_pressure += 1;
                if nodes.is_fluid(i) {
                    d.velocity[i] = d.n_velocity as u32;
                    d.n_velocity += 2;
                } else if let Some(t) = Self::sliding(nodes, mesh, i) {
                    d.velocity[i] = d.n_velocity as u32;
                    d.slide[i] = Some(t);
                    d.n_velocity += 1;
                }
            }
        }
        d
    }

    /// The tangent along which wall node `i` slides in `mesh`: a slip wall node in the mesh and
    /// not on its free surface (see [`DofMap::new`]).
    pub fn sliding(nodes: &Nodes, mesh: &Mesh, i: usize) -> Option<Vec2> {
        nodes
            .slip_tangent(i)
            .filter(|_| mesh.in_mesh[i] && !mesh.on_surface[i])
    }

    /// Velocity component `a` (0: x, 1: y) of node `i` in terms of the unknowns: `v_i[a]` =
    /// (known part) + w · unknown u for `Some((u, w))`; `None` when the component is prescribed.
    /// A fluid node's component a is its unknown a with w = 1; a sliding wall node's components
    /// are both its one unknown s, with w = `t[a]`. Assembling every element term through this
    /// map (rows and columns) is the rotation of a sliding node's 2 × 2 blocks into the wall's
    /// frame with the normal row and column dropped.
    #[inline]
    pub fn component(&self, i: usize, a: usize) -> Option<(usize, f64)> {
        let u = self.velocity[i];
        if u == NONE {
            return None;
        }
        Some(match self.slide[i] {
            None => (u as usize + a, 1.0),
            Some(t) => (u as usize, t[a]),
        })
    }

    /// Has node `i` velocity unknowns?
    #[inline]
    pub fn has_velocity(&self, i: usize) -> bool {
        self.velocity[i] != NONE
    }
}

/// Element geometry and stabilization of a step, on the configuration at tⁿ.
#[derive(Debug, Clone, Default)]
pub struct StepGeometry {
    /// Per element: the triangle at tⁿ.
    pub triangles: Vec<Triangle>,
    /// Per element: τ of Eq. (22) at tⁿ.
    pub tau: Vec<f64>,
}

/// The triangle of element `e` at positions `x`; `None` if inverted or degenerate.
#[inline]
pub fn triangle(x: &[Vec2], e: &[u32; 3]) -> Option<Triangle> {
    Triangle::new(&e.map(|i| x[i as usize]))
}

impl StepGeometry {
    /// Geometry of every element at positions `x`. Elements come from the alpha shape, which
    /// rejects degenerate triangles, so every element has a positive area here.
    pub fn new(x: &[Vec2], mesh: &Mesh, mat: &Material, dt: f64) -> Self {
        let triangles: Vec<Triangle> = mesh
            .elements
            .iter()
            .map(|e| triangle(x, e).expect("alpha shape keeps only positive-area triangles"))
            .collect();
        let tau = triangles
            .iter()
            .map(|t| t.tau(mat.density, mat.viscosity, dt))
            .collect();
        Self { triangles, tau }
    }
}

/// Assembles H_v = M0/Δt + K + K_v (Eq. 28b, 28c) over the velocity unknowns.
pub fn assemble_velocity_matrix(
    mesh: &Mesh,
    geo: &StepGeometry,
    dofs: &DofMap,
    mat: &Material,
    dt: f64,
    theta: f64,
    out: &mut LowerTriplets,
) {
    out.reset(dofs.n_velocity);
    velocity_matrix_entries(mesh, geo, dofs, mat, dt, theta, &mut |r, c, v| {
        out.add(r, c, v)
    });
}

/// Entries of M0/Δt + K + θ K_v over the velocity unknowns, passed to `add(row, col, value)`.
pub fn velocity_matrix_entries(
    mesh: &Mesh,
    geo: &StepGeometry,
    dofs: &DofMap,
    mat: &Material,
    dt: f64,
    theta: f64,
    add: &mut impl FnMut(usize, usize, f64),
) {
    let tdk = theta * dt * mat.bulk_modulus;
    for (e, t) in mesh.elements.iter().zip(&geo.triangles) {
        for i in 0..3 {
            if !dofs.has_velocity(e[i] as usize) {
                continue;
            }
            for j in 0..3 {
                if !dofs.has_velocity(e[j] as usize) {
                    continue;
                }
                let m = mat.density * t.mass(i, j) / dt;
                for a in 0..2 {
                    let Some((r, wr)) = dofs.component(e[i] as usize, a) else {
                        continue;
                    };
                    for b in 0..2 {
                        let Some((c, wc)) = dofs.component(e[j] as usize, b) else {
                            continue;
                        };
                        let mut v = t.viscous(mat.viscosity, i, j, a, b) + t.bulk(tdk, i, j, a, b);
                        if a == b {
                            v += m;
                        }
                        add(r, c, wr * wc * v);
                    }
                }
            }
        }
    }
}

/// Assembles H_p = M1/Δt + L + M_b (Eq. 30b) over the pressure unknowns. M_b lives on the
/// free-surface edges with h_n = l^e of the element the edge belongs to.
pub fn assemble_pressure_matrix(
    mesh: &Mesh,
    x: &[Vec2],
    geo: &StepGeometry,
    dofs: &DofMap,
    mat: &Material,
    dt: f64,
    out: &mut LowerTriplets,
) {
    out.reset(dofs.n_pressure);
    pressure_matrix_entries(mesh, x, geo, dofs, mat, dt, |r, c, v| out.add(r, c, v));
}

/// Entries of H_p = M1/Δt + L + M_b over the pressure unknowns, passed to `add(row, col, value)`
/// (both triangles).
pub fn pressure_matrix_entries(
    mesh: &Mesh,
    x: &[Vec2],
    geo: &StepGeometry,
    dofs: &DofMap,
    mat: &Material,
    dt: f64,
    mut add: impl FnMut(usize, usize, f64),
) {
    for ((e, t), &tau) in mesh.elements.iter().zip(&geo.triangles).zip(&geo.tau) {
        for i in 0..3 {
            let ri = dofs.pressure[e[i] as usize] as usize;
            for j in 0..3 {
                let cj = dofs.pressure[e[j] as usize] as usize;
                let v = t.mass(i, j) / (mat.bulk_modulus * dt) + tau * t.laplacian(i, j);
                add(ri, cj, v);
            }
        }
    }
    for s in &mesh.free_surface {
        let (tau, hn, len) = surface_edge_terms(s, x, geo);
        let c = 2.0 * tau / hn * len / 6.0;
        let (pa, pb) = (
            dofs.pressure[s.a as usize] as usize,
            dofs.pressure[s.b as usize] as usize,
        );
        add(pa, pa, 2.0 * c);
        add(pb, pb, 2.0 * c);
        add(pa, pb, c);
        add(pb, pa, c);
    }
}

/// What M_b needs of free-surface edge `s` at positions `x`: τ and h_n = l^e of the edge's
/// element, and the edge's length.
fn surface_edge_terms(s: &SurfaceEdge, x: &[Vec2], geo: &StepGeometry) -> (f64, f64, f64) {
    let el = s.element as usize;
    let len = (x[s.b as usize] - x[s.a as usize]).norm();
    (geo.tau[el], geo.triangles[el].length, len)
}

/// The free surface by fluid body ([`Mesh::bodies`], through fluid nodes), with the weights of
/// M_b: for body c, w_c = M_b 1_c, the row sums of M_b over c's free-surface edges,
/// ∫_Γc (2τ/h_n) N_i dΓ per node (the same edges and h_n as M_b). The net volume flux of M_b p
/// out of body c is w_cᵀp. Also the blocks of the solver's matrices: the bodies connected through
/// wall nodes too (elements of different blocks share no unknown; a block holds one or more
/// fluid bodies).
#[derive(Debug, Default, Clone)]
pub struct SurfaceBodies {
    /// Per fluid body: (pressure unknown, w) of its free-surface nodes, sorted (empty without a
    /// free surface).
    pub weights: Vec<Vec<(usize, f64)>>,
    /// Per fluid body: Σ w.
    pub totals: Vec<f64>,
    /// Per free-surface edge of the mesh (as `mesh.free_surface`): its fluid body.
    pub body_of_edge: Vec<usize>,
    /// Per fluid body: its matrix block.
    pub block_of_body: Vec<usize>,
    /// Per node: its matrix block (`usize::MAX` for a node in no element).
    pub block_of_node: Vec<usize>,
    /// Number of matrix blocks.
    pub blocks: usize,
}

impl SurfaceBodies {
    /// On the geometry `x` (that of M_b).
    pub fn new(mesh: &Mesh, nodes: &Nodes, x: &[Vec2], geo: &StepGeometry, dofs: &DofMap) -> Self {
        let (body, count) = mesh.bodies(nodes, false);
        let (block, blocks) = mesh.bodies(nodes, true);
        let mut out = SurfaceBodies {
            weights: vec![Vec::new(); count],
            totals: vec![0.0; count],
            body_of_edge: Vec::with_capacity(mesh.free_surface.len()),
            block_of_body: vec![0; count],
            block_of_node: vec![usize::MAX; nodes.len()],
            blocks,
        };
        for (e, el) in mesh.elements.iter().enumerate() {
            out.block_of_body[body[e]] = block[e];
            for &n in el {
                out.block_of_node[n as usize] = block[e];
            }
        }
        for s in &mesh.free_surface {
            let c = body[s.element as usize];
            out.body_of_edge.push(c);
            // M_b's row sum at either end: 3 × (2τ/h_n) len/6.
            let (tau, hn, len) = surface_edge_terms(s, x, geo);
            let half = tau / hn * len;
            let list = &mut out.weights[c];
            list.push((dofs.pressure[s.a as usize] as usize, half));
            list.push((dofs.pressure[s.b as usize] as usize, half));
        }
        for (list, total) in out.weights.iter_mut().zip(&mut out.totals) {
            list.sort_unstable_by_key(|&(d, _)| d);
            list.dedup_by(|next, kept| {
                let same = next.0 == kept.0;
                if same {
                    kept.1 += next.1;
                }
                same
            });
            *total = list.iter().map(|&(_, w)| w).sum();
        }
        out
    }
}

/// Entries of Q (Box 1), `Q_ij[a]` = ∫ ∂_a N_i N_j dV, passed to `add(velocity row, pressure
/// column, value)`.
pub fn gradient_matrix_entries(
    mesh: &Mesh,
    geo: &StepGeometry,
    dofs: &DofMap,
    mut add: impl FnMut(usize, usize, f64),
) {
    for (e, t) in mesh.elements.iter().zip(&geo.triangles) {
        for i in 0..3 {
            if !dofs.has_velocity(e[i] as usize) {
                continue;
            }
            let g = t.gradient_moment(i);
            for a in 0..2 {
                let Some((r, w)) = dofs.component(e[i] as usize, a) else {
                    continue;
                };
                for &nj in e {
                    let cj = dofs.pressure[nj as usize] as usize;
                    add(r, cj, w * g[a]);
                }
            }
        }
    }
}

/// The coupled matrix of one Newton iteration of the monolithic variant,
/// ```text
/// [ M0/Δt + K    Q   ] [Δv]   [ −r̄_m(v^k, p = 0)        ]
/// [ Qᵀ          −H_p ] [ p ] = [ −(M1 pⁿ/Δt + Qᵀ v^k + f_p) ]
/// ```
/// symmetric quasi-definite (velocity unknowns first, then pressures), its entries passed to
/// `add(row, col, value)` (both triangles).
///
/// With the mid-step mass balance the pressure rows are multiplied by 2 (the constraint acts on
/// ½(ⁿv + ⁿ⁺¹v), so its derivative is ½ Qᵀ): `pressure_scale` is 2 then, 1 otherwise, and keeps the
/// matrix symmetric. With `free_surface_terms`, the derivative of f_p's term ∫_Γt τ N ρ Dv_n/Dt
/// with respect to the velocities is added to the pressure rows, which makes the matrix
/// non-symmetric (solve it by LU).
#[allow(clippy::too_many_arguments)]
pub fn coupled_matrix_entries(
    mesh: &Mesh,
    x: &[Vec2],
    geo: &StepGeometry,
    dofs: &DofMap,
    mat: &Material,
    dt: f64,
    pressure_scale: f64,
    free_surface_terms: bool,
    drag: Option<(&[DragPoint], &[f64])>,
    mut add: impl FnMut(usize, usize, f64),
) {
    let nv = dofs.n_velocity;
    velocity_matrix_entries(mesh, geo, dofs, mat, dt, 0.0, &mut add);
    // With particles: −∂(f^pf/n_f)/∂v_f, each particle's β N_a N_b / n_f between the nodes of
    // the element where it reads the fluid (see `DragPoint`), with n_f at the particle so that
    // the block stays symmetric positive semi-definite. It changes the iteration matrix only,
    // not the residual, so the converged step is the same.
    if let Some((points, n_f)) = drag {
        for pt in points {
            let e = mesh.elements[pt.element as usize];
            let w = pt.weights;
            let nf: f64 = (0..3).map(|k| w[k] * n_f[e[k] as usize]).sum();
            let e = e.map(|i| i as usize);
            for a in 0..3 {
                for b in 0..3 {
                    let value = pt.beta * w[a] * w[b] / nf;
                    for c in 0..2 {
                        if let (Some((ra, wa)), Some((rb, wb))) =
                            (dofs.component(e[a], c), dofs.component(e[b], c))
                        {
                            add(ra, rb, wa * wb * value);
                        }
                    }
                }
            }
        }
    }
    gradient_matrix_entries(mesh, geo, dofs, |r, c, v| {
        add(r, nv + c, v);
        add(nv + c, r, v);
    });
    pressure_matrix_entries(mesh, x, geo, dofs, mat, dt, |r, c, v| {
        add(nv + r, nv + c, -pressure_scale * v)
    });
    if !free_surface_terms {
        return;
    }
    free_surface_tangent_entries(
        mesh,
        x,
        geo,
        dofs,
        mat,
        dt,
        pressure_scale,
        |_, row, col, v| add(nv + row, col, v),
    );
}

/// The derivative of f_p's free-surface term ∫_Γt τ N ρ Dv_n/Dt with respect to the velocities,
/// in the pressure rows of the coupled matrix: pressure row i, velocity column (j, a),
/// −scale · ∂(−f_p,i)/∂v_j,a with f_p,i ⊃ τ ρ/Δt ∫ N_i N_j dΓ (v_j − vⁿ_j)·n. Passed to
/// `add(surface edge, pressure unknown, velocity unknown, value)`.
#[allow(clippy::too_many_arguments)]
pub fn free_surface_tangent_entries(
    mesh: &Mesh,
    x: &[Vec2],
    geo: &StepGeometry,
    dofs: &DofMap,
    mat: &Material,
    dt: f64,
    pressure_scale: f64,
    mut add: impl FnMut(usize, usize, usize, f64),
) {
    for (k, s) in mesh.free_surface.iter().enumerate() {
        let el = s.element as usize;
        let tau = geo.tau[el];
        let edge = x[s.b as usize] - x[s.a as usize];
        let len = edge.norm();
        if len == 0.0 {
            continue;
        }
        let n = Vec2::new(edge.y, -edge.x) / len;
        let ends = [s.a as usize, s.b as usize];
        for (ii, &i) in ends.iter().enumerate() {
            let row = dofs.pressure[i] as usize;
            for (jj, &j) in ends.iter().enumerate() {
                let m = len / 6.0 * if ii == jj { 2.0 } else { 1.0 };
                let c = pressure_scale * tau * mat.density / dt * m;
                for a in 0..2 {
                    if let Some((col, w)) = dofs.component(j, a) {
                        add(k, row, col, w * c * n[a]);
                    }
                }
            }
        }
    }
}

/// The fields one Newton iteration reads.
pub struct IterationState<'a> {
    /// Velocities at tⁿ.
    pub v_old: &'a [Vec2],
    /// Pressures at tⁿ.
    pub p_old: &'a [f64],
    /// Current iterate of the velocities.
    pub v: &'a [Vec2],
    /// Current iterate of the pressures.
    pub p: &'a [f64],
    /// Current configuration ⁿ⁺¹x^k.
    pub x: &'a [Vec2],
    /// Body force per unit volume b = ρ g, N/m³.
    pub body_force: Vec2,
    /// Nodal fluid volume fraction at tⁿ⁺¹.
    pub n_f: &'a [f64],
    /// Nodal fluid volume fraction at tⁿ.
    pub n_f_old: &'a [f64],
    /// Nodal particle-to-fluid force per unit volume.
    pub f_pf: &'a [Vec2],
    /// Positions at tⁿ.
    pub x_old: &'a [Vec2],
    /// Evaluate ε_v of ½(vⁿ + v) on ½(xⁿ + x) (mid-step) rather than of v on xⁿ.
    pub mid_step: bool,
}

/// Momentum residual r̄_m = M0 (v − vⁿ)/Δt + K v + Q p − f_v (Eq. 28b) over the velocity
/// unknowns, with f_v = ∫ N (b + f^pf/n_f) dV on the current configuration (Box 1; no
/// prescribed tractions on the free surface).
pub fn momentum_residual(
    mesh: &Mesh,
    geo: &StepGeometry,
    dofs: &DofMap,
    mat: &Material,
    dt: f64,
    s: &IterationState,
    r: &mut [f64],
) {
    r.fill(0.0);
    for (e, t) in mesh.elements.iter().zip(&geo.triangles) {
        let n = e.map(|i| i as usize);
        if !n.iter().any(|&i| dofs.has_velocity(i)) {
            continue;
        }
        let f = element_momentum_residual(e, t, mat, dt, s);
        for i in 0..3 {
            for a in 0..2 {
                if let Some((ri, w)) = dofs.component(n[i], a) {
                    r[ri] += w * f[i][a];
                }
            }
        }
    }
}

/// The momentum residual of Eq. (28b) at every node, unknown or not, into `out`. At a wall
/// node it is the force the wall exerts on the fluid there (its reaction): the row of a
/// prescribed velocity is the one equation not solved, and the wall supplies what balances it.
/// At a converged iterate it vanishes at the free nodes.
pub fn nodal_momentum_residual(
    mesh: &Mesh,
    geo: &StepGeometry,
    mat: &Material,
    dt: f64,
    s: &IterationState,
    out: &mut Vec<Vec2>,
) {
    out.clear();
    out.resize(s.v.len(), Vec2::zeros());
    for (e, t) in mesh.elements.iter().zip(&geo.triangles) {
        let f = element_momentum_residual(e, t, mat, dt, s);
        for i in 0..3 {
            out[e[i] as usize] += f[i];
        }
    }
}

/// One element's part of r̄_m = M0 (v − vⁿ)/Δt + K v + Q p − f_v at its three nodes.
fn element_momentum_residual(
    e: &[u32; 3],
    t: &Triangle,
    mat: &Material,
    dt: f64,
    s: &IterationState,
) -> [Vec2; 3] {
    let n = e.map(|i| i as usize);
    let p_sum: f64 = n.iter().map(|&i| s.p[i]).sum();
    let current_volume = crate::mesh::signed_area(s.x, e);
    let scale = current_volume / t.volume;
    let load: [Vec2; 3] = n.map(|i| s.f_pf[i] / s.n_f[i]);
    let mut out = [Vec2::zeros(); 3];
    for (i, f) in out.iter_mut().enumerate() {
        *f = t.gradient_moment(i) * p_sum;
        *f -= s.body_force * (current_volume / 3.0);
        for j in 0..3 {
            let dv = s.v[n[j]] - s.v_old[n[j]];
            *f += dv * (mat.density * t.mass(i, j) / dt);
            *f -= load[j] * (t.mass(i, j) * scale);
            for a in 0..2 {
                for b in 0..2 {
                    f[a] += t.viscous(mat.viscosity, i, j, a, b) * s.v[n[j]][b];
                }
            }
        }
    }
    out
}

/// Right-hand side of Step 3 (Eq. 30a): M1 pⁿ/Δt + Qᵀ v^{k+1} + f_p (Qᵀ v^{k+1} becomes
/// ∫ N ε_v(½(vⁿ + v^{k+1})) on the mid-step configuration with `s.mid_step`), with
/// f_p = ∫_Γt τ N [ρ Dv_n/Dt − (2/h_n) 2μ ∂v_n/∂n] dΓ − ∫ τ ∇N·(b + f^pf/n_f) dV
///       + ∫ N (1/n_f) Dn_f/Dt dV
/// (Box 1; the f^pf term is the divergence of the full static momentum r̄_m of Eq. 20; t_n = 0
/// on the free surface). Matrices on the geometry at tⁿ, f_p on the current configuration.
///
/// With `free_surface_terms` and `neutral` (the volume-neutral surface term), the net of f_p's
/// free-surface terms over each body is taken out of that body in proportion to its w, as M_b's
/// is: they then move volume along the body's surface but create none.
#[allow(clippy::too_many_arguments)]
pub fn pressure_rhs(
    mesh: &Mesh,
    geo: &StepGeometry,
    dofs: &DofMap,
    mat: &Material,
    dt: f64,
    s: &IterationState,
    free_surface_terms: bool,
    neutral: Option<&SurfaceBodies>,
    rhs: &mut [f64],
) {
    rhs.fill(0.0);
    for ((e, t), &tau_n) in mesh.elements.iter().zip(&geo.triangles).zip(&geo.tau) {
        let n = e.map(|i| i as usize);
        let div = if s.mid_step {
            let mid = Triangle::new(&n.map(|i| 0.5 * (s.x_old[i] + s.x[i])));
            let vel = n.map(|i| 0.5 * (s.v_old[i] + s.v[i]));
            mid.unwrap_or(*t).divergence_integral(&vel) / 3.0
        } else {
            t.divergence_integral(&n.map(|i| s.v[i])) / 3.0
        };
        // Current configuration for the force vector f_p (Remark 5); fall back to tⁿ if the
        // element is momentarily inverted within the iteration.
        let (tc, tau) = match triangle(s.x, e) {
            Some(tc) => {
                let tau = tc.tau(mat.density, mat.viscosity, dt);
                (tc, tau)
            }
            None => (*t, tau_n),
        };
        let load: Vec2 = n.iter().map(|&i| s.f_pf[i] / s.n_f[i]).sum::<Vec2>() / 3.0;
        let static_force = s.body_force + load;
        // (1/n_f) Dn_f/Dt as D(ln n_f)/Dt: exact for any jump of n_f over the step, so n_f
        // going down and back up (a particle crossing element boundaries to and fro) returns
        // the volume it took, where (Δn_f / n_f) / Δt would drift.
        let rate: [f64; 3] = n.map(|i| (s.n_f[i] / s.n_f_old[i]).ln() / dt);
        for i in 0..3 {
            let ri = dofs.pressure[n[i]] as usize;
            let mut v = div - tau * tc.volume * tc.grad[i].dot(&static_force);
            for j in 0..3 {
                v += t.mass(i, j) / (mat.bulk_modulus * dt) * s.p_old[n[j]];
                v += tc.mass(i, j) * rate[j];
            }
            rhs[ri] += v;
        }
    }
    if !free_surface_terms {
        return;
    }
    let mut net = vec![0.0; neutral.map_or(0, |b| b.weights.len())];
    for (k, sf) in mesh.free_surface.iter().enumerate() {
        let (a, b) = (sf.a as usize, sf.b as usize);
        let edge = s.x[b] - s.x[a];
        let len = edge.norm();
        if len == 0.0 {
            continue;
        }
        let normal = Vec2::new(edge.y, -edge.x) / len;
        let e = &mesh.elements[sf.element as usize];
        let Some(tc) = triangle(s.x, e) else { continue };
        let tau = tc.tau(mat.density, mat.viscosity, dt);
        let grad_v = tc.velocity_gradient(&e.map(|i| s.v[i as usize]));
        let dvn_dn = normal.dot(&(grad_v * normal));
        let acc = |i: usize| mat.density * (s.v[i] - s.v_old[i]).dot(&normal) / dt;
        let (aa, ab) = (acc(a), acc(b));
        let viscous = 2.0 / tc.length * 2.0 * mat.viscosity * dvn_dn * len / 2.0;
        let (fa, fb) = (
            tau * (len / 6.0 * (2.0 * aa + ab) - viscous),
            tau * (len / 6.0 * (aa + 2.0 * ab) - viscous),
        );
        rhs[dofs.pressure[a] as usize] += fa;
        rhs[dofs.pressure[b] as usize] += fb;
        if let Some(b) = neutral {
            net[b.body_of_edge[k]] += fa + fb;
        }
    }
    if let Some(b) = neutral {
        for ((list, &total), &net) in b.weights.iter().zip(&b.totals).zip(&net) {
            if total > 0.0 {
                for &(d, w) in list {
                    rhs[d] -= w * net / total;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nodes::NodeKind;
    use std::collections::BTreeMap;

    /// A floor of three wall nodes under a row of three fluid nodes, in four triangles; the
    /// middle floor node (1) is under water. `kind_of_1` is its kind; with `slide` it slides.
    fn floor(kind_of_1: NodeKind, slide: Option<Vec2>) -> (Nodes, Mesh) {
        let mut nodes = Nodes::default();
        for (i, x) in [-1.0, 0.0, 1.0].into_iter().enumerate() {
            let kind = if i == 1 { kind_of_1 } else { NodeKind::Wall(0) };
            nodes.push(Vec2::new(x, 0.0), Vec2::zeros(), 0.0, kind);
        }
        for x in [-1.0, 0.0, 1.0] {
            nodes.push(Vec2::new(x, 1.0), Vec2::zeros(), 0.0, NodeKind::Fluid);
        }
        nodes.wall_edges = vec![(0, 1), (1, 2)];
        nodes.slip = vec![None, slide, None];
        let mesh = Mesh::from_elements(&nodes, vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]]);
        (nodes, mesh)
    }

    /// A sliding wall node has one velocity unknown s, v = s t, and its rows and columns are
    /// those of a free node projected on t: tᵀ K t on the diagonal, tᵀ K_(1, j) against a free
    /// node j, t · Q against the pressures. On the free surface it keeps the wall's velocity.
    #[test]
    fn a_sliding_wall_node_has_the_projected_rows_of_a_free_node() {
        let mat = Material {
            density: 1000.0,
            viscosity: 0.3,
            bulk_modulus: 2.2e9,
        };
        let dt = 1e-3;
        // Any unit tangent: the projection does not depend on the geometry.
        let t = Vec2::new(0.8, 0.6);
        let entries = |nodes: &Nodes, mesh: &Mesh| {
            let dofs = DofMap::new(nodes, mesh);
            let geo = StepGeometry::new(&nodes.x, mesh, &mat, dt);
            let mut m = BTreeMap::new();
            coupled_matrix_entries(
                mesh,
                &nodes.x,
                &geo,
                &dofs,
                &mat,
                dt,
                2.0,
                false,
                None,
                |r, c, v| *m.entry((r, c)).or_insert(0.0) += v,
            );
            (dofs, m)
        };
        let (free_nodes, free_mesh) = floor(NodeKind::Fluid, None);
        let (free, k) = entries(&free_nodes, &free_mesh);
        let (slide_nodes, slide_mesh) = floor(NodeKind::Wall(0), Some(t));
        let (slide, ks) = entries(&slide_nodes, &slide_mesh);
        assert_eq!(slide.n_velocity, free.n_velocity - 1);
        assert_eq!(
            slide.component(1, 0),
            Some((slide.velocity[1] as usize, t.x))
        );
        assert_eq!(
            slide.component(1, 1),
            Some((slide.velocity[1] as usize, t.y))
        );
        assert_eq!(
            slide.component(0, 0),
            None,
            "a corner keeps the wall's velocity"
        );
        let get = |m: &BTreeMap<(usize, usize), f64>, r: usize, c: usize| {
            m.get(&(r, c)).copied().unwrap_or(0.0)
        };
        let comps = |d: &DofMap, i: usize| [0, 1].map(|a| d.component(i, a).unwrap().0);
        let f1 = comps(&free, 1);
        let s1 = slide.velocity[1] as usize;
        let project = |r: [usize; 2], c: usize| t.x * get(&k, r[0], c) + t.y * get(&k, r[1], c);
        let tkt = t.x * project(f1, f1[0]) + t.y * project(f1, f1[1]);
        let scale = get(&k, f1[0], f1[0]);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * scale;
        assert!(
            close(get(&ks, s1, s1), tkt),
            "{} against {tkt}",
            get(&ks, s1, s1)
        );
        for j in 3..6 {
            for a in 0..2 {
                let (fj, sj) = (comps(&free, j)[a], comps(&slide, j)[a]);
                assert!(close(get(&ks, s1, sj), project(f1, fj)));
                assert!(close(get(&ks, sj, s1), project(f1, fj)), "symmetric");
            }
        }
        let (nvf, nvs) = (free.n_velocity, slide.n_velocity);
        for i in 0..6 {
            let (pf, ps) = (free.pressure[i] as usize, slide.pressure[i] as usize);
            assert!(
                close(get(&ks, s1, nvs + ps), project(f1, nvf + pf)),
                "t · Q"
            );
        }
        // In a mesh where node 1 is on the free surface (one triangle, with the fluid node at
        // (−1, 1)), it keeps the wall's velocity: no unknown.
        let (nodes, _) = floor(NodeKind::Wall(0), Some(t));
        let mesh = Mesh::from_elements(&nodes, vec![[0, 1, 3]]);
        let dofs = DofMap::new(&nodes, &mesh);
        assert!(mesh.on_surface[1] && !dofs.has_velocity(1));
    }

    /// The drag tangent that [`coupled_matrix_entries`] adds for one particle is β N_a N_b / n_f
    /// between the velocity unknowns of its element's nodes: symmetric, with the lumped nodal β
    /// as row sums, and it maps a velocity change δu to β δu(x_p) N_a / n_f, the change of the
    /// drag the particle gives node a.
    #[test]
    fn the_drag_tangent_is_the_consistent_particle_term() {
        let mut nodes = Nodes::default();
        for (x, y) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            nodes.push(Vec2::new(x, y), Vec2::zeros(), 0.0, NodeKind::Fluid);
        }
        let mesh = Mesh::from_elements(&nodes, vec![[0, 1, 2], [0, 2, 3]]);
        let dofs = DofMap::new(&nodes, &mesh);
        let mat = Material {
            density: 1000.0,
            viscosity: 1e-3,
            bulk_modulus: 2.2e9,
        };
        let dt = 1e-3;
        let geo = StepGeometry::new(&nodes.x, &mesh, &mat, dt);
        let n_f = [0.7, 0.8, 0.9, 1.0];
        let point = DragPoint {
            element: 1,
            weights: [0.2, 0.3, 0.5],
            beta: 4.0,
        };
        let entries = |drag: Option<(&[DragPoint], &[f64])>| {
            let mut m = BTreeMap::new();
            coupled_matrix_entries(
                &mesh,
                &nodes.x,
                &geo,
                &dofs,
                &mat,
                dt,
                1.0,
                false,
                drag,
                |r, c, v| *m.entry((r, c)).or_insert(0.0) += v,
            );
            m
        };
        // The tangent is read as a difference of entries of size ρ V / Δt: compare to 1e-9.
        let tol = 1e-9;
        let without = entries(None);
        let with = entries(Some((&[point], &n_f[..])));
        let mut tangent = BTreeMap::new();
        for (k, v) in &with {
            let d = v - without.get(k).copied().unwrap_or(0.0);
            if d != 0.0 {
                tangent.insert(*k, d);
            }
        }
        let e = mesh.elements[1].map(|i| i as usize);
        let nf_p: f64 = (0..3).map(|k| point.weights[k] * n_f[e[k]]).sum();
        // A velocity change δu at the nodes of the element, x and y components.
        let du = [
            Vec2::new(0.3, -1.0),
            Vec2::new(-0.2, 0.5),
            Vec2::new(1.1, 0.4),
        ];
        let du_p: Vec2 = (0..3).map(|k| du[k] * point.weights[k]).sum();
        for a in 0..3 {
            let ra = dofs.velocity[e[a]] as usize;
            let mut row_sum = 0.0;
            let mut applied = Vec2::zeros();
            for b in 0..3 {
                let rb = dofs.velocity[e[b]] as usize;
                let t = tangent.get(&(ra, rb)).copied().unwrap_or(0.0);
                assert!((t - tangent[&(rb, ra)]).abs() < tol, "symmetric");
                assert!((t - tangent[&(ra + 1, rb + 1)]).abs() < tol, "same in y");
                assert!(!tangent.contains_key(&(ra, rb + 1)), "no x–y coupling");
                row_sum += t;
                applied += du[b] * t;
            }
            let lumped = point.beta * point.weights[a] / nf_p;
            assert!((row_sum - lumped).abs() < tol, "{row_sum} against {lumped}");
            let expected = du_p * (point.beta * point.weights[a] / nf_p);
            assert!((applied - expected).norm() < tol);
        }
        // Nothing outside the particle's element, nothing in the pressure rows.
        assert_eq!(tangent.len(), 2 * 3 * 3);
    }
}
