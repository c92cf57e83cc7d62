//! The particle process of a coupled scene (DESIGN.md, "Coupling per Newton iteration"): it
//! answers the fluid process message by message.
//!
//! - `Begin`: the particles at t = 0 (`State`).
//! - `Fields` (every Newton iteration k of step n): back to the committed state at tⁿ, hold the
//!   fluid fields it was sent, advance to tⁿ⁺¹ with DEM sub-steps (drag and buoyancy
//!   re-evaluated each sub-step with the particle's own velocity), answer with `State`.
//! - `Commit`: tⁿ⁺¹ becomes the committed state (and a VTK frame if asked); `Ack` carries the
//!   particle kinetic energy, momentum (D), the walls' impulse on the particles over the step
//!   (D) and the particles' weight (D), for the momentum balance, then the particle probes for
//!   the fluid's `series.csv` row.
//! - `Rollback`: back to tⁿ. `Shutdown`: done.
//!
//! `State` records, per particle: x (D values), v (D), mean drag over the step (D), mean drag
//! coefficient |F_d|/|slip|. The `State` answering `Begin` has the particle's volume as one more,
//! last value; volumes do not change, so they are not sent again.
//!
//! `Fields` carries only what the scene's drag closure reads ([`FieldsLayout`]). Records, per
//! particle: fluid velocity (D), n_f, and ∇p (D) if the buoyancy is Ω ∇p. Then, in the tail,
//! one record per particle that the free surface concerns: the particle's index, and the
//! surface as a half-plane, outward normal (D) and offset (a point x lies `offset − normal·x`
//! below the surface; −∞: out of the fluid's reach). A particle without a tail record is in
//! the fluid, away from its surface (offset +∞). Most particles are: in `suspension_10k.toml`
//! the tail is empty and a `Fields` message has 5 values per particle instead of 8.

use crate::exchange::protocol::FLAG_FRAME;
use crate::exchange::{ExchangeError, Header, Kind, PayloadWriter, Transport};
use crate::particle_process::Backend;
use crate::scene::Scene;
use anyhow::{bail, Context, Result};
use particles::fluid_forces::{Buoyancy, DragClosure, FluidForcing, FluidSeen};
use particles::{Dem, Space};
use std::path::Path;
use std::time::Duration;

/// Values per particle in a `State` message.
pub fn state_fields(dim: usize) -> usize {
    3 * dim + 1
}

/// Values per particle in the `State` answering `Begin`: [`state_fields`] and the volume.
pub fn begin_state_fields(dim: usize) -> usize {
    state_fields(dim) + 1
}

/// What a `Fields` message carries (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldsLayout {
    /// 2 or 3.
    pub dim: usize,
    /// Whether ∇p is sent (the closure's buoyancy is Ω ∇p).
    pub grad_p: bool,
}

impl FieldsLayout {
    /// The layout for a scene of dimension `dim` whose particles use `closure`.
    pub fn new(dim: usize, closure: DragClosure) -> FieldsLayout {
        FieldsLayout {
            dim,
            grad_p: closure.buoyancy() == Buoyancy::PressureGradient,
        }
    }

    /// Values per particle record.
    pub fn fields(&self) -> usize {
        self.dim + 1 + if self.grad_p { self.dim } else { 0 }
    }

    /// Values per free-surface record of the tail: index, normal (D), offset.
    pub fn surface_record(&self) -> usize {
        self.dim + 2
    }
}

/// Packs the particles' `State`, with volumes if `volumes` (the answer to `Begin`).
fn state_payload<S: Space>(dem: &Dem<S>, volumes: bool, out: &mut PayloadWriter) {
    let (p, d) = (dem.particles(), S::DIM);
    let mut r = [0.0; 11];
    let sf = state_fields(d) + usize::from(volumes);
    for i in 0..p.len() {
        for k in 0..d {
            r[k] = p.x[i][k];
            r[d + k] = p.v[i][k];
            r[2 * d + k] = dem.mean_drag[i][k];
        }
        r[3 * d] = dem.mean_beta[i];
        r[3 * d + 1] = p.volume(i);
        out.extend(&r[..sf]);
    }
}

/// Reads a `Fields` payload of `n` records in `layout` into what the DEM holds during a step.
/// A malformed tail is an error (a particle index that is not one).
fn read_fields<S: Space>(
    layout: FieldsLayout,
    n: usize,
    data: &[f64],
    seen: &mut FluidSeen<S>,
) -> Result<(), ExchangeError> {
    let (d, ff, sr) = (S::DIM, layout.fields(), layout.surface_record());
    let vector = |c: &[f64]| S::from_slice(c).expect("D components");
    let (records, tail) = data.split_at(n * ff);
    for (i, r) in records.chunks_exact(ff).enumerate() {
        seen.velocity[i] = vector(&r[..d]);
        seen.fraction[i] = r[d];
        if layout.grad_p {
            seen.grad_p[i] = vector(&r[d + 1..2 * d + 1]);
        }
    }
    seen.surface_offset.fill(f64::INFINITY);
    if tail.len() % sr != 0 {
        return Err(ExchangeError::Protocol(format!(
            "the free-surface tail of Fields has {} values, not a multiple of {sr}",
            tail.len()
        )));
    }
    for r in tail.chunks_exact(sr) {
        let i = r[0] as usize;
        if r[0] != i as f64 || i >= n {
            return Err(ExchangeError::Protocol(format!(
                "a free-surface record of Fields names particle {}, of {n}",
                r[0]
            )));
        }
        seen.surface_normal[i] = vector(&r[1..1 + d]);
        seen.surface_offset[i] = r[1 + d];
    }
    Ok(())
}

/// LIGGGHTS behind the exchange (`--particles liggghts`). Per attempt of a step:
/// - back to the saved tⁿ (`restore`, exact, histories included);
/// - the fluid force on each particle linearized at its last iterate (tⁿ at the first):
///   F = β (u − v) + b, with β = |F_d|/|slip| of the drag law there and b the buoyancy, both
///   times the wet share there. LIGGGHTS evaluates it with the particle's velocity at every
///   sub-step. Where the native DEM evaluates the drag law itself at every sub-step, this
///   holds β and the wet share over the step; at a converged step β is the drag law's at the
///   step's end, and a steady velocity (a terminal velocity) is the drag law's exactly;
/// - LIGGGHTS' sub-steps to tⁿ⁺¹; the mean drag over the step is β (u − Δx/Δt).
///
/// The walls' impulse on the particles is not measured (NaN in the momentum balance).
struct LiggghtsEngine<S: Space> {
    #[cfg(feature = "liggghts")]
    lig: particles::liggghts::LiggghtsDem,
    /// Positions at tⁿ.
    start: Vec<S::Vector>,
    #[cfg(feature = "liggghts")]
    forces: Vec<particles::liggghts::LinearFluidForce>,
    restart: std::path::PathBuf,
}

impl<S: Space> LiggghtsEngine<S> {
    #[cfg(feature = "liggghts")]
    fn new(cfg: &particles::DemConfig, dem: &mut Dem<S>, out: &Path) -> Result<Self> {
        use particles::liggghts::LiggghtsDem;
        let mut lig = LiggghtsDem::new(cfg, dem, &out.join("liggghts.log"), true)?;
        let restart = out.join("liggghts.restart");
        lig.save(&restart)?;
        dem.wall_impulse = S::from_slice(&[f64::NAN; 3][..S::DIM]).expect("D components");
        Ok(LiggghtsEngine {
            lig,
            start: dem.particles().x.clone(),
            forces: Vec::new(),
            restart,
        })
    }

    #[cfg(not(feature = "liggghts"))]
    fn new(_: &particles::DemConfig, _: &mut Dem<S>, _: &Path) -> Result<Self> {
        bail!("this coupler was built without the LIGGGHTS backend (feature `liggghts`)")
    }

    /// One attempt of the step to `t_end` (of length `dt`); returns the DEM steps.
    #[cfg(feature = "liggghts")]
    fn advance(&mut self, dem: &mut Dem<S>, t_end: f64, dt: f64) -> Result<usize> {
        use particles::liggghts::LinearFluidForce;
        self.lig.restore()?;
        let forcing = dem.forcing.as_ref().expect("a coupled DEM has its forcing");
        let p = dem.particles();
        self.forces.clear();
        for i in 0..p.len() {
            let (_, b, beta) = forcing.forces(i, p.radius[i], p.x[i], p.v[i], dem.gravity);
            self.forces.push(LinearFluidForce {
                beta,
                velocity: S::to_xyz(forcing.seen.velocity[i]),
                rest: S::to_xyz(b),
            });
        }
        self.lig.set_fluid_forces(&self.forces)?;
        let steps = self.lig.advance_to(dem, t_end)?;
        let forcing = dem.forcing.as_ref().expect("a coupled DEM has its forcing");
        for i in 0..dem.state.particles.len() {
            let moved = (dem.state.particles.x[i] - self.start[i]) * (1.0 / dt);
            dem.mean_drag[i] = (forcing.seen.velocity[i] - moved) * self.forces[i].beta;
            dem.mean_beta[i] = self.forces[i].beta;
        }
        Ok(steps as usize)
    }

    #[cfg(not(feature = "liggghts"))]
    fn advance(&mut self, _: &mut Dem<S>, _: f64, _: f64) -> Result<usize> {
        unreachable!("never built without the feature")
    }

    /// tⁿ⁺¹ becomes the state to return to.
    fn commit(&mut self, dem: &Dem<S>) -> Result<()> {
        #[cfg(feature = "liggghts")]
        self.lig.save(&self.restart)?;
        self.start.clone_from(&dem.particles().x);
        Ok(())
    }
}

impl<S: Space> Drop for LiggghtsEngine<S> {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.restart);
    }
}

/// Serves the fluid process over `link` until `Shutdown`; writes `particles.pvd` and its
/// frames into `out`. `timeout` bounds every wait.
pub fn serve<S: Space>(
    scene: &Scene,
    out: &Path,
    link: &mut dyn Transport,
    timeout: Duration,
    backend: Backend,
) -> Result<()> {
    let cfg = scene
        .particle_config()
        .context("the scene has no particles")?;
    let fluid = scene.fluid.as_ref().context("the scene has no fluid")?;
    let mut dem: Dem<S> = cfg.build::<S>(&scene.gravity).context("invalid scene")?;
    let n = dem.particles().len();
    dem.forcing = Some(FluidForcing::new(
        cfg.drag,
        fluid.density,
        fluid.viscosity,
        n,
    ));
    let mut committed = dem.save();
    let mut lig = match backend {
        Backend::Native => None,
        Backend::Liggghts => Some(LiggghtsEngine::new(&cfg, &mut dem, out)?),
    };
    let frames_dir = out.join("vtk");
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("creating {}", frames_dir.display()))?;
    let mut frames: Vec<(f64, String)> = Vec::new();
    let mut write_frame = |dem: &Dem<S>| -> Result<()> {
        let file = format!("particles_{:05}.vtp", frames.len());
        particles::vtk::write_frame(&frames_dir.join(&file), dem)?;
        frames.push((dem.time(), format!("vtk/{file}")));
        fluid::vtk::write_collection(&out.join("particles.pvd"), &frames)?;
        Ok(())
    };
    write_frame(&dem)?;
    let layout = FieldsLayout::new(S::DIM, cfg.drag);
    let (d, sf, ff) = (S::DIM, state_fields(S::DIM), layout.fields());
    let mut reply = Vec::new();
    let (mut dem_seconds, mut dem_steps) = (0.0, 0usize);
    // Time spent handling messages (DEM work included), for the exchange accounting.
    let mut busy_seconds = 0.0;
    // Time writing VTK frames (the `output` phase, not the exchange).
    let mut output_seconds = 0.0;
    loop {
        // Fields are read where they lie; other messages carry no payload we need.
        let forcing = dem.forcing.as_mut().expect("set above");
        let mut read = Ok(());
        let h = link.receive_with(timeout, &mut |h, data| {
            if h.kind() == Some(Kind::Fields) && h.records as usize == n && h.fields as usize == ff
            {
                read = read_fields(layout, n, data, &mut forcing.seen);
            }
        })?;
        read?;
        let busy = std::time::Instant::now();
        match h.kind() {
            Some(Kind::Begin) => {
                let bf = begin_state_fields(S::DIM);
                link.send_with(Header::new(Kind::State, n, bf), n * bf, &mut |out| {
                    state_payload(&dem, true, out)
                })?;
            }
            Some(Kind::Fields) => {
                if h.records as usize != n || h.fields as usize != ff {
                    bail!(ExchangeError::Protocol(format!(
                        "Fields for {} particles × {} values, expected {n} × {ff} (the scene's \
                         drag closure {:?} reads {})",
                        h.records,
                        h.fields,
                        cfg.drag,
                        if layout.grad_p {
                            "the fluid velocity, n_f and ∇p"
                        } else {
                            "the fluid velocity and n_f"
                        }
                    )));
                }
                if (h.time - committed.t).abs() > 1e-9 * h.time.abs().max(1.0) {
                    bail!(ExchangeError::Protocol(format!(
                        "Fields for a step from t = {} s, but the particles are committed at t = {} s",
                        h.time, committed.t
                    )));
                }
                // Rolling back to tⁿ is DEM work, counted with the sub-steps. (The fields were
                // read into the forcing on receipt; `restore` leaves the forcing alone.)
                let t0 = std::time::Instant::now();
                match &mut lig {
                    None => {
                        dem.restore(&committed);
                        dem.compute_forces(false);
                        dem_steps += dem.advance_to(h.time + h.dt)?;
                    }
                    Some(e) => dem_steps += e.advance(&mut dem, h.time + h.dt, h.dt)?,
                }
                dem_seconds += t0.elapsed().as_secs_f64();
                // The State is packed straight into the shared-memory sample.
                let mut r = Header::new(Kind::State, n, sf);
                r.step = h.step;
                r.iteration = h.iteration;
                link.send_with(r, n * sf, &mut |out| state_payload(&dem, false, out))?;
                busy_seconds += busy.elapsed().as_secs_f64();
            }
            Some(Kind::Commit) => {
                let t0 = std::time::Instant::now();
                committed.clone_from(&dem.state);
                if let Some(e) = &mut lig {
                    e.commit(&dem)?;
                }
                dem_seconds += t0.elapsed().as_secs_f64();
                if h.flags & FLAG_FRAME != 0 {
                    let t1 = std::time::Instant::now();
                    write_frame(&dem)?;
                    output_seconds += t1.elapsed().as_secs_f64();
                }
                reply.clear();
                let p = dem.particles();
                reply.push(p.kinetic_energy());
                let (mut momentum, mut mass) = (S::zero(), 0.0);
                for i in 0..p.len() {
                    momentum += p.v[i] * p.mass[i];
                    mass += p.mass[i];
                }
                let weight = dem.gravity * mass;
                for k in 0..d {
                    reply.push(momentum[k]);
                }
                for k in 0..d {
                    reply.push(dem.wall_impulse[k]);
                }
                for k in 0..d {
                    reply.push(weight[k]);
                }
                reply.extend(cfg.probes.iter().map(|p| p.evaluate(&dem)));
                let len = reply.len();
                link.send(Header::new(Kind::Ack, 1, len), &reply)?;
                busy_seconds += busy.elapsed().as_secs_f64();
            }
            Some(Kind::Rollback) => {
                dem.restore(&committed);
                link.send(Header::new(Kind::Ack, 0, 0), &[])?;
            }
            Some(Kind::Shutdown) => {
                // What the fluid's summary reports for the particle side.
                link.send(
                    Header::new(Kind::Ack, 1, 4),
                    &[dem_seconds, dem_steps as f64, busy_seconds, output_seconds],
                )?;
                return Ok(());
            }
            other => bail!(ExchangeError::Protocol(format!(
                "the particle process cannot handle {other:?}"
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{read_fields, FieldsLayout};
    use particles::fluid_forces::{DragClosure, FluidForcing};
    use particles::{Plane, Space};

    /// The records fill velocity, n_f and ∇p; a tail record sets one particle's surface; the
    /// others are in the fluid; a tail record naming no particle is an error.
    #[test]
    fn fields_records_and_surface_tail() {
        let layout = FieldsLayout::new(2, DragClosure::Consistent);
        assert_eq!((layout.fields(), layout.surface_record()), (5, 4));
        assert_eq!(FieldsLayout::new(2, DragClosure::Archimedes).fields(), 3);
        let mut forcing = FluidForcing::<Plane>::new(DragClosure::Consistent, 1e3, 1e-3, 3);
        forcing.seen.surface_offset[2] = 7.0; // left from an earlier message
        let mut data = vec![
            1.0, 2.0, 0.9, 30.0, 40.0, // particle 0
            3.0, 4.0, 0.8, 50.0, 60.0, // particle 1
            5.0, 6.0, 1.0, 70.0, 80.0, // particle 2
        ];
        data.extend([1.0, 0.0, 1.0, 0.25]); // particle 1 near the surface
        read_fields(layout, 3, &data, &mut forcing.seen).unwrap();
        let seen = &forcing.seen;
        let v = |c: [f64; 2]| <Plane as Space>::from_slice(&c).unwrap();
        assert_eq!(seen.velocity[1], v([3.0, 4.0]));
        assert_eq!(seen.grad_p[2], v([70.0, 80.0]));
        assert_eq!(seen.fraction[0], 0.9);
        assert_eq!(seen.surface_normal[1], v([0.0, 1.0]));
        assert_eq!(seen.surface_offset[1], 0.25);
        assert_eq!(seen.surface_offset[0], f64::INFINITY);
        assert_eq!(seen.surface_offset[2], f64::INFINITY);
        for bad in [3.0, 0.5, -1.0] {
            let mut d = data.clone();
            d[15] = bad;
            let err = read_fields(layout, 3, &d, &mut forcing.seen).unwrap_err();
            assert!(err.to_string().contains("names particle"), "{err}");
        }
        let err = read_fields(layout, 3, &data[..18], &mut forcing.seen).unwrap_err();
        assert!(err.to_string().contains("not a multiple of 4"), "{err}");
    }
}
