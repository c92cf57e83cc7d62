//! Dam break against Martin & Moyce (1952).
//!
//! Surge front: Table 2, T = t √(2g/a), Z = x_front / a. Residual column height: Table 6,
//! H = height / (2a) against τ = t √(g/a) (the normalisation of the transcription we use; see
//! `validation/reference/README.md`).
//!
//! Measures (issue 2): the front speed dZ/dT fitted over 1.2 ≤ T ≤ 2.5 against the same fit of
//! the experiment; the RMS of Z over the experimental points in 0.5 ≤ T ≤ 3, unshifted and after
//! the shift in T (0 ≤ s ≤ 0.5) that minimises it; the largest relative front error over the
//! same points; the RMS of H over the experimental points of Table 6 that the run covers before
//! its return wave reaches the left wall.
//!
//! Why the cut: Table 6 falls steadily to its last point (τ = 7.4, H = 0.06), so no reflected
//! wave had reached the column there. In the 4a tank of the scene the wave reflected by the right
//! wall comes back to the left wall near τ = 7–7.6 (varying from run to run), and a point after
//! its arrival compares the reflected wave with the experiment's undisturbed column. The RMS over
//! all covered points is reported too.

use crate::{interpolate, linear_fit, read_reference, Series};
use anyhow::{bail, Context, Result};
use fluid::config::{FluidConfig, WallConfig};
use serde::Serialize;
use std::path::Path;

/// The column width of `cases/dam_break.toml`, m.
pub const A: f64 = 0.146;

/// `cases/dam_break.toml`'s fluid and walls at spacing a/n, for runs that drive the solver
/// directly: a water column a × 2a in a tank 4a × 3a, `dt_max` 2 ms, the default solver, and
/// the default remesh settings with `remesh` (lines of the fluid's `[remesh]` table) on top.
pub fn fluid_scene(n: f64, remesh: &str) -> Result<(FluidConfig, Vec<WallConfig>)> {
    let mut text = format!(
        "density = 1000.0\nviscosity = 1e-3\nbulk_modulus = 2.2e9\nspacing = {}\n\
         regions = [{{ rectangle = {{ min = [0.0, 0.0], max = [{A}, {}] }} }}]\n\
         [solver]\ndt_max = 0.002\n",
        A / n,
        2.0 * A
    );
    if !remesh.is_empty() {
        text += &format!("[remesh]\n{remesh}\n");
    }
    let cfg = toml::from_str(&text).with_context(|| format!("the remesh lines {remesh:?}"))?;
    let walls = vec![WallConfig {
        polyline: vec![
            [0.0, 3.0 * A],
            [0.0, 0.0],
            [4.0 * A, 0.0],
            [4.0 * A, 3.0 * A],
        ],
        velocity: [0.0, 0.0],
        condition: Default::default(),
        opening: None,
    }];
    Ok((cfg, walls))
}

/// The experiment's setup constants for the scene.
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    /// Column width a, m.
    pub a: f64,
    /// Gravity, m/s².
    pub g: f64,
}

impl Setup {
    /// √(2g/a), 1/s: T = t √(2g/a), the surge front's dimensionless time.
    pub fn front_rate(&self) -> f64 {
        (2.0 * self.g / self.a).sqrt()
    }
}

/// Simulated curves in the experiment's variables.
pub struct Curves {
    /// T = t √(2g/a).
    pub t_front: Vec<f64>,
    /// Z = front / a.
    pub z: Vec<f64>,
    /// τ = t √(g/a).
    pub tau: Vec<f64>,
    /// H = column height / 2a.
    pub height: Vec<f64>,
}

impl Curves {
    /// From a run's `series.csv` with columns `front_x` and `column_height`.
    pub fn from_series(s: &Series, setup: Setup) -> Result<Self> {
        Self::from_series_with_front(s, setup, "front_x")
    }

    /// The same with the front read from column `front` (e.g. a `front_x` probe with a
    /// `min_depth`).
    pub fn from_series_with_front(s: &Series, setup: Setup, front: &str) -> Result<Self> {
        let t = s.column("t")?;
        let front = s.column(front)?;
        let h = s.column("column_height")?;
        let (a, g) = (setup.a, setup.g);
        let rate = setup.front_rate();
        let mut t0 = vec![0.0];
        t0.extend(&t);
        let mut f0 = vec![a];
        f0.extend(&front);
        let mut h0 = vec![2.0 * a];
        h0.extend(&h);
        Ok(Curves {
            t_front: t0.iter().map(|t| t * rate).collect(),
            z: f0.iter().map(|x| x / a).collect(),
            tau: t0.iter().map(|t| t * (g / a).sqrt()).collect(),
            height: h0.iter().map(|y| y / (2.0 * a)).collect(),
        })
    }
}

/// Error measures of one run.
#[derive(Debug, Clone, Serialize)]
pub struct Errors {
    /// Fitted dZ/dT of the run over 1.2 ≤ T ≤ 2.5.
    pub front_speed: f64,
    /// The same fit of the experiment.
    pub front_speed_experiment: f64,
    /// Relative error of the front speed.
    pub front_speed_relative_error: f64,
    /// RMS of Z − Z_exp over the experimental points in 0.5 ≤ T ≤ 3, no shift.
    pub rms_unshifted: f64,
    /// The best shift s (the run is compared at T − s).
    pub best_shift: f64,
    /// RMS after the best shift.
    pub rms_shifted: f64,
    /// Largest |Z − Z_exp| / Z_exp over the same points, no shift.
    pub max_relative_front_error: f64,
    /// Mean (Z − Z_exp) / Z_exp: positive when the run is ahead.
    pub mean_relative_front_error: f64,
    /// (T, (Z − Z_exp) / Z_exp) at each of the same points (twelve of the table's sixteen), no
    /// shift: the point-by-point form of the two above, to see where the largest error lies.
    pub unshifted_error_by_point: Vec<(f64, f64)>,
    /// RMS of H − H_exp over the Table 6 points the run covers before its return wave reaches
    /// the left wall (τ = t √(g/a)).
    pub rms_height: f64,
    /// τ at which the run's return wave reaches the left wall: H first rises by more than
    /// [`RETURN_WAVE_RISE`] above its lowest value so far; `None` if it does not within the run.
    pub return_wave_tau: Option<f64>,
    /// RMS of H − H_exp over all the Table 6 points the run covers.
    pub rms_height_all: f64,
    /// Same with τ read as t √(2g/a) (the other normalisation found in the literature).
    pub rms_height_alt: f64,
}

/// The window of T over which the front is compared (issue 2: 0.5 ≤ T ≤ 3).
pub const FRONT_WINDOW: (f64, f64) = (0.5, 3.0);

/// Computes the error measures against the reference tables in `reference_dir`.
///
/// The run must reach every experimental front point of [`FRONT_WINDOW`]: a shorter run is an
/// error, not an RMS over the points it happens to reach (which would be zero for none).
pub fn errors(c: &Curves, reference_dir: &Path) -> Result<Errors> {
    let front = read_reference(&reference_dir.join(FRONT_TABLE))?;
    let height =
        read_reference(&reference_dir.join("martin_moyce_1952_residual_height_a2.25in_n2eq2.csv"))?;
    let window = compared_points(c, &front)?;
    let rms = |shift: f64| -> f64 {
        let e: Vec<f64> = window
            .iter()
            .filter_map(|&(t, z)| interpolate(&c.t_front, &c.z, t - shift).map(|zs| zs - z))
            .collect();
        (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt()
    };
    let (mut best_shift, mut best) = (0.0, rms(0.0));
    for k in 1..=500 {
        let s = k as f64 * 1e-3;
        let r = rms(s);
        if r < best {
            best = r;
            best_shift = s;
        }
    }
    let fit_sim: Vec<(f64, f64)> = c
        .t_front
        .iter()
        .zip(&c.z)
        .map(|(&t, &z)| (t, z))
        .filter(|(t, _)| (1.2..=2.5).contains(t))
        .collect();
    let fit_exp: Vec<(f64, f64)> = front
        .iter()
        .copied()
        .filter(|(t, _)| (1.2..=2.5).contains(t))
        .collect();
    let (_, speed) = linear_fit(&fit_sim);
    let (_, speed_exp) = linear_fit(&fit_exp);
    let by_point = relative_errors(c, &window);
    let rel: Vec<f64> = by_point.iter().map(|p| p.1).collect();
    let return_wave_tau = return_wave(c);
    let height_rms_until = |scale: f64, until: f64| {
        let e: Vec<f64> = height
            .iter()
            .filter(|&&(tau, _)| tau * scale < until)
            .filter_map(|&(tau, h)| interpolate(&c.tau, &c.height, tau * scale).map(|hs| hs - h))
            .collect();
        (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt()
    };
    Ok(Errors {
        front_speed: speed,
        front_speed_experiment: speed_exp,
        front_speed_relative_error: speed / speed_exp - 1.0,
        rms_unshifted: rms(0.0),
        best_shift,
        rms_shifted: best,
        max_relative_front_error: rel.iter().map(|x| x.abs()).fold(0.0, f64::max),
        mean_relative_front_error: rel.iter().sum::<f64>() / rel.len().max(1) as f64,
        unshifted_error_by_point: by_point,
        rms_height: height_rms_until(1.0, return_wave_tau.unwrap_or(f64::INFINITY)),
        return_wave_tau,
        rms_height_all: height_rms_until(1.0, f64::INFINITY),
        // τ' = t √(2g/a) = √2 τ: the table's abscissa read as τ' means τ = τ'/√2.
        rms_height_alt: height_rms_until(
            1.0 / 2f64.sqrt(),
            return_wave_tau.unwrap_or(f64::INFINITY),
        ),
    })
}

/// The surge-front table (Table 2) in the reference folder.
const FRONT_TABLE: &str = "martin_moyce_1952_surge_front_a2.25in_n2eq2.csv";

/// The experimental points of `front` in [`FRONT_WINDOW`], once the run is known to cover them
/// all (it starts at or before the first and reaches the last).
fn compared_points(c: &Curves, front: &[(f64, f64)]) -> Result<Vec<(f64, f64)>> {
    let window: Vec<(f64, f64)> = front
        .iter()
        .copied()
        .filter(|(t, _)| (FRONT_WINDOW.0..=FRONT_WINDOW.1).contains(t))
        .collect();
    let needed = window.last().map_or(FRONT_WINDOW.1, |p| p.0);
    let reached = c.t_front.last().copied().unwrap_or(0.0);
    if reached < needed {
        bail!(
            "the run ends at T = {reached:.3}; the comparison with Martin & Moyce needs it to \
             reach T = {needed} (their last front point in {} <= T <= {})",
            FRONT_WINDOW.0,
            FRONT_WINDOW.1
        );
    }
    let first = window.first().map_or(FRONT_WINDOW.0, |p| p.0);
    let start = c.t_front.first().copied().unwrap_or(f64::INFINITY);
    if start > first {
        bail!(
            "the run's front starts at T = {start:.3}, after Martin & Moyce's point at T = {first}"
        );
    }
    Ok(window)
}

/// (T, (Z − Z_exp) / Z_exp) at each of the points `window` of [`compared_points`], no shift.
fn relative_errors(c: &Curves, window: &[(f64, f64)]) -> Vec<(f64, f64)> {
    window
        .iter()
        .map(|&(t, z)| {
            let zs = interpolate(&c.t_front, &c.z, t).expect("compared_points: the run covers t");
            (t, (zs - z) / z)
        })
        .collect()
}

/// The rise of H (a fraction of the initial height 2a) above its lowest value so far that marks
/// the return wave at the left wall; the column's own surface jitters by about 0.01.
pub const RETURN_WAVE_RISE: f64 = 0.05;

/// The first τ at which H exceeds its running minimum by [`RETURN_WAVE_RISE`].
fn return_wave(c: &Curves) -> Option<f64> {
    let mut lowest = f64::INFINITY;
    for (&tau, &h) in c.tau.iter().zip(&c.height) {
        lowest = lowest.min(h);
        if h > lowest + RETURN_WAVE_RISE {
            return Some(tau);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference() -> std::path::PathBuf {
        crate::workspace_root().join("validation/reference")
    }

    /// A front that follows the experiment exactly has zero error and needs no shift; the
    /// same front stopped at T = 2 is refused, not scored over the points it reaches.
    #[test]
    fn errors_need_the_whole_window() {
        let front = read_reference(&reference().join(FRONT_TABLE)).unwrap();
        let curves = |until: f64| {
            let pts: Vec<&(f64, f64)> = front.iter().filter(|p| p.0 <= until).collect();
            Curves {
                t_front: pts.iter().map(|p| p.0).collect(),
                z: pts.iter().map(|p| p.1).collect(),
                tau: vec![0.0, 1.0],
                height: vec![1.0, 0.78],
            }
        };
        let e = errors(&curves(10.0), &reference()).unwrap();
        assert!(e.rms_unshifted < 1e-12 && e.best_shift == 0.0);
        assert!(e.front_speed_relative_error.abs() < 1e-12);
        let short = errors(&curves(2.0), &reference()).unwrap_err().to_string();
        assert!(short.contains("T = 2.98"), "{short}");
    }

    /// A front 10% ahead of the experiment before T = 2 and 20% behind it from T = 2 on has
    /// those errors at the twelve points of the window (0.5 ≤ T ≤ 3), whose largest magnitude
    /// and mean are the run's `max_relative_front_error` and `mean_relative_front_error`; a
    /// front that starts after the window's first point is refused.
    #[test]
    fn unshifted_errors_point_by_point() {
        let front = read_reference(&reference().join(FRONT_TABLE)).unwrap();
        let factor = |t: f64| if t < 2.0 { 1.1 } else { 0.8 };
        let c = Curves {
            t_front: front.iter().map(|p| p.0).collect(),
            z: front.iter().map(|p| factor(p.0) * p.1).collect(),
            tau: vec![0.0, 1.0],
            height: vec![1.0, 0.78],
        };
        let e = errors(&c, &reference()).unwrap();
        let by_point = &e.unshifted_error_by_point;
        assert_eq!(by_point.len(), 12);
        assert_eq!((by_point[0].0, by_point[11].0), (0.84, 2.98));
        for (t, err) in by_point {
            assert!((err - (factor(*t) - 1.0)).abs() < 1e-12, "T = {t}: {err}");
        }
        // Six points before T = 2 (0.84 … 1.98) at +0.1, six after at −0.2.
        assert!((e.max_relative_front_error - 0.2).abs() < 1e-12);
        assert!((e.mean_relative_front_error - (6.0 * 0.1 - 6.0 * 0.2) / 12.0).abs() < 1e-12);
        let late = Curves {
            t_front: c.t_front[3..].to_vec(),
            z: c.z[3..].to_vec(),
            ..c
        };
        let refused = errors(&late, &reference()).unwrap_err();
        assert!(
            refused.to_string().contains("starts at T = 1.190"),
            "{refused}"
        );
    }
}
