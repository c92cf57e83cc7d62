//! Fluid-to-particle forces as plain functions of particle and fluid quantities (Section 4 of
//! the paper, Eqs. 12, 13, 16, 17), ready for the coupling.
//!
//! - [`self_weight`] (Eq. 13);
//! - [`buoyancy`]: Ω ∇p (Eq. 16, pressure positive in tension as the paper, so ∇p points up in
//!   water at rest) or Archimedes' −ρ_f Ω g;
//! - [`drag`]: Di Felice's hindered drag with χ(Re), in three named closures ([`DragClosure`]).
//!
//! **Drag area.** The paper writes f_d = ½ ρ_f A C_d |u| u with A the particle *surface*
//! (4πr², or 2πr per unit length). We use the *projected* area (πr², or 2r per unit length) with
//! the standard correlations, which is the same force for C_d,paper = C_d · (projected /
//! surface) = C_d/4 (sphere) or C_d/π (disc).
//!
//! **Closures** (FACTS.md, "a convention trap"; Zhou et al. 2010 models A and B). With the slip
//! u = v_f − v_p, the superficial slip n_f u, and Re = ρ_f d n_f |u| / μ:
//! f_d0 = ½ ρ_f C_d(Re) A |n_f u| (n_f u), and
//! - [`DragClosure::Consistent`] (default): F_d = f_d0 n_f^(−χ), with buoyancy Ω ∇p;
//! - [`DragClosure::PaperLiteral`]: F_d = f_d0 n_f^(−(χ+1)) with Ω ∇p (Eq. 17 with Eq. 16; this
//!   counts the drag-induced part of ∇p twice);
//! - [`DragClosure::Archimedes`]: F_d = f_d0 n_f^(−(χ+1)) with hydrostatic buoyancy.
//!
//! At n_f = 1 all three are the single-particle drag ½ ρ_f C_d A |u| u.

use serde::{Deserialize, Serialize};

/// Self-weight (Eq. 13): ρ_p Ω g, with g the gravity vector.
pub fn self_weight<const D: usize>(density: f64, volume: f64, gravity: [f64; D]) -> [f64; D] {
    gravity.map(|g| density * volume * g)
}

/// How buoyancy is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Buoyancy {
    /// Ω ∇p (Eq. 16), with the mixture pressure of the fluid solver.
    PressureGradient,
    /// Archimedes: −ρ_f Ω g.
    Hydrostatic,
}

/// Buoyancy on a particle of volume Ω: Ω ∇p, or −ρ_f Ω g.
pub fn buoyancy<const D: usize>(
    kind: Buoyancy,
    volume: f64,
    grad_p: [f64; D],
    fluid_density: f64,
    gravity: [f64; D],
) -> [f64; D] {
    match kind {
        Buoyancy::PressureGradient => grad_p.map(|g| volume * g),
        Buoyancy::Hydrostatic => gravity.map(|g| -fluid_density * volume * g),
    }
}

/// The drag closures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DragClosure {
    /// f_d0 n_f^(−χ) with Ω ∇p buoyancy.
    #[default]
    Consistent,
    /// f_d0 n_f^(−(χ+1)) with Ω ∇p buoyancy: the paper's Eq. 17 with Eq. 16, literally.
    PaperLiteral,
    /// f_d0 n_f^(−(χ+1)) with hydrostatic buoyancy.
    Archimedes,
}

impl DragClosure {
    /// The buoyancy this closure pairs with.
    pub fn buoyancy(self) -> Buoyancy {
        match self {
            DragClosure::Consistent | DragClosure::PaperLiteral => Buoyancy::PressureGradient,
            DragClosure::Archimedes => Buoyancy::Hydrostatic,
        }
    }

    /// The exponent of n_f multiplying f_d0.
    pub fn exponent(self, chi: f64) -> f64 {
        match self {
            DragClosure::Consistent => -chi,
            DragClosure::PaperLiteral | DragClosure::Archimedes => -(chi + 1.0),
        }
    }
}

/// Di Felice's (1994) exponent χ = 3.7 − 0.65 exp(−(1.5 − log₁₀ Re)² / 2).
pub fn di_felice_chi(re: f64) -> f64 {
    if re <= 0.0 {
        // The limit Re → 0: the exponential vanishes.
        return 3.7;
    }
    chi_of_ln(re.ln())
}

/// χ from ln Re. The drag law evaluates every power through ln Re, computed once: the fluid
/// forces are most of a coupled DEM sub-step (measured on `suspension_10k.toml`: `pow`, `exp`
/// and `log10` took two thirds of the DEM's time).
#[inline]
fn chi_of_ln(ln_re: f64) -> f64 {
    let l = 1.5 - ln_re * std::f64::consts::LOG10_E;
    3.7 - 0.65 * (-0.5 * l * l).exp()
}

/// Drag coefficient of a sphere on its projected area, Schiller & Naumann (1933):
/// C_d = 24/Re (1 + 0.15 Re^0.687) for Re ≤ 1000, 0.44 above.
pub fn cd_sphere(re: f64) -> f64 {
    cd_sphere_of(re, re.ln())
}

/// [`cd_sphere`] with ln Re given.
#[inline]
fn cd_sphere_of(re: f64, ln_re: f64) -> f64 {
    if re <= 1000.0 {
        24.0 / re * (1.0 + 0.15 * (0.687 * ln_re).exp())
    } else {
        0.44
    }
}

/// Drag coefficient of a circular cylinder across the flow, per unit length on its projected
/// width 2r, Sucker & Brauer (1975), valid for 1e-4 < Re < 2e5:
/// C_d = 1.18 + 6.8 Re^−0.89 + 1.96 Re^−0.5 − 4e−4 Re / (1 + 3.64e−7 Re²).
pub fn cd_cylinder(re: f64) -> f64 {
    cd_cylinder_of(re, re.ln())
}

/// [`cd_cylinder`] with ln Re given.
#[inline]
fn cd_cylinder_of(re: f64, ln_re: f64) -> f64 {
    1.18 + 6.8 * (-0.89 * ln_re).exp() + 1.96 / re.sqrt() - 4e-4 * re / (1.0 + 3.64e-7 * re * re)
}

/// Terminal velocity of a single disc (2D, per unit length) of radius `r` and density `rho_p`
/// settling in fluid of density `rho_f` and viscosity `mu` under gravity `g`, by the
/// Sucker–Brauer drag on its projected width: (ρ_p − ρ_f) g π r² = ½ ρ_f C_d(Re) 2r u², solved
/// by fixed-point iteration (the reference the coupled single-disc checks compare with).
pub fn disc_terminal_velocity(r: f64, rho_p: f64, rho_f: f64, mu: f64, g: f64) -> f64 {
    let mut u: f64 = 0.1;
    for _ in 0..100 {
        let re = rho_f * u * 2.0 * r / mu;
        let cd = cd_cylinder(re);
        u = ((rho_p - rho_f) * g * std::f64::consts::PI * r / (rho_f * cd)).sqrt();
    }
    u
}

/// What the drag law needs to know about the fluid at the particle centre.
#[derive(Debug, Clone, Copy)]
pub struct FluidAtParticle<const D: usize> {
    /// Fluid velocity v_f, m/s.
    pub velocity: [f64; D],
    /// Fluid volume fraction n_f (0 < n_f ≤ 1).
    pub fraction: f64,
    /// Fluid density ρ_f, kg/m³.
    pub density: f64,
    /// Dynamic viscosity μ, Pa s.
    pub viscosity: f64,
}

/// The drag force on a particle of radius r moving at `v` (D = 2: a disc, per unit length,
/// with [`cd_cylinder`]; D = 3: a sphere with [`cd_sphere`]). Zero at zero slip.
pub fn drag<const D: usize>(
    closure: DragClosure,
    radius: f64,
    v: [f64; D],
    fluid: &FluidAtParticle<D>,
) -> [f64; D] {
    let mut slip = [0.0; D];
    for k in 0..D {
        slip[k] = fluid.velocity[k] - v[k];
    }
    let speed = slip.iter().map(|s| s * s).sum::<f64>().sqrt();
    if speed == 0.0 {
        return [0.0; D];
    }
    let nf = fluid.fraction;
    let superficial = nf * speed;
    let re = fluid.density * 2.0 * radius * superficial / fluid.viscosity;
    let ln_re = re.ln();
    let (cd, area) = if D == 2 {
        (cd_cylinder_of(re, ln_re), 2.0 * radius)
    } else {
        (
            cd_sphere_of(re, ln_re),
            std::f64::consts::PI * radius * radius,
        )
    };
    let chi = chi_of_ln(ln_re);
    // f_d0 = ½ ρ_f C_d A |n_f u| n_f u, then the closure's power of n_f.
    let power = if nf == 1.0 {
        1.0
    } else {
        (closure.exponent(chi) * nf.ln()).exp()
    };
    let scale = 0.5 * fluid.density * cd * area * superficial * nf * power;
    slip.map(|s| scale * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi_and_drag_coefficients_by_hand() {
        // χ(Re = 10^1.5) = 3.7 − 0.65 = 3.05 exactly; Re → 0 and large Re give 3.7.
        assert!((di_felice_chi(10f64.powf(1.5)) - 3.05).abs() < 1e-12);
        assert!((di_felice_chi(1e-8) - 3.7).abs() < 1e-9);
        // Schiller–Naumann at Re = 1: 24 · 1.15 = 27.6; at Re = 100: 0.24 (1 + 0.15 · 100^0.687).
        assert!((cd_sphere(1.0) - 27.6).abs() < 1e-12);
        let r100 = 0.24 * (1.0 + 0.15 * 100f64.powf(0.687));
        assert!((cd_sphere(100.0) - r100).abs() < 1e-12 && (r100 - 1.0910).abs() < 1e-3);
        // Sucker–Brauer at Re = 1: 1.18 + 6.8 + 1.96 − 4e-4/(1 + 3.64e-7) = 9.9396.
        assert!((cd_cylinder(1.0) - 9.939_6).abs() < 1e-6);
    }

    #[test]
    fn drag_closures_by_hand() {
        // A 1 mm sphere held in water moving up at 0.01 m/s, n_f = 0.8.
        let fluid = FluidAtParticle {
            velocity: [0.0, 0.0, 0.01],
            fraction: 0.8,
            density: 1000.0,
            viscosity: 1e-3,
        };
        let r = 0.5e-3;
        // Re = 1000 · 1e-3 · 0.8 · 0.01 / 1e-3 = 8.
        let re: f64 = 8.0;
        let cd = 24.0 / re * (1.0 + 0.15 * re.powf(0.687));
        let chi = 3.7 - 0.65 * (-0.5 * (1.5 - re.log10()).powi(2)).exp();
        let f0 = 0.5 * 1000.0 * cd * std::f64::consts::PI * r * r * (0.8f64 * 0.01).powi(2);
        let consistent = drag(DragClosure::Consistent, r, [0.0; 3], &fluid);
        assert!((consistent[2] - f0 * 0.8f64.powf(-chi)).abs() < 1e-15);
        assert_eq!(consistent[0], 0.0);
        let literal = drag(DragClosure::PaperLiteral, r, [0.0; 3], &fluid);
        assert!((literal[2] - f0 * 0.8f64.powf(-chi - 1.0)).abs() < 1e-15);
        // The particle moving with the fluid feels nothing; a particle at n_f = 1 feels the
        // single-sphere drag whatever the closure.
        assert_eq!(
            drag(DragClosure::Consistent, r, [0.0, 0.0, 0.01], &fluid),
            [0.0; 3]
        );
        let alone = FluidAtParticle {
            fraction: 1.0,
            ..fluid
        };
        let f1 = drag(DragClosure::Archimedes, r, [0.0; 3], &alone)[2];
        let cd10 = cd_sphere(10.0);
        assert!((f1 - 0.5 * 1000.0 * cd10 * std::f64::consts::PI * r * r * 1e-4).abs() < 1e-15);
    }

    #[test]
    fn buoyancy_of_a_disc_at_rest_balances_archimedes() {
        // Water at rest, p = −ρ g depth (tension positive): ∇p = (0, ρ g) points up.
        let volume = std::f64::consts::PI * 1e-6;
        let g = [0.0, -9.81];
        let a = buoyancy(Buoyancy::PressureGradient, volume, [0.0, 9810.0], 1000.0, g);
        let b = buoyancy(Buoyancy::Hydrostatic, volume, [0.0, 0.0], 1000.0, g);
        assert!((a[1] - b[1]).abs() < 1e-18 && a[1] > 0.0);
        assert_eq!(self_weight(2500.0, volume, g)[1], -2500.0 * volume * 9.81);
    }
}

/// The fluid held at each particle over a coupled step (what the fluid process sent).
#[derive(Debug, Clone)]
pub struct FluidSeen<S: crate::Space> {
    /// Fluid velocity at the centre, m/s.
    pub velocity: Vec<S::Vector>,
    /// Pressure gradient at the centre, Pa/m.
    pub grad_p: Vec<S::Vector>,
    /// Fluid volume fraction at the centre.
    pub fraction: Vec<f64>,
    /// The free surface near the particle as a half-plane (a half-space in 3D), `normal` out
    /// of the fluid: a point x lies `offset − normal·x` below it. Buoyancy and drag are scaled
    /// by the share of the particle below it ([`FluidSeen::submerged`]), evaluated at the
    /// particle's position of each sub-step, so a particle that enters or leaves the water
    /// within a step feels the fluid from the moment it does. Far from the surface the normal is
    /// zero and the offset +∞ (in the fluid) or −∞ (out of its reach).
    pub surface_normal: Vec<S::Vector>,
    /// See `surface_normal`, m.
    pub surface_offset: Vec<f64>,
}

impl<S: crate::Space> FluidSeen<S> {
    /// Share of particle `i`, of radius `r` and centre `x`, in the fluid.
    #[inline]
    pub fn submerged(&self, i: usize, x: S::Vector, r: f64) -> f64 {
        let offset = self.surface_offset[i];
        if offset == f64::INFINITY {
            return 1.0;
        }
        if offset == f64::NEG_INFINITY {
            return 0.0;
        }
        S::submerged_fraction(offset - S::dot(self.surface_normal[i], x), r)
    }
}

/// Everything the DEM needs to apply fluid forces during its sub-steps.
#[derive(Debug, Clone)]
pub struct FluidForcing<S: crate::Space> {
    /// The drag closure (and with it the buoyancy).
    pub closure: DragClosure,
    /// Fluid density, kg/m³.
    pub density: f64,
    /// Dynamic viscosity, Pa s.
    pub viscosity: f64,
    /// The fluid at each particle.
    pub seen: FluidSeen<S>,
}

impl<S: crate::Space> FluidForcing<S> {
    /// Forcing for `n` particles, all outside the fluid until fields arrive.
    pub fn new(closure: DragClosure, density: f64, viscosity: f64, n: usize) -> Self {
        FluidForcing {
            closure,
            density,
            viscosity,
            seen: FluidSeen {
                velocity: vec![S::zero(); n],
                grad_p: vec![S::zero(); n],
                fraction: vec![1.0; n],
                surface_normal: vec![S::zero(); n],
                surface_offset: vec![f64::NEG_INFINITY; n],
            },
        }
    }

    /// (drag, buoyancy, drag coefficient |F_d| / |slip|) on particle `i` of radius `r` at `x`
    /// moving at `v`, under `gravity`.
    pub fn forces(
        &self,
        i: usize,
        r: f64,
        x: S::Vector,
        v: S::Vector,
        gravity: S::Vector,
    ) -> (S::Vector, S::Vector, f64) {
        let submerged = self.seen.submerged(i, x, r);
        if submerged <= 0.0 {
            return (S::zero(), S::zero(), 0.0);
        }
        let fluid_v = self.seen.velocity[i];
        let volume = S::volume(r);
        let kind = self.closure.buoyancy();
        let mut d = S::zero();
        let mut b = S::zero();
        if S::DIM == 2 {
            let f = FluidAtParticle::<2> {
                velocity: [fluid_v[0], fluid_v[1]],
                fraction: self.seen.fraction[i],
                density: self.density,
                viscosity: self.viscosity,
            };
            let dv = drag(self.closure, r, [v[0], v[1]], &f);
            let g = self.seen.grad_p[i];
            let bv = buoyancy(
                kind,
                volume,
                [g[0], g[1]],
                self.density,
                [gravity[0], gravity[1]],
            );
            for k in 0..2 {
                d[k] = dv[k];
                b[k] = bv[k];
            }
        } else {
            let f = FluidAtParticle::<3> {
                velocity: [fluid_v[0], fluid_v[1], fluid_v[2]],
                fraction: self.seen.fraction[i],
                density: self.density,
                viscosity: self.viscosity,
            };
            let dv = drag(self.closure, r, [v[0], v[1], v[2]], &f);
            let g = self.seen.grad_p[i];
            let bv = buoyancy(
                kind,
                volume,
                [g[0], g[1], g[2]],
                self.density,
                [gravity[0], gravity[1], gravity[2]],
            );
            for k in 0..3 {
                d[k] = dv[k];
                b[k] = bv[k];
            }
        }
        d *= submerged;
        b *= submerged;
        let slip = S::norm2(fluid_v - v).sqrt();
        let beta = if slip > 0.0 {
            S::norm2(d).sqrt() / slip
        } else {
            0.0
        };
        (d, b, beta)
    }
}
