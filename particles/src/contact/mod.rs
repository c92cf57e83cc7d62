//! Contact laws. One file per law; [`interact`] composes a law's normal force with the
//! tangential history force, the torques and rolling resistance, in the order LIGGGHTS'
//! `pair gran` does, for particle–particle and particle–wall contacts alike.
//!
//! - [`hertz`]: Hertz–Mindlin, spheres (3D).
//! - [`linear`]: linear spring–dashpot (2D and 3D).
//! - [`tangential`]: Coulomb-limited tangential force with history.
//! - [`rolling`]: optional rolling resistance.

pub mod hertz;
pub mod linear;
pub mod rolling;
pub mod tangential;

use crate::material::PairCoefficients;
use crate::space::Space;
use serde::{Deserialize, Serialize};

/// The contact law of a scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum ContactLaw {
    /// Hertz–Mindlin (no-slip), LIGGGHTS `model hertz`. (A struct variant without fields, not a
    /// unit variant: serde's `deny_unknown_fields` does not reach a unit variant of an internally
    /// tagged enum, so `{ model = "hertz", normal_stiffness = 1e5 }` would pass unnoticed.)
    Hertz {},
    /// Linear spring–dashpot, LIGGGHTS `model hooke`.
    Linear(linear::LinearStiffness),
}

/// Stiffness and damping of one contact at its current overlap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffness {
    /// Normal stiffness: F_n,elastic = k_n δ.
    pub kn: f64,
    /// Normal damping (≥ 0): F_n,damping = −γ_n v_n.
    pub gamma_n: f64,
    /// Tangential stiffness.
    pub kt: f64,
    /// Tangential damping (≥ 0).
    pub gamma_t: f64,
}

impl ContactLaw {
    /// The law's coefficients for a pair (or a particle and a wall: R* = r, m* = m).
    #[inline]
    pub fn stiffness(
        &self,
        dim: usize,
        c: &PairCoefficients,
        reff: f64,
        meff: f64,
        overlap: f64,
    ) -> Stiffness {
        match self {
            ContactLaw::Hertz {} => hertz::coefficients(c, reff, meff, overlap),
            ContactLaw::Linear(s) => {
                let kn = linear::normal_stiffness(s, c, dim, reff, meff);
                linear::coefficients(s, c, kn, meff)
            }
        }
    }
}

/// Where and how two bodies touch. `en` is the unit normal from j (or the wall) to i.
#[derive(Debug, Clone, Copy)]
pub struct Touch<S: Space> {
    /// Unit normal from j to i.
    pub en: S::Vector,
    /// Overlap δ > 0.
    pub overlap: f64,
    /// Lever arm of i: r_i − δ/2 (LIGGGHTS' `cri`).
    pub arm_i: f64,
    /// Lever arm of j (0 for a wall).
    pub arm_j: f64,
    /// Effective radius R*.
    pub reff: f64,
    /// Effective mass m*.
    pub meff: f64,
}

/// Velocities of the two bodies (a wall: its translation velocity and no spin).
#[derive(Debug, Clone, Copy)]
pub struct Motion<S: Space> {
    /// Velocity of i.
    pub v_i: S::Vector,
    /// Velocity of j.
    pub v_j: S::Vector,
    /// Angular velocity of i.
    pub w_i: S::Angular,
    /// Angular velocity of j.
    pub w_j: S::Angular,
}

/// The result of one contact: the force on i (j gets its opposite) and the two torques.
#[derive(Debug, Clone, Copy)]
pub struct Interaction<S: Space> {
    /// Force on i.
    pub force: S::Vector,
    /// Torque on i.
    pub torque_i: S::Angular,
    /// Torque on j.
    pub torque_j: S::Angular,
}

/// How a contact is evaluated.
#[derive(Debug, Clone, Copy)]
pub struct Evaluation {
    /// Spatial dimension.
    pub dim: usize,
    /// Time step, for the shear history.
    pub dt: f64,
    /// Tangential force and torques (macroscopic particles); normal force only if false.
    pub tangential: bool,
    /// Advance the shear history (false only for the force evaluation at t = 0).
    pub update_history: bool,
}

/// One contact's force and torques; updates its shear history.
#[inline(always)]
pub fn interact<S: Space>(
    law: &ContactLaw,
    c: &PairCoefficients,
    touch: &Touch<S>,
    motion: &Motion<S>,
    eval: Evaluation,
    shear: &mut S::Vector,
) -> Interaction<S> {
    let en = touch.en;
    let vr = motion.v_i - motion.v_j;
    let vn = S::dot(vr, en);
    let k = law.stiffness(eval.dim, c, touch.reff, touch.meff, touch.overlap);
    let fn_normal = k.kn * touch.overlap - k.gamma_n * vn;
    let mut force = en * fn_normal;
    let (mut torque_i, mut torque_j) = (S::angular_zero(), S::angular_zero());
    if eval.tangential {
        let vt = vr - en * vn;
        // Relative velocity of the contact points: v_i + ω_i × (−a_i n) − v_j − ω_j × (a_j n).
        let w = motion.w_i * touch.arm_i + motion.w_j * touch.arm_j;
        let vtr = vt - S::spin(w, en);
        let ft = tangential::history_force::<S>(
            shear,
            en,
            vtr,
            k.kt,
            k.gamma_t,
            c.friction,
            fn_normal,
            eval.dt,
            eval.update_history,
        );
        force += ft;
        torque_i = S::moment(en * (-touch.arm_i), ft);
        torque_j = S::moment(en * (-touch.arm_j), ft);
        if c.rolling_friction > 0.0 {
            let m = rolling::torque::<S>(
                c.rolling_friction,
                touch.reff,
                fn_normal,
                motion.w_i - motion.w_j,
            );
            torque_i += m;
            torque_j -= m;
        }
    }
    Interaction {
        force,
        torque_i,
        torque_j,
    }
}
