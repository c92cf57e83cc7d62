//! Observed order of the dam-break front Z(T = 2) from runs already made, without running
//! anything: the rows of `work_precision` CSVs (one row per run) together with run folders of
//! the dam break that reach T = 2 (those of a finer resolution, run only as far as check 5
//! needs). For the front and each front depth, it prints the mean ± standard deviation
//! at each resolution, the change per halving, and the least-squares order with its 68% range
//! (`validation::convergence`), as `work_precision` does for its own runs.
//!
//! Usage:
//! `cargo run --release -p validation --bin front_order -- \
//!     --csv validation/figures/work_precision_ensemble_21_default_e05fd53.csv \
//!     [--run 320:out/wp320/n320_cfl1 ...] [--sd-from 320:160] [--resolutions 40,80,160,320]`
//!
//! A run folder is named with its resolution n (spacing a/n) and must hold the `series.csv` of
//! a scene made as `work_precision` makes its scenes: the probes `front_x` and
//! `front_x_depth_{δ}a` for each depth δ of the CSVs' `z_at_T2_depth_{δ}a` columns.
//!
//! `work_precision` writes Z to four decimals, so an order from its CSV can differ in the second
//! decimal from the one it printed from the unrounded values (0.26 for 0.27 on the default's
//! ensemble). A run given both in a CSV and as a folder counts twice: give each run once.

use anyhow::{bail, Context, Result};
use clap::Parser;
use std::collections::BTreeMap;
use std::path::PathBuf;
use validation::convergence::{level_of_runs, report_fit, Level};
use validation::dam_break::{Curves, Setup, A};
use validation::{interpolate, mean_sd, Series};

#[derive(Parser)]
struct Args {
    /// CSVs written by `work_precision` (columns `n`, `z_at_T2`, `z_at_T2_depth_{δ}a`).
    #[arg(long)]
    csv: Vec<PathBuf>,
    /// A run folder with its resolution, `N:DIR` (spacing a/N).
    #[arg(long, value_parser = parse_run)]
    run: Vec<(f64, PathBuf)>,
    /// `N:M`: weigh resolution N's mean, for each front measure, by the sample standard
    /// deviation of resolution M's runs in place of its own (for a resolution of one to three
    /// runs, whose own is not or barely measured). The run-to-run scatter falls with the
    /// spacing, so a coarser M overstates N's and weighs it less. It is printed beside the
    /// measured one.
    #[arg(long, value_parser = parse_sd_from)]
    sd_from: Vec<(f64, f64)>,
    /// Fit only these resolutions (default: all that the CSVs and runs hold).
    #[arg(long, value_delimiter = ',')]
    resolutions: Vec<f64>,
}

fn parse_resolution(n: &str) -> Result<f64, String> {
    let n: f64 = n
        .parse()
        .map_err(|_| format!("resolution {n:?} is not a number"))?;
    if !(n.is_finite() && n > 0.0) {
        return Err(format!("resolution must be positive, got {n}"));
    }
    Ok(n)
}

fn parse_pair(s: &str) -> Result<(f64, &str), String> {
    let (n, rest) = s
        .split_once(':')
        .ok_or_else(|| format!("expected N:VALUE, got {s:?}"))?;
    Ok((parse_resolution(n)?, rest))
}

fn parse_run(s: &str) -> Result<(f64, PathBuf), String> {
    let (n, dir) = parse_pair(s)?;
    Ok((n, PathBuf::from(dir)))
}

fn parse_sd_from(s: &str) -> Result<(f64, f64), String> {
    let (n, m) = parse_pair(s)?;
    Ok((n, parse_resolution(m)?))
}

/// Z(T = 2) of every run, by front measure (`None` is the front, the last node;
/// `Some(δ)` the front at depth δ/a, as written in the column names) and by resolution.
type Values = BTreeMap<Option<String>, BTreeMap<u64, Vec<f64>>>;

/// A resolution as a map key (the n of a/n, exact for the sweeps' integers and halves).
fn key(n: f64) -> u64 {
    (n * 1000.0).round() as u64
}

/// The depths δ of a source's columns `{prefix}{δ}a`.
fn depth_columns(s: &Series, prefix: &str) -> Vec<String> {
    s.columns
        .iter()
        .filter_map(|c| c.strip_prefix(prefix)?.strip_suffix('a'))
        .map(str::to_string)
        .collect()
}

/// Adds one run's Z(T = 2) of `front` at resolution n.
fn record(values: &mut Values, front: Option<String>, n: f64, z: f64) {
    values
        .entry(front)
        .or_default()
        .entry(key(n))
        .or_default()
        .push(z);
}

fn main() -> Result<()> {
    let args = Args::parse();
    if args.csv.is_empty() && args.run.is_empty() {
        bail!("nothing to fit: give --csv and/or --run");
    }
    let mut values = Values::new();
    let mut depths: Option<Vec<String>> = None;
    let mut same_depths = |mut found: Vec<String>, source: &str| -> Result<()> {
        found.sort();
        match &depths {
            None => depths = Some(found),
            Some(d) if *d != found => bail!(
                "{source} has the front depths {found:?}, the sources before it {d:?}: \
                 a fit needs the same fronts at every resolution"
            ),
            Some(_) => {}
        }
        Ok(())
    };
    for path in &args.csv {
        let s = Series::read(path)?;
        let found = depth_columns(&s, "z_at_T2_depth_");
        same_depths(found.clone(), &path.display().to_string())?;
        let ns = s.column("n").with_context(|| path.display().to_string())?;
        let mut add = |front: Option<String>, column: &str| -> Result<()> {
            let z = s
                .column(column)
                .with_context(|| path.display().to_string())?;
            for (&n, z) in ns.iter().zip(z) {
                if !z.is_finite() {
                    bail!(
                        "{}: column {column} has {z} for a run at a/{n}: that run did not \
                         reach T = 2",
                        path.display()
                    );
                }
                record(&mut values, front.clone(), n, z);
            }
            Ok(())
        };
        add(None, "z_at_T2")?;
        for d in &found {
            add(Some(d.clone()), &format!("z_at_T2_depth_{d}a"))?;
        }
    }
    let setup = Setup { a: A, g: 9.81 };
    for (n, dir) in &args.run {
        let path = dir.join("series.csv");
        let s = Series::read(&path)?;
        let found = depth_columns(&s, "front_x_depth_");
        same_depths(found.clone(), &path.display().to_string())?;
        let fronts = std::iter::once((None, "front_x".to_string())).chain(found.iter().map(|d| {
            let column = format!("front_x_depth_{d}a");
            (Some(d.clone()), column)
        }));
        for (front, column) in fronts {
            let c = Curves::from_series_with_front(&s, setup, &column)
                .with_context(|| path.display().to_string())?;
            let z = interpolate(&c.t_front, &c.z, 2.0).with_context(|| {
                format!(
                    "{}: the run does not reach T = 2 (it ends at T = {:.3})",
                    path.display(),
                    c.t_front.last().copied().unwrap_or(0.0)
                )
            })?;
            record(&mut values, front, *n, z);
        }
    }
    let Some(held) = values.get(&None) else {
        bail!("the CSVs hold no runs, and no --run was given");
    };
    let wanted: Vec<u64> = args.resolutions.iter().map(|&n| key(n)).collect();
    for &n in &args.resolutions {
        if !held.contains_key(&key(n)) {
            bail!("--resolutions names a/{n}, which no CSV or run holds");
        }
    }
    for &(n, m) in &args.sd_from {
        for r in [n, m] {
            if !held.contains_key(&key(r)) {
                bail!("--sd-from names a/{r}, which no CSV or run holds");
            }
        }
        if !wanted.is_empty() && !wanted.contains(&key(n)) {
            bail!("--sd-from names a/{n}, which --resolutions leaves out");
        }
        if held[&key(m)].len() < 2 {
            bail!("--sd-from takes the scatter of a/{m}, which has fewer than two runs");
        }
    }
    for (front, by_n) in &values {
        let label = match front {
            None => "front Z (last node)".to_string(),
            Some(d) => format!("front Z at depth {d} a"),
        };
        report(&label, by_n, &wanted, &args.sd_from);
    }
    Ok(())
}

/// The levels of one front measure and the fit of its order.
fn report(label: &str, by_n: &BTreeMap<u64, Vec<f64>>, wanted: &[u64], sd_from: &[(f64, f64)]) {
    let mut shown = Vec::new();
    let mut means = Vec::new();
    let mut levels: Vec<Level> = Vec::new();
    let mut left_out = Vec::new();
    for (&k, z) in by_n {
        if !wanted.is_empty() && !wanted.contains(&k) {
            continue;
        }
        let n = k as f64 / 1000.0;
        let (m, sd) = mean_sd(z);
        means.push(m);
        let assumed = sd_from
            .iter()
            .find(|&&(an, _)| key(an) == k)
            .map(|&(_, from)| (from, mean_sd(&by_n[&key(from)]).1));
        let mut text = format!("a/{n} {m:.4} ± {sd:.4} ({} runs", z.len());
        match (assumed, level_of_runs(n, z)) {
            (Some((from, sd_assumed)), _) => {
                text.push_str(&format!("; weighed with a/{from}'s sd, {sd_assumed:.4}"));
                levels.push(Level {
                    h: 1.0 / n,
                    mean: m,
                    standard_error: sd_assumed / (z.len() as f64).sqrt(),
                });
            }
            (None, Some(l)) => levels.push(l),
            (None, None) => left_out.push(format!("a/{n}")),
        }
        text.push(')');
        shown.push(text);
    }
    println!("{label} at T = 2: {}", shown.join(", "));
    let steps: Vec<String> = means
        .windows(2)
        .map(|w| format!("{:+.4}", w[1] - w[0]))
        .collect();
    println!(
        "  change of the mean from each resolution to the next: {}",
        steps.join(", ")
    );
    println!("  {}", report_fit(&levels, &left_out, "Z"));
}
