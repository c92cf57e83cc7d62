//! Rolling resistance: a constant directional torque (LIGGGHTS `rolling_friction cdt`),
//! M_r = −μ_r R* |F_n| ω_rel / |ω_rel| on particle i (and the opposite on j), ω_rel = ω_i − ω_j.

use crate::space::Space;

/// The rolling-resistance torque on particle i.
#[inline]
pub fn torque<S: Space>(
    rolling_friction: f64,
    reff: f64,
    fn_normal: f64,
    w_rel: S::Angular,
) -> S::Angular {
    let n = S::angular_norm2(w_rel).sqrt();
    if n == 0.0 || rolling_friction == 0.0 {
        return S::angular_zero();
    }
    w_rel * (-rolling_friction * reff * fn_normal.abs() / n)
}
