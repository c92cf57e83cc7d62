//! The DEM time integration: velocity Verlet (the central-difference scheme of Eqs. 29b/31b),
//! ordered as LIGGGHTS' `fix nve/sphere`:
//!
//! 1. half kick: v += ½Δt F/m, ω += ½Δt T/I; drift: x += Δt v; walls move;
//! 2. [`Dem::compute_forces`] at the new positions: contacts (Eqs. 14–15), self-weight
//!    (Eq. 13) and the fluid force held from the coupling (F^fp of Eq. 12);
//! 3. half kick with the new forces.
//!
//! [`Dem::advance_to`] takes as many sub-steps as the contact time step needs to reach an outer
//! time (the fluid's t^{n+1}); [`Dem::save`] / [`Dem::restore`] keep the full state, contact
//! histories included, so the coupling can roll a step back and redo it bit for bit.

use crate::contact::{self, ContactLaw, Evaluation, Interaction, Motion, Touch};
use crate::fluid_forces::FluidForcing;
use crate::material::{Material, PairTable};
use crate::neighbours::Neighbours;
use crate::particles::{Class, Particles};
use crate::space::Space;
use crate::walls::Wall;
use crate::DemError;
use rayon::prelude::*;

mod team;

/// Everything that changes during a run; [`Dem::save`] copies it, [`Dem::restore`] puts it back.
#[derive(Debug)]
pub struct State<S: Space> {
    /// The particles.
    pub particles: Particles<S>,
    /// Verlet lists with the contact histories.
    pub neighbours: Neighbours<S>,
    /// Wall displacements since t = 0.
    pub wall_offsets: Vec<S::Vector>,
    /// Time, s.
    pub t: f64,
    /// Steps taken.
    pub steps: u64,
    /// Per particle: time spent touching anything, s.
    pub contact_time: Vec<f64>,
    /// Per particle: number of contacts in the last force evaluation.
    pub contacts: Vec<u32>,
}

clone_in_place!(State {
    particles,
    neighbours,
    wall_offsets,
    t,
    steps,
    contact_time,
    contacts,
});

/// The DEM solver.
#[derive(Debug)]
pub struct Dem<S: Space> {
    /// The evolving state.
    pub state: State<S>,
    /// Walls (their offsets live in the state).
    pub walls: Vec<Wall<S>>,
    /// Materials, indexed by `Particles::material` and `Wall::material`.
    pub materials: Vec<Material>,
    /// Contact law.
    pub law: ContactLaw,
    /// Gravity, m/s².
    pub gravity: S::Vector,
    /// Time step, s.
    pub dt: f64,
    /// Fluid forces of a coupled run: drag and buoyancy from the fluid held at each particle,
    /// re-evaluated every sub-step with the particle's own velocity.
    pub forcing: Option<FluidForcing<S>>,
    /// Mean drag on each particle over the last [`Dem::advance_to`] (what the fluid receives
    /// for Eq. 18, so that the momentum the particles gain is the momentum the fluid loses).
    pub mean_drag: Vec<S::Vector>,
    /// Mean drag coefficient |F_d| / |slip| over the last [`Dem::advance_to`].
    pub mean_beta: Vec<f64>,
    /// Impulse of the walls on the particles over the last [`Dem::advance_to`], N s (per unit
    /// thickness in 2D): the trapezoidal sum of the wall contact forces over the sub-steps,
    /// which is how velocity Verlet applies them. For the momentum balance of a coupled run.
    pub wall_impulse: S::Vector,
    /// The wall force of the last force evaluation that `wall_impulse` has counted.
    wall_force_counted: S::Vector,
    drag_now: Vec<S::Vector>,
    beta_now: Vec<f64>,
    table: PairTable,
    pair_out: Vec<Interaction<S>>,
    pair_touching: Vec<bool>,
    wall_out: Vec<Interaction<S>>,
    wall_touching: Vec<bool>,
}

/// Below this many particles the sub-steps run on one thread even when more are available.
const TEAM_MIN_PARTICLES: usize = 256;

/// Minimum work per rayon task (particles or contacts): large enough that a task costs
/// several microseconds, so that waking a second thread pays.
const CHUNK: usize = 1024;

impl<S: Space> Dem<S> {
    /// A solver over `particles`; builds the neighbour lists and evaluates the initial forces
    /// (without advancing any contact history).
    pub fn new(
        particles: Particles<S>,
        walls: Vec<Wall<S>>,
        materials: Vec<Material>,
        law: ContactLaw,
        gravity: S::Vector,
        dt: f64,
        skin: f64,
    ) -> Dem<S> {
        let n = particles.len();
        let table = PairTable::new(&materials);
        let mut neighbours = Neighbours::new(skin);
        neighbours.build(&particles, &walls);
        let wall_offsets = walls.iter().map(|w| w.offset).collect();
        let mut dem = Dem {
            state: State {
                particles,
                neighbours,
                wall_offsets,
                t: 0.0,
                steps: 0,
                contact_time: vec![0.0; n],
                contacts: vec![0; n],
            },
            walls,
            materials,
            law,
            gravity,
            dt,
            forcing: None,
            mean_drag: vec![S::zero(); n],
            mean_beta: vec![0.0; n],
            wall_impulse: S::zero(),
            wall_force_counted: S::zero(),
            drag_now: vec![S::zero(); n],
            beta_now: vec![0.0; n],
            table,
            pair_out: Vec::new(),
            pair_touching: Vec::new(),
            wall_out: Vec::new(),
            wall_touching: Vec::new(),
        };
        dem.compute_forces(false);
        dem
    }

    /// The particles.
    pub fn particles(&self) -> &Particles<S> {
        &self.state.particles
    }

    /// Mutable particles (e.g. to set the fluid force before a step).
    pub fn particles_mut(&mut self) -> &mut Particles<S> {
        &mut self.state.particles
    }

    /// Current time, s.
    pub fn time(&self) -> f64 {
        self.state.t
    }

    /// A copy of the full state.
    pub fn save(&self) -> State<S> {
        self.state.clone()
    }

    /// Puts a saved state back; the next steps repeat the saved run bit for bit.
    pub fn restore(&mut self, saved: &State<S>) {
        self.state.clone_from(saved);
        for (w, &o) in self.walls.iter_mut().zip(&self.state.wall_offsets) {
            w.offset = o;
        }
    }

    /// Sub-steps of at most `dt` to reach `t_target` exactly; returns their number. The fluid
    /// force in `particles.fluid_force` is held for all of them.
    pub fn advance_to(&mut self, t_target: f64) -> Result<usize, DemError> {
        let span = t_target - self.state.t;
        if span <= 0.0 {
            return Ok(0);
        }
        // Tolerate rounding in `span` (outer times are sums of steps).
        let n = (span / self.dt * (1.0 - 1e-9)).ceil().max(1.0) as usize;
        let h = span / n as f64;
        let coupled = self.forcing.is_some();
        if coupled {
            self.mean_drag.iter_mut().for_each(|d| *d = S::zero());
            self.mean_beta.iter_mut().for_each(|b| *b = 0.0);
        }
        self.wall_impulse = S::zero();
        self.wall_force_counted = self.wall_force_total();
        let threads = rayon::current_num_threads();
        if threads > 1 && self.state.particles.len() >= TEAM_MIN_PARTICLES {
            self.steps_on_team(n, h, span, threads);
            // The team counted the wall impulse of all steps but the last.
            self.count_wall_impulse(h);
            self.state.t = t_target;
            self.check_finite()?;
            return Ok(n);
        }
        for k in 0..n {
            self.step(h);
            self.count_wall_impulse(h);
            if coupled {
                for (m, &d) in self.mean_drag.iter_mut().zip(&self.drag_now) {
                    *m += d * (h / span);
                }
                for (m, &b) in self.mean_beta.iter_mut().zip(&self.beta_now) {
                    *m += b * (h / span);
                }
            }
            if k + 1 == n {
                self.state.t = t_target;
            }
        }
        self.check_finite()?;
        Ok(n)
    }

    /// Sum of the forces of the touching wall contacts on the particles (current outputs).
    fn wall_force_total(&self) -> S::Vector {
        let mut total = S::zero();
        for (out, &touching) in self.wall_out.iter().zip(&self.wall_touching) {
            if touching {
                total += out.force;
            }
        }
        total
    }

    /// Adds a sub-step of length `h` to `wall_impulse`: ½ h (F_w before + F_w after).
    fn count_wall_impulse(&mut self, h: f64) {
        let now = self.wall_force_total();
        self.wall_impulse += (self.wall_force_counted + now) * (0.5 * h);
        self.wall_force_counted = now;
    }

    /// One velocity-Verlet step of length `h`.
    pub fn step(&mut self, h: f64) {
        self.kick(0.5 * h);
        self.drift(h);
        self.state.t += h;
        self.state.steps += 1;
        if self
            .state
            .neighbours
            .outdated(&self.state.particles, &self.walls)
        {
            self.state
                .neighbours
                .build(&self.state.particles, &self.walls);
        }
        self.compute_forces_with(h, true);
        self.kick(0.5 * h);
        let st = &mut self.state;
        for (t, &c) in st.contact_time.iter_mut().zip(&st.contacts) {
            if c > 0 {
                *t += h;
            }
        }
    }

    /// Half kick. Serial: a few flops per particle cost less than waking a second thread.
    fn kick(&mut self, h: f64) {
        let p = &mut self.state.particles;
        for i in 0..p.len() {
            p.v[i] += p.force[i] * (h / p.mass[i]);
            if p.class[i] == Class::Macroscopic {
                p.w[i] += p.torque[i] * (h / p.inertia[i]);
            }
        }
    }

    /// Drift of the particles and the walls (serial, as the kick).
    fn drift(&mut self, h: f64) {
        let p = &mut self.state.particles;
        for (x, &v) in p.x.iter_mut().zip(&p.v) {
            *x += v * h;
        }
        for (w, o) in self.walls.iter_mut().zip(&mut self.state.wall_offsets) {
            *o += w.velocity * h;
            w.offset = *o;
        }
    }

    /// Evaluates all forces at the current positions with step `self.dt` for the histories.
    pub fn compute_forces(&mut self, update_history: bool) {
        self.compute_forces_with(self.dt, update_history);
    }

    fn compute_forces_with(&mut self, h: f64, update_history: bool) {
        self.size_contact_outputs();
        let k = Kernels {
            law: &self.law,
            table: &self.table,
            walls: &self.walls,
            p: &self.state.particles,
            update_history,
        };
        let nb = &mut self.state.neighbours;
        // Pairs: each writes only its own output and history.
        (
            &mut self.pair_out,
            &mut self.pair_touching,
            &mut nb.pair_shear,
        )
            .into_par_iter()
            .zip((&nb.pair_i, &nb.pair_j).into_par_iter())
            .with_min_len(CHUNK)
            .for_each(|((out, touching, shear), (&i, &j))| {
                *touching = k.pair(i as usize, j as usize, h, out, shear);
            });
        // Walls: the same, particle against wall.
        (
            &mut self.wall_out,
            &mut self.wall_touching,
            &mut nb.wall_shear,
        )
            .into_par_iter()
            .zip((&nb.wall_particle, &nb.wall_index).into_par_iter())
            .with_min_len(CHUNK)
            .for_each(|((out, touching, shear), (&i, &w))| {
                *touching = k.wall(i as usize, w as usize, h, out, shear);
            });
        // Fluid forces at the current velocities (coupled runs).
        let gravity = self.gravity;
        if let Some(forcing) = &self.forcing {
            let p = &mut self.state.particles;
            for i in 0..p.len() {
                let (drag, buoyancy, beta) =
                    forcing.forces(i, p.radius[i], p.x[i], p.v[i], gravity);
                self.drag_now[i] = drag;
                self.beta_now[i] = beta;
                p.fluid_force[i] = drag + buoyancy;
            }
        }
        // Sums per particle in a fixed order: own pairs, pairs as second, walls.
        let p = &mut self.state.particles;
        let sums = Sums {
            pair_out: &self.pair_out,
            pair_touching: &self.pair_touching,
            wall_out: &self.wall_out,
            wall_touching: &self.wall_touching,
            nb: &self.state.neighbours,
            mass: &p.mass,
            fluid_force: &p.fluid_force,
            gravity,
        };
        (&mut p.force, &mut p.torque, &mut self.state.contacts)
            .into_par_iter()
            .enumerate()
            .with_min_len(CHUNK)
            .for_each(|(i, (f, t, contacts))| {
                (*f, *t, *contacts) = sums.of(i);
            });
    }

    /// Sizes the per-contact outputs to the current neighbour lists.
    fn size_contact_outputs(&mut self) {
        let none = Interaction {
            force: S::zero(),
            torque_i: S::angular_zero(),
            torque_j: S::angular_zero(),
        };
        let nb = &self.state.neighbours;
        self.pair_out.resize(nb.pair_i.len(), none);
        self.pair_touching.resize(nb.pair_i.len(), false);
        self.wall_out.resize(nb.wall_particle.len(), none);
        self.wall_touching.resize(nb.wall_particle.len(), false);
    }

    /// The per-particle sums over the current contact outputs (used by the thread team).
    fn sums(&self) -> Sums<'_, S> {
        Sums {
            pair_out: &self.pair_out,
            pair_touching: &self.pair_touching,
            wall_out: &self.wall_out,
            wall_touching: &self.wall_touching,
            nb: &self.state.neighbours,
            mass: &self.state.particles.mass,
            fluid_force: &self.state.particles.fluid_force,
            gravity: self.gravity,
        }
    }

    fn kernels(&self, update_history: bool) -> Kernels<'_, S> {
        Kernels {
            law: &self.law,
            table: &self.table,
            walls: &self.walls,
            p: &self.state.particles,
            update_history,
        }
    }

    fn check_finite(&self) -> Result<(), DemError> {
        let p = &self.state.particles;
        for i in 0..p.len() {
            let bad = (0..S::DIM).any(|k| !(p.x[i][k].is_finite() && p.v[i][k].is_finite()));
            if bad {
                return Err(DemError::Diverged {
                    t: self.state.t,
                    id: p.id[i],
                });
            }
        }
        Ok(())
    }

    /// Number of contacts touching now (pairs and walls).
    pub fn contact_count(&self) -> usize {
        self.pair_touching.iter().filter(|&&t| t).count()
            + self.wall_touching.iter().filter(|&&t| t).count()
    }
}

/// The contact computations, shared by the serial path and the thread team.
struct Kernels<'a, S: Space> {
    law: &'a ContactLaw,
    table: &'a PairTable,
    walls: &'a [Wall<S>],
    p: &'a Particles<S>,
    update_history: bool,
}

impl<S: Space> Kernels<'_, S> {
    fn eval(&self, h: f64, tangential: bool) -> Evaluation {
        Evaluation {
            dim: S::DIM,
            dt: h,
            tangential,
            update_history: self.update_history,
        }
    }

    /// Pair (i, j): writes the interaction if touching (and then returns true); resets the
    /// history otherwise.
    #[inline]
    fn pair(
        &self,
        i: usize,
        j: usize,
        h: f64,
        out: &mut Interaction<S>,
        shear: &mut S::Vector,
    ) -> bool {
        let p = self.p;
        let d = p.x[i] - p.x[j];
        let dist2 = S::norm2(d);
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let sum = ri + rj;
        if dist2 >= sum * sum {
            // `out` is read only where touching.
            *shear = S::zero();
            return false;
        }
        let dist = dist2.sqrt();
        let overlap = sum - dist;
        let (mi, mj) = (p.mass[i], p.mass[j]);
        let touch = Touch {
            en: d * (1.0 / dist),
            overlap,
            arm_i: ri - 0.5 * overlap,
            arm_j: rj - 0.5 * overlap,
            reff: ri * rj / sum,
            meff: mi * mj / (mi + mj),
        };
        let motion = Motion {
            v_i: p.v[i],
            v_j: p.v[j],
            w_i: p.w[i],
            w_j: p.w[j],
        };
        let tangential = p.class[i] == Class::Macroscopic && p.class[j] == Class::Macroscopic;
        let c = self.table.get(p.material[i], p.material[j]);
        *out = contact::interact(
            self.law,
            c,
            &touch,
            &motion,
            self.eval(h, tangential),
            shear,
        );
        true
    }

    /// Particle i against wall w, likewise.
    #[inline]
    fn wall(
        &self,
        i: usize,
        w: usize,
        h: f64,
        out: &mut Interaction<S>,
        shear: &mut S::Vector,
    ) -> bool {
        let p = self.p;
        let wall = &self.walls[w];
        let r = p.radius[i];
        let Some(wt) = wall.touch(p.x[i], r) else {
            *shear = S::zero();
            return false;
        };
        let overlap = r - wt.distance;
        let touch = Touch {
            en: wt.en,
            overlap,
            arm_i: r - 0.5 * overlap,
            arm_j: 0.0,
            reff: r,
            meff: p.mass[i],
        };
        let motion = Motion {
            v_i: p.v[i],
            v_j: wall.velocity,
            w_i: p.w[i],
            w_j: S::angular_zero(),
        };
        let c = self.table.get(p.material[i], wall.material);
        let tangential = p.class[i] == Class::Macroscopic;
        *out = contact::interact(
            self.law,
            c,
            &touch,
            &motion,
            self.eval(h, tangential),
            shear,
        );
        true
    }
}

/// The per-particle sums of contact forces, in a fixed order: own pairs, pairs as second,
/// walls; plus weight and the fluid force.
struct Sums<'a, S: Space> {
    pair_out: &'a [Interaction<S>],
    pair_touching: &'a [bool],
    wall_out: &'a [Interaction<S>],
    wall_touching: &'a [bool],
    nb: &'a Neighbours<S>,
    mass: &'a [f64],
    fluid_force: &'a [S::Vector],
    gravity: S::Vector,
}

impl<S: Space> Sums<'_, S> {
    #[inline]
    fn of(&self, i: usize) -> (S::Vector, S::Angular, u32) {
        let nb = self.nb;
        let mut force = self.gravity * self.mass[i] + self.fluid_force[i];
        let mut torque = S::angular_zero();
        let mut count = 0;
        for k in nb.pair_start[i] as usize..nb.pair_start[i + 1] as usize {
            if self.pair_touching[k] {
                force += self.pair_out[k].force;
                torque += self.pair_out[k].torque_i;
                count += 1;
            }
        }
        for &k in &nb.second_pairs[nb.second_start[i] as usize..nb.second_start[i + 1] as usize] {
            let k = k as usize;
            if self.pair_touching[k] {
                force -= self.pair_out[k].force;
                torque += self.pair_out[k].torque_j;
                count += 1;
            }
        }
        for k in nb.wall_start[i] as usize..nb.wall_start[i + 1] as usize {
            if self.wall_touching[k] {
                force += self.wall_out[k].force;
                torque += self.wall_out[k].torque_i;
                count += 1;
            }
        }
        (force, torque, count)
    }
}
