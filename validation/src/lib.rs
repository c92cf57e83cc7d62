//! Comparison of our results with reference data: reading `series.csv` and reference tables,
//! the dam-break error measures, the DEM cross-checks against LIGGGHTS and YADE, and PNG plots.

use anyhow::{bail, Context, Result};
use std::path::Path;

pub mod convergence;
pub mod dam_break;
pub mod dem;
pub mod plot;

/// A `series.csv`: column names and rows.
pub struct Series {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows of values.
    pub rows: Vec<Vec<f64>>,
}

impl Series {
    /// Reads a `series.csv`.
    pub fn read(path: &Path) -> Result<Series> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut lines = text.lines();
        let columns: Vec<String> = lines
            .next()
            .context("empty series")?
            .split(',')
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for (i, l) in lines.enumerate() {
            let row: Vec<f64> = l
                .split(',')
                .map(|v| v.parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .with_context(|| format!("{}: row {}", path.display(), i + 2))?;
            if row.len() != columns.len() {
                bail!(
                    "{}: row {} has {} values for {} columns",
                    path.display(),
                    i + 2,
                    row.len(),
                    columns.len()
                );
            }
            rows.push(row);
        }
        Ok(Series { columns, rows })
    }

    /// One column by name.
    pub fn column(&self, name: &str) -> Result<Vec<f64>> {
        let k = self
            .columns
            .iter()
            .position(|c| c == name)
            .with_context(|| format!("no column {name:?} in series"))?;
        Ok(self.rows.iter().map(|r| r[k]).collect())
    }
}

/// Reads a two-column reference table (lines starting with `#` are comments, one header line).
pub fn read_reference(path: &Path) -> Result<Vec<(f64, f64)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    for l in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let mut it = l.split(',');
        let (Some(a), Some(b)) = (it.next(), it.next()) else {
            continue;
        };
        out.push((a.trim().parse()?, b.trim().parse()?));
    }
    Ok(out)
}

/// Linear interpolation of (xs, ys) at x (xs increasing); None outside the range.
pub fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    if xs.is_empty() || x < xs[0] || x > *xs.last().unwrap() {
        return None;
    }
    let k = xs.partition_point(|&v| v < x).max(1).min(xs.len() - 1);
    let (x0, x1, y0, y1) = (xs[k - 1], xs[k], ys[k - 1], ys[k]);
    Some(if x1 == x0 {
        y1
    } else {
        y0 + (x - x0) / (x1 - x0) * (y1 - y0)
    })
}

/// Least-squares line y = a + b x; returns (a, b).
pub fn linear_fit(pts: &[(f64, f64)]) -> (f64, f64) {
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / n, sy / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

/// The `coupler` binary next to the running benchmark (built by `cargo build --release`).
pub fn coupler_binary() -> Result<std::path::PathBuf> {
    let coupler = std::env::current_exe()?.with_file_name("coupler");
    if !coupler.exists() {
        anyhow::bail!(
            "{} not found: run `cargo build --release` first",
            coupler.display()
        );
    }
    Ok(coupler)
}

/// The median (the mean of the middle two for an even count).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The mean and the sample standard deviation (NaN for fewer than two values).
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    (m, sd)
}

/// The workspace root (for reference data and scenes).
pub fn workspace_root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}
