//! Probes of the particles: one `series.csv` column each. "Height" is the last coordinate
//! (y in 2D, z in 3D), the direction gravity usually points against.

use crate::dem::Dem;
use crate::space::Space;
use serde::{Deserialize, Serialize};

/// A particle probe, by kind (`kind = "..."` in `[[particles.probes]]`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ParticleProbe {
    /// Height of the centre of mass, m (column `z_cm` unless named).
    ZCm {
        /// Column name.
        #[serde(default)]
        name: Option<String>,
    },
    /// Largest centre height, m (column `z_max`).
    ZMax {
        /// Column name.
        #[serde(default)]
        name: Option<String>,
    },
    /// One component of one particle's position or velocity (column `particle_<quantity>:<id>`).
    Particle {
        /// Stable particle id.
        id: u64,
        /// `x`, `y`, `z` (position, m), `vx`, `vy`, `vz` (velocity, m/s).
        quantity: Quantity,
        /// Column name.
        #[serde(default)]
        name: Option<String>,
    },
    /// Total time the particle has spent touching a particle or a wall, s, counted per DEM
    /// sub-step (column `contact_time:<id>`). Read after one impact, it is the contact duration.
    ContactTime {
        /// Stable particle id.
        id: u64,
        /// Column name.
        #[serde(default)]
        name: Option<String>,
    },
    /// Solid fraction of a box (column `solid_fraction`): over the particles whose centre lies
    /// inside the box in the horizontal directions, the exact volume of each between the box's
    /// lower and upper heights, divided by the box volume.
    SolidFraction {
        /// Lower corner, m.
        lower: Vec<f64>,
        /// Upper corner, m.
        upper: Vec<f64>,
        /// Column name.
        #[serde(default)]
        name: Option<String>,
    },
    /// Share of one particle below the free surface at its own position, as the fluid last
    /// showed the surface to it (column `submerged:<id>`; NaN in a dry scene): 1 under water, 0
    /// out of it, in between while the waterline crosses it (a floating particle).
    Submerged {
        /// Stable particle id.
        id: u64,
        /// Column name.
        #[serde(default)]
        name: Option<String>,
    },
    /// Mean fluid volume fraction n_f at the particles inside the fluid (column
    /// `mean_fluid_fraction`; NaN in a dry scene or with every particle outside the fluid).
    MeanFluidFraction {
        /// Column name.
        #[serde(default)]
        name: Option<String>,
    },
    /// Mean velocity component over all particles, m/s (column `mean_v<axis>`).
    MeanVelocity {
        /// `x`, `y` or `z`.
        axis: Axis,
        /// Column name.
        #[serde(default)]
        name: Option<String>,
    },
}

/// A coordinate axis.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// First axis.
    X,
    /// Second axis.
    Y,
    /// Third axis (3D only).
    Z,
}

impl Axis {
    /// Index of the axis.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// What [`ParticleProbe::Particle`] reads.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// x position.
    X,
    /// y position.
    Y,
    /// z position.
    Z,
    /// x velocity.
    Vx,
    /// y velocity.
    Vy,
    /// z velocity.
    Vz,
}

impl Quantity {
    fn split(self) -> (bool, usize) {
        match self {
            Quantity::X => (false, 0),
            Quantity::Y => (false, 1),
            Quantity::Z => (false, 2),
            Quantity::Vx => (true, 0),
            Quantity::Vy => (true, 1),
            Quantity::Vz => (true, 2),
        }
    }
    fn label(self) -> &'static str {
        ["x", "y", "z", "vx", "vy", "vz"][self as usize]
    }
}

impl ParticleProbe {
    /// The column name.
    pub fn name(&self) -> String {
        let given = match self {
            ParticleProbe::ZCm { name }
            | ParticleProbe::ZMax { name }
            | ParticleProbe::Particle { name, .. }
            | ParticleProbe::ContactTime { name, .. }
            | ParticleProbe::SolidFraction { name, .. }
            | ParticleProbe::Submerged { name, .. }
            | ParticleProbe::MeanFluidFraction { name }
            | ParticleProbe::MeanVelocity { name, .. } => name,
        };
        if let Some(n) = given {
            return n.clone();
        }
        match self {
            ParticleProbe::ZCm { .. } => "z_cm".into(),
            ParticleProbe::ZMax { .. } => "z_max".into(),
            ParticleProbe::Particle { id, quantity, .. } => {
                format!("particle_{}:{id}", quantity.label())
            }
            ParticleProbe::ContactTime { id, .. } => format!("contact_time:{id}"),
            ParticleProbe::SolidFraction { .. } => "solid_fraction".into(),
            ParticleProbe::Submerged { id, .. } => format!("submerged:{id}"),
            ParticleProbe::MeanFluidFraction { .. } => "mean_fluid_fraction".into(),
            ParticleProbe::MeanVelocity { axis, .. } => {
                format!("mean_v{}", ["x", "y", "z"][axis.index()])
            }
        }
    }

    /// What is wrong with the probe in dimension `dim`, if anything.
    pub fn check(&self, dim: usize) -> Result<(), String> {
        match self {
            ParticleProbe::Particle { quantity, .. } if quantity.split().1 >= dim => Err(format!(
                "quantity {:?} needs 3 dimensions",
                quantity.label()
            )),
            ParticleProbe::MeanVelocity { axis, .. } if axis.index() >= dim => {
                Err("axis z needs 3 dimensions".into())
            }
            ParticleProbe::SolidFraction { lower, upper, .. } => {
                if lower.len() != dim || upper.len() != dim {
                    return Err(format!("lower and upper need {dim} components"));
                }
                if lower
                    .iter()
                    .zip(upper)
                    .any(|(a, b)| !(a.is_finite() && b > a))
                {
                    return Err("the box needs lower < upper in every direction".into());
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// The stable id the probe reads, if any.
    pub fn particle_id(&self) -> Option<u64> {
        match self {
            ParticleProbe::Particle { id, .. }
            | ParticleProbe::ContactTime { id, .. }
            | ParticleProbe::Submerged { id, .. } => Some(*id),
            _ => None,
        }
    }

    /// The probe's value now (NaN if it reads a particle that no longer exists).
    pub fn evaluate<S: Space>(&self, dem: &Dem<S>) -> f64 {
        let p = dem.particles();
        let up = S::DIM - 1;
        match self {
            ParticleProbe::ZCm { .. } => {
                let m: f64 = p.mass.iter().sum();
                p.x.iter().zip(&p.mass).map(|(x, m)| x[up] * m).sum::<f64>() / m
            }
            ParticleProbe::ZMax { .. } => p.x.iter().map(|x| x[up]).fold(f64::NAN, f64::max),
            ParticleProbe::Particle { id, quantity, .. } => {
                let (velocity, k) = quantity.split();
                p.index_of(*id)
                    .map_or(f64::NAN, |i| if velocity { p.v[i][k] } else { p.x[i][k] })
            }
            ParticleProbe::ContactTime { id, .. } => p
                .index_of(*id)
                .map_or(f64::NAN, |i| dem.state.contact_time[i]),
            ParticleProbe::SolidFraction { lower, upper, .. } => {
                let mut box_volume = 1.0;
                for k in 0..S::DIM {
                    box_volume *= upper[k] - lower[k];
                }
                let solid: f64 = (0..p.len())
                    .filter(|&i| (0..up).all(|k| lower[k] <= p.x[i][k] && p.x[i][k] <= upper[k]))
                    .map(|i| slab_volume(S::DIM, p.radius[i], p.x[i][up], lower[up], upper[up]))
                    .sum();
                solid / box_volume
            }
            ParticleProbe::Submerged { id, .. } => match (&dem.forcing, p.index_of(*id)) {
                (Some(f), Some(i)) => f.seen.submerged(i, p.x[i], p.radius[i]),
                _ => f64::NAN,
            },
            ParticleProbe::MeanFluidFraction { .. } => match &dem.forcing {
                Some(f) => {
                    let (sum, n) = (0..p.len())
                        .filter(|&i| f.seen.submerged(i, p.x[i], p.radius[i]) > 0.0)
                        .fold((0.0, 0usize), |(s, n), i| (s + f.seen.fraction[i], n + 1));
                    if n > 0 {
                        sum / n as f64
                    } else {
                        f64::NAN
                    }
                }
                None => f64::NAN,
            },
            ParticleProbe::MeanVelocity { axis, .. } => {
                let k = axis.index();
                p.v.iter().map(|v| v[k]).sum::<f64>() / p.len() as f64
            }
        }
    }
}

/// Volume of a sphere (area of a disc in 2D) of radius r centred at height c between the
/// heights a < b: ∫ π (r² − u²) du (3D) or ∫ 2 √(r² − u²) du (2D) over the part of [a − c, b − c]
/// inside [−r, r].
pub fn slab_volume(dim: usize, r: f64, c: f64, a: f64, b: f64) -> f64 {
    let u1 = (a - c).max(-r);
    let u2 = (b - c).min(r);
    if u2 <= u1 {
        return 0.0;
    }
    let prim = |u: f64| {
        if dim == 3 {
            std::f64::consts::PI * (r * r * u - u * u * u / 3.0)
        } else {
            u * (r * r - u * u).max(0.0).sqrt() + r * r * (u / r).clamp(-1.0, 1.0).asin()
        }
    };
    prim(u2) - prim(u1)
}

#[cfg(test)]
mod tests {
    use super::slab_volume;
    use std::f64::consts::PI;

    #[test]
    fn slab_volumes() {
        let r = 0.002;
        // Whole sphere, half sphere, a cap of height r/2: π h² (3r − h)/3.
        assert!((slab_volume(3, r, 0.0, -1.0, 1.0) - 4.0 / 3.0 * PI * r.powi(3)).abs() < 1e-20);
        assert!((slab_volume(3, r, 0.0, 0.0, 1.0) - 2.0 / 3.0 * PI * r.powi(3)).abs() < 1e-20);
        let h = r / 2.0;
        let cap = PI * h * h * (3.0 * r - h) / 3.0;
        assert!((slab_volume(3, r, 0.0, r - h, 1.0) - cap).abs() < 1e-20);
        // Whole and half disc.
        assert!((slab_volume(2, r, 5.0, 0.0, 10.0) - PI * r * r).abs() < 1e-18);
        assert!((slab_volume(2, r, 5.0, 5.0, 10.0) - 0.5 * PI * r * r).abs() < 1e-18);
    }
}
