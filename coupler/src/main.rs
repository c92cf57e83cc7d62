//! `coupler`: the user's entry point. Reads a scene, launches the solver processes it needs,
//! supervises them, and leaves the output contract of DESIGN.md in the output folder.
//!
//! - [`scene`]: the scene file and its validation.
//! - [`supervise`]: starting and watching worker processes.
//! - [`fluid_process`]: the fluid worker (the same binary in the `worker fluid` role).
//! - [`output`]: `series.csv`, `summary.json`.

mod fluid_process;
mod output;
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
        None => run(&default_scene(), None, false, 120.0),
        Some(Cmd::Run {
            scene,
            out,
            quiet,
            stall_timeout,
        }) => run(&scene, out, quiet, stall_timeout),
        Some(Cmd::Check { scene }) => Scene::load(&scene)
            .and_then(|s| check_fluid(&s))
            .map(|_| println!("{}: ok", scene.display())),
        Some(Cmd::Worker {
            role: Role::Fluid { scene, out, run_id },
        }) => Scene::load(&scene).and_then(|s| fluid_process::run(&s, &out, &run_id)),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Builds the fluid's initial cloud once, so that errors found while seeding (a region outside
/// every wall, a region covered by walls) are reported before any output exists.
fn check_fluid(scene: &Scene) -> Result<()> {
    if let Some(cfg) = &scene.fluid {
        fluid::FluidSolver::new(cfg.clone(), &scene.walls, scene.gravity)
            .context("invalid scene")?;
    }
    Ok(())
}

fn run(scene_path: &Path, out: Option<PathBuf>, quiet: bool, stall_timeout: f64) -> Result<()> {
    if !(stall_timeout.is_finite() && stall_timeout > 0.0) {
        anyhow::bail!("--stall-timeout must be a positive number of seconds, got {stall_timeout}");
    }
    let scene = Scene::load(scene_path)?;
    check_fluid(&scene)?;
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
    let result = supervise::run_fluid_worker(
        scene_path,
        &out,
        &run_id,
        Duration::from_secs_f64(stall_timeout),
        |p| {
            bar.set_position((1000.0 * p.t / t_end).round() as u64);
            bar.set_message(format!(
                "{:.4} s, step {}, dt {:.2e} s, {} iterations",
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
    if let Some(p) = s["probes"].as_object() {
        for (k, v) in p {
            println!("  {k} = {v}");
        }
    }
    println!("  output in {}", out.display());
}
