//! # fluid: a 2D PFEM solver for free-surface quasi-incompressible Newtonian flow
//!
//! Oñate et al., *Lagrangian analysis of multiscale particulate flows with the particle finite
//! element method*, Sections 3 and 6–10. Reading order:
//!
//! - [`config`]: the `[fluid]` part of a scene, with units, and its validation.
//! - [`nodes`]: the point cloud (structure of arrays), wall segments, initial seeding.
//! - [`mesh`]: Delaunay triangulation ([`mesh::delaunay`]), the alpha shape
//!   ([`mesh::alpha_shape`]) and node management ([`mesh::node_management`]), Section 10.1.
//! - [`fic`]: the FIC-stabilized P1/P1 element matrices of Box 1 ([`fic::element`]) and their
//!   assembly ([`fic::assembly`]), Sections 6–8.
//! - [`linear`]: sparse LDLᵀ (the coupled quasi-definite matrix), Cholesky (H_v, H_p of the
//!   staggered scheme) and LU (non-symmetric variants, fallbacks), with symbolic reuse (faer).
//! - [`solver`]: the time step, Section 9 Steps 1–8 and Remark 9.
//! - [`coupling`]: the fluid side of the particle coupling (fields at particles, n_f and f^pf
//!   per node, the hook of Steps 5–7).
//! - [`probes`]: quantities a scene asks to record (pressure at a point, front position, ...).
//! - [`vtk`]: ParaView output (`.vtu` per frame, `.pvd` series).
#![warn(missing_docs)]
// Element kernels index nodes and components as the formulas do (i, j, a, b).
#![allow(clippy::needless_range_loop)]

pub mod config;
pub mod coupling;
pub mod error;
pub mod fic;
pub mod linear;
pub mod mesh;
pub mod nodes;
pub mod probes;
pub mod solver;
pub mod vtk;

pub use config::FluidConfig;
pub use error::FluidError;
pub use solver::FluidSolver;
