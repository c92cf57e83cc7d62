//! Tangential force with history and Coulomb's limit, as LIGGGHTS 3.8 `tangential history`
//! (`tangential_model_history.h`):
//!
//! 1. the shear displacement s grows by v_t,rel Δt and is projected on the current tangent
//!    plane;
//! 2. F_t = −k_t s − γ_t v_t,rel;
//! 3. if the elastic part exceeds the Coulomb limit, k_t |s| > μ |F_n|, the elastic part is scaled
//!    to μ |F_n|, the damping part is dropped, and s is reset to −F_t / k_t (sliding).

use crate::space::Space;

/// The tangential force on particle i. `update` is false only in a force evaluation that must
/// not advance the history (the evaluation at t = 0, as LIGGGHTS' setup).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn history_force<S: Space>(
    shear: &mut S::Vector,
    en: S::Vector,
    vtr: S::Vector,
    kt: f64,
    gamma_t: f64,
    friction: f64,
    fn_normal: f64,
    dt: f64,
    update: bool,
) -> S::Vector {
    if update {
        *shear += vtr * dt;
        let along = S::dot(*shear, en);
        *shear -= en * along;
    }
    let elastic = S::norm2(*shear).sqrt() * kt;
    let limit = friction * fn_normal.abs();
    if elastic > limit {
        if elastic == 0.0 {
            return S::zero();
        }
        let ft = *shear * (-kt * limit / elastic);
        if update {
            *shear = ft * (-1.0 / kt);
        }
        ft
    } else {
        *shear * (-kt) - vtr * gamma_t
    }
}
