//! Materials and the pair coefficients the contact laws read.

use serde::{Deserialize, Serialize};

/// A particle (or wall) material.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name that particles and walls refer to.
    pub name: String,
    /// Density ρ, kg/m³.
    pub density: f64,
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Poisson's ratio ν (−1 < ν < 0.5).
    pub poisson_ratio: f64,
    /// Coefficient of restitution e of a normal impact (0 < e ≤ 1).
    pub restitution: f64,
    /// Coulomb friction coefficient μ (macroscopic particles only).
    #[serde(default)]
    pub friction: f64,
    /// Rolling-resistance coefficient μ_r (constant directional torque; 0 switches it off).
    #[serde(default)]
    pub rolling_friction: f64,
}

/// Coefficients of one pair of materials, as LIGGGHTS' `global_properties.cpp` builds them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairCoefficients {
    /// Effective Young's modulus Y* = 1 / ((1 − ν₁²)/E₁ + (1 − ν₂²)/E₂).
    pub y_eff: f64,
    /// Effective shear modulus G* = 1 / (2(2 − ν₁)(1 + ν₁)/E₁ + 2(2 − ν₂)(1 + ν₂)/E₂).
    pub g_eff: f64,
    /// β = ln e / √(ln² e + π²) (≤ 0; 0 for e = 1).
    pub beta: f64,
    /// Coulomb friction μ.
    pub friction: f64,
    /// Rolling resistance μ_r.
    pub rolling_friction: f64,
}

impl PairCoefficients {
    /// The coefficients of materials `a` and `b`. Restitution, friction and rolling friction
    /// of two different materials are the arithmetic means of theirs (one material: its own).
    pub fn new(a: &Material, b: &Material) -> PairCoefficients {
        let y_eff = 1.0
            / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus
                + (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
        let g_eff = 1.0
            / (2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus
                + 2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus);
        let mean = |x: f64, y: f64| if x == y { x } else { 0.5 * (x + y) };
        let e = mean(a.restitution, b.restitution);
        let ln_e = e.ln();
        PairCoefficients {
            y_eff,
            g_eff,
            beta: ln_e / (ln_e * ln_e + std::f64::consts::PI.powi(2)).sqrt(),
            friction: mean(a.friction, b.friction),
            rolling_friction: mean(a.rolling_friction, b.rolling_friction),
        }
    }
}

/// All pairs of a list of materials, indexed `[a * n + b]`.
#[derive(Debug, Clone)]
pub struct PairTable {
    n: usize,
    pairs: Vec<PairCoefficients>,
}

impl PairTable {
    /// The table of every pair of `materials`.
    pub fn new(materials: &[Material]) -> PairTable {
        let n = materials.len();
        let mut pairs = Vec::with_capacity(n * n);
        for a in materials {
            for b in materials {
                pairs.push(PairCoefficients::new(a, b));
            }
        }
        PairTable { n, pairs }
    }

    /// The coefficients of materials `a` and `b`.
    #[inline]
    pub fn get(&self, a: u32, b: u32) -> &PairCoefficients {
        &self.pairs[a as usize * self.n + b as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effective_moduli_of_one_material() {
        let m = Material {
            name: "glass".into(),
            density: 2500.0,
            youngs_modulus: 5e6,
            poisson_ratio: 0.3,
            restitution: 0.5,
            friction: 0.5,
            rolling_friction: 0.0,
        };
        let c = PairCoefficients::new(&m, &m);
        // Y* = E / (2 (1 − ν²)), G* = E / (4 (2 − ν)(1 + ν)).
        assert!((c.y_eff - 5e6 / (2.0 * 0.91)).abs() < 1e-6);
        assert!((c.g_eff - 5e6 / (4.0 * 1.7 * 1.3)).abs() < 1e-6);
        // β for e = 0.5: ln 0.5 / √(ln² 0.5 + π²) = −0.215 453 76
        assert!((c.beta + 0.215_453_762).abs() < 1e-8, "{}", c.beta);
    }
}
