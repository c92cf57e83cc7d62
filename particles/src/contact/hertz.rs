//! Hertz–Mindlin (no-slip) for spheres, as LIGGGHTS 3.8 `model hertz` (`normal_model_hertz.h`):
//!
//! - S_n = 2 Y* √(R* δ), S_t = 8 G* √(R* δ);
//! - normal stiffness k_n = ⁴⁄₃ Y* √(R* δ) (so F_n = ⁴⁄₃ Y* √R* δ^{3/2} − γ_n v_n);
//! - tangential stiffness k_t = S_t;
//! - damping γ_n = −2 √(5/6) β √(S_n m*), γ_t = −2 √(5/6) β √(S_t m*), β = ln e / √(ln² e + π²).
//!
//! The damping grows with δ^{1/4}, so the coefficient of restitution does not depend on the
//! impact speed; the factor 2√(5/6) is Tsuji's approximation of the exact mapping from β to e,
//! which is why the measured restitution differs slightly from the set one (see
//! `validation/README.md`).

use super::Stiffness;
use crate::material::PairCoefficients;

const SQRT_FIVE_SIXTHS: f64 = 0.912_870_929_175_276_8;

/// The Hertz–Mindlin coefficients at overlap δ of a pair with effective radius R* and mass m*.
#[inline]
pub fn coefficients(c: &PairCoefficients, reff: f64, meff: f64, overlap: f64) -> Stiffness {
    let sqrtval = (reff * overlap).sqrt();
    let sn = 2.0 * c.y_eff * sqrtval;
    let st = 8.0 * c.g_eff * sqrtval;
    Stiffness {
        kn: 4.0 / 3.0 * c.y_eff * sqrtval,
        gamma_n: -2.0 * SQRT_FIVE_SIXTHS * c.beta * (sn * meff).sqrt(),
        kt: st,
        gamma_t: -2.0 * SQRT_FIVE_SIXTHS * c.beta * (st * meff).sqrt(),
    }
}

/// The Rayleigh time π r √(ρ/G) / (0.1631 ν + 0.8766) of a sphere: the time a shear wave takes
/// to cross it, the usual scale for a stable Hertz time step.
pub fn rayleigh_time(radius: f64, density: f64, youngs_modulus: f64, poisson_ratio: f64) -> f64 {
    let shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson_ratio));
    std::f64::consts::PI * radius * (density / shear_modulus).sqrt()
        / (0.1631 * poisson_ratio + 0.8766)
}

/// The duration of an undamped Hertz impact at normal speed v:
/// t_c = 2.8683 (m*² / (R* Y*² v))^{1/5}.
pub fn contact_duration(meff: f64, reff: f64, y_eff: f64, speed: f64) -> f64 {
    2.868_265_699 * (meff * meff / (reff * y_eff * y_eff * speed)).powf(0.2)
}
