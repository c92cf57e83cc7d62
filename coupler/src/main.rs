//! `coupler`: the user's entry point. Reads a scene, launches the solver processes it needs,
//! supervises them, and leaves the output contract of DESIGN.md in the output folder.
//!
//! - [`scene`]: the scene file and its validation.
//! - [`supervise`]: starting and watching worker processes.
//! - [`fluid_process`]: the fluid worker (the same binary in the `worker fluid` role).
//! - [`particle_process`]: the particle worker (`worker particles`), for dry scenes.
//! - [`coupled_particles`], [`particle_link`]: the two ends of a coupled run's exchange
//!   ([`exchange`], from the library part of this crate).
//! - [`output`]: `series.csv`, `summary.json`.

mod coupled_particles;
mod fluid_process;
mod output;
mod particle_link;
mod particle_process;
mod scene;
mod supervise;

pub use coupler::exchange;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use scene::Scene;
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "coupler",
    version,
    about = "PFEM fluid and DEM particle co-simulation",
    after_help = "Without a command, runs the default scene, cases/particles_into_water.toml, into out/particles_into_water."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Cmd>,
}

/// `coupler run`.
#[derive(clap::Args)]
struct RunArgs {
    /// Scene file (TOML), see cases/README.md.
    scene: PathBuf,
    /// Output folder (default out/<scene name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar and no summary line.
    #[arg(long)]
    quiet: bool,
    /// Seconds a solver process may stay silent before it is considered hung.
    #[arg(long, default_value_t = 120.0)]
    stall_timeout: f64,
    /// Threads of the particle solver (results do not depend on it).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Exchange of a coupled scene: `shm` (two processes over iceoryx2) or `local` (both
    /// solvers in this process, for tests).
    #[arg(long, default_value = "shm", hide = true)]
    transport: String,
    /// How the two solver processes of a coupled scene wait for each other: `poll` (busy,
    /// without the wake-up latency of a sleeping process; it keeps a core busy), `sleep`
    /// (in the kernel until notified), or `auto`: `poll` if the machine has a core for the
    /// fluid process and each particle thread, else `sleep`.
    #[arg(long, default_value = "auto")]
    exchange_wait: String,
    /// The particle solver: `native` (this project's DEM) or `liggghts` (LIGGGHTS 3.8
    /// through its C library; needs a build with `cargo build --release --features
    /// coupler/liggghts`).
    #[arg(long, default_value = "native")]
    particles: String,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scene.
    Run(RunArgs),
    /// Check a scene file and exit.
    ///
    /// Parses it, validates every field and sets both solvers up (which finds overlapping
    /// particles, a DEM step too long for the contacts and fluid outside every wall), writing
    /// nothing.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
    },
    /// Internal: run as a solver process.
    #[command(hide = true)]
    Worker {
        #[command(subcommand)]
        role: Role,
    },
}

#[derive(Subcommand)]
enum Role {
    /// The fluid solver.
    Fluid {
        #[arg(long)]
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        run_id: String,
        /// Seconds any exchange wait may take.
        #[arg(long, default_value_t = 60.0)]
        timeout: f64,
        /// `poll` or `sleep` (see `run --exchange-wait`).
        #[arg(long, default_value = "sleep")]
        wait: String,
    },
    /// The particle solver.
    Particles {
        #[arg(long)]
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        run_id: String,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Seconds any exchange wait may take.
        #[arg(long, default_value_t = 60.0)]
        timeout: f64,
        /// `poll` or `sleep` (see `run --exchange-wait`).
        #[arg(long, default_value = "sleep")]
        wait: String,
        /// `native` or `liggghts` (see `run --particles`).
        #[arg(long, default_value = "native")]
        backend: String,
    },
}

/// The scene `cargo run --release` runs without arguments: particles falling into water.
fn default_scene() -> PathBuf {
    let here = Path::new("cases/particles_into_water.toml");
    if here.exists() {
        return here.to_path_buf();
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/particles_into_water.toml")
}

fn main() {
    let cli = Cli::parse();
    let command = cli.command.unwrap_or_else(|| {
        // No arguments: `run` of the default scene, every option at its default.
        let scene = default_scene().into_os_string();
        Cli::parse_from(["coupler".into(), "run".into(), scene])
            .command
            .expect("a run command")
    });
    let result = match command {
        Cmd::Run(args) => run(&args),
        Cmd::Check { scene } => Scene::load(&scene)
            .and_then(|s| check_solvers(&s, &scene))
            .map(|_| println!("{}: ok", scene.display())),
        Cmd::Worker {
            role:
                Role::Fluid {
                    scene,
                    out,
                    run_id,
                    timeout,
                    wait,
                },
        } => wait_policy(&wait).and_then(|wait| {
            Scene::load(&scene).and_then(|s| fluid_worker(&s, &out, &run_id, timeout, wait))
        }),
        Cmd::Worker {
            role:
                Role::Particles {
                    scene,
                    out,
                    run_id,
                    threads,
                    timeout,
                    wait,
                    backend,
                },
        } => wait_policy(&wait).and_then(|wait| {
            let backend = particle_process::Backend::from_name(&backend)?;
            Scene::load(&scene)
                .and_then(|s| particle_worker(&s, &out, &run_id, threads, timeout, wait, backend))
        }),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// The fluid process: alone, or coupled to the particle process over shared memory.
/// A worker's `--wait`.
fn wait_policy(name: &str) -> Result<exchange::Wait> {
    exchange::Wait::from_name(name)
        .with_context(|| format!("--wait must be poll or sleep, got {name:?}"))
}

fn fluid_worker(
    scene: &Scene,
    out: &Path,
    run_id: &str,
    timeout: f64,
    wait: exchange::Wait,
) -> Result<()> {
    let timeout = Duration::from_secs_f64(timeout);
    if scene.particles.is_none() {
        return fluid_process::run(scene, out, run_id, None, timeout, true);
    }
    let mut link = exchange::shm::ShmEnd::open(run_id, exchange::Side::Fluid, 1 << 16, timeout)?;
    link.set_wait(wait);
    fluid_process::run(scene, out, run_id, Some(&mut link), timeout, true)
}

/// The particle process: a dry scene on its own, or the particle side of a coupled scene.
fn particle_worker(
    scene: &Scene,
    out: &Path,
    run_id: &str,
    threads: usize,
    timeout: f64,
    wait: exchange::Wait,
    backend: particle_process::Backend,
) -> Result<()> {
    if scene.fluid.is_none() {
        return particle_process::run(scene, out, run_id, threads, backend);
    }
    backend.check(scene)?;
    let timeout = Duration::from_secs_f64(timeout);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the particle solver's threads")?;
    // The iceoryx2 ports are not `Send`: open them on the pool's thread that uses them.
    pool.install(|| -> Result<()> {
        let mut link =
            exchange::shm::ShmEnd::open(run_id, exchange::Side::Particles, 1 << 16, timeout)?;
        link.set_wait(wait);
        coupled_particles::serve::<particles::Plane>(scene, out, &mut link, timeout, backend)
    })?;
    // On a line of its own: LIGGGHTS writes to standard output without ending its line
    // (`read_restart` prints the restart's version, `-screen none` notwithstanding).
    println!("\ndone");
    Ok(())
}

/// Both solvers of a coupled scene in this process, over channels (the test transport).
fn run_in_process(
    scene: &Scene,
    out: &Path,
    run_id: &str,
    timeout: Duration,
    backend: particle_process::Backend,
) -> Result<()> {
    let (mut fluid_end, mut particle_end) = exchange::local::pair();
    let particle_scene = scene.clone();
    let particle_out = out.to_path_buf();
    let particles = std::thread::spawn(move || {
        coupled_particles::serve::<particles::Plane>(
            &particle_scene,
            &particle_out,
            &mut particle_end,
            timeout,
            backend,
        )
    });
    let fluid = fluid_process::run(scene, out, run_id, Some(&mut fluid_end), timeout, false);
    drop(fluid_end);
    let particles = particles
        .join()
        .map_err(|_| anyhow::anyhow!("the particle thread panicked"))?;
    fluid.and(particles)
}

/// Builds the fluid's initial cloud and the particles of `scene` (read from `path`) once, so
/// that errors found while seeding (a region outside every wall, overlapping particles, an
/// unstable time step) are reported, naming the file, before any output exists.
fn check_solvers(scene: &Scene, path: &Path) -> Result<()> {
    let invalid = || format!("invalid scene {}", path.display());
    if let Some(cfg) = &scene.fluid {
        fluid::FluidSolver::new(cfg.clone(), &scene.walls, scene.gravity_2d())
            .with_context(invalid)?;
    }
    if scene.particles.is_some() {
        match scene.dimension {
            2 => particle_process::build::<particles::Plane>(scene).map(drop),
            _ => particle_process::build::<particles::Space3>(scene).map(drop),
        }
        .with_context(invalid)?;
    }
    Ok(())
}

/// Removes what an earlier run wrote into `out` (the output contract's files and frames), so
/// that a run into a used folder leaves no frame or collection of the old one beside its own:
/// `summary.json`, `series.csv` and the `.pvd` collections (which the run writes anew), and in
/// `vtk/` the frames named as a run names them (`fluid_00012.vtu`, `particles_00012.vtp`). A
/// `vtk` that is a symbolic link is not followed. Other files are left alone. Returns how many
/// were removed.
fn remove_previous_outputs(out: &Path) -> Result<usize> {
    let frame = |name: &str, stem: &str, ext: &str| {
        name.strip_prefix(stem)
            .and_then(|r| r.strip_suffix(ext))
            .is_some_and(|n| n.len() == 5 && n.bytes().all(|b| b.is_ascii_digit()))
    };
    let mut removed = remove_files(out, |n| {
        matches!(
            n,
            "summary.json" | "series.csv" | "fluid.pvd" | "particles.pvd"
        )
    })?;
    let vtk = out.join("vtk");
    if std::fs::symlink_metadata(&vtk).is_ok_and(|m| m.is_dir()) {
        removed += remove_files(&vtk, |n| {
            frame(n, "fluid_", ".vtu") || frame(n, "particles_", ".vtp")
        })?;
    }
    Ok(removed)
}

/// Removes the regular files of `dir` whose names satisfy `ours`; returns how many.
fn remove_files(dir: &Path, ours: impl Fn(&str) -> bool) -> Result<usize> {
    let mut removed = 0;
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let entry = entry.with_context(|| format!("reading {}", dir.display()))?;
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if is_file && entry.file_name().to_str().is_some_and(&ours) {
            std::fs::remove_file(entry.path())
                .with_context(|| format!("removing {}", entry.path().display()))?;
            removed += 1;
        }
    }
    Ok(removed)
}

fn run(args: &RunArgs) -> Result<()> {
    let RunArgs {
        scene: scene_path,
        out,
        quiet,
        stall_timeout,
        threads,
        transport,
        exchange_wait,
        particles,
    } = args;
    let (out, quiet, stall_timeout, threads) = (out.clone(), *quiet, *stall_timeout, *threads);
    let exchange_wait = exchange_wait.as_str();
    let backend = particle_process::Backend::from_name(particles)?;
    if !(transport == "shm" || transport == "local") {
        anyhow::bail!("--transport must be shm or local, got {transport:?}");
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let wait = match exchange_wait {
        "auto" if cores > threads => "poll",
        "auto" => "sleep",
        "poll" | "sleep" => exchange_wait,
        _ => anyhow::bail!("--exchange-wait must be auto, poll or sleep, got {exchange_wait:?}"),
    };
    if !(stall_timeout.is_finite() && stall_timeout > 0.0) {
        anyhow::bail!("--stall-timeout must be a positive number of seconds, got {stall_timeout}");
    }
    if threads == 0 {
        anyhow::bail!("--threads must be at least 1");
    }
    let scene = Scene::load(scene_path)?;
    check_solvers(&scene, scene_path)?;
    backend.check(&scene)?;
    let out = out.unwrap_or_else(|| Path::new("out").join(scene.name()));
    if out.exists() && !out.is_dir() {
        anyhow::bail!("--out {} is a file, not a folder", out.display());
    }
    std::fs::create_dir_all(&out)
        .with_context(|| format!("creating output folder {}", out.display()))?;
    let stale = remove_previous_outputs(&out)?;
    if stale > 0 && !quiet {
        eprintln!(
            "{}: removed {stale} files of a previous run (summary, series, frames)",
            out.display()
        );
    }
    let run_id = supervise::new_run_id();
    let t_end = scene.time.end;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(1000)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} t = {msg}  (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = std::time::Instant::now();
    // A worker gives up waiting for its peer well before the supervisor gives up on it, so the
    // error that reaches the user is the worker's own.
    let timeout = format!("{}", 0.5 * stall_timeout);
    let threads = threads.to_string();
    let (workers, per_step) = match (scene.fluid.is_some(), scene.particles.is_some()) {
        (true, false) => (vec![(supervise::Worker::Fluid, vec![])], "iterations"),
        (false, _) => (
            vec![(
                supervise::Worker::Particles,
                vec![
                    "--threads".to_string(),
                    threads,
                    "--backend".to_string(),
                    backend.name().to_string(),
                ],
            )],
            "DEM steps",
        ),
        (true, true) => (
            vec![
                (
                    supervise::Worker::Fluid,
                    vec![
                        "--timeout".to_string(),
                        timeout.clone(),
                        "--wait".to_string(),
                        wait.to_string(),
                    ],
                ),
                (
                    supervise::Worker::Particles,
                    vec![
                        "--threads".to_string(),
                        threads,
                        "--timeout".to_string(),
                        timeout,
                        "--wait".to_string(),
                        wait.to_string(),
                        "--backend".to_string(),
                        backend.name().to_string(),
                    ],
                ),
            ],
            "iterations",
        ),
    };
    if transport == "local" && workers.len() == 2 {
        let r = run_in_process(
            &scene,
            &out,
            &run_id,
            Duration::from_secs_f64(0.5 * stall_timeout),
            backend,
        );
        if r.is_ok() && !quiet {
            print_summary(&out, started.elapsed().as_secs_f64());
        }
        return r;
    }
    exchange::shm::cleanup_stale();
    let result = supervise::run_workers(
        &workers,
        scene_path,
        &out,
        &run_id,
        Duration::from_secs_f64(stall_timeout),
        |p| {
            bar.set_position((1000.0 * p.t / t_end).round() as u64);
            bar.set_message(format!(
                "{:.4} s, step {}, dt {:.2e} s, {} {per_step}",
                p.t, p.step, p.dt, p.iterations
            ));
        },
    );
    bar.finish_and_clear();
    // Shared-memory resources of a worker that died are removed now, not at the next run.
    exchange::shm::cleanup_stale();
    if let Err(e) = &result {
        // A worker killed outright wrote no summary: say at least what happened.
        if !out.join("summary.json").exists() {
            let mut s = output::Summary::failed(scene.name(), &run_id, format!("{e:#}"));
            s.dimension = scene.dimension;
            s.wall_seconds = started.elapsed().as_secs_f64();
            let _ = output::write_summary(&out, &s);
        }
    }
    result?;
    if !quiet {
        print_summary(&out, started.elapsed().as_secs_f64());
    }
    Ok(())
}

fn print_summary(out: &Path, wall: f64) {
    let Ok(text) = std::fs::read_to_string(out.join("summary.json")) else {
        return;
    };
    let Ok(s) = serde_json::from_str::<serde_json::Value>(&text) else {
        return;
    };
    if let Some(p) = s["particles"].as_object() {
        println!(
            "{}: {} particles, {} steps ({} DEM steps of {:.3e} s) to t = {:.4} s in {:.1} s; {:.3e} particle-steps/s on {} thread(s), {} neighbour-list builds",
            s["scene"].as_str().unwrap_or("?"),
            p["count"],
            s["steps"],
            p["dem_steps"],
            p["dem_dt"].as_f64().unwrap_or(0.0),
            s["t_end"].as_f64().unwrap_or(0.0),
            wall,
            p["particle_steps_per_second"].as_f64().unwrap_or(0.0),
            p["threads"],
            p["neighbour_builds"],
        );
    } else {
        print_fluid_line(&s, wall);
        if let Some(c) = s["coupling"].as_object() {
            let phase = |k: &str| s["phase_seconds"][k].as_f64().unwrap_or(0.0);
            let total = s["wall_seconds"].as_f64().unwrap_or(0.0).max(1e-12);
            println!(
                "  {} particles: {} DEM steps in {:.1} s ({:.0}% of the run), coupling {:.1}% and exchange {:.1}% of the run, {} rollbacks",
                s["particle_count"],
                c["dem_steps"],
                phase("dem"),
                100.0 * phase("dem") / total,
                100.0 * phase("coupling") / total,
                100.0 * phase("exchange") / total,
                c["rollbacks"],
            );
            let w = &s["water_volume"];
            if let (Some(w0), Some(w1)) = (w["initial"].as_f64(), w["final"].as_f64()) {
                println!(
                    "  water volume (∫ n_f dV, without the particles) change {:+.3}% (max {:.3}%)",
                    100.0 * (w1 / w0 - 1.0),
                    100.0 * w["max_relative_change"].as_f64().unwrap_or(0.0),
                );
            }
            let m = &s["momentum"];
            if let Some(r) = m["residual_relative_to_particle_weight"].as_f64() {
                println!(
                    "  momentum residual {:.2}% of the particles' weight impulse ({:.2}% without the remeshes)",
                    100.0 * r,
                    100.0
                        * m["residual_without_remesh_relative_to_particle_weight"]
                            .as_f64()
                            .unwrap_or(0.0),
                );
            }
        }
    }
    if let Some(p) = s["probes"].as_object() {
        for (k, v) in p {
            println!("  {k} = {v}");
        }
    }
    println!("  output in {}", out.display());
}

fn print_fluid_line(s: &serde_json::Value, wall: f64) {
    let vol = &s["fluid_volume"];
    println!(
        "{}: {} steps to t = {:.4} s in {:.1} s; Newton iterations mean {:.2}, max {}; volume change {:+.3}%, {:.3}% of it out of the container (largest |V + outflow - V0| / V0 {:.3}%, {:.3}% up to t = {} s; largest remesh jump {:.3}%)",
        s["scene"].as_str().unwrap_or("?"),
        s["steps"],
        s["t_end"].as_f64().unwrap_or(0.0),
        wall,
        s["newton_iterations"]["mean"].as_f64().unwrap_or(0.0),
        s["newton_iterations"]["max"],
        100.0 * (vol["final"].as_f64().unwrap_or(0.0) / vol["initial"].as_f64().unwrap_or(1.0) - 1.0),
        100.0 * vol["outflow"].as_f64().unwrap_or(0.0) / vol["initial"].as_f64().unwrap_or(1.0),
        100.0 * vol["max_conservation_error"].as_f64().unwrap_or(0.0),
        100.0 * vol["max_conservation_error_to_reference_time"].as_f64().unwrap_or(0.0),
        vol["reference_time"],
        100.0 * vol["max_remesh_relative_change"].as_f64().unwrap_or(0.0),
    );
}
