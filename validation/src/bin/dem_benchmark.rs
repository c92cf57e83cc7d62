//! DEM performance on the settling bed (2,000 spheres, 0.5 s): particle-steps per second of our
//! solver on one and two threads and of LIGGGHTS 3.8 on one process, in the same run, at the
//! scene's Δt = 1e-5 s (median of `--repeat` runs each), and a work-precision sweep over time
//! steps: wall time against the error of the final centre-of-mass height, for both codes.
//!
//! Usage: `cargo run --release -p validation --bin dem_benchmark -- [--dts 5e-6,1e-5,2e-5,4e-5]
//! [--repeat 3] [--t-end 0.5] [--out out/dem_benchmark] [--no-liggghts]`
//! Writes `dem_benchmark.csv`, `dem_work_precision.csv` and `dem_work_precision.png`.
//!
//! The error of z_cm is measured against our run at the smallest Δt of the sweep. The bed is
//! chaotic: runs that differ only in round-off (or the neighbour skin, in LIGGGHTS) end up to
//! about 0.5% apart, so errors below that are noise (validation/README.md).

use anyhow::{bail, Context, Result};
use clap::Parser;
use particles::probes::ParticleProbe;
use particles::{Dem, Space3};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use validation::dem::load_case;
use validation::plot::{lines, Curve};
use validation::{median, workspace_root};

#[derive(Parser)]
struct Args {
    /// Time steps of the sweep, s.
    #[arg(long, value_delimiter = ',', default_values_t = [5e-6, 1e-5, 2e-5, 4e-5])]
    dts: Vec<f64>,
    /// Runs per code at Δt = 1e-5 for the medians.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Simulated time, s.
    #[arg(long, default_value_t = 0.5)]
    t_end: f64,
    /// Output folder.
    #[arg(long, default_value = "out/dem_benchmark")]
    out: PathBuf,
    /// Do not run LIGGGHTS even if it is installed.
    #[arg(long)]
    no_liggghts: bool,
}

/// One timed run.
#[derive(Debug, Clone, Copy)]
struct Run {
    dt: f64,
    seconds: f64,
    z_cm: f64,
    steps: usize,
}

impl Run {
    fn rate(&self) -> f64 {
        2000.0 * self.steps as f64 / self.seconds
    }
}

/// Our solver in this process on `threads` threads; times the stepping only.
fn ours(dt: f64, t_end: f64, threads: usize) -> Result<Run> {
    let mut case = load_case(&workspace_root().join("cases/settling_bed.toml"))?;
    case.config.dt = Some(dt);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| {
        let mut dem: Dem<Space3> = case.config.build(&case.gravity)?;
        // Outer steps of 1e-3 s, as `time.step` of the scene.
        let start = Instant::now();
        let mut steps = 0;
        let outer = (t_end / 1e-3).round() as usize;
        for k in 1..=outer {
            steps += dem.advance_to(k as f64 * 1e-3)?;
        }
        let seconds = start.elapsed().as_secs_f64();
        let z_cm = ParticleProbe::ZCm { name: None }.evaluate(&dem);
        Ok(Run {
            dt,
            seconds,
            z_cm,
            steps,
        })
    })
}

/// LIGGGHTS on the same bed (validation/liggghts/settling_bed.in with Δt and the step count
/// replaced), timed by its own "Loop time".
fn liggghts(dt: f64, t_end: f64, work: &Path) -> Result<Run> {
    let src = workspace_root().join("validation/liggghts");
    let steps = (t_end / dt).round() as usize;
    let script = std::fs::read_to_string(src.join("settling_bed.in"))?;
    let script = script
        .replace("timestep        1e-5", &format!("timestep        {dt:e}"))
        .replace("run             50000", &format!("run             {steps}"));
    if !script.contains(&format!("run             {steps}")) {
        bail!("validation/liggghts/settling_bed.in changed: cannot set its step count");
    }
    std::fs::create_dir_all(work)?;
    std::fs::write(work.join("bench.in"), script)?;
    let status = Command::new("python3")
        .arg(workspace_root().join("validation/scripts/dem_postprocess.py"))
        .arg("liggghts-atoms")
        .arg(workspace_root().join("validation/dem_inputs/settling_bed_initial.csv"))
        .arg(work.join("settling_bed_atoms.in"))
        .status()
        .context("running python3 for the LIGGGHTS atom list")?;
    if !status.success() {
        bail!("dem_postprocess.py liggghts-atoms failed");
    }
    let out = Command::new("liggghts")
        .current_dir(work)
        .args([
            "-in",
            "bench.in",
            "-log",
            "bench.log",
            "-echo",
            "none",
            "-var",
            "dir",
        ])
        .arg(&src)
        .output()
        .context("running liggghts")?;
    if !out.status.success() {
        bail!("liggghts failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let log = std::fs::read_to_string(work.join("bench.log"))?;
    // "Loop time of 13.1 on 1 procs for 50000 steps with 2000 atoms".
    let seconds: f64 = log
        .lines()
        .find(|l| l.starts_with("Loop time of") && l.contains(&format!("for {steps} steps")))
        .and_then(|l| l.split_whitespace().nth(3))
        .and_then(|s| s.parse().ok())
        .context("no Loop time in the LIGGGHTS log")?;
    // The last thermo row before the loop line: step atoms zave zmax ket ker.
    let mut z_cm = f64::NAN;
    for l in log.lines() {
        let w: Vec<&str> = l.split_whitespace().collect();
        if w.len() == 6 && w[0] == steps.to_string() {
            z_cm = w[2].parse().unwrap_or(f64::NAN);
        }
    }
    Ok(Run {
        dt,
        seconds,
        z_cm,
        steps,
    })
}

fn main() -> Result<()> {
    let args = Args::parse();
    std::fs::create_dir_all(&args.out)?;
    let have_liggghts = !args.no_liggghts
        && Command::new("liggghts")
            .arg("-h")
            // It writes log.liggghts into its working directory.
            .current_dir(std::env::temp_dir())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok();
    if !have_liggghts && !args.no_liggghts {
        eprintln!("liggghts not found (bash validation/scripts/rerun_dem_references --install-only installs it); timing ours only");
    }
    let work = args.out.join("liggghts");

    // Headline: medians at 1e-5 s, the codes interleaved so that machine noise hits both.
    let dt0 = 1e-5;
    let (mut one, mut two, mut lig) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..args.repeat {
        eprintln!("repeat {}/{} at dt = {dt0:e}", k + 1, args.repeat);
        one.push(ours(dt0, args.t_end, 1)?);
        two.push(ours(dt0, args.t_end, 2)?);
        if have_liggghts {
            lig.push(liggghts(dt0, args.t_end, &work)?);
        }
    }
    let rate = |runs: &[Run]| median(runs.iter().map(Run::rate).collect());
    let mut csv =
        String::from("code,threads,dt,runs,median_particle_steps_per_second,median_seconds,z_cm\n");
    let mut report = Vec::new();
    for (name, threads, runs) in [("ours", 1, &one), ("ours", 2, &two), ("liggghts", 1, &lig)] {
        if runs.is_empty() {
            continue;
        }
        let r = rate(runs);
        let s = median(runs.iter().map(|r| r.seconds).collect());
        csv.push_str(&format!(
            "{name},{threads},{dt0:e},{},{r:.6e},{s:.4},{:.9e}\n",
            runs.len(),
            runs[0].z_cm
        ));
        report.push((name, threads, r, s));
    }
    std::fs::write(args.out.join("dem_benchmark.csv"), &csv)?;
    println!(
        "settling bed, 2,000 spheres, dt = {dt0:e} s, {} s simulated, medians of {}:",
        args.t_end, args.repeat
    );
    let lig_rate = report.iter().find(|r| r.0 == "liggghts").map(|r| r.2);
    for (name, threads, r, s) in &report {
        let ratio = lig_rate.map_or(String::new(), |l| format!(", {:.3}× LIGGGHTS", r / l));
        println!("  {name:9} {threads} thread(s): {r:.3e} particle-steps/s ({s:.2} s){ratio}");
    }

    // Work-precision sweep.
    let mut sweep: Vec<(&str, Run)> = Vec::new();
    for &dt in &args.dts {
        eprintln!("sweep dt = {dt:e}");
        sweep.push(("ours", ours(dt, args.t_end, 1)?));
        if have_liggghts {
            sweep.push(("liggghts", liggghts(dt, args.t_end, &work)?));
        }
    }
    let dt_min = args.dts.iter().cloned().fold(f64::INFINITY, f64::min);
    let reference = sweep
        .iter()
        .find(|(c, r)| *c == "ours" && r.dt == dt_min)
        .map(|(_, r)| r.z_cm)
        .context("no run at the smallest dt")?;
    let mut wp =
        String::from("code,dt,seconds,particle_steps_per_second,z_cm,z_cm_relative_error\n");
    for (code, r) in &sweep {
        wp.push_str(&format!(
            "{code},{:e},{:.4},{:.6e},{:.9e},{:.3e}\n",
            r.dt,
            r.seconds,
            r.rate(),
            r.z_cm,
            (r.z_cm / reference - 1.0).abs()
        ));
    }
    std::fs::write(args.out.join("dem_work_precision.csv"), &wp)?;
    print!("{wp}");
    let curve = |code: &'static str| Curve {
        label: code,
        points: sweep
            .iter()
            .filter(|(c, r)| *c == code && r.dt != dt_min)
            .map(|(_, r)| (r.seconds, (r.z_cm / reference - 1.0).abs().max(1e-7)))
            .collect(),
        markers: true,
    };
    let mut curves = vec![curve("ours")];
    if have_liggghts {
        curves.push(curve("liggghts"));
    }
    lines(
        &args.out.join("dem_work_precision.png"),
        "Settling bed: wall time against z_cm error (reference: ours at the smallest dt)",
        "wall time of the stepping, s",
        "|z_cm / z_cm,ref - 1|",
        &curves,
        false,
    )?;
    println!("wrote {}", args.out.display());
    Ok(())
}
