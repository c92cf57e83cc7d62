//! Work-precision benchmark of the dam break: wall time against front error and volume error over
//! a sweep of resolutions and time-step factors, with the phase times of every run, the
//! observed convergence order of the front position at T = 2, the unshifted front error at
//! each point of Martin & Moyce by resolution, and by resolution the figures issue 2 asks for:
//! front errors, residual-height error (Table 6), volume change, Newton iterations, cost and
//! phase shares (run to t ≥ 0.69 s, T = 8, for the volume check, and to t ≥ 0.90 s for the
//! whole of Table 6).
//!
//! Usage (the coupler must be built first):
//! `cargo build --release && cargo run --release -p validation --bin work_precision -- \
//!     [--resolutions 20,40,80] [--cfl 1,0.5] [--t-end 0.4] [--front-depths 0.025,0.05,0.1] \
//!     [--out out/work_precision] [--reuse [--no-run] | --scenes-only] [--viscosity 0.1] [--alpha 1.3] \
//!     [--wall-contact-tracking] [--insert-fluid-velocity]`
//! Writes `work_precision.csv`, `work_precision_front.png` and `work_precision_volume.png`.

use anyhow::{Context, Result};
use clap::Parser;
use std::path::{Path, PathBuf};
use std::process::Command;
use validation::convergence::{level_of_runs, report_fit};
use validation::dam_break::{errors, Curves, Setup, FRONT_WINDOW};
use validation::plot::{lines, Curve};
use validation::{interpolate, mean_sd, median, workspace_root, Series};

#[derive(Parser)]
struct Args {
    /// Resolutions n (spacing a/n).
    #[arg(long, value_delimiter = ',', default_values_t = [20.0, 40.0, 80.0])]
    resolutions: Vec<f64>,
    /// Time-step factors (`fluid.solver.cfl`).
    #[arg(long, value_delimiter = ',', default_values_t = [1.0, 0.5])]
    cfl: Vec<f64>,
    /// End time, s.
    #[arg(long, default_value_t = 0.4)]
    t_end: f64,
    /// Output folder.
    #[arg(long, default_value = "out/work_precision")]
    out: PathBuf,
    /// Depths δ/a of the extra front measures: the largest x at which the main body is at
    /// least δ thick (probe `front_x` with `min_depth`); Z(T = 2) and its order are reported
    /// for each, next to the front (the body's last node).
    #[arg(long, value_delimiter = ',', default_values_t = [0.025, 0.05, 0.1])]
    front_depths: Vec<f64>,
    /// Reuse a run already in the output folder whose scene file is the same and whose
    /// summary says it completed (to resume a sweep, or to redo the table and plots only).
    #[arg(long)]
    reuse: bool,
    /// With `--reuse`: start no run, and report on those of the sweep already in the output
    /// folder (to combine sweeps made separately, such as a few runs at a finer resolution
    /// with many at the coarser ones).
    #[arg(long, requires = "reuse")]
    no_run: bool,
    /// Write the sweep's scene files into the output folder and run nothing: to run one by
    /// hand, such as a finer resolution only as far as T = 2 (`front_order` reads its Z(T = 2)
    /// with the sweep's CSV).
    #[arg(long, conflicts_with = "reuse")]
    scenes_only: bool,
    /// Dynamic viscosity μ, Pa s, in place of the scene's (water, 1e-3): the runs are named
    /// with it. To see whether the tip converges once the floor's viscous layer is resolved.
    #[arg(long)]
    viscosity: Option<f64>,
    /// Alpha-shape parameter α (`fluid.remesh.alpha`, in units of h) in place of the default
    /// 1.2: the runs are named with it. To see how the tip's film depends on the remesh.
    #[arg(long)]
    alpha: Option<f64>,
    /// Turn on `fluid.remesh.wall_contact_tracking` (the contact node slides along the wall to
    /// the surface's level): the runs are named with `_tracking`.
    #[arg(long)]
    wall_contact_tracking: bool,
    /// Set `fluid.remesh.insert_velocity = "fluid_nodes"` (an inserted node takes the mean
    /// velocity of its triangle's fluid nodes, not counting wall nodes): the runs are named with
    /// `_insert_fluid`.
    #[arg(long)]
    insert_fluid_velocity: bool,
    /// Set `fluid.remesh.wetting_any_node = true` in the scene (the wetting distance holds for
    /// every fluid node of a triangle on dry wall, not only the surface's): the runs are named
    /// with `_wet_any`. The default since e05fd53; the flag names the runs
    /// made before as they were.
    #[arg(long, conflicts_with = "no_wetting_any_node")]
    wetting_any_node: bool,
    /// Set `fluid.remesh.wetting_any_node = false` (the default before e05fd53, which the
    /// figures measured with the option off used): the runs are named with `_wet_off`.
    #[arg(long)]
    no_wetting_any_node: bool,
}

struct RunResult {
    n: f64,
    cfl: f64,
    summary: serde_json::Value,
    errors: validation::dam_break::Errors,
    z_at_t2: f64,
    /// Z(T = 2) of the front at each of `--front-depths`.
    z_at_t2_depth: Vec<f64>,
    /// The error measures of the front at each of `--front-depths`.
    errors_depth: Vec<validation::dam_break::Errors>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    if let Some(mu) = args.viscosity {
        if mu.is_nan() || mu <= 0.0 {
            anyhow::bail!("--viscosity must be a positive number of Pa s, got {mu}");
        }
    }
    let mut depths = args.front_depths.clone();
    depths.sort_by(f64::total_cmp);
    depths.dedup();
    if depths.len() != args.front_depths.len() || depths.iter().any(|d| d.is_nan() || *d <= 0.0) {
        anyhow::bail!(
            "--front-depths must be distinct positive numbers, got {:?}",
            args.front_depths
        );
    }
    let a = 0.146;
    // The front is compared over 0.5 <= T <= 3 and its convergence read at T = 2: a shorter
    // run has nothing to report, so refuse it before running anything.
    let t_needed = FRONT_WINDOW.1 / Setup { a, g: 9.81 }.front_rate();
    if args.t_end.is_nan() || args.t_end < t_needed {
        anyhow::bail!(
            "--t-end must reach T = {} of the Martin & Moyce comparison, t >= {t_needed:.4} s; \
             got {}",
            FRONT_WINDOW.1,
            args.t_end
        );
    }
    let root = workspace_root();
    let coupler = validation::coupler_binary()?;
    std::fs::create_dir_all(&args.out)?;
    let base: toml::Table =
        toml::from_str(&std::fs::read_to_string(root.join("cases/dam_break.toml"))?)?;
    let mut results = Vec::new();
    for &n in &args.resolutions {
        for &cfl in &args.cfl {
            let mut name = format!("dam_break_n{n}_cfl{cfl}");
            if let Some(mu) = args.viscosity {
                name.push_str(&format!("_mu{mu}"));
            }
            if let Some(alpha) = args.alpha {
                name.push_str(&format!("_alpha{alpha}"));
            }
            if args.wall_contact_tracking {
                name.push_str("_tracking");
            }
            if args.insert_fluid_velocity {
                name.push_str("_insert_fluid");
            }
            if args.wetting_any_node {
                name.push_str("_wet_any");
            }
            if args.no_wetting_any_node {
                name.push_str("_wet_off");
            }
            let dir = args.out.join(&name);
            let mut scene = scene_for(&base, &name, a / n, cfl, args.t_end, &args)?;
            add_depth_fronts(&mut scene, &args.front_depths, a)?;
            let scene_path = args.out.join(format!("{name}.toml"));
            let text = toml::to_string(&scene)?;
            if args.reuse && completed_with(&dir, &scene_path, &text) {
                eprintln!("reusing {name}");
                results.push(evaluate(&dir, n, cfl, a, &root, &args.front_depths)?);
                continue;
            }
            if args.no_run {
                eprintln!(
                    "{name}: no completed run of this scene in {}, left out (--no-run)",
                    args.out.display()
                );
                continue;
            }
            std::fs::write(&scene_path, &text)?;
            if args.scenes_only {
                eprintln!("wrote {}", scene_path.display());
                continue;
            }
            eprintln!("running {name} ...");
            let status = Command::new(&coupler)
                .args(["run", "--quiet", "--out"])
                .arg(&dir)
                .arg(&scene_path)
                .status()?;
            if !status.success() {
                eprintln!("{name} failed ({status}); skipped");
                continue;
            }
            results.push(evaluate(&dir, n, cfl, a, &root, &args.front_depths)?);
        }
    }
    if args.scenes_only {
        return Ok(());
    }
    let front_rate = Setup { a, g: 9.81 }.front_rate();
    write_csv(
        &args.out.join("work_precision.csv"),
        &results,
        &args.front_depths,
        front_rate,
    )?;
    plot(&args.out, &results)?;
    report_resolutions(&results, &args.front_depths, front_rate);
    report_order("front Z (last node)", &results, &|r| r.z_at_t2);
    for (k, d) in args.front_depths.iter().enumerate() {
        report_order(&format!("front Z at depth {d} a"), &results, &|r| {
            r.z_at_t2_depth[k]
        });
    }
    report_by_point("front Z (last node)", &results, &|r| {
        &r.errors.unshifted_error_by_point
    });
    for (k, d) in args.front_depths.iter().enumerate() {
        report_by_point(&format!("front Z at depth {d} a"), &results, &|r| {
            &r.errors_depth[k].unshifted_error_by_point
        });
    }
    Ok(())
}

/// Did the run in `dir` complete from exactly the scene `text` (as written to `scene_path`)?
fn completed_with(dir: &Path, scene_path: &Path, text: &str) -> bool {
    let same_scene = std::fs::read_to_string(scene_path).is_ok_and(|s| s == text);
    let completed = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        .is_some_and(|v| v["status"] == "completed");
    same_scene && completed
}

/// The base scene with spacing `h`, time-step factor `cfl`, end time `t_end` and, if given,
/// the viscosity and alpha-shape parameter of `args` in place of its own.
fn scene_for(
    base: &toml::Table,
    name: &str,
    h: f64,
    cfl: f64,
    t_end: f64,
    args: &Args,
) -> Result<toml::Table> {
    let mut s = base.clone();
    s.insert("name".into(), name.into());
    let time = s
        .get_mut("time")
        .and_then(|t| t.as_table_mut())
        .context("[time]")?;
    time.insert("end".into(), t_end.into());
    time.insert("output_interval".into(), (t_end / 4.0).into());
    let fluid = s
        .get_mut("fluid")
        .and_then(|t| t.as_table_mut())
        .context("[fluid]")?;
    fluid.insert("spacing".into(), h.into());
    if let Some(mu) = args.viscosity {
        fluid.insert("viscosity".into(), mu.into());
    }
    let mut set_remesh = |key: &str, value: toml::Value| -> Result<()> {
        fluid
            .entry("remesh")
            .or_insert(toml::Value::Table(Default::default()))
            .as_table_mut()
            .context("[fluid.remesh]")?
            .insert(key.into(), value);
        Ok(())
    };
    if let Some(alpha) = args.alpha {
        set_remesh("alpha", alpha.into())?;
    }
    if args.wall_contact_tracking {
        set_remesh("wall_contact_tracking", true.into())?;
    }
    if args.insert_fluid_velocity {
        set_remesh("insert_velocity", "fluid_nodes".into())?;
    }
    if args.wetting_any_node || args.no_wetting_any_node {
        set_remesh("wetting_any_node", args.wetting_any_node.into())?;
    }
    let solver = fluid
        .entry("solver")
        .or_insert(toml::Value::Table(Default::default()))
        .as_table_mut()
        .context("[fluid.solver]")?;
    solver.insert("cfl".into(), cfl.into());
    for p in s
        .get_mut("probes")
        .and_then(|p| p.as_array_mut())
        .context("[[probes]]")?
    {
        if let Some(t) = p.as_table_mut() {
            if t.get("kind").and_then(|k| k.as_str()) == Some("surface_height") {
                t.insert("x".into(), (0.5 * h).into());
            }
        }
    }
    Ok(s)
}

/// Column name of the front at depth `d` (in units of a).
fn depth_column(d: f64) -> String {
    format!("front_x_depth_{d}a")
}

/// Adds a `front_x` probe with `min_depth = d a` for each `d`.
fn add_depth_fronts(scene: &mut toml::Table, depths: &[f64], a: f64) -> Result<()> {
    let probes = scene
        .get_mut("probes")
        .and_then(|p| p.as_array_mut())
        .context("[[probes]]")?;
    for &d in depths {
        let mut t = toml::Table::new();
        t.insert("name".into(), depth_column(d).into());
        t.insert("kind".into(), "front_x".into());
        t.insert("min_depth".into(), (d * a).into());
        probes.push(toml::Value::Table(t));
    }
    Ok(())
}

fn evaluate(
    dir: &Path,
    n: f64,
    cfl: f64,
    a: f64,
    root: &Path,
    depths: &[f64],
) -> Result<RunResult> {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
    let series = Series::read(&dir.join("series.csv"))?;
    let curves = Curves::from_series(&series, Setup { a, g: 9.81 })?;
    let reference = root.join("validation/reference");
    let front_errors = errors(&curves, &reference)?;
    let z_at_t2 = interpolate(&curves.t_front, &curves.z, 2.0).unwrap_or(f64::NAN);
    let mut z_at_t2_depth = Vec::new();
    let mut errors_depth = Vec::new();
    for &d in depths {
        let c = Curves::from_series_with_front(&series, Setup { a, g: 9.81 }, &depth_column(d))?;
        z_at_t2_depth.push(interpolate(&c.t_front, &c.z, 2.0).unwrap_or(f64::NAN));
        errors_depth.push(errors(&c, &reference)?);
    }
    Ok(RunResult {
        n,
        cfl,
        summary,
        errors: front_errors,
        z_at_t2,
        z_at_t2_depth,
        errors_depth,
    })
}

/// Writes the table of the runs; `front_rate` is √(2g/a), to give the volume's reference time
/// as T.
fn write_csv(path: &Path, results: &[RunResult], depths: &[f64], front_rate: f64) -> Result<()> {
    let mut s = String::from("n,cfl,steps,wall_seconds,us_per_step_per_node,remesh_s,assemble_s,solve_s,output_s,newton_mean,front_rms_unshifted,front_rms_shifted,best_shift,front_max_rel_error,front_speed_rel_error,volume_max_conservation_error,volume_max_remesh_jump,z_at_T2");
    for d in depths {
        s.push_str(&format!(",z_at_T2_depth_{d}a"));
    }
    // Added after the columns above, so that the earlier CSVs of `figures/` keep their layout.
    s.push_str(",front_mean_rel_error,height_rms,height_return_wave_tau,newton_median,newton_max,volume_reference_T,volume_max_conservation_error_to_reference");
    for d in depths {
        s.push_str(&format!(
            ",front_mean_rel_error_depth_{d}a,front_max_rel_error_depth_{d}a"
        ));
    }
    s.push('\n');
    for r in results {
        let su = &r.summary;
        let ph = &su["phase_seconds"];
        let f = number;
        s.push_str(&format!(
            "{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.4},{:.4},{:.3},{:.4},{:.4},{:.5},{:.5},{:.4}",
            r.n, r.cfl, su["steps"], f(&su["wall_seconds"]), f(&su["microseconds_per_step_per_node"]),
            f(&ph["remesh"]), f(&ph["assemble"]), f(&ph["solve"]), f(&ph["output"]), f(&su["newton_iterations"]["mean"]),
            r.errors.rms_unshifted, r.errors.rms_shifted, r.errors.best_shift, r.errors.max_relative_front_error,
            r.errors.front_speed_relative_error, f(&su["fluid_volume"]["max_conservation_error"]),
            f(&su["fluid_volume"]["max_remesh_relative_change"]), r.z_at_t2
        ));
        for z in &r.z_at_t2_depth {
            s.push_str(&format!(",{z:.4}"));
        }
        let fv = &su["fluid_volume"];
        s.push_str(&format!(
            ",{:.4},{:.4},{:.3},{},{},{:.3},{:.5}",
            r.errors.mean_relative_front_error,
            r.errors.rms_height,
            r.errors.return_wave_tau.unwrap_or(f64::NAN),
            f(&su["newton_iterations"]["median"]),
            f(&su["newton_iterations"]["max"]),
            f(&fv["reference_time"]) * front_rate,
            f(&fv["max_conservation_error_to_reference_time"]),
        ));
        for e in &r.errors_depth {
            s.push_str(&format!(
                ",{:.4},{:.4}",
                e.mean_relative_front_error, e.max_relative_front_error
            ));
        }
        s.push('\n');
    }
    std::fs::write(path, &s)?;
    print!("{s}");
    Ok(())
}

fn plot(out: &Path, results: &[RunResult]) -> Result<()> {
    // Results come resolution by resolution, so the factors repeat: sort before dedup.
    let mut cfls: Vec<f64> = results.iter().map(|r| r.cfl).collect();
    cfls.sort_by(|a, b| b.total_cmp(a));
    cfls.dedup();
    let ns = distinct(results.iter().map(|r| r.n));
    let resolutions = ns
        .iter()
        .map(|n| format!("a/{n}"))
        .collect::<Vec<_>>()
        .join(", ");
    let labels: Vec<String> = cfls
        .iter()
        .map(|c| format!("cfl {c} ({resolutions}, left to right)"))
        .collect();
    let wall = |r: &RunResult| number(&r.summary["wall_seconds"]);
    let curves = |f: &dyn Fn(&RunResult) -> f64| -> Vec<Curve> {
        cfls.iter()
            .zip(&labels)
            .map(|(c, l)| Curve {
                label: l,
                points: results
                    .iter()
                    .filter(|r| r.cfl == *c)
                    .map(|r| (wall(r), f(r)))
                    .collect(),
                markers: false,
            })
            .collect()
    };
    lines(
        &out.join("work_precision_front.png"),
        "Dam break: wall time vs front error (shift-corrected RMS of Z)",
        "wall time (s)",
        "RMS of Z after best shift",
        &curves(&|r| r.errors.rms_shifted),
        true,
    )?;
    lines(
        &out.join("work_precision_volume.png"),
        "Dam break: wall time vs volume error",
        "wall time (s)",
        "max |V + outflow - V0| / V0",
        &curves(&|r| number(&r.summary["fluid_volume"]["max_conservation_error"])),
        true,
    )?;
    Ok(())
}

/// Observed order of a front measure Z(T = 2) from successive halvings, for each time-step
/// factor and for the mean over the factors: p = log2(|Z_h − Z_h/2| / |Z_h/2 − Z_h/4|). The
/// mean is printed with the spread (sample standard deviation) over the factors: the front's
/// tip attaches and detaches from run to run, and the mean shows whether the resolutions differ
/// by more than that.
fn report_order(label: &str, results: &[RunResult], z_of: &dyn Fn(&RunResult) -> f64) {
    let cfls = distinct(results.iter().map(|r| r.cfl));
    let ns = distinct(results.iter().map(|r| r.n));
    let order = |z: &[(f64, f64)]| {
        for w in z.windows(3) {
            let (d1, d2) = ((w[1].1 - w[0].1).abs(), (w[2].1 - w[1].1).abs());
            let monotone = (w[1].1 - w[0].1) * (w[2].1 - w[1].1) > 0.0;
            println!(
                "  observed order from n = {}, {}, {}: {:.2}{}",
                w[0].0,
                w[1].0,
                w[2].0,
                (d1 / d2).log2(),
                if monotone {
                    ""
                } else {
                    " (not monotone: no order)"
                }
            );
        }
    };
    for &cfl in &cfls {
        let mut z: Vec<(f64, f64)> = results
            .iter()
            .filter(|r| r.cfl == cfl)
            .map(|r| (r.n, z_of(r)))
            .collect();
        z.sort_by(|a, b| a.0.total_cmp(&b.0));
        let shown: Vec<String> = z.iter().map(|(n, z)| format!("a/{n} {z:.3}")).collect();
        println!("{label} at T = 2, cfl {cfl}: {}", shown.join(", "));
        order(&z);
    }
    if cfls.len() > 1 {
        let mut means = Vec::new();
        let mut shown = Vec::new();
        let mut levels = Vec::new();
        let mut unweighed = Vec::new();
        for &n in &ns {
            let z: Vec<f64> = results.iter().filter(|r| r.n == n).map(z_of).collect();
            let (m, sd) = mean_sd(&z);
            means.push((n, m));
            shown.push(format!("a/{n} {m:.3} ± {sd:.3} ({} runs)", z.len()));
            match level_of_runs(n, &z) {
                Some(l) => levels.push(l),
                None => unweighed.push(format!("a/{n}")),
            }
        }
        println!(
            "{label} at T = 2, mean over the factors: {}",
            shown.join(", ")
        );
        order(&means);
        println!("  {}", report_fit(&levels, &unweighed, "Z"));
    }
}

/// The figures issue 2 asks for at each resolution, over the runs at that resolution: the
/// front's errors (the front and each depth), the residual height, the volume, Newton
/// iterations, the cost and where the time goes.
fn report_resolutions(results: &[RunResult], depths: &[f64], front_rate: f64) {
    let pct_to = |v: &[f64], digits: usize| {
        span(&v.iter().map(|x| 100.0 * x).collect::<Vec<_>>(), digits) + "%"
    };
    let pct = |v: &[f64]| pct_to(v, 1);
    println!("by resolution (range over the runs; phase shares of the wall time, medians):");
    for n in distinct(results.iter().map(|r| r.n)) {
        let runs: Vec<&RunResult> = results.iter().filter(|r| r.n == n).collect();
        let of = |g: &dyn Fn(&RunResult) -> f64| runs.iter().map(|r| g(r)).collect::<Vec<f64>>();
        let share = |phase: &str| {
            median(of(&|r| {
                number(&r.summary["phase_seconds"][phase]) / number(&r.summary["wall_seconds"])
            }))
        };
        let mut fronts = vec![format!(
            "last node mean {} largest {}",
            pct(&of(&|r| r.errors.mean_relative_front_error)),
            pct(&of(&|r| r.errors.max_relative_front_error))
        )];
        for (k, d) in depths.iter().enumerate() {
            fronts.push(format!(
                "{d} a deep mean {} largest {}",
                pct(&of(&|r| r.errors_depth[k].mean_relative_front_error)),
                pct(&of(&|r| r.errors_depth[k].max_relative_front_error))
            ));
        }
        println!(
            "  a/{n} ({} runs): unshifted front error {}; front speed {}; shifted RMS {} at \
             shift {}; residual height RMS {} ({}); conservation \
             error {} to T = {}, largest remesh {}; Newton mean {}, median {}, max {}; {} \
             µs per step per node; remesh {:.0}%, assemble {:.0}%, solve {:.0}%, output {:.0}%",
            runs.len(),
            fronts.join(", "),
            pct(&of(&|r| r.errors.front_speed_relative_error)),
            span(&of(&|r| r.errors.rms_shifted), 3),
            span(&of(&|r| r.errors.best_shift), 3),
            span(&of(&|r| r.errors.rms_height), 3),
            return_waves(&runs),
            pct_to(
                &of(&|r| number(
                    &r.summary["fluid_volume"]["max_conservation_error_to_reference_time"]
                )),
                3
            ),
            span(
                &of(&|r| number(&r.summary["fluid_volume"]["reference_time"]) * front_rate),
                2
            ),
            pct_to(
                &of(&|r| number(&r.summary["fluid_volume"]["max_remesh_relative_change"])),
                3
            ),
            span(&of(&|r| number(&r.summary["newton_iterations"]["mean"])), 2),
            span(
                &of(&|r| number(&r.summary["newton_iterations"]["median"])),
                0
            ),
            span(&of(&|r| number(&r.summary["newton_iterations"]["max"])), 0),
            span(
                &of(&|r| number(&r.summary["microseconds_per_step_per_node"])),
                1
            ),
            100.0 * share("remesh"),
            100.0 * share("assemble"),
            100.0 * share("solve"),
            100.0 * share("output"),
        );
    }
}

/// Over which part of the runs the residual height's RMS is taken: up to each run's return
/// wave where it has one, or the whole run.
fn return_waves(runs: &[&RunResult]) -> String {
    let tau: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.errors.return_wave_tau)
        .collect();
    match tau.len() {
        0 => "no return wave within the runs".to_string(),
        k if k == runs.len() => format!("before the return wave, τ < {}", span(&tau, 2)),
        k => format!(
            "before the return wave in {k} of {} runs, τ < {}; the others have none",
            runs.len(),
            span(&tau, 2)
        ),
    }
}

/// A number of a run's `summary.json` (NaN where it has none).
fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// "lo … hi" of `v` with `digits` decimals, or one value when both read the same.
fn span(v: &[f64], digits: usize) -> String {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = (format!("{lo:.digits$}"), format!("{hi:.digits$}"));
    if lo == hi {
        lo
    } else {
        format!("{lo} … {hi}")
    }
}

/// The distinct values, in increasing order.
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The unshifted front error at each experimental point of the compared window, mean ±
/// standard deviation over the runs at each resolution, and the range and median of each run's
/// largest |error| (check 2's "within 15%").
fn report_by_point(
    label: &str,
    results: &[RunResult],
    by_point: &dyn Fn(&RunResult) -> &[(f64, f64)],
) {
    let ns = distinct(results.iter().map(|r| r.n));
    println!("{label}, unshifted error (Z − Z_exp) / Z_exp at each point of Martin & Moyce:");
    for &n in &ns {
        let runs: Vec<&[(f64, f64)]> = results.iter().filter(|r| r.n == n).map(by_point).collect();
        let points: Vec<String> = (0..runs[0].len())
            .map(|k| {
                let e: Vec<f64> = runs.iter().map(|r| 100.0 * r[k].1).collect();
                let (m, sd) = mean_sd(&e);
                format!("T = {:.2} {m:+.1} ± {sd:.1}%", runs[0][k].0)
            })
            .collect();
        let largest: Vec<f64> = runs
            .iter()
            .map(|r| r.iter().map(|p| 100.0 * p.1.abs()).fold(0.0, f64::max))
            .collect();
        println!(
            "  a/{n} ({} runs): {}; largest per run {:.1}–{:.1}% (median {:.1}%)",
            runs.len(),
            points.join(", "),
            largest.iter().copied().fold(f64::INFINITY, f64::min),
            largest.iter().copied().fold(0.0, f64::max),
            median(largest),
        );
    }
}
