//! `particles`: a discrete element solver for rigid discs (2D, per unit thickness) and spheres
//! (3D), written once over the dimension (Section 4 of the paper, Eqs. 11–17).
//!
//! - [`space`]: what differs between 2D and 3D (vector and spin types, volume, inertia).
//! - [`particles`]: structure-of-arrays storage with stable ids; microscopic or macroscopic.
//! - [`material`]: materials and the pair coefficients of the contact laws.
//! - [`contact`]: the contact laws (Hertz–Mindlin, linear spring–dashpot), the tangential
//!   history force, rolling resistance; each reproduces LIGGGHTS 3.8's formulas.
//! - [`walls`]: planes, segments and triangles, fixed or moving.
//! - [`neighbours`]: cell-grid Verlet lists with a skin; contact histories.
//! - [`dem`]: velocity Verlet, sub-stepping to an outer time, save and restore.
//! - [`fluid_forces`]: self-weight, buoyancy and the Di Felice drag closures for the coupling.
//! - [`config`]: the scene's `[particles]` table, validated into a solver.
//! - [`probes`]: `series.csv` columns.
//! - [`vtk`]: `.vtp` frames for ParaView.
//! - `liggghts` (feature `liggghts`): LIGGGHTS 3.8 as a backend, through its C library.
#![warn(missing_docs)]

/// `Clone` for a state struct generic over the space, whose `clone_from` reuses every field's
/// allocation. A derived `Clone` reallocates everything (its `clone_from` is `*self =
/// source.clone()`), and the coupled DEM puts its state back at every Newton iteration: on
/// `suspension_10k.toml` that was megabytes of fresh pages per iteration, zeroed by the
/// kernel. Listing the fields in a destructuring pattern makes a forgotten field a compile
/// error.
macro_rules! clone_in_place {
    ($ty:ident { $($field:ident),* $(,)? }) => {
        impl<S: crate::space::Space> Clone for $ty<S> {
            fn clone(&self) -> Self {
                let $ty { $($field),* } = self;
                $ty { $($field: $field.clone()),* }
            }

            fn clone_from(&mut self, source: &Self) {
                let $ty { $($field),* } = source;
                $(self.$field.clone_from($field);)*
            }
        }
    };
}

pub mod config;
pub mod contact;
pub mod dem;
mod error;
pub mod fluid_forces;
#[cfg(feature = "liggghts")]
pub mod liggghts;
pub mod material;
pub mod neighbours;
pub mod particles;
pub mod probes;
pub mod space;
pub mod vtk;
pub mod walls;

pub use config::DemConfig;
pub use dem::Dem;
pub use error::DemError;
pub use space::{Plane, Space, Space3};
