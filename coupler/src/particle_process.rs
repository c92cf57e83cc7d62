//! The particle solver process for a scene without fluid: advances the DEM in outer steps of
//! `time.step` (each made of DEM sub-steps), writes the output contract and reports progress to
//! the supervising coupler on standard output like the fluid process:
//! `progress <t> <step> <dt> <substeps>`, then `done`.

use crate::output::{self, ParticleStats, PhaseSeconds, Row, Series, Summary};
use crate::scene::Scene;
use anyhow::{Context, Result};
use particles::{Dem, Plane, Space, Space3};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// Which code advances the particles (`coupler run --particles`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// This project's DEM (`particles::Dem`).
    Native,
    /// LIGGGHTS 3.8 through its C library (feature `liggghts`).
    Liggghts,
}

impl Backend {
    /// `native` or `liggghts`.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Native => "native",
            Backend::Liggghts => "liggghts",
        }
    }

    /// From its [`name`](Backend::name).
    pub fn from_name(name: &str) -> Result<Backend> {
        match name {
            "native" => Ok(Backend::Native),
            "liggghts" => Ok(Backend::Liggghts),
            _ => anyhow::bail!("--particles must be native or liggghts, got {name:?}"),
        }
    }

    /// Whether this backend can run the particles of `scene`: the first field that asks for
    /// something it cannot do, as an error, before anything starts.
    pub fn check(self, scene: &Scene) -> Result<()> {
        let Some(cfg) = scene.particle_config() else {
            if self != Backend::Native {
                anyhow::bail!(
                    "--particles {} asks for a particle solver, but the scene has no `[particles]` table",
                    self.name()
                );
            }
            return Ok(());
        };
        match self {
            Backend::Native => Ok(()),
            #[cfg(feature = "liggghts")]
            Backend::Liggghts => particles::liggghts::check(&cfg, scene.dimension)
                .context("invalid scene for the LIGGGHTS backend"),
            #[cfg(not(feature = "liggghts"))]
            Backend::Liggghts => {
                let _ = cfg;
                anyhow::bail!(
                    "this coupler was built without the LIGGGHTS backend: build it with \
                     `--features coupler/liggghts` (it links libliggghts; `bash scripts/setup` installs it)"
                )
            }
        }
    }
}

/// Advances the particles to a time; returns the DEM steps taken.
type Advance<'a, S> = Box<dyn FnMut(&mut Dem<S>, f64) -> Result<u64> + 'a>;

/// Runs the particles of `scene` with `backend` (and `threads` worker threads for the native
/// one), writing into `out`. `summary.json` is written on every path.
pub fn run(
    scene: &Scene,
    out: &Path,
    run_id: &str,
    threads: usize,
    backend: Backend,
) -> Result<()> {
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the particle solver's threads")?;
    let result = pool.install(|| match (scene.dimension, backend) {
        (2, Backend::Native) => {
            run_in::<Plane>(scene, out, run_id, threads, started, backend, native)
        }
        (_, Backend::Native) => {
            run_in::<Space3>(scene, out, run_id, threads, started, backend, native)
        }
        (2, Backend::Liggghts) => {
            backend.check(scene)?;
            run_in::<Plane>(scene, out, run_id, 1, started, backend, |dem| {
                liggghts_advance(scene, dem, out)
            })
        }
        (_, Backend::Liggghts) => {
            backend.check(scene)?;
            run_in::<Space3>(scene, out, run_id, 1, started, backend, |dem| {
                liggghts_advance(scene, dem, out)
            })
        }
    });
    if let Err(e) = &result {
        if !out.join("summary.json").exists() {
            let mut s = Summary::failed(scene.name(), run_id, format!("{e:#}"));
            s.wall_seconds = started.elapsed().as_secs_f64();
            let _ = output::write_summary(out, &s);
        }
    }
    result
}

/// Builds the particle solver of a scene.
pub fn build<S: Space>(scene: &Scene) -> Result<Dem<S>> {
    let cfg = scene
        .particles
        .as_ref()
        .context("the scene has no particles")?;
    Ok(cfg.build::<S>(&scene.gravity)?)
}

/// The native DEM advancing itself.
fn native<'a, S: Space>(_: &Dem<S>) -> Result<Advance<'a, S>> {
    Ok(Box::new(
        |dem: &mut Dem<S>, t| Ok(dem.advance_to(t)? as u64),
    ))
}

/// LIGGGHTS set up from the native solver's initial particles, advancing them in its place.
#[cfg(feature = "liggghts")]
fn liggghts_advance<'a, S: Space>(
    scene: &Scene,
    dem: &Dem<S>,
    out: &Path,
) -> Result<Advance<'a, S>> {
    let cfg = scene
        .particles
        .as_ref()
        .context("the scene has no particles")?;
    let mut lig =
        particles::liggghts::LiggghtsDem::new(cfg, dem, &out.join("liggghts.log"), false)?;
    Ok(Box::new(move |dem: &mut Dem<S>, t| {
        Ok(lig.advance_to(dem, t)?)
    }))
}

#[cfg(not(feature = "liggghts"))]
fn liggghts_advance<'a, S: Space>(
    scene: &Scene,
    _dem: &Dem<S>,
    _out: &Path,
) -> Result<Advance<'a, S>> {
    Backend::Liggghts.check(scene)?;
    unreachable!("the check fails without the feature")
}

fn run_in<'a, S: Space>(
    scene: &Scene,
    out: &Path,
    run_id: &str,
    threads: usize,
    started: Instant,
    backend: Backend,
    make_advance: impl FnOnce(&Dem<S>) -> Result<Advance<'a, S>>,
) -> Result<()> {
    let cfg = scene
        .particles
        .as_ref()
        .context("the scene has no particles")?;
    let mut dem = build::<S>(scene).context("invalid scene")?;
    let mut advance = make_advance(&dem)?;
    let names = scene.probe_names();
    let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut series = Series::create(out, &name_refs)?;
    let mut summary = Summary::new(scene.name(), run_id);
    summary.dimension = scene.dimension;
    summary.particle_count = dem.particles().len();
    let frames_dir = out.join("vtk");
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("creating {}", frames_dir.display()))?;
    let mut frames: Vec<(f64, String)> = Vec::new();
    let mut output_seconds = 0.0;
    let mut dem_seconds = 0.0;
    let write_frame = |dem: &Dem<S>, frames: &mut Vec<(f64, String)>| -> Result<f64> {
        let t0 = Instant::now();
        let file = format!("particles_{:05}.vtp", frames.len());
        particles::vtk::write_frame(&frames_dir.join(&file), dem)?;
        frames.push((dem.time(), format!("vtk/{file}")));
        fluid::vtk::write_collection(&out.join("particles.pvd"), frames)?;
        Ok(t0.elapsed().as_secs_f64())
    };
    output_seconds += write_frame(&dem, &mut frames)?;

    let t_end = scene.time.end;
    let step = scene.time.step.unwrap_or(100.0 * dem.dt).min(t_end);
    let interval = scene.time.output_interval;
    let mut next_frame = if interval > 0.0 {
        interval
    } else {
        f64::INFINITY
    };
    let mut substeps: u64 = 0;
    let stdout = std::io::stdout();
    let mut k: u64 = 0;
    let result: Result<()> = (|| {
        while dem.time() < t_end * (1.0 - 1e-12) {
            k += 1;
            let target = (k as f64 * step).min(t_end);
            let t0 = Instant::now();
            let t_before = dem.time();
            let n = advance(&mut dem, target)?;
            dem_seconds += t0.elapsed().as_secs_f64();
            substeps += n as u64;
            summary.steps += 1;

            let t0 = Instant::now();
            let probes: Vec<f64> = cfg.probes.iter().map(|p| p.evaluate(&dem)).collect();
            series.write(
                &Row {
                    t: dem.time(),
                    dt: dem.time() - t_before,
                    newton_iterations: 0,
                    fluid_volume: 0.0,
                    fluid_kinetic_energy: 0.0,
                    particle_kinetic_energy: dem.particles().kinetic_energy(),
                },
                &probes,
            )?;
            let at_end = dem.time() >= t_end * (1.0 - 1e-12);
            if dem.time() >= next_frame * (1.0 - 1e-12) || (at_end && interval == 0.0) {
                output_seconds += write_frame(&dem, &mut frames)?;
                while next_frame <= dem.time() * (1.0 + 1e-12) {
                    next_frame += interval;
                }
            }
            output_seconds += t0.elapsed().as_secs_f64();
            let mut lock = stdout.lock();
            writeln!(
                lock,
                "progress {} {} {} {}",
                dem.time(),
                summary.steps,
                dem.time() - t_before,
                n
            )?;
            lock.flush()?;
        }
        Ok(())
    })();

    summary.t_end = dem.time();
    summary.phase_seconds = PhaseSeconds {
        dem: dem_seconds,
        output: output_seconds,
        ..PhaseSeconds::default()
    };
    let n = dem.particles().len() as f64;
    summary.particles = Some(ParticleStats {
        count: dem.particles().len(),
        dem_dt: dem.dt,
        dem_steps: substeps,
        neighbour_builds: dem.state.neighbours.builds,
        threads,
        backend: backend.name(),
        particle_steps_per_second: if dem_seconds > 0.0 {
            n * substeps as f64 / dem_seconds
        } else {
            0.0
        },
    });
    for p in &cfg.probes {
        let v = p.evaluate(&dem);
        summary.set_probe(p.name(), v);
    }
    summary.wall_seconds = started.elapsed().as_secs_f64();
    summary.set_outcome(&result);
    output::write_summary(out, &summary)?;
    result?;
    writeln!(stdout.lock(), "done")?;
    Ok(())
}
