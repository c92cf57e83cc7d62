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
//! `State` records, per particle: x (D values), v (D), volume, mean drag over the step (D),
//! mean drag coefficient |F_d|/|slip|.
//! `Fields` records: fluid velocity (D), ∇p (D), n_f, then the free surface near the particle as
//! a half-plane: outward normal (D) and offset (a point x lies `offset − normal·x` below the
//! surface; normal 0 and offset +∞ in the fluid, −∞ out of its reach).

use crate::exchange::protocol::FLAG_FRAME;
use crate::exchange::{ExchangeError, Header, Kind, Transport};
use crate::scene::Scene;
use anyhow::{bail, Context, Result};
use particles::fluid_forces::FluidForcing;
use particles::{Dem, Space};
use std::path::Path;
use std::time::Duration;

/// Values per particle in a `State` message.
pub fn state_fields(dim: usize) -> usize {
    3 * dim + 2
}

/// Values per particle in a `Fields` message.
pub fn fields_fields(dim: usize) -> usize {
    3 * dim + 2
}

fn state_payload<S: Space>(dem: &Dem<S>, out: &mut [f64]) {
    let (p, d) = (dem.particles(), S::DIM);
    for (i, r) in out.chunks_exact_mut(state_fields(d)).enumerate() {
        for k in 0..d {
            r[k] = p.x[i][k];
            r[d + k] = p.v[i][k];
            r[2 * d + 1 + k] = dem.mean_drag[i][k];
        }
        r[2 * d] = p.volume(i);
        r[3 * d + 1] = dem.mean_beta[i];
    }
}

/// Serves the fluid process over `link` until `Shutdown`; writes `particles.pvd` and its
/// frames into `out`. `timeout` bounds every wait.
pub fn serve<S: Space>(
    scene: &Scene,
    out: &Path,
    link: &mut dyn Transport,
    timeout: Duration,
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
    let (d, sf, ff) = (S::DIM, state_fields(S::DIM), fields_fields(S::DIM));
    let mut reply = Vec::new();
    let (mut dem_seconds, mut dem_steps) = (0.0, 0usize);
    // Time spent handling messages (DEM work included), for the exchange accounting.
    let mut busy_seconds = 0.0;
    // Time writing VTK frames (the `output` phase, not the exchange).
    let mut output_seconds = 0.0;
    loop {
        // Fields are read where they lie; other messages carry no payload we need.
        let forcing = dem.forcing.as_mut().expect("set above");
        let h = link.receive_with(timeout, &mut |h, data| {
            if h.kind() == Some(Kind::Fields) && h.records as usize == n && h.fields as usize == ff
            {
                for i in 0..n {
                    let r = &data[i * ff..(i + 1) * ff];
                    for k in 0..d {
                        forcing.seen.velocity[i][k] = r[k];
                        forcing.seen.grad_p[i][k] = r[d + k];
                    }
                    forcing.seen.fraction[i] = r[2 * d];
                    for k in 0..d {
                        forcing.seen.surface_normal[i][k] = r[2 * d + 1 + k];
                    }
                    forcing.seen.surface_offset[i] = r[3 * d + 1];
                }
            }
        })?;
        let busy = std::time::Instant::now();
        match h.kind() {
            Some(Kind::Begin) => {
                link.send_with(Header::new(Kind::State, n, sf), n * sf, &mut |out| {
                    state_payload(&dem, out)
                })?;
            }
            Some(Kind::Fields) => {
                if h.records as usize != n || h.fields as usize != ff {
                    bail!(ExchangeError::Protocol(format!(
                        "Fields for {} particles × {} values, expected {n} × {ff}",
                        h.records, h.fields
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
                dem.restore(&committed);
                dem.compute_forces(false);
                dem_steps += dem.advance_to(h.time + h.dt)?;
                dem_seconds += t0.elapsed().as_secs_f64();
                // The State is packed straight into the shared-memory sample.
                let mut r = Header::new(Kind::State, n, sf);
                r.step = h.step;
                r.iteration = h.iteration;
                link.send_with(r, n * sf, &mut |out| state_payload(&dem, out))?;
                busy_seconds += busy.elapsed().as_secs_f64();
            }
            Some(Kind::Commit) => {
                let t0 = std::time::Instant::now();
                committed.clone_from(&dem.state);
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
