//! The PFEM time step (Sections 9 and 10).
//!
//! [`FluidSolver::step`] advances the cloud from tⁿ to tⁿ⁺¹:
//! 1. **Remesh** (Section 10.1): node management, Delaunay triangulation of all nodes, alpha
//!    shape → fluid elements and free surface (skipped while no node has moved, so that the
//!    numbering and the symbolic factorization stay).
//! 2. **Time step** (Remark 9): Δt = min(cfl · l^e/|v| over elements, Δt_b near walls, dt_max)
//!    (Remark 9 as printed, smallest l^e over largest speed, with `courant = "global"`).
//! 3. **Iteration matrices** (Remark 5): on the geometry at tⁿ, factored once per step: the
//!    coupled velocity–pressure matrix (default) or H_v and H_p (the paper's staggered variant).
//! 4. **Newton-type loop** k = 1, 2, …: Step 1 velocity increments (Eq. 28), Step 2 velocity
//!    update (Eq. 29a), Step 3 pressures (Eq. 30), Step 4 positions (Eq. 31a), Steps 5–7 the
//!    coupling fields n_f and f^pf (held fixed by a fluid-only run; set by the coupling through
//!    [`Nodes::n_f`] and [`Nodes::f_pf`]), Step 8 convergence (Eq. 32).
//! 5. **Commit**: the step is accepted unless a node crossed a wall, an element inverted or the
//!    iteration diverged, in which case it is redone with half the time step (Section 10.2: no
//!    node leaks through); moving walls advance.
//!
//! Nodes in no fluid element (drops, splashes) fly ballistically under gravity and rejoin the
//! fluid when the alpha shape meshes them again.
//!
//! ## Departures from the paper's literal text (all selectable, all measured)
//!
//! *Monolithic iteration (default `scheme = "monolithic"`).* The paper's Step 1 solves
//! H_v Δv = −r̄_m with the bulk tangent K_v standing in for the pressure response, then Step 3
//! updates the pressure from the FIC mass balance. With the physical bulk modulus of water the FIC
//! term L dominates M1/Δt by about 10⁵, so the true pressure response to a velocity change is
//! Q H_p⁻¹ Qᵀ ≈ (1/τ) × (a projection), a mass-like operator of size 2ρ/Δt, while K_v grows like
//! θκΔt k² with the wave number k. A mode analysis of the staggered iteration gives an error
//! factor (X − 2)/(1 + X) with X = θκΔt² k²/ρ: no θ makes it small for all k (low modes diverge
//! when θ is small, high modes stall when θ is large). Measured on the dam break at a/20: θ = 1,
//! 0.1, 0.01: median 17–20 iterations (unconverged), 30–45% volume loss; θ ≤ 1e-3 diverges. The
//! monolithic variant solves the same equations (27a) and (27b) as one symmetric quasi-definite
//! system per iteration, the matrix again evaluated on the geometry at tⁿ and factored once per
//! step; it needs 2–4 iterations (the remaining nonlinearity is the geometry of f_v and f_p).
//!
//! *Mid-step mass balance (default `mass_balance = "mid_step"`).* Remark 5 evaluates ε_v of ⁿ⁺¹v
//! on the configuration at tⁿ, but Eq. (31a) moves the nodes with ½(ⁿv + ⁿ⁺¹v). A linear
//! triangle's area after a displacement d changes by ∫ ∇·d + det(∇d) A, so the scheme changes
//! the fluid area by about Δt² det(∇v̄) A per step even when the mass balance holds: measured
//! 0.98% lost by T = 1 and 3.4% by T = 2.5 on the dam break at a/20. Evaluating ε_v of
//! ½(ⁿv + ⁿ⁺¹v) on the mid-step configuration makes the area change exactly what the mass balance
//! prescribes (the area is quadratic in the positions, so the midpoint rule is exact): the loss in
//! the solves dropped to 0.06% by T = 1 and 0.18% by T = 2.8.
//!
//! *Volume-neutral free-surface term (default `volume_neutral_surface = true`).* Summed over the
//! nodes of a fluid body (q = 1 on it) the FIC mass balance of Box 1 changes the body's volume
//! only through its free-surface term: ΔV = Δt ∮_Γt (2τ/h_n) p dΓ besides compressibility and
//! n_f (the Laplacian rows sum to zero, and so does the body-force term). With τ ≈ Δt/2ρ that is
//! a leak of first order in Δt wherever the computed surface pressure is not zero, and on a
//! moving surface it is not (of the order of ρ g h there): on the dam break at a/40 the solves
//! lost 0.7% of the water by T = 8 at the default step and 1.2% at twice that step (7% by
//! t = 1 s). With this option M_b acts on p − p̄_c over the surface of each fluid body c,
//! p̄_c = ∮_Γc (2τ/h_n) p / ∮_Γc (2τ/h_n) the body's weighted mean surface pressure: the term
//! still moves volume along the surface where the pressure differs from its mean, as Box 1's
//! does, but creates none, and each body's mean surface pressure is set by its volume (it is the
//! Lagrange multiplier of the volume, acting on the surface through Q) rather than by the
//! penalty. One p̄ for the whole mesh would let volume pass between bodies that do not touch
//! (measured: a pool at rest next to the piston test gained 1.4% in 0.5 s). The p̄_c are implicit,
//! low-rank terms of the coupled matrix solved by the Woodbury identity with the step's
//! factorization (`SurfaceMeans`). Measured on the dam break at a/40 to t = 1 s: the solves
//! change the volume by −0.003% (−4.6% without), and the conservation error to T = 8 is 0.016%
//! at the default step and at twice it (0.71% and 1.22% without).
//!
//! *Per-element Courant limit (default `courant = "per_element"`).* Remark 9 divides the
//! smallest l^e of the mesh by the largest nodal speed of the mesh, so a small element where the
//! fluid is slow (at a wall, in the column still at rest) limits the step as if it moved with the
//! front's speed. An element is distorted in one step by the motion of its own nodes, so the
//! default takes the smallest l^e / |v|_e over the elements, |v|_e the largest speed of its nodes,
//! which is never smaller than the paper's step (the wall limit Δt_b is the paper's either way).
//! Measured on the dam break at a/40 to t = 1 s (before the wall rules' hysteresis): 1,374 steps
//! against 2,307 with `"global"` (the paper's step is 1.7 times smaller on average), with
//! conservation 0.016% and the largest remesh jump 0.016% in both, Newton mean 3.45 against
//! 3.19; the front speed −1.1% against −5.6%, both within the spread of the default's runs at
//! cfl 0.9–1.1. What the run-up jet throws over the far wall by t = 1 s may depend on the rule
//! (median 2.4% of the water per element, 0.9% global, five runs each, a suggestive but not
//! established difference; neither converged in Δt): validation/README.md, "Which Remark 9 step".
//!
//! Two smaller choices are documented where they are made: Box 1's free-surface terms of f_p are
//! off by default (`free_surface_terms`, measured in validation/README.md), and the reference
//! norm of Eq. (32) is the larger of ‖ⁿv‖ and ‖ⁿ⁺¹v‖ (‖ⁿv‖ is zero at a release from rest).

use crate::config::{Courant, FluidConfig, WallConfig};
use crate::config::{MassBalance, Scheme};
use crate::error::FluidError;
use crate::fic::assembly::{self, DofMap, IterationState, Material, StepGeometry, NONE};
use crate::linear::{
    Factor, LdltSolver, LowerTriplets, LuSolver, MatrixBuilder, SpdSolver, Triplets,
};
use crate::mesh::node_management::{self, NodeChanges};
use crate::mesh::record::{self, RemeshRecord, TriangleChanges, TriangleState};
use crate::mesh::wall_contact::ContactTracker;
use crate::mesh::{signed_area, Mesh, VolumeControl};
use crate::nodes::{self, Nodes, Vec2, WallSegment};
use std::time::Instant;

/// Wall-clock seconds spent in each phase, summed over the run.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct PhaseTimes {
    /// Node management, Delaunay and alpha shape.
    pub remesh: f64,
    /// Element geometry, matrix and residual assembly.
    pub assemble: f64,
    /// Sparse factorizations and triangular solves.
    pub solve: f64,
}

/// What one accepted step did.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepReport {
    /// Time at the end of the step, s.
    pub t: f64,
    /// Time step taken, s.
    pub dt: f64,
    /// Newton-type iterations of the accepted attempt.
    pub iterations: usize,
    /// Did Eq. (32) hold within `max_iterations`?
    pub converged: bool,
    /// Attempts rejected (node crossing a wall or inverted element) before acceptance.
    pub rejected: usize,
    /// Fluid volume (area) of the mesh at the end of the step, m².
    pub volume: f64,
    /// Volume of the mesh before the remesh at the start of this step (old connectivity at
    /// the new positions), m².
    pub volume_before_remesh: f64,
    /// Volume right after the remesh, m².
    pub volume_after_remesh: f64,
    /// Node management counts of this step's remesh.
    pub changes: NodeChanges,
    /// Fluid nodes in no element (flying ballistically).
    pub isolated: usize,
    /// The fluid's momentum and the forces on it at the end of the step.
    pub momentum: MomentumBalance,
    /// The fluid's momentum right after this step's remesh (as `momentum.fluid_momentum`): what
    /// the remesh changed is this less the end of the step before.
    pub momentum_after_remesh: Vec2,
    /// The fluid's kinetic plus potential energy right after this step's remesh
    /// ([`FluidSolver::kinetic_energy`] + [`FluidSolver::potential_energy`]), J per m: what the
    /// remesh changed is this less the end of the step before.
    pub energy_after_remesh: f64,
    /// The same with the P1 field's kinetic energy ([`FluidSolver::field_kinetic_energy`]), J
    /// per m.
    pub field_energy_after_remesh: f64,
    /// What the sliding wall nodes did to the energy in this step. Measured only for a run that
    /// keeps a [`FluidSolver::remesh_record`] (a diagnostic run) and has slip walls; zero
    /// otherwise.
    pub sliding: SlidingEnergy,
}

/// The sliding wall nodes' part of a step's change of the water's energy, J per m: a node on a
/// slip wall has the water's tangential velocity, but Step 4 moves it with its wall.
#[derive(Debug, Clone, Copy, Default)]
pub struct SlidingEnergy {
    /// What their carry of the water's velocity at the end of the step
    /// ([`Nodes::carry_sliding_velocities`]) changed of the field's kinetic energy: a part of
    /// the step's change that the Newton loop does not make.
    pub carried: f64,
    /// What holding them in place changed of the field's kinetic and potential energy: the
    /// energies at the end of the Newton loop less those with each sliding node placed at
    /// ⁿx + ½(ⁿ⁺¹v + ⁿv) Δt, as Step 4 places a fluid node (Eq. 31a), instead of where its wall
    /// took it.
    pub held: [f64; 2],
    /// Gravity's work on them in the step, Σ m_i g·½(ⁿ⁺¹v_i + ⁿv_i) Δt, with lumped masses on
    /// the configuration at tⁿ (as the momentum balance's body force): the kinetic energy the
    /// momentum balance gives them from gravity. Their velocity is the water's (on a moving
    /// wall, with the wall's), but they stay on the wall.
    pub gravity_work: f64,
}

impl std::ops::AddAssign for SlidingEnergy {
    fn add_assign(&mut self, o: Self) {
        self.carried += o.carried;
        self.held[0] += o.held[0];
        self.held[1] += o.held[1];
        self.gravity_work += o.gravity_work;
    }
}

/// The fluid's momentum, weight and the walls' force on it at the end of a step, per unit
/// thickness, for the momentum balance of a run (with particles: of fluid plus particles). The
/// fluid counts with its own volume, n_f of the mixture's.
#[derive(Debug, Clone, Copy, Default)]
pub struct MomentumBalance {
    /// ρ ∫ n_f v dV (lumped: ρ Σ_j n_f,j V_j v_j on the current configuration), N s/m.
    pub fluid_momentum: Vec2,
    /// ρ g ∫ n_f dV, N/m.
    pub fluid_weight: Vec2,
    /// The walls' force on the fluid: the momentum residual (Eq. 28b) of the wall nodes, whose
    /// rows are the ones not solved (summed over all nodes, the internal forces cancel), N/m.
    pub wall_force: Vec2,
}

/// The factored iteration matrices of one step.
enum IterationFactors {
    Staggered {
        hv: Factor,
        hp: Factor,
    },
    Monolithic {
        a: Factor,
        surface_mean: Option<SurfaceMeans>,
    },
}

/// The terms of `solver.volume_neutral_surface` in the coupled matrix: one low-rank term per
/// fluid body c with a free surface, solved by the Woodbury identity with the step's
/// factorization.
///
/// M_b acting on p − p̄_c over c's surface, p̄_c = w_cᵀp / W_c the M_b-weighted mean surface
/// pressure of the body (w_c = M_b 1_c, W_c = Σ w_c), is M_b − Σ_c w_c w_cᵀ/W_c. In the coupled
/// matrix the pressure block is −s H_p (s the pressure-row scale), so the term added is
/// Σ_c (s/W_c) w_c w_cᵀ = Σ_c u_c u_cᵀ with u_c = √(s/W_c) w_c on the pressure unknowns. Each
/// M_b,c − w_c w_cᵀ/W_c is positive semidefinite (Cauchy–Schwarz in the M_b inner product), so
/// the pressure block stays negative semidefinite and the matrix keeps its inertia. Each body's
/// mean surface pressure is then fixed by its own volume, through Q, not by the penalty of M_b.
/// With `free_surface_terms` a second term per body projects the Newton tangent of f_p's
/// free-surface term the same way (u = −w_c/W_c, v = the column sums of that tangent over the
/// body's edges), as `assembly::pressure_rhs` projects the term itself.
///
/// The fluid bodies lie in the blocks of the matrix A (bodies connected through wall nodes share
/// a block; different blocks share no unknown), so A⁻¹u_c lives on c's block alone. The bodies of
/// a block are numbered 0, 1, … (their slot), and one solve of A z = Σ u_c over the bodies of one
/// slot gives A⁻¹u_c for every body of that slot, each on its own block: as many solves per term
/// as the largest number of bodies in one block (usually one or two), whatever the number of
/// bodies. The Woodbury matrix C = I + VᵀA⁻¹U is then block diagonal over the matrix blocks:
/// (A + U Vᵀ)⁻¹ b = y − Z C⁻¹ Vᵀy, y = A⁻¹b, applied block by block.
/// A sparse column: (unknown, value).
type SparseColumn = Vec<(usize, f64)>;

struct SurfaceMeans {
    /// Matrix block of every unknown of the coupled system (`usize::MAX`: none).
    block_of_unknown: Vec<usize>,
    /// Per slot and term j: z = A⁻¹ Σ u_c,j over the bodies of that slot.
    z: Vec<Vec<Vec<f64>>>,
    /// Per block: its constrained bodies' v_c,j (by slot, then term), sparse.
    v: Vec<Vec<Vec<SparseColumn>>>,
    /// Per block with constrained bodies: C_B⁻¹, (bodies · m) square.
    c_inv: Vec<Option<nalgebra::DMatrix<f64>>>,
    /// Terms per body, m.
    m: usize,
}

impl SurfaceMeans {
    /// From the sparse u_c,j and v_c,j per fluid body (`u[c]` has m columns, or none for a body
    /// without a free surface), for the factored `a`.
    fn new(
        u: Vec<Vec<SparseColumn>>,
        mut v: Vec<Vec<SparseColumn>>,
        m: usize,
        bodies: &assembly::SurfaceBodies,
        block_of_unknown: Vec<usize>,
        a: &Factor,
    ) -> Result<Self, String> {
        let n = block_of_unknown.len();
        // Slots: the constrained bodies of each block in order.
        let mut per_block: Vec<Vec<usize>> = vec![Vec::new(); bodies.blocks];
        for (c, cols) in u.iter().enumerate() {
            if !cols.is_empty() {
                per_block[bodies.block_of_body[c]].push(c);
            }
        }
        let slots = per_block.iter().map(Vec::len).max().unwrap_or(0);
        let z: Vec<Vec<Vec<f64>>> = (0..slots)
            .map(|slot| {
                (0..m)
                    .map(|j| {
                        let mut z = vec![0.0; n];
                        for list in &per_block {
                            if let Some(&c) = list.get(slot) {
                                for &(i, x) in &u[c][j] {
                                    z[i] += x;
                                }
                            }
                        }
                        a.solve_in_place(&mut z);
                        z
                    })
                    .collect()
            })
            .collect();
        let mut v_by_block = Vec::with_capacity(bodies.blocks);
        let mut c_inv = Vec::with_capacity(bodies.blocks);
        for (b, list) in per_block.iter().enumerate() {
            if list.is_empty() {
                v_by_block.push(Vec::new());
                c_inv.push(None);
                continue;
            }
            let cols: Vec<Vec<SparseColumn>> =
                list.iter().map(|&c| std::mem::take(&mut v[c])).collect();
            let k = list.len() * m;
            // Row (slot r, term j) against column (slot q, term l): δ + v_r,j · A⁻¹u_q,l, where
            // A⁻¹u_q,l is z of slot q, term l on this block (v_r,j lives on the block).
            let block = nalgebra::DMatrix::from_fn(k, k, |row, col| {
                let d = if row == col { 1.0 } else { 0.0 };
                d + sparse_dot(&cols[row / m][row % m], &z[col / m][col % m])
            });
            let inverse = block
                .try_inverse()
                .filter(|x| x.iter().all(|e| e.is_finite()))
                .ok_or_else(|| {
                    format!(
                        "the Woodbury block I + VᵀA⁻¹U of matrix block {b}'s mean surface pressures is singular"
                    )
                })?;
            v_by_block.push(cols);
            c_inv.push(Some(inverse));
        }
        Ok(Self {
            block_of_unknown,
            z,
            v: v_by_block,
            c_inv,
            m,
        })
    }

    /// Turns y = A⁻¹b into (A + U Vᵀ)⁻¹ b in place.
    fn correct(&self, y: &mut [f64]) {
        let m = self.m;
        let s: Vec<Option<nalgebra::DVector<f64>>> = self
            .v
            .iter()
            .zip(&self.c_inv)
            .map(|(cols, inv)| {
                inv.as_ref().map(|inv| {
                    let t = nalgebra::DVector::from_iterator(
                        cols.len() * m,
                        cols.iter().flatten().map(|col| sparse_dot(col, y)),
                    );
                    inv * t
                })
            })
            .collect();
        for (i, yi) in y.iter_mut().enumerate() {
            let b = self.block_of_unknown[i];
            if let Some(Some(sb)) = s.get(b) {
                for (k, sk) in sb.iter().enumerate() {
                    *yi -= self.z[k / m][k % m][i] * sk;
                }
            }
        }
    }
}

fn sparse_dot(a: &[(usize, f64)], b: &[f64]) -> f64 {
    a.iter().map(|&(i, x)| x * b[i]).sum()
}

/// Largest number of halvings of Δt before a step is declared failed.
const MAX_ATTEMPTS: usize = 12;

/// The 2D PFEM fluid solver: the cloud, its mesh and the scratch of the Newton loop.
pub struct FluidSolver {
    /// Scene settings.
    pub cfg: FluidConfig,
    /// Material constants.
    pub material: Material,
    /// Gravity, m/s².
    pub gravity: Vec2,
    /// Walls, as segments (moved with their prescribed velocity).
    pub walls: Vec<WallSegment>,
    wall_velocity: Vec<Vec2>,
    /// The walls that open (`opening`): index, opening, and the polyline as seeded.
    openings: Vec<(u16, crate::config::Opening, Vec<Vec2>)>,
    /// The cloud of nodes.
    pub nodes: Nodes,
    /// The current mesh (built at the start of the last step, on the positions at its tⁿ).
    pub mesh: Mesh,
    /// Node positions when the mesh was built (to decide whether a remesh can be skipped).
    mesh_positions: Vec<Vec2>,
    /// The volume the remeshes changed so far, less what left the container, m²: the volume
    /// control of the next remesh makes it up, so that the residuals of single remeshes (up to
    /// a boundary triangle each, or more where the control finds no triangle to add) do not add
    /// up over a run (measured on the dam break: −0.7% by T = 8 without it). One remesh makes
    /// up at most h² of it (about two triangles; less on a coarse mesh, see
    /// [`DRIFT_LIMIT_FRACTION`]), so that a drift built up over several remeshes
    /// (where the fluid leaves a wall, the control has nothing to add) is not given back in
    /// one: uncapped, a single remesh of the dam break at a/40 gave back 0.098% at once.
    remesh_volume_drift: f64,
    /// The wall nodes that slide to where a free surface meets a wall
    /// (`remesh.wall_contact_tracking`); `None` when none can.
    contacts: Option<ContactTracker>,
    /// Current time, s.
    pub t: f64,
    /// Accepted steps so far.
    pub steps: u64,
    /// Phase times.
    pub times: PhaseTimes,
    /// Linear solvers (symbolic reuse statistics live here).
    pub velocity_solver: SpdSolver,
    /// Pressure solver.
    pub pressure_solver: SpdSolver,
    /// Coupled velocity–pressure solver (monolithic scheme).
    pub coupled_solver: LdltSolver,
    /// Coupled solver for the non-symmetric matrix with free-surface terms.
    pub coupled_lu: LuSolver,
    /// When `Some`, each remesh records there what it changed, triangle by triangle (cleared
    /// first; empty after a skipped remesh), for diagnostics. `None` (the default) records
    /// nothing.
    pub remesh_record: Option<RemeshRecord>,
    scratch: Scratch,
}

#[derive(Default)]
struct Scratch {
    hv: LowerTriplets,
    hp: LowerTriplets,
    coupled: LowerTriplets,
    coupled_full: Triplets,
    coupled_rhs: Vec<f64>,
    zeros: Vec<f64>,
    surface_bodies: assembly::SurfaceBodies,
    r: Vec<f64>,
    rhs: Vec<f64>,
    x_old: Vec<Vec2>,
    v_old: Vec<Vec2>,
    p_old: Vec<f64>,
    v_prev: Vec<Vec2>,
    p_prev: Vec<f64>,
}

impl FluidSolver {
    /// Seeds the cloud of a validated scene and builds the first mesh.
    pub fn new(
        cfg: FluidConfig,
        walls: &[WallConfig],
        gravity: [f64; 2],
    ) -> Result<Self, FluidError> {
        cfg.validate(walls)?;
        let gravity = Vec2::new(gravity[0], gravity[1]);
        let mut nodes = nodes::seed(&cfg, walls, gravity)?;
        let material = Material {
            density: cfg.density,
            viscosity: cfg.viscosity,
            bulk_modulus: cfg.bulk_modulus(),
        };
        let build = |nodes: &Nodes, wetting| {
            Mesh::build(
                nodes,
                cfg.spacing,
                cfg.remesh.alpha,
                up(gravity),
                wetting,
                None,
            )
        };
        let mut mesh = build(&nodes, None);
        let velocities: Vec<Vec2> = walls
            .iter()
            .map(|w| Vec2::new(w.velocity[0], w.velocity[1]))
            .collect();
        let contacts = up(gravity)
            .filter(|_| cfg.remesh.wall_contact_tracking)
            .map(|up| ContactTracker::new(&nodes, |w| velocities[w as usize] == Vec2::zeros(), up))
            .filter(|c| !c.is_empty());
        if let Some(c) = &contacts {
            // The seeded surface may meet a wall between two wall nodes (a region's vertex off
            // the wall, or a wall vertex near the surface).
            let (climbed, moved) = c.place(&mut nodes, &mesh, CONTACT_REACH * cfg.spacing);
            if moved {
                let wetted = merged(mesh.wetted.clone(), &climbed);
                let wetting = crate::mesh::Wetting {
                    previously_wetted: &wetted,
                    distance: None,
                    hysteresis: cfg.remesh.wall_contact_hysteresis,
                    any_node: false,
                    previously_in_mesh: &[],
                };
                mesh = build(&nodes, Some(wetting));
            }
        }
        let initial = cfg.initial_pressure;
        let mut solver = Self {
            material,
            gravity,
            walls: nodes::wall_segments(walls),
            wall_velocity: velocities,
            openings: walls
                .iter()
                .enumerate()
                .filter_map(|(w, c)| {
                    let polyline = c.polyline.iter().map(|p| Vec2::new(p[0], p[1])).collect();
                    Some((w as u16, c.opening?, polyline))
                })
                .collect(),
            mesh_positions: nodes.x.clone(),
            remesh_volume_drift: 0.0,
            contacts,
            nodes,
            mesh,
            t: 0.0,
            steps: 0,
            times: PhaseTimes::default(),
            velocity_solver: SpdSolver::default(),
            pressure_solver: SpdSolver::default(),
            coupled_solver: LdltSolver::default(),
            coupled_lu: LuSolver::default(),
            remesh_record: None,
            scratch: Scratch::default(),
            cfg,
        };
        if initial == crate::config::InitialPressure::Hydrostatic {
            solver.initial_static_pressure()?;
        }
        Ok(solver)
    }

    /// The pressure of the fluid at rest in its initial shape: Step 3 (Eq. 30a) with v = 0.
    /// Under a horizontal free surface this is p = −ρ g·depth (compression negative); for a
    /// column released at t = 0 (dam break) it is the pressure at the instant of release.
    fn initial_static_pressure(&mut self) -> Result<(), FluidError> {
        let dt = self.cfg.solver.dt_max;
        let mat = self.material;
        self.save_old_state();
        let dofs = DofMap::new(&self.nodes, &self.mesh);
        let geo = StepGeometry::new(&self.nodes.x, &self.mesh, &mat, dt);
        assembly::assemble_pressure_matrix(
            &self.mesh,
            &self.nodes.x,
            &geo,
            &dofs,
            &mat,
            dt,
            &mut self.scratch.hp,
        );
        let hp = self
            .pressure_solver
            .factor(&mut self.scratch.hp)
            .map_err(|e| FluidError::Factorization {
                matrix: "H_p",
                t: 0.0,
                detail: e.0,
            })?;
        let mut rhs = vec![0.0; dofs.n_pressure];
        assembly::pressure_rhs(
            &self.mesh,
            &geo,
            &dofs,
            &mat,
            dt,
            &self.iteration_state(self.gravity * mat.density, false),
            false,
            None,
            &mut rhs,
        );
        hp.solve_in_place(&mut rhs);
        for i in 0..self.nodes.len() {
            let d = dofs.pressure[i];
            self.nodes.p[i] = if d != NONE { rhs[d as usize] } else { 0.0 };
        }
        Ok(())
    }

    /// Node positions at the start of the last step (after its remesh), m.
    pub fn positions_at_step_start(&self) -> &[Vec2] {
        &self.scratch.x_old
    }

    /// The sparse solvers' counts, summed.
    pub fn factor_stats(&self) -> crate::linear::FactorStats {
        self.velocity_solver.stats
            + self.pressure_solver.stats
            + self.coupled_solver.stats
            + self.coupled_lu.stats
    }

    /// Fluid volume at the current positions, m²: the mesh's, and what the drops (fluid nodes in
    /// no element) carry.
    pub fn volume(&self) -> f64 {
        self.mesh_volume() + self.drop_volume()
    }

    /// Fluid volume of the current mesh at the current positions, m².
    pub fn mesh_volume(&self) -> f64 {
        self.mesh.volume(&self.nodes.x)
    }

    /// Fluid volume carried by the drops (fluid nodes in no element), m².
    pub fn drop_volume(&self) -> f64 {
        self.nodes.carried_volume.iter().sum()
    }

    /// Kinetic energy of the fluid, ½ Σ m_i |v_i|² with lumped nodal masses, J per m.
    pub fn kinetic_energy(&self) -> f64 {
        let (x, v) = (&self.nodes.x, &self.nodes.v);
        let rho = self.material.density;
        self.mesh
            .elements
            .iter()
            .map(|e| {
                let m = rho * signed_area(x, e) / 3.0;
                e.iter()
                    .map(|&i| 0.5 * m * v[i as usize].norm_squared())
                    .sum::<f64>()
            })
            .sum()
    }

    /// Kinetic energy of the P1 velocity field, ½ ρ ∫ |v|² dV = ½ vᵀ M0 v with the consistent
    /// mass of Box 1, J per m. It is below [`FluidSolver::kinetic_energy`] by
    /// ρ/8 Σ_e V_e Σ_i |v_i − v̄_e|², what lumping adds for the velocity's variation across each
    /// element.
    pub fn field_kinetic_energy(&self) -> f64 {
        let rho = self.material.density;
        self.mesh
            .elements
            .iter()
            .map(|e| TriangleState::of(&self.nodes, e).kinetic_energy(rho))
            .sum()
    }

    /// Potential energy of the mesh's fluid in gravity, −ρ ∫ g·x dV, J per m (zero at the origin).
    pub fn potential_energy(&self) -> f64 {
        let x = &self.nodes.x;
        let rho = self.material.density;
        self.mesh
            .elements
            .iter()
            .map(|e| {
                let centroid = e.iter().map(|&i| x[i as usize]).sum::<Vec2>() / 3.0;
                -rho * signed_area(x, e) * self.gravity.dot(&centroid)
            })
            .sum()
    }

    /// Advances one step of at most `dt_limit` seconds (the caller's end time or output time).
    pub fn step(&mut self, dt_limit: f64) -> Result<StepReport, FluidError> {
        self.step_coupled(dt_limit, &mut crate::coupling::NoCoupling)
    }

    /// [`FluidSolver::step`] with particles: `coupling` exchanges with them in every Newton
    /// iteration (Steps 5–7), and commits or rolls them back with the step.
    pub fn step_coupled(
        &mut self,
        dt_limit: f64,
        coupling: &mut dyn crate::coupling::Coupling,
    ) -> Result<StepReport, FluidError> {
        let mut report = StepReport {
            volume_before_remesh: self.volume(),
            ..Default::default()
        };
        let t0 = Instant::now();
        report.changes = self.remesh();
        report.volume_after_remesh = self.volume();
        report.momentum_after_remesh = self.fluid_momentum();
        let potential = self.potential_energy();
        report.energy_after_remesh = self.kinetic_energy() + potential;
        report.field_energy_after_remesh = self.field_kinetic_energy() + potential;
        self.times.remesh += t0.elapsed().as_secs_f64();

        let mut dt = self.time_step().min(dt_limit);
        self.save_old_state();
        for attempt in 0..MAX_ATTEMPTS {
            let it = crate::coupling::Iteration {
                step: self.steps,
                k: 0,
                t: self.t,
                dt,
            };
            let outcome = match self.newton_loop(dt, coupling, &mut report.momentum) {
                Ok(r) => self.check_step().map(|()| r),
                // A diverging iteration is a rejected attempt like a wall crossing: redo the step
                // with half the time step.
                Err(FluidError::NonFinite { what, .. }) => {
                    Err(format!("non-finite {what} in the Newton iteration"))
                }
                Err(e) => return Err(e),
            };
            match outcome {
                Ok((iterations, converged)) => {
                    report.t = self.t + dt;
                    report.dt = dt;
                    report.iterations = iterations;
                    report.converged = converged;
                    report.rejected = attempt;
                    coupling.accept(it)?;
                    self.t += dt;
                    self.steps += 1;
                    let measure =
                        self.remesh_record.is_some() && self.nodes.slip.iter().any(Option::is_some);
                    if measure {
                        (report.sliding.held, report.sliding.gravity_work) =
                            self.held_sliding_energy(dt);
                    }
                    let before = measure.then(|| self.field_kinetic_energy());
                    self.carry_sliding_velocities(dt);
                    report.sliding.carried =
                        before.map_or(0.0, |e| self.field_kinetic_energy() - e);
                    self.move_walls(dt);
                    self.commit_coupling_fields(dt);
                    report.volume = self.volume();
                    report.isolated = (0..self.nodes.len())
                        .filter(|&i| self.nodes.is_fluid(i) && !self.mesh.in_mesh[i])
                        .count();
                    return Ok(report);
                }
                Err(reason) => {
                    self.restore_old_state();
                    coupling.reject(it, &mut self.nodes)?;
                    if attempt + 1 == MAX_ATTEMPTS {
                        return Err(FluidError::StepFailed {
                            t: self.t,
                            attempts: MAX_ATTEMPTS,
                            dt,
                            reason,
                        });
                    }
                    dt *= 0.5;
                }
            }
        }
        unreachable!()
    }

    /// Section 10.1: node management, then Delaunay and the alpha shape, with the volume control.
    fn remesh(&mut self) -> NodeChanges {
        let h = self.cfg.spacing;
        let params = self.cfg.remesh;
        let mut changes = NodeChanges::default();
        // A wall that opens first gives up the segments its edge has passed, so that node
        // management measures distances to the wall as it now is.
        self.clip_opened_walls();
        // For the record: the old mesh at the new positions, before any node goes.
        let old_triangles = match &mut self.remesh_record {
            Some(record) => {
                *record = RemeshRecord::default();
                record::keyed(&self.nodes, &self.mesh.elements)
            }
            None => Vec::new(),
        };
        // The volume each node stands for: its nodal volume in the old mesh, or what it carries
        // as a drop.
        let mut stands_for = Vec::new();
        crate::coupling::node_volumes(&self.nodes, &self.mesh, &mut stands_for);
        for (i, v) in stands_for.iter_mut().enumerate() {
            if !self.mesh.in_mesh.get(i).copied().unwrap_or(false) {
                *v = self.nodes.carried_volume[i];
            }
        }
        let mut keep = node_management::removal_mask(
            &self.nodes,
            &self.mesh.on_surface,
            &self.walls,
            h,
            &params,
            up(self.gravity),
            &stands_for,
            &mut changes,
        );
        let freed = self.withdraw_opened_wall_nodes(&mut keep, &mut changes);
        let unchanged = keep.iter().all(|&k| k);
        if unchanged && self.mesh_is_current(h, &params) {
            changes.skipped = true;
            return changes;
        }
        // Its element indices are those of the mesh about to be replaced.
        self.nodes.drag_points.clear();
        // The volume control keeps the volume of mesh and drops at the new positions, less what
        // left the container, and prefers the old mesh's triangles (renumbered past the removed
        // nodes).
        let before = self.volume() - changes.outflow_volume;
        // The drift a remesh leaves: h², or less where h² is a large part of the water.
        let catch_up = (h * h).min(DRIFT_LIMIT_FRACTION * before.abs());
        let target = before - self.remesh_volume_drift.clamp(-catch_up, catch_up);
        let renumber = nodes::renumbering(&keep, &freed);
        let previous = previous_elements(&self.mesh.elements, &renumber);
        // The contact nodes slide after the target is taken: the control makes up their sliver.
        let climbed = match &self.contacts {
            Some(c) => c.place(&mut self.nodes, &self.mesh, CONTACT_REACH * h).0,
            None => Vec::new(),
        };
        let mut wetted = std::mem::take(&mut self.mesh.wetted);
        if !unchanged {
            let wall_numbering = self.nodes.retain(&keep, &freed);
            let freed_volumes: Vec<f64> = freed.iter().map(|&i| stands_for[i]).collect();
            let mut k = keep.iter();
            stands_for.retain(|_| *k.next().unwrap());
            stands_for.extend(freed_volumes);
            if let Some(new) = wall_numbering {
                // Wall nodes went: the wetted segments that remain, renumbered.
                wetted = nodes::renumber_pairs(&wetted, &new);
            }
        }
        let wetted = merged(wetted, &climbed);
        // Only `wetting_any_node` reads it.
        let mut previously_in_mesh = Vec::new();
        if params.wetting_any_node {
            previously_in_mesh.resize(self.nodes.len(), false);
            for &n in previous.iter().flatten() {
                if let Some(p) = previously_in_mesh.get_mut(n as usize) {
                    *p = true;
                }
            }
        }
        let wetting = Some(crate::mesh::Wetting {
            previously_wetted: &wetted,
            distance: (params.wetting_distance > 0.0).then_some(params.wetting_distance * h),
            hysteresis: params.wall_contact_hysteresis,
            any_node: params.wetting_any_node,
            previously_in_mesh: &previously_in_mesh,
        });
        let control = (params.volume_control_radius > 0.0).then_some(VolumeControl {
            target,
            tolerance: VOLUME_CONTROL_TOLERANCE * target.abs(),
            max_radius: params.volume_control_radius * h,
            reach_radius: params.volume_control_reach * h,
            previous: &previous,
            drops: &stands_for,
        });
        let build = |nodes: &Nodes| {
            Mesh::build(
                nodes,
                h,
                params.alpha,
                up(self.gravity),
                wetting,
                control.as_ref(),
            )
        };
        let mut mesh = build(&self.nodes);
        let meshed = self.remesh_record.as_mut().map(|record| {
            // The old triangles under the kept nodes' new numbers; those of removed nodes under
            // numbers no node has.
            let mut gone = self.nodes.len() as u32;
            let old: Vec<_> = old_triangles
                .into_iter()
                .map(|(k, s)| {
                    let mut r = k.map(|i| renumber[i as usize]);
                    if r.contains(&None) {
                        gone += 1;
                        r = [Some(gone), Some(gone), Some(gone)];
                    }
                    let mut r = r.map(Option::unwrap);
                    r.sort_unstable();
                    (r, s)
                })
                .collect();
            let meshed = record::keyed(&self.nodes, &mesh.elements);
            record.meshed = TriangleChanges::between(&old, &meshed);
            meshed
        });
        if node_management::insert_in_large_triangles(
            &mut self.nodes,
            &mesh,
            h,
            &params,
            &mut changes,
        ) {
            // The counts are those of the mesh kept (the first one only placed the new nodes).
            mesh = build(&self.nodes);
            if let (Some(record), Some(meshed)) = (self.remesh_record.as_mut(), meshed) {
                let rebuilt = record::keyed(&self.nodes, &mesh.elements);
                record.inserted = TriangleChanges::between(&meshed, &rebuilt);
            }
        }
        // A node that left the mesh carries its volume as a drop; one that re-entered gave its
        // volume back (the control counted it in the mesh's target).
        for i in 0..self.nodes.len() {
            self.nodes.carried_volume[i] = if self.nodes.is_fluid(i) && !mesh.in_mesh[i] {
                stands_for.get(i).copied().unwrap_or(0.0)
            } else {
                0.0
            };
        }
        changes.control = mesh.control;
        self.mesh = mesh;
        // A sliding wall node that no longer slides (dry, or where the surface meets the wall)
        // starts the step at the wall's velocity: its velocity at tⁿ enters the mid-step mass
        // balance, and its sliding speed would carry volume through the surface for one step.
        for i in 0..self.nodes.slip.len() {
            if let nodes::NodeKind::Wall(w) = self.nodes.kind[i] {
                if DofMap::sliding(&self.nodes, &self.mesh, i).is_none() {
                    self.nodes.v[i] = self.wall_velocity[w as usize];
                }
            }
        }
        // What the control could not catch up: beyond `catch_up`, the surface gives it back.
        let drift = self.remesh_volume_drift + self.volume() - before;
        if control.is_some() && params.volume_surface_correction && drift.abs() > catch_up {
            changes.surface_correction = crate::mesh::volume_control::displace_surface(
                &mut self.nodes,
                &self.mesh,
                &self.walls,
                -drift,
                SURFACE_CORRECTION_MAX_SHIFT * h,
            );
        }
        self.mesh_positions.clone_from(&self.nodes.x);
        self.remesh_volume_drift += self.volume() - before;
        changes
    }

    /// Is the mesh still the one a remesh would build? True when no node moved more than
    /// `skip_displacement · h` since it was built and no triangle needs a new node.
    fn mesh_is_current(&self, h: f64, params: &crate::config::RemeshParams) -> bool {
        let limit = params.skip_displacement * h;
        limit > 0.0
            && self.mesh_positions.len() == self.nodes.len()
            && self
                .mesh_positions
                .iter()
                .zip(&self.nodes.x)
                .all(|(a, b)| (a - b).norm() < limit)
            && !node_management::needs_insertion(&self.nodes, &self.mesh, h, params)
    }

    /// Remark 9: Δt = min(cfl · Δt_c, Δt_b, dt_max). The convective limit Δt_c is, by default,
    /// min_e l^e / |v|_e with |v|_e the largest nodal speed of element e (`courant =
    /// "per_element"`), or Remark 9 as printed, min_e l^e / max_i |v_i| (`"global"`); Δt_b lets
    /// no node travel more than `wall_step_fraction` of its distance to a wall it approaches.
    pub fn time_step(&self) -> f64 {
        let s = &self.cfg.solver;
        let (x, v) = (&self.nodes.x, &self.nodes.v);
        let mut dt = s.dt_max;
        let (mut l_min, mut speed_max) = (f64::INFINITY, 0.0_f64);
        for e in &self.mesh.elements {
            let speed = e.iter().map(|&i| v[i as usize].norm()).fold(0.0, f64::max);
            let l = 2.0 * signed_area(x, e).abs().sqrt();
            match s.courant {
                Courant::PerElement if speed > 0.0 => dt = dt.min(s.cfl * l / speed),
                Courant::PerElement => {}
                Courant::Global => (l_min, speed_max) = (l_min.min(l), speed_max.max(speed)),
            }
        }
        if speed_max > 0.0 {
            dt = dt.min(s.cfl * l_min / speed_max);
        }
        let reach = 2.0 * self.cfg.spacing;
        for i in 0..self.nodes.len() {
            if !self.nodes.is_fluid(i) {
                continue;
            }
            for w in &self.walls {
                let d = w.distance(x[i]);
                if d > reach + v[i].norm() * dt {
                    continue;
                }
                let approach =
                    -(v[i] - self.wall_velocity[w.wall as usize]).dot(&w.normal_towards(x[i]));
                if approach > 0.0 && d > 0.0 {
                    dt = dt.min(s.wall_step_fraction * d / approach);
                }
            }
        }
        dt
    }

    fn save_old_state(&mut self) {
        let s = &mut self.scratch;
        s.x_old.clone_from(&self.nodes.x);
        s.v_old.clone_from(&self.nodes.v);
        s.p_old.clone_from(&self.nodes.p);
    }

    fn restore_old_state(&mut self) {
        let s = &self.scratch;
        self.nodes.x.clone_from(&s.x_old);
        self.nodes.v.clone_from(&s.v_old);
        self.nodes.p.clone_from(&s.p_old);
    }

    /// Steps 1–8 of Section 9 for one time step of length `dt`. Returns the iteration count and
    /// whether Eq. (32) was met.
    fn newton_loop(
        &mut self,
        dt: f64,
        coupling: &mut dyn crate::coupling::Coupling,
        balance: &mut MomentumBalance,
    ) -> Result<(usize, bool), FluidError> {
        let mat = self.material;
        let params = self.cfg.solver;
        let dofs = DofMap::new(&self.nodes, &self.mesh);
        let geo = StepGeometry::new(&self.scratch.x_old, &self.mesh, &mat, dt);
        // n_f, f^pf and the drag tangent at tⁿ on this step's mesh, from the committed
        // particles: before the matrix, which holds the tangent.
        coupling.predict(
            crate::coupling::Iteration {
                step: self.steps,
                k: 0,
                t: self.t,
                dt,
            },
            &mut self.nodes,
            &self.mesh,
        )?;
        let mut factors = self.iteration_matrices(&dofs, &geo, dt)?;
        // The drag tangent the matrix was built with (see `Nodes::drag_points`).
        let mut tangent_used = drag_tangent_total(&self.nodes);

        // Initialize: ⁿ⁺¹(x, v, p)¹ = ⁿ(x, v, p); walls move with their prescribed velocity,
        // and a sliding wall node in the mesh starts from its tangential velocity at tⁿ.
        let n = self.nodes.len();
        let body_force = self.gravity * mat.density;
        for i in 0..n {
            if let nodes::NodeKind::Wall(w) = self.nodes.kind[i] {
                let wall = self.wall_velocity[w as usize];
                self.nodes.v[i] = match dofs.slide[i] {
                    None => wall,
                    Some(t) => wall + t * t.dot(&(self.scratch.v_old[i] - wall)),
                };
            }
        }
        let h = self.cfg.spacing;
        let g = self.gravity.norm().max(1e-12);
        let v_floor = 1e-6 * (g * h).sqrt();
        let p_floor = 1e-6 * mat.density * g * h;
        let has_v = |i: usize| dofs.velocity[i] != NONE;
        let has_p = |i: usize| dofs.pressure[i] != NONE;
        let v_old_norm = rms((0..n)
            .filter(|&i| has_v(i))
            .map(|i| self.scratch.v_old[i].norm_squared()));
        let p_old_norm = rms((0..n)
            .filter(|&i| has_p(i))
            .map(|i| self.scratch.p_old[i].powi(2)));

        let mut converged = false;
        let mut k = 0;
        while k < params.max_iterations {
            k += 1;
            self.scratch.v_prev.clone_from(&self.nodes.v);
            self.scratch.p_prev.clone_from(&self.nodes.p);
            // With particles, the drag tangent of the matrix is that of the committed particles
            // at tⁿ. When the particles' drag has changed a lot since (a cloud entering the
            // water) the iteration converges slowly; after a few iterations, refactor once with
            // the current tangent. The converged step does not depend on it.
            let tangent_now = drag_tangent_total(&self.nodes);
            if k == TANGENT_REFRESH_ITERATION
                && (tangent_now - tangent_used).abs() > 0.1 * tangent_used.max(tangent_now)
            {
                factors = self.iteration_matrices(&dofs, &geo, dt)?;
                tangent_used = tangent_now;
            }

            // Steps 1–3: velocities and pressures.
            match &factors {
                IterationFactors::Staggered { hv, hp } => {
                    self.velocity_then_pressure(&dofs, &geo, dt, body_force, hv, hp)
                }
                IterationFactors::Monolithic { a, surface_mean } => self.velocity_and_pressure(
                    &dofs,
                    &geo,
                    dt,
                    body_force,
                    a,
                    surface_mean.as_ref(),
                ),
            }
            // Nodes in no element fly ballistically: vⁿ + g Δt.
            for i in 0..n {
                if !has_v(i) && self.nodes.is_fluid(i) {
                    self.nodes.v[i] = self.scratch.v_old[i] + self.gravity * dt;
                }
                if !has_p(i) {
                    self.nodes.p[i] = 0.0;
                }
            }

            // Step 4: ⁿ⁺¹x^{k+1} = ⁿx + ½(ⁿ⁺¹v^{k+1} + ⁿv) Δt (Eq. 31a); wall nodes move with
            // their wall (a sliding node's tangential velocity is the fluid's there, not its own).
            for i in 0..n {
                self.nodes.x[i] = match self.nodes.kind[i] {
                    nodes::NodeKind::Wall(w) => {
                        self.scratch.x_old[i] + self.wall_velocity[w as usize] * dt
                    }
                    nodes::NodeKind::Fluid => {
                        self.scratch.x_old[i]
                            + (self.nodes.v[i] + self.scratch.v_old[i]) * (0.5 * dt)
                    }
                };
            }

            // Steps 5–7: the particles advance in the fluid of this iteration and return n_f and
            // f^pf per node (a fluid-only run holds them).
            let coupling_change = coupling.iterate(
                crate::coupling::Iteration {
                    step: self.steps,
                    k,
                    t: self.t,
                    dt,
                },
                &mut self.nodes,
                &self.mesh,
            )?;

            // Step 8: Eq. (32), relative to max(‖ⁿv‖, ‖ⁿ⁺¹v^{k+1}‖) with a floor far below any
            // physical scale, so that a fluid at rest converges (RMS norms over the unknowns).
            let (v, p) = (&self.nodes.v, &self.nodes.p);
            let (vp, pp) = (&self.scratch.v_prev, &self.scratch.p_prev);
            let dv = rms((0..n)
                .filter(|&i| has_v(i))
                .map(|i| (v[i] - vp[i]).norm_squared()));
            let dp = rms((0..n).filter(|&i| has_p(i)).map(|i| (p[i] - pp[i]).powi(2)));
            let v_norm = rms((0..n).filter(|&i| has_v(i)).map(|i| v[i].norm_squared()));
            let p_norm = rms((0..n).filter(|&i| has_p(i)).map(|i| p[i].powi(2)));
            if !(dv.is_finite() && dp.is_finite()) {
                return Err(FluidError::NonFinite {
                    what: "velocity or pressure",
                    t: self.t,
                });
            }
            if dv <= params.tolerance_velocity * v_old_norm.max(v_norm).max(v_floor)
                && dp <= params.tolerance_pressure * p_old_norm.max(p_norm).max(p_floor)
                && coupling_change <= params.tolerance_velocity
            {
                converged = true;
                break;
            }
        }
        *balance = self.momentum_balance(&geo, dt, body_force);
        Ok((k, converged))
    }

    /// ρ ∫ n_f v dV, lumped on the current configuration.
    fn fluid_momentum(&self) -> Vec2 {
        let mut volumes = Vec::new();
        crate::coupling::node_volumes(&self.nodes, &self.mesh, &mut volumes);
        let mut p = Vec2::zeros();
        for (j, &vol) in volumes.iter().enumerate() {
            p += self.nodes.v[j] * (self.material.density * vol * self.nodes.n_f[j]);
        }
        p
    }

    /// The fluid's momentum and the forces on it at the current iterate.
    fn momentum_balance(&self, geo: &StepGeometry, dt: f64, body_force: Vec2) -> MomentumBalance {
        let mut residual = Vec::new();
        let state = self.iteration_state(body_force, false);
        assembly::nodal_momentum_residual(
            &self.mesh,
            geo,
            &self.material,
            dt,
            &state,
            &mut residual,
        );
        let mut volumes = Vec::new();
        crate::coupling::node_volumes(&self.nodes, &self.mesh, &mut volumes);
        let mut b = MomentumBalance::default();
        for (j, &vol) in volumes.iter().enumerate() {
            let fluid = vol * self.nodes.n_f[j];
            b.fluid_momentum += self.nodes.v[j] * (self.material.density * fluid);
            b.fluid_weight += body_force * fluid;
            if !self.nodes.is_fluid(j) {
                b.wall_force += residual[j];
            }
        }
        b
    }

    /// Assembles and factors the iteration matrices on the geometry at tⁿ (Remark 5), once per
    /// step: H_v and H_p (staggered) or the coupled matrix (monolithic).
    fn iteration_matrices(
        &mut self,
        dofs: &DofMap,
        geo: &StepGeometry,
        dt: f64,
    ) -> Result<IterationFactors, FluidError> {
        let mat = self.material;
        let t = self.t;
        let ta = Instant::now();
        let x_old = &self.scratch.x_old;
        let factors = match self.cfg.solver.scheme {
            Scheme::Staggered => {
                assembly::assemble_velocity_matrix(
                    &self.mesh,
                    geo,
                    dofs,
                    &mat,
                    dt,
                    self.cfg.solver.theta,
                    &mut self.scratch.hv,
                );
                assembly::assemble_pressure_matrix(
                    &self.mesh,
                    x_old,
                    geo,
                    dofs,
                    &mat,
                    dt,
                    &mut self.scratch.hp,
                );
                self.times.assemble += ta.elapsed().as_secs_f64();
                let ts = Instant::now();
                let hv = self
                    .velocity_solver
                    .factor(&mut self.scratch.hv)
                    .map_err(|e| FluidError::Factorization {
                        matrix: "H_v",
                        t,
                        detail: e.0,
                    })?;
                let hp = self
                    .pressure_solver
                    .factor(&mut self.scratch.hp)
                    .map_err(|e| FluidError::Factorization {
                        matrix: "H_p",
                        t,
                        detail: e.0,
                    })?;
                self.times.solve += ts.elapsed().as_secs_f64();
                IterationFactors::Staggered { hv, hp }
            }
            Scheme::Monolithic => {
                let scale = self.pressure_row_scale();
                let fs = self.cfg.solver.free_surface_terms;
                let n = dofs.n_velocity + dofs.n_pressure;
                let (mesh, sc) = (&self.mesh, &mut self.scratch);
                let nodes = &self.nodes;
                let drag = (!nodes.drag_points.is_empty())
                    .then_some((&nodes.drag_points[..], &nodes.n_f[..]));
                let fill = |out: &mut dyn MatrixBuilder| {
                    out.reset(n);
                    assembly::coupled_matrix_entries(
                        mesh,
                        &sc.x_old,
                        geo,
                        dofs,
                        &mat,
                        dt,
                        scale,
                        fs,
                        drag,
                        |r, c, v| out.add(r, c, v),
                    );
                };
                // Symmetric quasi-definite → LDLᵀ; with the free-surface terms it is not
                // symmetric → LU.
                if fs {
                    fill(&mut sc.coupled_full);
                } else {
                    fill(&mut sc.coupled);
                }
                self.times.assemble += ta.elapsed().as_secs_f64();
                let ts = Instant::now();
                let a = if fs {
                    self.coupled_lu.factor(&self.scratch.coupled_full)
                } else {
                    self.coupled_solver.factor(&mut self.scratch.coupled)
                };
                let a = a.map_err(|e| FluidError::Factorization {
                    matrix: "[M0/dt+K, Q; Qt, -H_p]",
                    t,
                    detail: e.0,
                })?;
                let surface_mean = if self.cfg.solver.volume_neutral_surface {
                    self.surface_mean_term(dofs, geo, dt, scale, &a)
                        .map_err(|detail| FluidError::Factorization {
                            matrix: "[M0/dt+K, Q; Qt, -H_p]",
                            t,
                            detail,
                        })?
                } else {
                    None
                };
                self.times.solve += ts.elapsed().as_secs_f64();
                IterationFactors::Monolithic { a, surface_mean }
            }
        };
        self.scratch.r.resize(dofs.n_velocity, 0.0);
        self.scratch.rhs.resize(dofs.n_pressure, 0.0);
        Ok(factors)
    }

    /// The terms of `solver.volume_neutral_surface` for the coupled matrix `a` (see
    /// [`SurfaceMeans`]); `None` without a free surface.
    fn surface_mean_term(
        &mut self,
        dofs: &DofMap,
        geo: &StepGeometry,
        dt: f64,
        scale: f64,
        a: &Factor,
    ) -> Result<Option<SurfaceMeans>, String> {
        let x = &self.scratch.x_old;
        let bodies = assembly::SurfaceBodies::new(&self.mesh, &self.nodes, x, geo, dofs);
        let nv = dofs.n_velocity;
        let fs = self.cfg.solver.free_surface_terms;
        let count = bodies.weights.len();
        let (mut u, mut v) = (vec![Vec::new(); count], vec![Vec::new(); count]);
        for (c, (list, &total)) in bodies.weights.iter().zip(&bodies.totals).enumerate() {
            if total > 0.0 {
                let f = (scale / total).sqrt();
                let col: Vec<(usize, f64)> = list.iter().map(|&(d, w)| (nv + d, f * w)).collect();
                u[c].push(col.clone());
                v[c].push(col);
            }
        }
        if fs {
            let mut sums: Vec<std::collections::BTreeMap<usize, f64>> =
                vec![Default::default(); count];
            assembly::free_surface_tangent_entries(
                &self.mesh,
                x,
                geo,
                dofs,
                &self.material,
                dt,
                scale,
                |edge, _, col, value| {
                    *sums[bodies.body_of_edge[edge]].entry(col).or_default() += value;
                },
            );
            for (c, ((list, &total), sum)) in bodies
                .weights
                .iter()
                .zip(&bodies.totals)
                .zip(sums)
                .enumerate()
            {
                if total > 0.0 {
                    u[c].push(list.iter().map(|&(d, w)| (nv + d, -w / total)).collect());
                    v[c].push(sum.into_iter().collect());
                }
            }
        }
        let term = if u.iter().all(|cols| cols.is_empty()) {
            None
        } else {
            let mut block_of_unknown = vec![usize::MAX; nv + dofs.n_pressure];
            for (node, &b) in bodies.block_of_node.iter().enumerate() {
                if b == usize::MAX {
                    continue;
                }
                for a in 0..2 {
                    if let Some((d, _)) = dofs.component(node, a) {
                        block_of_unknown[d] = b;
                    }
                }
                if dofs.pressure[node] != NONE {
                    block_of_unknown[nv + dofs.pressure[node] as usize] = b;
                }
            }
            let m = if fs { 2 } else { 1 };
            Some(SurfaceMeans::new(u, v, m, &bodies, block_of_unknown, a)?)
        };
        self.scratch.surface_bodies = bodies;
        Ok(term)
    }

    /// r̄_m of the current iterate (Eq. 28b) into `scratch.r`; with `zero_pressure` without the
    /// Q p term (the monolithic scheme solves for p itself).
    fn momentum_residual(
        &mut self,
        dofs: &DofMap,
        geo: &StepGeometry,
        dt: f64,
        body_force: Vec2,
        zero_pressure: bool,
    ) {
        let mut r = std::mem::take(&mut self.scratch.r);
        let state = self.iteration_state(body_force, zero_pressure);
        assembly::momentum_residual(&self.mesh, geo, dofs, &self.material, dt, &state, &mut r);
        self.scratch.r = r;
    }

    /// The right-hand side of Step 3 (Eq. 30a) for the current iterate into `scratch.rhs`.
    fn pressure_rhs(&mut self, dofs: &DofMap, geo: &StepGeometry, dt: f64, body_force: Vec2) {
        let mut rhs = std::mem::take(&mut self.scratch.rhs);
        let fs = self.cfg.solver.free_surface_terms;
        let state = self.iteration_state(body_force, false);
        let neutral = self
            .cfg
            .solver
            .volume_neutral_surface
            .then_some(&self.scratch.surface_bodies);
        assembly::pressure_rhs(
            &self.mesh,
            geo,
            dofs,
            &self.material,
            dt,
            &state,
            fs,
            neutral,
            &mut rhs,
        );
        self.scratch.rhs = rhs;
    }

    /// Staggered Steps 1–3: H_v Δv = −r̄_m (Eq. 28a), v^{k+1} = v^k + Δv (Eq. 29a), then
    /// H_p p^{k+1} = M1 pⁿ/Δt + Qᵀ v^{k+1} + f_p (Eq. 30a).
    fn velocity_then_pressure(
        &mut self,
        dofs: &DofMap,
        geo: &StepGeometry,
        dt: f64,
        body_force: Vec2,
        hv: &Factor,
        hp: &Factor,
    ) {
        let ta = Instant::now();
        self.momentum_residual(dofs, geo, dt, body_force, false);
        self.times.assemble += ta.elapsed().as_secs_f64();
        let ts = Instant::now();
        let mut r = std::mem::take(&mut self.scratch.r);
        r.iter_mut().for_each(|x| *x = -*x);
        hv.solve_in_place(&mut r);
        self.times.solve += ts.elapsed().as_secs_f64();
        self.add_velocity_increments(dofs, &r);
        self.scratch.r = r;

        let ta = Instant::now();
        self.pressure_rhs(dofs, geo, dt, body_force);
        self.times.assemble += ta.elapsed().as_secs_f64();
        let ts = Instant::now();
        let mut rhs = std::mem::take(&mut self.scratch.rhs);
        hp.solve_in_place(&mut rhs);
        self.times.solve += ts.elapsed().as_secs_f64();
        self.set_pressures(dofs, &rhs);
        self.scratch.rhs = rhs;
    }

    /// Monolithic Steps 1–3: the velocity increments and the pressures from one coupled solve
    /// (see [`assembly::coupled_matrix_entries`]).
    fn velocity_and_pressure(
        &mut self,
        dofs: &DofMap,
        geo: &StepGeometry,
        dt: f64,
        body_force: Vec2,
        a: &Factor,
        surface_mean: Option<&SurfaceMeans>,
    ) {
        let ta = Instant::now();
        let nv = dofs.n_velocity;
        self.scratch.zeros.resize(self.nodes.len(), 0.0);
        self.momentum_residual(dofs, geo, dt, body_force, true);
        self.pressure_rhs(dofs, geo, dt, body_force);
        let scale = self.pressure_row_scale();
        let sc = &mut self.scratch;
        sc.coupled_rhs.clear();
        sc.coupled_rhs.extend(
            sc.r.iter()
                .map(|x| -x)
                .chain(sc.rhs.iter().map(|x| -scale * x)),
        );
        self.times.assemble += ta.elapsed().as_secs_f64();
        let ts = Instant::now();
        let mut b = std::mem::take(&mut self.scratch.coupled_rhs);
        a.solve_in_place(&mut b);
        if let Some(term) = surface_mean {
            term.correct(&mut b);
        }
        self.times.solve += ts.elapsed().as_secs_f64();
        self.add_velocity_increments(dofs, &b[..nv]);
        self.set_pressures(dofs, &b[nv..]);
        self.scratch.coupled_rhs = b;
    }

    /// 2 with the mid-step mass balance (see [`assembly::coupled_matrix_entries`]), else 1.
    fn pressure_row_scale(&self) -> f64 {
        match self.cfg.solver.mass_balance {
            MassBalance::MidStep => 2.0,
            MassBalance::Paper => 1.0,
        }
    }

    fn add_velocity_increments(&mut self, dofs: &DofMap, dv: &[f64]) {
        for (i, &d) in dofs.velocity.iter().enumerate() {
            if d == NONE {
                continue;
            }
            let d = d as usize;
            self.nodes.v[i] += match dofs.slide[i] {
                None => Vec2::new(dv[d], dv[d + 1]),
                Some(t) => t * dv[d],
            };
        }
    }

    fn set_pressures(&mut self, dofs: &DofMap, p: &[f64]) {
        for (i, &d) in dofs.pressure.iter().enumerate() {
            if d != NONE {
                self.nodes.p[i] = p[d as usize];
            }
        }
    }

    /// The fields an iteration reads; with `zero_pressure` the current pressure reads as 0
    /// (the monolithic scheme solves for the pressure itself).
    fn iteration_state(&self, body_force: Vec2, zero_pressure: bool) -> IterationState<'_> {
        IterationState {
            v_old: &self.scratch.v_old,
            p_old: &self.scratch.p_old,
            v: &self.nodes.v,
            p: if zero_pressure {
                &self.scratch.zeros
            } else {
                &self.nodes.p
            },
            x: &self.nodes.x,
            body_force,
            n_f: &self.nodes.n_f,
            n_f_old: &self.nodes.n_f_old,
            f_pf: &self.nodes.f_pf,
            x_old: &self.scratch.x_old,
            mid_step: self.cfg.solver.mass_balance == MassBalance::MidStep,
        }
    }

    /// Section 10.2: reject a step in which a fluid node crossed a wall or a fluid element
    /// turned inside out.
    fn check_step(&self) -> Result<(), String> {
        let (x0, x1) = (&self.scratch.x_old, &self.nodes.x);
        for i in 0..self.nodes.len() {
            if !self.nodes.is_fluid(i) {
                continue;
            }
            if let Some(w) = self.walls.iter().find(|w| w.crossed_by(x0[i], x1[i])) {
                return Err(format!(
                    "fluid node at ({:.5}, {:.5}) would cross wall {}",
                    x0[i].x, x0[i].y, w.wall
                ));
            }
        }
        if let Some(e) = self
            .mesh
            .elements
            .iter()
            .find(|e| signed_area(x1, e) <= 0.0)
        {
            let c = (x1[e[0] as usize] + x1[e[1] as usize] + x1[e[2] as usize]) / 3.0;
            return Err(format!("element at ({:.5}, {:.5}) would invert", c.x, c.y));
        }
        Ok(())
    }

    /// The walls that open (`WallConfig::opening`) at the time of this remesh keep only the
    /// segments, or parts of them, that their edge has not yet passed.
    fn clip_opened_walls(&mut self) {
        for (w, opening, polyline) in &self.openings {
            let open = opening.opened(self.t);
            if open <= 0.0 {
                continue;
            }
            self.walls.retain(|s| s.wall != *w);
            let mut start = 0.0;
            for seg in polyline.windows(2) {
                let len = (seg[1] - seg[0]).norm();
                if start + len > open {
                    let from = ((open - start) / len).max(0.0);
                    self.walls.push(WallSegment {
                        a: seg[0] + (seg[1] - seg[0]) * from,
                        b: seg[1],
                        wall: *w,
                    });
                }
                start += len;
            }
        }
    }

    /// The nodes of the walls that open that leave them in this remesh (`keep` false): those
    /// the wall's edge has passed by `remesh.wall_distance` h, so that a node that becomes a
    /// fluid node is not removed at once for being too close to the wall. Returns those of
    /// them that are in a fluid element, in order: they become fluid nodes (`Nodes::retain`);
    /// the others are removed. A node on another wall (the floor under a gate, which seeding
    /// gave to the wall listed first) stays.
    fn withdraw_opened_wall_nodes(
        &self,
        keep: &mut [bool],
        changes: &mut NodeChanges,
    ) -> Vec<usize> {
        let h = self.cfg.spacing;
        let margin = self.cfg.remesh.wall_distance * h;
        let mut freed = Vec::new();
        for (w, opening, polyline) in &self.openings {
            let open = opening.opened(self.t) - margin;
            if open <= 0.0 {
                continue;
            }
            for i in 0..self.nodes.len() {
                let x = self.nodes.x[i];
                let passed = self.nodes.kind[i] == nodes::NodeKind::Wall(*w)
                    && keep[i]
                    && along(polyline, x) < open;
                if passed
                    && !self
                        .walls
                        .iter()
                        .any(|s| s.wall != *w && s.distance(x) < SHARED_WALL_NODE * h)
                {
                    keep[i] = false;
                    if self.mesh.in_mesh[i] {
                        freed.push(i);
                        changes.opened_freed += 1;
                    } else {
                        changes.opened_removed += 1;
                    }
                }
            }
        }
        freed
    }

    /// [`SlidingEnergy::held`] and [`SlidingEnergy::gravity_work`] at the end of the Newton loop
    /// (positions restored exactly).
    fn held_sliding_energy(&mut self, dt: f64) -> ([f64; 2], f64) {
        let energies = |s: &Self| [s.field_kinetic_energy(), s.potential_energy()];
        let now = energies(self);
        let sliding: Vec<usize> = (0..self.nodes.len())
            .filter(|&i| DofMap::sliding(&self.nodes, &self.mesh, i).is_some())
            .collect();
        // V_i on the configuration at tⁿ, as the momentum balance's body force.
        std::mem::swap(&mut self.nodes.x, &mut self.scratch.x_old);
        let mut volumes = Vec::new();
        crate::coupling::node_volumes(&self.nodes, &self.mesh, &mut volumes);
        std::mem::swap(&mut self.nodes.x, &mut self.scratch.x_old);
        let held: Vec<Vec2> = sliding.iter().map(|&i| self.nodes.x[i]).collect();
        let mut gravity_work = 0.0;
        for &i in &sliding {
            let shift = (self.nodes.v[i] + self.scratch.v_old[i]) * (0.5 * dt);
            self.nodes.x[i] = self.scratch.x_old[i] + shift;
            gravity_work += self.material.density * volumes[i] * self.gravity.dot(&shift);
        }
        let moved = energies(self);
        for (&i, &x) in sliding.iter().zip(&held) {
            self.nodes.x[i] = x;
        }
        ([now[0] - moved[0], now[1] - moved[1]], gravity_work)
    }

    /// The sliding wall nodes take the velocity of the water that the step brought to them
    /// ([`Nodes::carry_sliding_velocities`]).
    fn carry_sliding_velocities(&mut self, dt: f64) {
        let sliding: Vec<Option<Vec2>> = (0..self.nodes.slip.len())
            .map(|i| DofMap::sliding(&self.nodes, &self.mesh, i))
            .collect();
        self.nodes
            .carry_sliding_velocities(&sliding, &self.wall_velocity, dt);
    }

    /// Moves the wall segments with their prescribed velocity (the wall nodes moved in Step 4).
    fn move_walls(&mut self, dt: f64) {
        for w in &mut self.walls {
            let shift = self.wall_velocity[w.wall as usize] * dt;
            w.a += shift;
            w.b += shift;
        }
    }

    /// On acceptance, the coupling fields at tⁿ⁺¹ become those at tⁿ of the next step, and
    /// D(ln n_f)/Dt of the step is kept for the next step's first iterate.
    fn commit_coupling_fields(&mut self, dt: f64) {
        let nodes = &mut self.nodes;
        for i in 0..nodes.len() {
            nodes.n_f_rate[i] = (nodes.n_f[i] / nodes.n_f_old[i]).ln() / dt;
        }
        nodes.n_f_old.clone_from(&nodes.n_f);
    }
}

/// Σ β of the particles' drag tangent.
fn drag_tangent_total(nodes: &Nodes) -> f64 {
    nodes.drag_points.iter().map(|p| p.beta).sum()
}

/// The Newton iteration at which a coupled step whose drag tangent has changed by more than 10%
/// since the matrix was built refactors it.
const TANGENT_REFRESH_ITERATION: usize = 3;

/// The volume control leaves a remesh's volume change alone below this fraction of the volume.
const VOLUME_CONTROL_TOLERANCE: f64 = 1e-5;

/// The largest drift from the fluid's volume that the remeshes leave, as a fraction of it,
/// where h² is more (a coarse mesh: h² is 0.125% of the dam break's water at a/20, 0.031% at
/// a/40). A remesh that finds a larger drift gives it back at once (the control's target, then
/// the surface correction), so this is also about what one remesh changes: half of the dam
/// break's bound for one remesh (0.1%). Measured at a/20, with a drift held to h² instead, two
/// contact triangles dropped in two steps (h²/2 each) left the water 0.119% short, and the
/// correction gave it back in one remesh.
const DRIFT_LIMIT_FRACTION: f64 = 5e-4;

/// The largest distance, × h, that one remesh moves the free surface to give back the remeshes'
/// drift (`remesh.volume_surface_correction`); what is left waits for the next remesh.
const SURFACE_CORRECTION_MAX_SHIFT: f64 = 0.1;

/// The elements of a mesh in the numbering `renumber` (of `nodes::renumbering`), without those
/// of removed nodes; each sorted, and sorted (the form `VolumeControl::previous` takes).
fn previous_elements(elements: &[[u32; 3]], renumber: &[Option<u32>]) -> Vec<[u32; 3]> {
    let mut out: Vec<[u32; 3]> = elements
        .iter()
        .filter_map(|t| {
            let mut s = [
                renumber[t[0] as usize]?,
                renumber[t[1] as usize]?,
                renumber[t[2] as usize]?,
            ];
            s.sort_unstable();
            Some(s)
        })
        .collect();
    out.sort_unstable();
    out
}

/// A wall node within this distance, × h, of another wall's segment is that wall's too (the
/// distance within which seeding merges the nodes of two walls, `nodes::seed`).
const SHARED_WALL_NODE: f64 = 0.25;

/// How far from a wall, × h, the surface node beside a contact node may be
/// ([`ContactTracker::place`]): about one spacing, with room for the flow's distortion.
const CONTACT_REACH: f64 = 1.5;

/// The union of two sorted lists of segments, sorted (`a` itself when `b` is empty, as it is
/// in every remesh without `wall_contact_tracking`).
fn merged(mut a: Vec<(u32, u32)>, b: &[(u32, u32)]) -> Vec<(u32, u32)> {
    if !b.is_empty() {
        a.extend_from_slice(b);
        a.sort_unstable();
        a.dedup();
    }
    a
}

/// The distance along `polyline` from its first vertex to the point of it nearest `x`.
fn along(polyline: &[Vec2], x: Vec2) -> f64 {
    let (mut best, mut at, mut start) = (f64::INFINITY, 0.0, 0.0);
    for seg in polyline.windows(2) {
        let d = seg[1] - seg[0];
        let len = d.norm();
        let s = ((x - seg[0]).dot(&d) / (len * len)).clamp(0.0, 1.0);
        let dist = (x - (seg[0] + d * s)).norm();
        if dist < best {
            (best, at) = (dist, start + s * len);
        }
        start += len;
    }
    at
}

/// Unit vector against gravity, if there is gravity.
fn up(gravity: Vec2) -> Option<Vec2> {
    let g = gravity.norm();
    (g > 0.0).then(|| -gravity / g)
}

fn rms(squares: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for q in squares {
        s += q;
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}
