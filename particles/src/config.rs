//! The `[particles]` table of a scene: materials, contact law, particles, walls, time step and
//! probes. [`DemConfig::build`] validates every value (errors name the field) and returns a
//! ready solver. Every field is documented in `cases/README.md`.

use crate::contact::{hertz, linear, ContactLaw};
use crate::dem::Dem;
use crate::material::{Material, PairTable};
use crate::particles::{Class, Particles};
use crate::probes::ParticleProbe;
use crate::space::Space;
use crate::walls::{Shape, Wall};
use crate::DemError;
use serde::{Deserialize, Serialize};

/// `[particles]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemConfig {
    /// `[particles.contact]`: `model = "hertz"` or `"linear"` (with its stiffness fields).
    pub contact: ContactLaw,
    /// `[[particles.materials]]`; particles and walls name one (default: the first).
    pub materials: Vec<Material>,
    /// `[[particles.lattice]]`: blocks of particles on a regular lattice.
    #[serde(default)]
    pub lattice: Vec<LatticeConfig>,
    /// `[[particles.single]]`: individual particles.
    #[serde(default)]
    pub single: Vec<SingleConfig>,
    /// `[[particles.walls]]`.
    #[serde(default)]
    pub walls: Vec<WallConfig>,
    /// DEM time step, s. Default: a tenth of the contact time scale (see [`time_scale`]).
    #[serde(default)]
    pub dt: Option<f64>,
    /// Run with a `dt` above the stability limit.
    #[serde(default)]
    pub allow_unstable_dt: bool,
    /// Verlet skin, m. Default: half the largest radius.
    #[serde(default)]
    pub skin: Option<f64>,
    /// Largest initial overlap allowed, as a fraction of the smaller radius of the pair.
    #[serde(default = "default_overlap_tolerance")]
    pub overlap_tolerance: f64,
    /// Check that every particle starts inside every plane wall (and closed polyline).
    #[serde(default)]
    pub enclosed: bool,
    /// `[[particles.probes]]`: `series.csv` columns.
    #[serde(default)]
    pub probes: Vec<ParticleProbe>,
    /// Drag closure in a scene with fluid (`"consistent"`, `"paper_literal"`, `"archimedes"`).
    #[serde(default)]
    pub drag: crate::fluid_forces::DragClosure,
    /// Lower limit of the fluid fraction n_f at a fluid node (scenes with fluid).
    #[serde(default = "default_min_fluid_fraction")]
    pub min_fluid_fraction: f64,
}

fn default_min_fluid_fraction() -> f64 {
    0.2
}

fn default_overlap_tolerance() -> f64 {
    1e-3
}

/// A block of particles at `first + spacing · (i, j, k)`, with the last index outermost and
/// the first innermost; ids follow that order. Optional jitter: per particle, for each axis
/// whose amplitude is non-zero (x first), (2u − 1) · amplitude with u from SplitMix64 seeded by
/// `seed` (u = (s >> 11) · 2⁻⁵³).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeConfig {
    /// Centre of the first particle, m.
    pub first: Vec<f64>,
    /// Lattice spacing, m.
    pub spacing: f64,
    /// Particles along each axis.
    pub counts: Vec<usize>,
    /// Radius, m.
    pub radius: f64,
    /// Material name (default: the first material).
    #[serde(default)]
    pub material: Option<String>,
    /// Microscopic or macroscopic (default).
    #[serde(default)]
    pub class: Class,
    /// Initial velocity, m/s (default rest).
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
    /// Jitter amplitude per axis, m (default none).
    #[serde(default)]
    pub jitter: Option<Vec<f64>>,
    /// Seed of the jitter.
    #[serde(default)]
    pub seed: u64,
}

/// One particle.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SingleConfig {
    /// Centre, m.
    pub position: Vec<f64>,
    /// Velocity, m/s (default rest).
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
    /// Radius, m.
    pub radius: f64,
    /// Material name (default: the first material).
    #[serde(default)]
    pub material: Option<String>,
    /// Microscopic or macroscopic (default).
    #[serde(default)]
    pub class: Class,
}

/// A wall, by kind.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallConfig {
    /// An infinite plane (line in 2D); `normal` points to the particles' side.
    Plane {
        /// A point of the plane, m.
        point: Vec<f64>,
        /// Normal towards the particles (normalised here).
        normal: Vec<f64>,
        /// Translation velocity, m/s.
        #[serde(default)]
        velocity: Option<Vec<f64>>,
        /// Material name (default: the first material).
        #[serde(default)]
        material: Option<String>,
    },
    /// A chain of segments through `points`; `closed` joins the last point to the first.
    Polyline {
        /// Vertices, m.
        points: Vec<Vec<f64>>,
        /// Join the last point to the first.
        #[serde(default)]
        closed: bool,
        /// Translation velocity, m/s.
        #[serde(default)]
        velocity: Option<Vec<f64>>,
        /// Material name (default: the first material).
        #[serde(default)]
        material: Option<String>,
    },
    /// A triangle (3D).
    Triangle {
        /// The three corners, m.
        corners: Vec<Vec<f64>>,
        /// Translation velocity, m/s.
        #[serde(default)]
        velocity: Option<Vec<f64>>,
        /// Material name (default: the first material).
        #[serde(default)]
        material: Option<String>,
    },
}

fn field(field: impl Into<String>, message: impl Into<String>) -> DemError {
    DemError::Field {
        field: field.into(),
        message: message.into(),
    }
}

fn vector<S: Space>(name: &str, c: &[f64]) -> Result<S::Vector, DemError> {
    let v = S::from_slice(c).ok_or_else(|| {
        field(
            name,
            format!("needs {} components, got {}", S::DIM, c.len()),
        )
    })?;
    if c.iter().any(|x| !x.is_finite()) {
        return Err(field(name, format!("{c:?} is not finite")));
    }
    Ok(v)
}

fn positive(name: &str, x: f64) -> Result<f64, DemError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(field(name, format!("must be a positive number, got {x}")))
    }
}

/// The contact time scale of a scene and what it is: the Rayleigh time of the smallest
/// particle (Hertz), or the duration π √(m*/k_n) of the stiffest, lightest pair (linear).
pub fn time_scale<S: Space>(
    law: &ContactLaw,
    materials: &[Material],
    particles: &Particles<S>,
) -> (f64, &'static str) {
    let table = PairTable::new(materials);
    let mut t = f64::INFINITY;
    for i in 0..particles.len() {
        let m = &materials[particles.material[i] as usize];
        let r = particles.radius[i];
        let ti = match law {
            ContactLaw::Hertz {} => {
                hertz::rayleigh_time(r, m.density, m.youngs_modulus, m.poisson_ratio)
            }
            ContactLaw::Linear(s) => {
                let c = table.get(particles.material[i], particles.material[i]);
                let meff = 0.5 * particles.mass[i];
                let kn = linear::normal_stiffness(s, c, S::DIM, 0.5 * r, meff);
                std::f64::consts::PI * (meff / kn).sqrt()
            }
        };
        t = t.min(ti);
    }
    match law {
        ContactLaw::Hertz {} => (t, "Rayleigh time of the smallest particle"),
        ContactLaw::Linear(_) => (t, "linear contact duration of the lightest pair"),
    }
}

/// Largest allowed step as a fraction of [`time_scale`]: 0.3 for Hertz, 0.2 for linear (whose
/// undamped stability limit is 0.64 of the contact duration).
pub fn stability_fraction(law: &ContactLaw) -> f64 {
    match law {
        ContactLaw::Hertz {} => 0.3,
        ContactLaw::Linear(_) => 0.2,
    }
}

impl DemConfig {
    /// The column names of the probes.
    pub fn probe_names(&self) -> Vec<String> {
        self.probes.iter().map(|p| p.name()).collect()
    }

    /// Validates the table and builds the solver in space `S` with `gravity`.
    pub fn build<S: Space>(&self, gravity: &[f64]) -> Result<Dem<S>, DemError> {
        let gravity = vector::<S>("gravity", gravity)?;
        let materials = self.check_materials()?;
        let material = |name: &str, m: &Option<String>| -> Result<u32, DemError> {
            match m {
                None => Ok(0),
                Some(n) => materials
                    .iter()
                    .position(|x| &x.name == n)
                    .map(|k| k as u32)
                    .ok_or_else(|| field(name, format!("no material is named {n:?}"))),
            }
        };
        match (&self.contact, S::DIM) {
            (ContactLaw::Hertz {}, 2) => {
                return Err(field(
                    "particles.contact.model",
                    "\"hertz\" is the point-contact law of spheres; discs (dimension = 2) use \"linear\" (line contact, k_n = π Y*/4 per unit thickness by default)",
                ))
            }
            (ContactLaw::Linear(s), d) => {
                if let (Some(_), Some(_)) = (s.normal_stiffness, s.characteristic_velocity) {
                    return Err(field(
                        "particles.contact.characteristic_velocity",
                        "give `normal_stiffness` or `characteristic_velocity`, not both (the stiffness would win)",
                    ));
                }
                if let (2, Some(_)) = (d, s.characteristic_velocity) {
                    return Err(field(
                        "particles.contact.characteristic_velocity",
                        "sets k_n of the 3D (point-contact) linear law; discs (dimension = 2) take `normal_stiffness`, or k_n = π Y*/4 per unit thickness without it",
                    ));
                }
                if let Some(k) = s.normal_stiffness {
                    positive("particles.contact.normal_stiffness", k)?;
                } else if d == 3 {
                    match s.characteristic_velocity {
                        Some(v) => {
                            positive("particles.contact.characteristic_velocity", v)?;
                        }
                        None => {
                            return Err(field(
                                "particles.contact",
                                "the linear law in 3D needs `normal_stiffness` or `characteristic_velocity`",
                            ))
                        }
                    }
                }
                if !(s.tangential_ratio.is_finite() && s.tangential_ratio >= 0.0) {
                    return Err(field(
                        "particles.contact.tangential_ratio",
                        format!("must be a non-negative number, got {}", s.tangential_ratio),
                    ));
                }
            }
            _ => {}
        }

        let mut particles = Particles::<S>::default();
        let mut next_id = 0u64;
        for (b, l) in self.lattice.iter().enumerate() {
            let name = |f: &str| format!("particles.lattice[{b}].{f}");
            let first = vector::<S>(&name("first"), &l.first)?;
            let spacing = positive(&name("spacing"), l.spacing)?;
            let radius = positive(&name("radius"), l.radius)?;
            let mat = material(&name("material"), &l.material)?;
            let v = match &l.velocity {
                Some(v) => vector::<S>(&name("velocity"), v)?,
                None => S::zero(),
            };
            if l.counts.len() != S::DIM || l.counts.contains(&0) {
                return Err(field(
                    name("counts"),
                    format!("needs {} positive counts, got {:?}", S::DIM, l.counts),
                ));
            }
            let jitter = match &l.jitter {
                Some(j) => {
                    let jv = vector::<S>(&name("jitter"), j)?;
                    if j.iter().any(|&a| a < 0.0) {
                        return Err(field(name("jitter"), "amplitudes must be non-negative"));
                    }
                    Some(jv)
                }
                None => None,
            };
            let mut rng = SplitMix64(l.seed);
            let total: usize = l.counts.iter().product();
            for flat in 0..total {
                let mut x = first;
                let mut rest = flat;
                for k in 0..S::DIM {
                    let idx = rest % l.counts[k];
                    rest /= l.counts[k];
                    x[k] += spacing * idx as f64;
                }
                if let Some(j) = jitter {
                    for k in 0..S::DIM {
                        if j[k] > 0.0 {
                            x[k] += (2.0 * rng.uniform() - 1.0) * j[k];
                        }
                    }
                }
                let density = materials[mat as usize].density;
                particles.push(next_id, x, v, radius, density, mat, l.class);
                next_id += 1;
            }
        }
        for (s, one) in self.single.iter().enumerate() {
            let name = |f: &str| format!("particles.single[{s}].{f}");
            let x = vector::<S>(&name("position"), &one.position)?;
            let radius = positive(&name("radius"), one.radius)?;
            let mat = material(&name("material"), &one.material)?;
            let v = match &one.velocity {
                Some(v) => vector::<S>(&name("velocity"), v)?,
                None => S::zero(),
            };
            let density = materials[mat as usize].density;
            particles.push(next_id, x, v, radius, density, mat, one.class);
            next_id += 1;
        }
        if particles.is_empty() {
            return Err(field(
                "particles",
                "no particles: add `[[particles.lattice]]` or `[[particles.single]]`",
            ));
        }

        let walls = self.build_walls::<S>(&material)?;
        if self.enclosed {
            check_enclosed(&particles, &walls, &self.walls)?;
        }
        for (k, p) in self.probes.iter().enumerate() {
            p.check(S::DIM)
                .map_err(|m| field(format!("particles.probes[{k}]"), m))?;
            if let Some(id) = p.particle_id() {
                if id >= next_id {
                    return Err(field(
                        format!("particles.probes[{k}].id"),
                        format!("there is no particle {id} (ids are 0..{next_id})"),
                    ));
                }
            }
        }

        let (scale, what) = time_scale(&self.contact, &materials, &particles);
        let limit = stability_fraction(&self.contact) * scale;
        let dt = match self.dt {
            Some(dt) => {
                positive("particles.dt", dt)?;
                if dt > limit && !self.allow_unstable_dt {
                    return Err(DemError::TimeStep {
                        dt,
                        limit,
                        what: format!(
                            "{} × {what}, {scale:.3e} s",
                            stability_fraction(&self.contact)
                        ),
                    });
                }
                dt
            }
            None => 0.1 * scale,
        };
        let r_max = particles.radius.iter().cloned().fold(0.0, f64::max);
        let skin = match self.skin {
            Some(s) => positive("particles.skin", s)?,
            None => 0.5 * r_max,
        };
        if !(self.min_fluid_fraction > 0.0 && self.min_fluid_fraction < 1.0) {
            return Err(field(
                "particles.min_fluid_fraction",
                format!("must be in (0, 1), got {}", self.min_fluid_fraction),
            ));
        }
        if !(self.overlap_tolerance.is_finite() && self.overlap_tolerance >= 0.0) {
            return Err(field(
                "particles.overlap_tolerance",
                format!(
                    "must be a non-negative number, got {}",
                    self.overlap_tolerance
                ),
            ));
        }
        let dem = Dem::new(particles, walls, materials, self.contact, gravity, dt, skin);
        check_overlaps(&dem, self.overlap_tolerance)?;
        Ok(dem)
    }

    fn check_materials(&self) -> Result<Vec<Material>, DemError> {
        if self.materials.is_empty() {
            return Err(field(
                "particles.materials",
                "at least one `[[particles.materials]]` is needed",
            ));
        }
        for (k, m) in self.materials.iter().enumerate() {
            let name = |f: &str| format!("particles.materials[{k}].{f}");
            positive(&name("density"), m.density)?;
            positive(&name("youngs_modulus"), m.youngs_modulus)?;
            if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
                return Err(field(
                    name("poisson_ratio"),
                    format!("must be in (−1, 0.5), got {}", m.poisson_ratio),
                ));
            }
            if !(m.restitution > 0.0 && m.restitution <= 1.0) {
                return Err(field(
                    name("restitution"),
                    format!("must be in (0, 1], got {}", m.restitution),
                ));
            }
            for (f, x) in [
                ("friction", m.friction),
                ("rolling_friction", m.rolling_friction),
            ] {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(field(
                        name(f),
                        format!("must be a non-negative number, got {x}"),
                    ));
                }
            }
            if self.materials[..k].iter().any(|o| o.name == m.name) {
                return Err(field(name("name"), format!("{:?} is used twice", m.name)));
            }
        }
        Ok(self.materials.clone())
    }

    fn build_walls<S: Space>(&self, material: &MaterialLookup) -> Result<Vec<Wall<S>>, DemError> {
        let mut walls = Vec::new();
        for (w, cfg) in self.walls.iter().enumerate() {
            let name = |f: &str| format!("particles.walls[{w}].{f}");
            let (velocity, mat) = match cfg {
                WallConfig::Plane {
                    velocity,
                    material: m,
                    ..
                }
                | WallConfig::Polyline {
                    velocity,
                    material: m,
                    ..
                }
                | WallConfig::Triangle {
                    velocity,
                    material: m,
                    ..
                } => (velocity, material(&name("material"), m)?),
            };
            let velocity = match velocity {
                Some(v) => vector::<S>(&name("velocity"), v)?,
                None => S::zero(),
            };
            let wall = |shape| Wall {
                shape,
                velocity,
                offset: S::zero(),
                material: mat,
                source: w,
            };
            match cfg {
                WallConfig::Plane { point, normal, .. } => {
                    let point = vector::<S>(&name("point"), point)?;
                    let n = vector::<S>(&name("normal"), normal)?;
                    let len = S::norm2(n).sqrt();
                    if len == 0.0 {
                        return Err(field(name("normal"), "must not be zero"));
                    }
                    walls.push(wall(Shape::Plane {
                        point,
                        normal: n * (1.0 / len),
                    }));
                }
                WallConfig::Polyline { points, closed, .. } => {
                    if points.len() < 2 {
                        return Err(field(name("points"), "needs at least two points"));
                    }
                    let pts = points
                        .iter()
                        .enumerate()
                        .map(|(k, p)| vector::<S>(&name(&format!("points[{k}]")), p))
                        .collect::<Result<Vec<_>, _>>()?;
                    let n = pts.len();
                    let segments = if *closed { n } else { n - 1 };
                    for k in 0..segments {
                        let (a, b) = (pts[k], pts[(k + 1) % n]);
                        if S::norm2(b - a) == 0.0 {
                            return Err(field(
                                name("points"),
                                format!("points {k} and {} coincide", (k + 1) % n),
                            ));
                        }
                        walls.push(wall(Shape::Segment {
                            a,
                            b,
                            shared_start: k > 0 || *closed,
                        }));
                    }
                }
                WallConfig::Triangle { corners, .. } => {
                    if corners.len() != 3 {
                        return Err(field(name("corners"), "needs three corners"));
                    }
                    let c = corners
                        .iter()
                        .enumerate()
                        .map(|(k, p)| vector::<S>(&name(&format!("corners[{k}]")), p))
                        .collect::<Result<Vec<_>, _>>()?;
                    walls.push(wall(Shape::Triangle {
                        corners: [c[0], c[1], c[2]],
                    }));
                }
            }
        }
        Ok(walls)
    }
}

/// Finds a material index by the (optional) name a scene entry gives.
type MaterialLookup<'a> = dyn Fn(&str, &Option<String>) -> Result<u32, DemError> + 'a;

/// Every particle centre on the inner side of every plane and inside every closed polyline
/// (2D).
fn check_enclosed<S: Space>(
    p: &Particles<S>,
    walls: &[Wall<S>],
    cfg: &[WallConfig],
) -> Result<(), DemError> {
    let outside = |i: usize, wall: usize| DemError::NotEnclosed {
        id: p.id[i],
        position: (0..S::DIM).map(|k| p.x[i][k]).collect(),
        wall,
    };
    for w in walls {
        if w.plane_distance(p.x[0]).is_some() {
            for i in 0..p.len() {
                if w.plane_distance(p.x[i]).unwrap_or(0.0) <= 0.0 {
                    return Err(outside(i, w.source));
                }
            }
        }
    }
    if S::DIM == 2 {
        for (w, c) in cfg.iter().enumerate() {
            if let WallConfig::Polyline {
                points,
                closed: true,
                ..
            } = c
            {
                for i in 0..p.len() {
                    if !inside_polygon(p.x[i][0], p.x[i][1], points) {
                        return Err(outside(i, w));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Crossing-number test of a point against a polygon.
fn inside_polygon(x: f64, y: f64, poly: &[Vec<f64>]) -> bool {
    let n = poly.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (&poly[k], &poly[(k + 1) % n]);
        if (a[1] > y) != (b[1] > y) {
            let xc = a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if x < xc {
                inside = !inside;
            }
        }
    }
    inside
}

/// Fails if two particles overlap by more than `tolerance` of the smaller radius.
fn check_overlaps<S: Space>(dem: &Dem<S>, tolerance: f64) -> Result<(), DemError> {
    let p = dem.particles();
    let nb = &dem.state.neighbours;
    for (&i, &j) in nb.pair_i.iter().zip(&nb.pair_j) {
        let (i, j) = (i as usize, j as usize);
        let overlap = p.radius[i] + p.radius[j] - S::norm2(p.x[i] - p.x[j]).sqrt();
        let relative = overlap / p.radius[i].min(p.radius[j]);
        if relative > tolerance {
            return Err(DemError::Overlap {
                a: p.id[i],
                b: p.id[j],
                overlap,
                relative,
                tolerance,
            });
        }
    }
    Ok(())
}

/// SplitMix64 (Steele, Lea and Flood 2014): the jitter's generator, small enough to reproduce
/// in the reference scripts (`validation/dem_inputs/generate_lattice.py`).
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}
