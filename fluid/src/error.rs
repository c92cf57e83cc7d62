//! Typed errors of the fluid solver.

use thiserror::Error;

/// What can go wrong in setting up or running the fluid solver.
#[derive(Debug, Error)]
pub enum FluidError {
    /// A scene value parses but is not acceptable; `field` is its dotted path in the scene file.
    #[error("invalid scene field `{field}`: {reason}")]
    InvalidField {
        /// Dotted path of the field, e.g. `fluid.density`.
        field: String,
        /// Why the value is rejected.
        reason: String,
    },
    /// A sparse factorization failed (the matrix is named, e.g. `H_v`).
    #[error("factorization of {matrix} failed at t = {t} s: {detail}")]
    Factorization {
        /// Which matrix (`H_v` or `H_p`).
        matrix: &'static str,
        /// Simulation time of the step.
        t: f64,
        /// faer's message.
        detail: String,
    },
    /// The step could not be completed even after halving the time step repeatedly.
    #[error(
        "time step at t = {t} s failed after {attempts} attempts (last dt = {dt} s): {reason}"
    )]
    StepFailed {
        /// Simulation time at the start of the step.
        t: f64,
        /// Number of attempts.
        attempts: usize,
        /// The last time step tried.
        dt: f64,
        /// Why the last attempt was rejected.
        reason: String,
    },
    /// A non-finite value appeared in the solution.
    #[error("non-finite {what} at t = {t} s")]
    NonFinite {
        /// Which field.
        what: &'static str,
        /// Simulation time.
        t: f64,
    },
    /// Writing output failed.
    #[error("writing {path}: {detail}")]
    Output {
        /// The file.
        path: String,
        /// The underlying error.
        detail: String,
    },
    /// The fluid–particle coupling failed.
    #[error("coupling: {0}")]
    Coupling(String),
}
