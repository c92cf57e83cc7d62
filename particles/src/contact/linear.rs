//! The linear spring–dashpot, as LIGGGHTS 3.8 `model hooke` (`normal_model_hooke.h`):
//!
//! - k_n from the scene, or in 3D from the Hertz stiffness at a characteristic impact speed V,
//!   k_n = ¹⁶⁄₁₅ √R* Y* (15 m* V² / (16 √R* Y*))^{1/5}, as LIGGGHTS does;
//!   in 2D (discs per unit thickness) the line-contact stiffness k_n = π Y* / 4 (N/m per m);
//! - k_t = k_n times a ratio (1 in LIGGGHTS, ²⁄₇ with its `ktToKnUser`);
//! - γ_n = √(4 m* k_n ln² e / (ln² e + π²)), γ_t = γ_n.
//!
//! With contact ending when the overlap returns to zero (no force limit, as LIGGGHTS' default),
//! a normal impact has restitution exactly e and duration π / √(k_n/m* − (γ_n / 2m*)²).

use super::Stiffness;
use crate::material::PairCoefficients;
use serde::{Deserialize, Serialize};

/// How the linear law's normal stiffness is set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearStiffness {
    /// k_n in N/m (N/m per metre of thickness in 2D). If absent: from `characteristic_velocity`
    /// in 3D, π Y*/4 in 2D.
    #[serde(default)]
    pub normal_stiffness: Option<f64>,
    /// Impact speed V (m/s) that sets k_n in 3D as LIGGGHTS does.
    #[serde(default)]
    pub characteristic_velocity: Option<f64>,
    /// k_t / k_n (default 1, as LIGGGHTS).
    #[serde(default = "one")]
    pub tangential_ratio: f64,
}

fn one() -> f64 {
    1.0
}

impl Default for LinearStiffness {
    fn default() -> Self {
        LinearStiffness {
            normal_stiffness: None,
            characteristic_velocity: None,
            tangential_ratio: 1.0,
        }
    }
}

/// The normal stiffness of a pair.
#[inline]
pub fn normal_stiffness(
    s: &LinearStiffness,
    c: &PairCoefficients,
    dim: usize,
    reff: f64,
    meff: f64,
) -> f64 {
    if let Some(k) = s.normal_stiffness {
        return k;
    }
    match (dim, s.characteristic_velocity) {
        (3, Some(v)) => {
            let sq = reff.sqrt();
            16.0 / 15.0 * sq * c.y_eff * (15.0 * meff * v * v / (16.0 * sq * c.y_eff)).powf(0.2)
        }
        // Validation (config.rs) requires one of the two in 3D.
        _ => 0.25 * std::f64::consts::PI * c.y_eff,
    }
}

/// The linear spring–dashpot coefficients of a pair with normal stiffness `kn`.
#[inline]
pub fn coefficients(s: &LinearStiffness, c: &PairCoefficients, kn: f64, meff: f64) -> Stiffness {
    let ln2 = log_restitution_squared(c.beta);
    let gamma_n = (4.0 * meff * kn * ln2 / (ln2 + std::f64::consts::PI.powi(2))).sqrt();
    Stiffness {
        kn,
        gamma_n,
        kt: s.tangential_ratio * kn,
        gamma_t: gamma_n,
    }
}

/// ln² e from β = ln e / √(ln² e + π²).
#[inline]
fn log_restitution_squared(beta: f64) -> f64 {
    let b2 = beta * beta;
    b2 * std::f64::consts::PI.powi(2) / (1.0 - b2)
}

/// Duration of a normal impact of the linear law: π / ω_d.
pub fn contact_duration(kn: f64, gamma_n: f64, meff: f64) -> f64 {
    let w0 = kn / meff;
    let z = gamma_n / (2.0 * meff);
    std::f64::consts::PI / (w0 - z * z).sqrt()
}
