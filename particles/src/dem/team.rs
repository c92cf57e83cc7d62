//! Sub-steps on several threads: a team of threads that stays alive for a whole
//! [`Dem::advance_to`] and meets at spinning barriers between the four phases of each step,
//! with a static partition of particles, pairs and wall contacts.
//!
//! Why not rayon here: a DEM step of a few thousand particles takes a few hundred microseconds
//! in four phases, and a rayon worker that goes idle between them sleeps; waking it costs more
//! than the phase (measured: two threads were slower than one). A spinning barrier costs about
//! a microsecond.
//!
//! Soundness. Every array a phase writes is written through a raw view ([`Slice`]) taken from a
//! `&mut` at an exclusive point (before the team starts, or by thread 0 alone between two
//! barriers after a rebuild of the neighbour lists); each thread writes only its own index range,
//! and nothing written in a phase is read by another thread before the barrier that ends it.
//! During a phase, threads read the solver through shared references only, and no reference to
//! an element being written exists. The arithmetic per particle and per contact is the serial
//! code's and the sums run in the same order, so the result is bit-identical to one thread.

use super::Dem;
use crate::particles::Class;
use crate::space::Space;
use std::cell::UnsafeCell;
use std::ops::Range;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// A barrier whose waiters spin (yielding after a while), for phases of microseconds.
struct SpinBarrier {
    n: usize,
    count: AtomicUsize,
    generation: AtomicUsize,
    /// Set when a thread of the team panicked: the others leave the barrier and panic too,
    /// instead of spinning forever.
    poisoned: AtomicBool,
}

impl SpinBarrier {
    fn new(n: usize) -> Self {
        SpinBarrier {
            n,
            count: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
        }
    }

    fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.count.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.count.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::AcqRel);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            if self.poisoned.load(Ordering::Relaxed) {
                panic!("another thread of the DEM team panicked");
            }
            if spins < 1 << 16 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// Part `k` of `0..n` split into `parts` contiguous ranges.
fn part(n: usize, parts: usize, k: usize) -> Range<usize> {
    (n * k / parts)..(n * (k + 1) / parts)
}

/// Raw view of a slice for disjoint writes by several threads.
struct Slice<T>(*mut T, usize);

impl<T> Clone for Slice<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Slice<T> {}

impl<T> Slice<T> {
    fn of(v: &mut [T]) -> Self {
        Slice(v.as_mut_ptr(), v.len())
    }
    /// SAFETY: no other thread reads or writes index `i` in the current phase.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    unsafe fn at(&self, i: usize) -> &mut T {
        assert!(i < self.1);
        unsafe { &mut *self.0.add(i) }
    }
}

/// The write views of one step's phases.
struct Views<S: Space> {
    x: Slice<S::Vector>,
    v: Slice<S::Vector>,
    w: Slice<S::Angular>,
    force: Slice<S::Vector>,
    torque: Slice<S::Angular>,
    fluid_force: Slice<S::Vector>,
    contacts: Slice<u32>,
    contact_time: Slice<f64>,
    drag_now: Slice<S::Vector>,
    beta_now: Slice<f64>,
    mean_drag: Slice<S::Vector>,
    mean_beta: Slice<f64>,
    pair_out: Slice<crate::contact::Interaction<S>>,
    pair_touching: Slice<bool>,
    pair_shear: Slice<S::Vector>,
    wall_out: Slice<crate::contact::Interaction<S>>,
    wall_touching: Slice<bool>,
    wall_shear: Slice<S::Vector>,
}

impl<S: Space> Views<S> {
    fn of(dem: &mut Dem<S>) -> Views<S> {
        let p = &mut dem.state.particles;
        let nb = &mut dem.state.neighbours;
        Views {
            x: Slice::of(&mut p.x),
            v: Slice::of(&mut p.v),
            w: Slice::of(&mut p.w),
            force: Slice::of(&mut p.force),
            torque: Slice::of(&mut p.torque),
            fluid_force: Slice::of(&mut p.fluid_force),
            contacts: Slice::of(&mut dem.state.contacts),
            contact_time: Slice::of(&mut dem.state.contact_time),
            drag_now: Slice::of(&mut dem.drag_now),
            beta_now: Slice::of(&mut dem.beta_now),
            mean_drag: Slice::of(&mut dem.mean_drag),
            mean_beta: Slice::of(&mut dem.mean_beta),
            pair_out: Slice::of(&mut dem.pair_out),
            pair_touching: Slice::of(&mut dem.pair_touching),
            pair_shear: Slice::of(&mut nb.pair_shear),
            wall_out: Slice::of(&mut dem.wall_out),
            wall_touching: Slice::of(&mut dem.wall_touching),
            wall_shear: Slice::of(&mut nb.wall_shear),
        }
    }
}

/// The solver and its views, shared by the team under the discipline of the module doc.
struct Team<S: Space> {
    dem: *mut Dem<S>,
    views: UnsafeCell<Views<S>>,
}

// SAFETY: see the module documentation.
unsafe impl<S: Space> Sync for Team<S> {}

impl<S: Space> Team<S> {
    /// Shared access during a phase.
    fn read(&self) -> &Dem<S> {
        unsafe { &*self.dem }
    }
    /// The write views of the current phase.
    fn views(&self) -> &Views<S> {
        unsafe { &*self.views.get() }
    }
    /// Exclusive access. SAFETY: only thread 0, between two barriers, while the others wait.
    #[allow(clippy::mut_from_ref)]
    unsafe fn exclusive(&self) -> &mut Dem<S> {
        unsafe { &mut *self.dem }
    }
    /// Takes the views again (after the neighbour lists were rebuilt). SAFETY: as `exclusive`.
    unsafe fn refresh(&self) {
        unsafe { *self.views.get() = Views::of(&mut *self.dem) };
    }
}

impl<S: Space> Dem<S> {
    /// `n` velocity-Verlet steps of length `h` on `threads` threads, accumulating the drag means
    /// over `span`; bit-identical to the serial loop of [`Dem::advance_to`].
    pub(super) fn steps_on_team(&mut self, n: usize, h: f64, span: f64, threads: usize) {
        let coupled = self.forcing.is_some();
        self.size_contact_outputs();
        let views = Views::of(self);
        let team = Team {
            dem: self as *mut Dem<S>,
            views: UnsafeCell::new(views),
        };
        let barrier = SpinBarrier::new(threads);
        let max_disp: Vec<AtomicU64> = (0..threads).map(|_| AtomicU64::new(0)).collect();
        let run = |tid: usize| {
            for step in 0..n {
                // Phase 1: half kick and drift of own particles.
                {
                    let (dem, v) = (team.read(), team.views());
                    let p = &dem.state.particles;
                    for i in part(p.id.len(), threads, tid) {
                        unsafe {
                            let vi = v.v.at(i);
                            *vi += p.force[i] * (0.5 * h / p.mass[i]);
                            if p.class[i] == Class::Macroscopic {
                                *v.w.at(i) += p.torque[i] * (0.5 * h / p.inertia[i]);
                            }
                            *v.x.at(i) += *vi * h;
                        }
                    }
                }
                barrier.wait();
                // Phase 2: own particles' displacement since the lists were built.
                {
                    let dem = team.read();
                    let range = part(dem.state.particles.id.len(), threads, tid);
                    let d2 = dem
                        .state
                        .neighbours
                        .max_displacement2(&dem.state.particles, range);
                    max_disp[tid].store(d2.to_bits(), Ordering::Relaxed);
                }
                barrier.wait();
                // Thread 0 alone: walls, time, and the lists if outdated.
                if tid == 0 {
                    let dem = unsafe { team.exclusive() };
                    // The wall contacts of the step before are still in place: count them.
                    if step > 0 {
                        dem.count_wall_impulse(h);
                    }
                    for (wall, o) in dem.walls.iter_mut().zip(&mut dem.state.wall_offsets) {
                        *o += wall.velocity * h;
                        wall.offset = *o;
                    }
                    dem.state.t += h;
                    dem.state.steps += 1;
                    let d2 = max_disp
                        .iter()
                        .map(|a| f64::from_bits(a.load(Ordering::Relaxed)))
                        .fold(0.0, f64::max);
                    if dem.state.neighbours.outdated_after(d2, &dem.walls) {
                        dem.state.neighbours.build(&dem.state.particles, &dem.walls);
                        dem.size_contact_outputs();
                        unsafe { team.refresh() };
                    }
                }
                barrier.wait();
                // Phase 3: own pairs, own wall contacts, own particles' fluid forces.
                {
                    let (dem, v) = (team.read(), team.views());
                    let nb = &dem.state.neighbours;
                    let kernels = dem.kernels(true);
                    for k in part(nb.pair_i.len(), threads, tid) {
                        unsafe {
                            *v.pair_touching.at(k) = kernels.pair(
                                nb.pair_i[k] as usize,
                                nb.pair_j[k] as usize,
                                h,
                                v.pair_out.at(k),
                                v.pair_shear.at(k),
                            );
                        }
                    }
                    for k in part(nb.wall_particle.len(), threads, tid) {
                        unsafe {
                            *v.wall_touching.at(k) = kernels.wall(
                                nb.wall_particle[k] as usize,
                                nb.wall_index[k] as usize,
                                h,
                                v.wall_out.at(k),
                                v.wall_shear.at(k),
                            );
                        }
                    }
                    if let Some(forcing) = &dem.forcing {
                        let p = &dem.state.particles;
                        for i in part(p.id.len(), threads, tid) {
                            let (drag, buoyancy, beta) =
                                forcing.forces(i, p.radius[i], p.x[i], p.v[i], dem.gravity);
                            unsafe {
                                *v.drag_now.at(i) = drag;
                                *v.beta_now.at(i) = beta;
                                *v.fluid_force.at(i) = drag + buoyancy;
                            }
                        }
                    }
                }
                barrier.wait();
                // Phase 4: own particles' sums, second half kick, contact time, drag means.
                {
                    let (dem, v) = (team.read(), team.views());
                    let p = &dem.state.particles;
                    let sums = dem.sums();
                    for i in part(p.id.len(), threads, tid) {
                        let (force, torque, count) = sums.of(i);
                        unsafe {
                            *v.force.at(i) = force;
                            *v.torque.at(i) = torque;
                            *v.contacts.at(i) = count;
                            *v.v.at(i) += force * (0.5 * h / p.mass[i]);
                            if p.class[i] == Class::Macroscopic {
                                *v.w.at(i) += torque * (0.5 * h / p.inertia[i]);
                            }
                            if count > 0 {
                                *v.contact_time.at(i) += h;
                            }
                            if coupled {
                                *v.mean_drag.at(i) += *v.drag_now.at(i) * (h / span);
                                *v.mean_beta.at(i) += *v.beta_now.at(i) * (h / span);
                            }
                        }
                    }
                }
                barrier.wait();
            }
        };
        // A panic on one thread poisons the barrier, so the others stop too; the first panic
        // is then raised here.
        let guarded = |tid: usize| {
            if let Err(e) = catch_unwind(AssertUnwindSafe(|| run(tid))) {
                barrier.poisoned.store(true, Ordering::Relaxed);
                resume_unwind(e);
            }
        };
        let guarded = &guarded;
        std::thread::scope(|scope| {
            for tid in 1..threads {
                scope.spawn(move || guarded(tid));
            }
            guarded(0);
        });
    }
}
