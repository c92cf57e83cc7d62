//! `coupler`: the user's entry point. Reads a scene, launches the solver processes it needs,
//! supervises them, and leaves the output contract of DESIGN.md in the output folder.
//!
//! - [`scene`]: the scene file and its validation.
//! - [`supervise`]: starting and watching worker processes.
//! - [`fluid_process`]: the fluid worker (the same binary in the `worker fluid` role).
//! - [`particle_process`]: the particle worker (`worker particles`), for dry scenes.
//! - [`output`]: `series.csv`, `summary.json`.

mod fluid_process;
mod output;
mod particle_process;
mod scene;
mod supervise;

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
    about = "PFEM fluid (and, later, DEM particle) co-simulation"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scene.
    Run {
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
    },
    /// Check a scene file and exit.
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
    },
}

/// The scene `cargo run --release` runs without arguments.
fn default_scene() -> PathBuf {
    let here = Path::new("cases/dam_break.toml");
    if here.exists() {
        return here.to_path_buf();
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/dam_break.toml")
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        None => run(&default_scene(), None, false, 120.0, 1),
        Some(Cmd::Run {
            scene,
            out,
            quiet,
            stall_timeout,
            threads,
        }) => run(&scene, out, quiet, stall_timeout, threads),
        Some(Cmd::Check { scene }) => Scene::load(&scene)
            .and_then(|s| check_solvers(&s))
            .map(|_| println!("{}: ok", scene.display())),
        Some(Cmd::Worker {
            role: Role::Fluid { scene, out, run_id },
        }) => Scene::load(&scene).and_then(|s| fluid_process::run(&s, &out, &run_id)),
        Some(Cmd::Worker {
            role:
                Role::Particles {
                    scene,
                    out,
                    run_id,
                    threads,
                },
        }) => Scene::load(&scene).and_then(|s| particle_process::run(&s, &out, &run_id, threads)),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Builds the fluid's initial cloud and the particles once, so that errors found while seeding
/// (a region outside every wall, overlapping particles, an unstable time step) are reported
/// before any output exists.
fn check_solvers(scene: &Scene) -> Result<()> {
    if let Some(cfg) = &scene.fluid {
        fluid::FluidSolver::new(cfg.clone(), &scene.walls, scene.gravity_2d())
            .context("invalid scene")?;
    }
    if scene.particles.is_some() {
        match scene.dimension {
            2 => drop(particle_process::build::<particles::Plane>(scene)?),
            _ => drop(particle_process::build::<particles::Space3>(scene)?),
        }
    }
    Ok(())
}

fn run(
    scene_path: &Path,
    out: Option<PathBuf>,
    quiet: bool,
    stall_timeout: f64,
    threads: usize,
) -> Result<()> {
    if !(stall_timeout.is_finite() && stall_timeout > 0.0) {
        anyhow::bail!("--stall-timeout must be a positive number of seconds, got {stall_timeout}");
    }
    if threads == 0 {
        anyhow::bail!("--threads must be at least 1");
    }
    let scene = Scene::load(scene_path)?;
    check_solvers(&scene)?;
    let out = out.unwrap_or_else(|| Path::new("out").join(scene.name()));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("creating output folder {}", out.display()))?;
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
    let (worker, extra, per_step) = if scene.fluid.is_some() {
        (supervise::Worker::Fluid, vec![], "iterations")
    } else {
        (
            supervise::Worker::Particles,
            vec!["--threads".to_string(), threads.to_string()],
            "DEM steps",
        )
    };
    let result = supervise::run_worker(
        worker,
        scene_path,
        &out,
        &run_id,
        &extra,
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
        "{}: {} steps to t = {:.4} s in {:.1} s; Newton iterations mean {:.2}, max {}; volume change {:+.3}% (max {:.3}%, {:.3}% up to t = {} s; largest remesh jump {:.3}%)",
        s["scene"].as_str().unwrap_or("?"),
        s["steps"],
        s["t_end"].as_f64().unwrap_or(0.0),
        wall,
        s["newton_iterations"]["mean"].as_f64().unwrap_or(0.0),
        s["newton_iterations"]["max"],
        100.0 * (vol["final"].as_f64().unwrap_or(0.0) / vol["initial"].as_f64().unwrap_or(1.0) - 1.0),
        100.0 * vol["max_relative_change"].as_f64().unwrap_or(0.0),
        100.0 * vol["max_relative_change_to_reference_time"].as_f64().unwrap_or(0.0),
        vol["reference_time"],
        100.0 * vol["max_remesh_relative_change"].as_f64().unwrap_or(0.0),
    );
}
