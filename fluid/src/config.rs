//! The fluid part of a scene: material, geometry, solver and remeshing settings.
//!
//! Every field is documented in `cases/README.md`; this module is its source of truth.
//! Deserialisation rejects unknown fields (serde names the field), and [`FluidConfig::validate`]
//! rejects values that parse but make no physical sense, naming the field in the error.

use crate::error::FluidError;
use serde::{Deserialize, Serialize};

/// Fluid material, geometry and numerics of a scene (`[fluid]` and its sub-tables).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidConfig {
    /// Density ρ_f in kg/m³.
    pub density: f64,
    /// Dynamic viscosity μ in Pa·s.
    pub viscosity: f64,
    /// Bulk modulus κ = ρ c² in Pa. Give this or `sound_speed`, not both.
    #[serde(default)]
    pub bulk_modulus: Option<f64>,
    /// Speed of sound c in m/s; κ = ρ c². Give this or `bulk_modulus`.
    #[serde(default)]
    pub sound_speed: Option<f64>,
    /// Initial node spacing h in m; also the length scale of the alpha shape and node management.
    pub spacing: f64,
    /// Regions initially filled with fluid at rest.
    pub regions: Vec<Region>,
    /// Initial pressure: `"hydrostatic"` (each region's own column, p = ρ g·(depth), negative in
    /// compression as in the paper) or `"zero"`.
    #[serde(default)]
    pub initial_pressure: InitialPressure,
    /// Solver settings (`[fluid.solver]`).
    #[serde(default)]
    pub solver: SolverParams,
    /// Remeshing and node-management settings (`[fluid.remesh]`).
    #[serde(default)]
    pub remesh: RemeshParams,
}

/// A region of fluid: a rectangle or a polygon.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum Region {
    /// Axis-aligned rectangle with corners `min` and `max` in m.
    Rectangle {
        /// Lower-left corner [x, y] in m.
        min: [f64; 2],
        /// Upper-right corner [x, y] in m.
        max: [f64; 2],
    },
    /// Simple polygon, vertices in order (either orientation), in m.
    Polygon {
        /// Vertices [[x, y], ...] in m.
        vertices: Vec<[f64; 2]>,
    },
}

/// How the initial pressure field is set.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialPressure {
    /// p = ρ g·(y − y_top) of the region the node was seeded in (paper sign: negative = compression).
    #[default]
    Hydrostatic,
    /// p = 0 everywhere.
    Zero,
}

/// A wall: a polyline of fixed (or prescribed-velocity) nodes meshed together with the fluid.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    /// Vertices [[x, y], ...] of the polyline in m; nodes are placed along it at the fluid spacing.
    pub polyline: Vec<[f64; 2]>,
    /// Prescribed velocity [vx, vy] in m/s (default at rest).
    #[serde(default)]
    pub velocity: [f64; 2],
    /// The fluid's velocity condition at the wall: `"no_slip"` (the default; the wall nodes move
    /// with the wall) or `"slip"` (only the velocity normal to the wall is the wall's; the
    /// tangential one is an unknown, see [`crate::nodes::Nodes::slip`]).
    #[serde(default)]
    pub condition: WallCondition,
    /// The wall withdraws along itself from its first vertex (a gate lifted out of the water);
    /// `None` (the default): it stays whole. See [`Opening`].
    #[serde(default)]
    pub opening: Option<Opening>,
}

/// A wall at rest that withdraws along itself, from its first vertex, at a constant speed: the
/// part within `speed · (t − start)` of the first vertex, measured along the polyline, is no
/// longer wall. A vertical gate lifted out of the water is the wall from the floor up, opening
/// from the floor. Its nodes do not move: the wall's edge passes them, and each node it has
/// passed by `remesh.wall_distance` h (so that node management does not remove it at once for
/// being too close to the wall) leaves the wall at the next remesh. A node under water becomes
/// a fluid node where it stands, with the velocity it had (at rest, or its sliding velocity on
/// a slip wall) and its pressure, so the water beside the gate keeps its volume; a dry one is
/// removed. A gate whose nodes moved with it would carry the water beside it along, no-slip, or
/// as a slip wall from the ends of its sliding stretch (`velocity` in `cases/README.md`); a real
/// gate drags only its thin boundary layer. A node the wall shares
/// with another wall (the floor under the gate) stays.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Opening {
    /// Speed, m/s, at which the wall's edge recedes along the polyline from its first vertex.
    pub speed: f64,
    /// Time, s, at which it starts to recede.
    #[serde(default)]
    pub start: f64,
}

impl Opening {
    /// How much of the wall, m along the polyline from its first vertex, is open at time `t`.
    pub fn opened(&self, t: f64) -> f64 {
        self.speed * (t - self.start).max(0.0)
    }
}

/// The velocity condition of the fluid at a wall.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallCondition {
    /// v = v_wall: the wall nodes' velocity is prescribed.
    #[default]
    NoSlip,
    /// v·n = v_wall·n, the tangential velocity free (no shear stress from the wall): a wall node
    /// inside a straight stretch of the wall has one velocity unknown, along the wall, and stays
    /// where the wall takes it. Where the wall turns (a corner, a node shared with another wall
    /// at an angle) the node keeps the wall's velocity.
    Slip,
}

/// Numerical settings of the time integration and the Newton-type loop (Section 9).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverParams {
    /// Largest time step in s (Δt of Remark 9 is also bounded by this).
    pub dt_max: f64,
    /// Factor on the convective step limit of Remark 9 (see `courant`).
    pub cfl: f64,
    /// How the convective step limit is taken over the mesh: `"per_element"` (the smallest
    /// l^e / |v|_e over the elements, |v|_e the largest nodal speed of element e) or `"global"`
    /// (Remark 9 as printed: the smallest l^e of all elements over the largest nodal speed of the
    /// mesh, which is never larger).
    pub courant: Courant,
    /// Fraction of the distance to a wall that a node may travel in one step (Δt_b of Remark 9).
    pub wall_step_fraction: f64,
    /// Velocity tolerance e_v of Eq. (32).
    pub tolerance_velocity: f64,
    /// Pressure tolerance e_p of Eq. (32).
    pub tolerance_pressure: f64,
    /// Largest number of iterations of the Newton-type loop in one step.
    pub max_iterations: usize,
    /// θ of the bulk tangent matrix K_v, Eq. (28c), 0 < θ ≤ 1.
    pub theta: f64,
    /// How each iteration solves for velocity and pressure: `"monolithic"` (one coupled
    /// velocity–pressure solve per iteration) or `"staggered"` (the paper's Steps 1 and 3 with the
    /// bulk tangent K_v and `theta`). See the solver's module documentation for why the default
    /// is monolithic.
    pub scheme: Scheme,
    /// Where the volumetric strain rate ε_v of the mass balance is evaluated: `"mid_step"`
    /// (ε_v of the mean velocity ½(ⁿv + ⁿ⁺¹v) on the mid-step configuration, so that the element
    /// areas after the trapezoidal position update Eq. (31a) change exactly as the mass balance
    /// prescribes) or `"paper"` (ε_v of ⁿ⁺¹v on the configuration at tⁿ, Remark 5).
    pub mass_balance: MassBalance,
    /// Include the free-surface terms ρ Dv_n/Dt and 2μ ∂v_n/∂n of f_p (Box 1), evaluated from the
    /// previous iterate (Remark 3).
    pub free_surface_terms: bool,
    /// Take the net volume flux out of the FIC free-surface term: M_b (Box 1) acts on p − p̄_c,
    /// with p̄_c the M_b-weighted mean pressure of the free surface of each fluid body c, so that
    /// the term moves volume along a body's surface but creates or destroys none. Summed over a
    /// body's nodes, the mass balance of Box 1 changes its volume by Δt ∮ (2τ/h_n) p dΓ per step,
    /// a first-order leak in Δt (τ ≈ Δt/2ρ) on any surface whose pressure is not exactly zero;
    /// with this option and `mass_balance = "mid_step"` the solves change each body's volume only
    /// through compressibility and n_f (with `"paper"` the configuration error of Remark 5
    /// remains). The same is done to f_p's free-surface terms when `free_surface_terms` is on.
    /// `false` is Box 1 as printed. Monolithic scheme only (p̄_c is implicit: low-rank terms
    /// solved with the step's factorization).
    pub volume_neutral_surface: bool,
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            dt_max: 1e-3,
            cfl: 1.0,
            courant: Courant::PerElement,
            wall_step_fraction: 0.5,
            tolerance_velocity: 1e-3,
            tolerance_pressure: 1e-3,
            max_iterations: 20,
            theta: 1.0,
            scheme: Scheme::Monolithic,
            mass_balance: MassBalance::MidStep,
            free_surface_terms: false,
            volume_neutral_surface: true,
        }
    }
}

/// How the convective step limit of Remark 9 is taken over the mesh (see
/// [`SolverParams::courant`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Courant {
    /// min over elements e of l^e / |v|_e.
    PerElement,
    /// (min over elements of l^e) / (max over the mesh's nodes of |v|), Remark 9 as printed.
    Global,
}

/// The solution scheme of one Newton-type iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Velocity increments and pressures from one coupled (saddle-point) system per iteration.
    Monolithic,
    /// The paper's Step 1 (H_v with K_v) then Step 3 (H_p), one after the other.
    Staggered,
}

/// Where ε_v of the mass balance is evaluated (see [`SolverParams::mass_balance`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MassBalance {
    /// ε_v(½(ⁿv + ⁿ⁺¹v)) on ½(ⁿx + ⁿ⁺¹x).
    MidStep,
    /// ε_v(ⁿ⁺¹v) on ⁿx, as Remark 5 reads.
    Paper,
}

/// Remeshing settings (Section 10.1) and node management. Lengths are multiples of the spacing h.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RemeshParams {
    /// Alpha-shape parameter: a Delaunay triangle is fluid if its circumradius is at most α·h.
    pub alpha: f64,
    /// Two fluid nodes closer than this (× h) are merged into one.
    pub remove_distance: f64,
    /// A fluid node closer than this (× h) to a wall node is removed.
    pub wall_distance: f64,
    /// A node is inserted at the centroid of a fluid triangle whose circumradius exceeds this
    /// (× h); must be below `alpha`.
    pub insert_radius: f64,
    /// The remesh is skipped (mesh and numbering kept, so the symbolic factorization is reused)
    /// when no node moved more than this (× h) since the mesh was built and node management has
    /// nothing to do; 0 remeshes every step.
    pub skip_displacement: f64,
    /// A dry wall segment is wetted (a triangle of two wall nodes and a free-surface fluid node
    /// becomes fluid) only when the fluid node is within this distance (× h) of it; 0 wets any
    /// segment the alpha shape reaches. Otherwise, with `wetting_any_node`, it must exceed
    /// `wall_distance`, within which node management removes a fluid node before the alpha
    /// shape looks for one.
    pub wetting_distance: f64,
    /// The wetting distance applies to every fluid node of a contact triangle on dry wall, not
    /// only to free-surface ones: a dry floor-like segment is wetted (a triangle of it and a
    /// fluid node) only by a fluid node within `wetting_distance` of it, and a dry wall node (in
    /// no element and no wet segment of the previous mesh, and on no steep segment) only by a
    /// triangle with a fluid node within `wetting_distance` of it. Off (the default before
    /// e05fd53): a fluid node that the alpha triangles surround (as those reaching to the dry
    /// floor ahead of a surge's nose do) wets at any distance, and on the dam break the front
    /// node then has no observed order at T = 2 (validation/README.md, "The wetting rule's
    /// gap").
    pub wetting_any_node: bool,
    /// A contact triangle at a steep wall (more than 45° from horizontal) that was wet in the
    /// previous mesh stays fluid while it fails the projection test of the wall rules by less
    /// than this fraction of the edge length (see `mesh::alpha_shape`); 0 for none, at most 0.5.
    pub wall_contact_hysteresis: f64,
    /// Before each mesh build, the wall node where a free surface meets a steep wall at rest
    /// slides along the wall to the level of the surface node beside it, so that the surface
    /// can be level at the wall (see `mesh::wall_contact`). Off by default: it holds water at
    /// rest whose level lies between two wall nodes, but on the dam break the front a/10 deep
    /// then runs 4.3–6.7% slower than the experiment, 2.7–8.4 points slower than without it
    /// (validation/README.md, "Walls out of step"); false keeps the wall nodes where they were
    /// seeded.
    pub wall_contact_tracking: bool,
    /// Volume control (see `mesh::volume_control`): a remesh keeps the fluid volume by adding
    /// free-surface triangles with a circumradius up to this (× h, above `alpha`) or removing
    /// free-surface triangles; 0 turns it off.
    pub volume_control_radius: f64,
    /// Where no triangle up to `volume_control_radius` is left and volume is still missing, the
    /// volume control adds triangles with a circumradius up to this (× h, at least
    /// `volume_control_radius`). Measured on the dam break: with the reach equal to the radius
    /// (1.5), two runs in five met remeshes losing up to 0.1% that the control could not make
    /// up (the run-up leaving a wall, a plunging wave raining drops); with 2.0, none.
    pub volume_control_reach: f64,
    /// With the volume control on: when the remeshes have drifted from the fluid's volume by
    /// more than h², or 0.05% of the water where that is less (what the control catches up in
    /// one remesh), the free surface is moved along its outward normal by one common distance,
    /// at most 0.1 h per remesh, to give the drift back (see
    /// `mesh::volume_control::displace_surface`). A calm surface has no triangle for the
    /// control to add or remove, and a level going up and down a steep wall loses what the
    /// wall rules drop; measured on a sloshing tank, 1.6% in 3.4 periods without it
    /// (validation/README.md, "Sloshing tank"). False lets the drift stand.
    pub volume_surface_correction: bool,
    /// The velocity a node inserted in a large triangle starts with (see [`InsertVelocity`]).
    pub insert_velocity: InsertVelocity,
}

/// The velocity of a node inserted at a fluid triangle's centroid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InsertVelocity {
    /// The mean of the triangle's three nodes (the P1 field at the centroid), wall nodes
    /// included (default).
    Element,
    /// The mean of the triangle's fluid nodes only. Measured on the dam break
    /// (validation/README.md, "The whole run, by resolution"): the default's wall nodes start
    /// the nodes inserted beside a wall at a third or two thirds of the speed there, a drag on
    /// the first row of nodes that holds a sliver of water against the side wall (at a/40
    /// wholly, at a/80 in part). With this option the a/40 run has no sliver, but its last
    /// front node runs further ahead on the floor. A node inserted beside a wall at rest at
    /// its fluid nodes' full speed gives the element a divergence the mass balance must cancel,
    /// and the tip then outruns the ideal fluid's front: in 3 of 47 dam-break runs the water's
    /// kinetic energy passes what the fall can give.
    FluidNodes,
}

impl Default for RemeshParams {
    fn default() -> Self {
        Self {
            alpha: 1.2,
            remove_distance: 0.3,
            wall_distance: 0.3,
            insert_radius: 0.9,
            skip_displacement: 1e-3,
            wetting_distance: 0.5,
            wetting_any_node: true,
            wall_contact_hysteresis: 0.25,
            wall_contact_tracking: false,
            volume_control_radius: 1.5,
            volume_control_reach: 2.0,
            volume_surface_correction: true,
            insert_velocity: InsertVelocity::Element,
        }
    }
}

impl FluidConfig {
    /// The bulk modulus κ in Pa, from `bulk_modulus` or `sound_speed`.
    pub fn bulk_modulus(&self) -> f64 {
        match (self.bulk_modulus, self.sound_speed) {
            (Some(k), _) => k,
            (None, Some(c)) => self.density * c * c,
            (None, None) => f64::NAN,
        }
    }

    /// Checks every value that parses but is not physical; the error names the field.
    pub fn validate(&self, walls: &[WallConfig]) -> Result<(), FluidError> {
        let bad = |field: &str, reason: String| {
            Err(FluidError::InvalidField {
                field: format!("fluid.{field}"),
                reason,
            })
        };
        positive("fluid.density", self.density)?;
        non_negative("fluid.viscosity", self.viscosity)?;
        positive("fluid.spacing", self.spacing)?;
        match (self.bulk_modulus, self.sound_speed) {
            (Some(_), Some(_)) => {
                return bad(
                    "bulk_modulus",
                    "give either bulk_modulus or sound_speed, not both".into(),
                )
            }
            (None, None) => {
                return bad(
                    "bulk_modulus",
                    "missing: give bulk_modulus (Pa) or sound_speed (m/s)".into(),
                )
            }
            (Some(k), None) => positive("fluid.bulk_modulus", k)?,
            (None, Some(c)) => positive("fluid.sound_speed", c)?,
        }
        if self.regions.is_empty() {
            return bad("regions", "at least one fluid region is needed".into());
        }
        for (i, r) in self.regions.iter().enumerate() {
            let field = format!("fluid.regions[{i}]");
            match r {
                Region::Rectangle { min, max } => {
                    finite_all(&field, &[min[0], min[1], max[0], max[1]])?;
                    if max[0] - min[0] < self.spacing || max[1] - min[1] < self.spacing {
                        return Err(FluidError::InvalidField {
                            field,
                            reason: format!(
                                "rectangle {min:?}..{max:?} is smaller than one spacing h = {}",
                                self.spacing
                            ),
                        });
                    }
                }
                Region::Polygon { vertices } => {
                    if vertices.len() < 3 {
                        return Err(FluidError::InvalidField {
                            field,
                            reason: "a polygon needs at least 3 vertices".into(),
                        });
                    }
                    finite_all(
                        &field,
                        &vertices.iter().flatten().copied().collect::<Vec<_>>(),
                    )?;
                }
            }
        }
        let s = &self.solver;
        positive("fluid.solver.dt_max", s.dt_max)?;
        positive("fluid.solver.cfl", s.cfl)?;
        in_unit("fluid.solver.wall_step_fraction", s.wall_step_fraction)?;
        positive("fluid.solver.tolerance_velocity", s.tolerance_velocity)?;
        positive("fluid.solver.tolerance_pressure", s.tolerance_pressure)?;
        in_unit("fluid.solver.theta", s.theta)?;
        if s.max_iterations == 0 {
            return bad("solver.max_iterations", "must be at least 1".into());
        }
        if s.volume_neutral_surface && s.scheme == Scheme::Staggered {
            return bad(
                "solver.volume_neutral_surface",
                "needs scheme = \"monolithic\" (the staggered pressure solve alone cannot fix the surface's mean pressure); set it to false with the staggered scheme".into(),
            );
        }
        let m = &self.remesh;
        positive("fluid.remesh.alpha", m.alpha)?;
        non_negative("fluid.remesh.remove_distance", m.remove_distance)?;
        non_negative("fluid.remesh.wall_distance", m.wall_distance)?;
        positive("fluid.remesh.insert_radius", m.insert_radius)?;
        non_negative("fluid.remesh.skip_displacement", m.skip_displacement)?;
        non_negative("fluid.remesh.wetting_distance", m.wetting_distance)?;
        non_negative(
            "fluid.remesh.wall_contact_hysteresis",
            m.wall_contact_hysteresis,
        )?;
        if m.wall_contact_hysteresis > 0.5 {
            return bad(
                "remesh.wall_contact_hysteresis",
                format!(
                    "must be at most 0.5 (a fraction of the edge; beyond half an edge the triangle belongs to the next wall segment), got {}",
                    m.wall_contact_hysteresis
                ),
            );
        }
        if m.insert_radius >= m.alpha {
            return bad(
                "remesh.insert_radius",
                format!(
                    "must be below remesh.alpha = {} (a triangle must be refined before the alpha shape drops it)",
                    m.alpha
                ),
            );
        }
        non_negative(
            "fluid.remesh.volume_control_radius",
            m.volume_control_radius,
        )?;
        if m.volume_control_radius > 0.0 && m.volume_control_radius <= m.alpha {
            return bad(
                "remesh.volume_control_radius",
                format!(
                    "must be above remesh.alpha = {} (it adds triangles the alpha shape left out), or 0 to turn the volume control off",
                    m.alpha
                ),
            );
        }
        if m.volume_control_radius > 0.0
            && !(m.volume_control_reach.is_finite()
                && m.volume_control_reach >= m.volume_control_radius)
        {
            return bad(
                "remesh.volume_control_reach",
                format!(
                    "must be a finite multiple of h at least remesh.volume_control_radius = {}, got {}",
                    m.volume_control_radius, m.volume_control_reach
                ),
            );
        }
        if m.wetting_any_node && m.wetting_distance > 0.0 && m.wetting_distance <= m.wall_distance {
            return bad(
                "remesh.wetting_distance",
                format!(
                    "must be 0 or above remesh.wall_distance = {}, got {}: node management removes every fluid node within wall_distance of a wall before the alpha shape, so only a node inserted in the same remesh could wet a dry floor (on the dam break at a/80, 0.25 holds the front back by 0.75 a at T = 2); with remesh.wetting_any_node = false the check does not apply",
                    m.wall_distance, m.wetting_distance
                ),
            );
        }
        if m.remove_distance >= 0.5 * m.insert_radius {
            return bad(
                "remesh.remove_distance",
                "must be below half of remesh.insert_radius, or inserted nodes are removed again"
                    .into(),
            );
        }
        for (i, w) in walls.iter().enumerate() {
            let field = format!("walls[{i}].polyline");
            if w.polyline.len() < 2 {
                return Err(FluidError::InvalidField {
                    field,
                    reason: "a wall polyline needs at least 2 vertices".into(),
                });
            }
            finite_all(
                &field,
                &w.polyline.iter().flatten().copied().collect::<Vec<_>>(),
            )?;
            finite_all(&format!("walls[{i}].velocity"), &w.velocity)?;
            if let Some(o) = &w.opening {
                positive(&format!("walls[{i}].opening.speed"), o.speed)?;
                non_negative(&format!("walls[{i}].opening.start"), o.start)?;
                let refuse = |reason: &str| {
                    Err(FluidError::InvalidField {
                        field: format!("walls[{i}].opening"),
                        reason: reason.into(),
                    })
                };
                if w.velocity != [0.0, 0.0] {
                    return refuse("a wall that opens must be at rest (velocity [0, 0]); its edge, not its nodes, moves");
                }
                if m.wall_contact_tracking {
                    return refuse("does not work with remesh.wall_contact_tracking (the tracker keeps every wall node for the whole run); set it to false");
                }
            }
            for (k, seg) in w.polyline.windows(2).enumerate() {
                let len =
                    ((seg[1][0] - seg[0][0]).powi(2) + (seg[1][1] - seg[0][1]).powi(2)).sqrt();
                if len == 0.0 {
                    return Err(FluidError::InvalidField {
                        field: field.clone(),
                        reason: format!("segment {k} has zero length"),
                    });
                }
            }
        }
        Ok(())
    }
}

fn finite_all(field: &str, values: &[f64]) -> Result<(), FluidError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(FluidError::InvalidField {
            field: field.to_string(),
            reason: format!("{v} is not a finite number"),
        }),
        None => Ok(()),
    }
}

/// Errors unless `value` is finite and > 0.
pub fn positive(field: &str, value: f64) -> Result<(), FluidError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(FluidError::InvalidField {
            field: field.to_string(),
            reason: format!("must be a positive number, got {value}"),
        })
    }
}

fn non_negative(field: &str, value: f64) -> Result<(), FluidError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(FluidError::InvalidField {
            field: field.to_string(),
            reason: format!("must be a non-negative number, got {value}"),
        })
    }
}

fn in_unit(field: &str, value: f64) -> Result<(), FluidError> {
    if value.is_finite() && value > 0.0 && value <= 1.0 {
        Ok(())
    } else {
        Err(FluidError::InvalidField {
            field: field.to_string(),
            reason: format!("must be in (0, 1], got {value}"),
        })
    }
}
