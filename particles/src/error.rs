//! Errors of the particle solver.

use thiserror::Error;

/// Everything that can go wrong setting up or running the DEM.
#[derive(Debug, Error)]
pub enum DemError {
    /// A scene value that parses but makes no sense.
    #[error("invalid scene field `{field}`: {message}")]
    Field {
        /// Dotted path of the field, e.g. `particles.materials[0].density`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// Two particles overlap at the start by more than the scene allows.
    #[error(
        "invalid scene field `particles.overlap_tolerance`: particles {a} and {b} overlap by {overlap:.3e} m at the start, {relative:.3e} of the smaller radius (tolerance {tolerance:.3e})"
    )]
    Overlap {
        /// Id of one particle.
        a: u64,
        /// Id of the other.
        b: u64,
        /// Overlap, m.
        overlap: f64,
        /// Overlap over the smaller radius.
        relative: f64,
        /// The scene's tolerance.
        tolerance: f64,
    },
    /// The time step is above the stability limit and the scene did not override it.
    #[error(
        "invalid scene field `particles.dt`: {dt:.3e} s is above the stability limit {limit:.3e} s ({what}); lower it, or set `particles.allow_unstable_dt = true` to run anyway"
    )]
    TimeStep {
        /// The scene's step.
        dt: f64,
        /// The limit.
        limit: f64,
        /// How the limit was computed.
        what: String,
    },
    /// A particle is outside the walls the scene says enclose it.
    #[error(
        "invalid scene field `particles.enclosed`: particle {id} at {position:?} is outside wall {wall} (`particles.walls[{wall}]`)"
    )]
    NotEnclosed {
        /// Particle id.
        id: u64,
        /// Its position.
        position: Vec<f64>,
        /// Scene index of the wall.
        wall: usize,
    },
    /// The state went non-finite.
    #[error("the particle solver diverged at t = {t:.6e} s: particle {id} has a non-finite position or velocity")]
    Diverged {
        /// Time.
        t: f64,
        /// Particle id.
        id: u64,
    },
    /// Writing output failed.
    #[error("cannot write {path}: {detail}")]
    Output {
        /// File.
        path: String,
        /// The I/O error.
        detail: String,
    },
}
