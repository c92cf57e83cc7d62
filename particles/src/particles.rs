//! Particle storage: structure of arrays, one entry per particle, with stable ids.

use crate::space::Space;
use serde::{Deserialize, Serialize};

/// How a particle interacts (Section 4 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// Normal contact forces only (the remark after Eq. 15); no rotation.
    Microscopic,
    /// Normal plus Coulomb-limited tangential forces with history, torques and rotation.
    #[default]
    Macroscopic,
}

/// All particles. Index `i` of every array is the same particle; `id[i]` is its stable id
/// (ids are not reused and do not change when particles are reordered).
#[derive(Debug)]
pub struct Particles<S: Space> {
    /// Stable id.
    pub id: Vec<u64>,
    /// Centre position, m.
    pub x: Vec<S::Vector>,
    /// Velocity, m/s.
    pub v: Vec<S::Vector>,
    /// Angular velocity, rad/s.
    pub w: Vec<S::Angular>,
    /// Radius, m.
    pub radius: Vec<f64>,
    /// Mass, kg (kg/m in 2D).
    pub mass: Vec<f64>,
    /// Moment of inertia, kg m² (per unit thickness in 2D).
    pub inertia: Vec<f64>,
    /// Material index.
    pub material: Vec<u32>,
    /// Microscopic or macroscopic.
    pub class: Vec<Class>,
    /// Total force of the last evaluation (contacts, weight, fluid), N.
    pub force: Vec<S::Vector>,
    /// Total torque of the last evaluation, N m.
    pub torque: Vec<S::Angular>,
    /// Fluid force held constant over a step (drag and buoyancy from the coupling), N.
    pub fluid_force: Vec<S::Vector>,
}

clone_in_place!(Particles {
    id,
    x,
    v,
    w,
    radius,
    mass,
    inertia,
    material,
    class,
    force,
    torque,
    fluid_force,
});

impl<S: Space> Default for Particles<S> {
    fn default() -> Self {
        Particles {
            id: Vec::new(),
            x: Vec::new(),
            v: Vec::new(),
            w: Vec::new(),
            radius: Vec::new(),
            mass: Vec::new(),
            inertia: Vec::new(),
            material: Vec::new(),
            class: Vec::new(),
            force: Vec::new(),
            torque: Vec::new(),
            fluid_force: Vec::new(),
        }
    }
}

impl<S: Space> Particles<S> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True if there are none.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Appends a particle at rest-spin with velocity `v`; mass and inertia from the density.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        id: u64,
        x: S::Vector,
        v: S::Vector,
        radius: f64,
        density: f64,
        material: u32,
        class: Class,
    ) {
        let mass = density * S::volume(radius);
        self.id.push(id);
        self.x.push(x);
        self.v.push(v);
        self.w.push(S::angular_zero());
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia
            .push(S::INERTIA_FACTOR * mass * radius * radius);
        self.material.push(material);
        self.class.push(class);
        self.force.push(S::zero());
        self.torque.push(S::angular_zero());
        self.fluid_force.push(S::zero());
    }

    /// Index of the particle with stable id `id`.
    pub fn index_of(&self, id: u64) -> Option<usize> {
        self.id.iter().position(|&i| i == id)
    }

    /// Particle volume Ω_i (area in 2D).
    pub fn volume(&self, i: usize) -> f64 {
        S::volume(self.radius[i])
    }

    /// Translational plus rotational kinetic energy, J (J/m in 2D).
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                0.5 * self.mass[i] * S::norm2(self.v[i])
                    + 0.5 * self.inertia[i] * S::angular_norm2(self.w[i])
            })
            .sum()
    }
}
