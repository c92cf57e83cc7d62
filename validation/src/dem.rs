//! DEM cross-checks: our solver on the cases of `cases/` against the recorded LIGGGHTS and
//! YADE outputs of `liggghts/out` and `yade/out`, and against the theory of a single impact.
//!
//! The measures are defined as the reference post-processor (`scripts/dem_postprocess.py`)
//! defines them: restitution = rebound / impact speed of the relative normal motion, one step
//! before the first contact and one step after separation; contact duration = the number of
//! steps with an overlap, times Δt.

use anyhow::{anyhow, bail, Context, Result};
use particles::contact::hertz;
use particles::material::PairCoefficients;
use particles::{Dem, DemConfig, Space};
use std::collections::BTreeMap;
use std::path::Path;

/// A particle scene: its `[particles]` table, gravity and `[time] end`.
pub struct Case {
    /// The `[particles]` table.
    pub config: DemConfig,
    /// Gravity.
    pub gravity: Vec<f64>,
    /// End time, s.
    pub end: f64,
}

/// Reads the particle part of a scene file (the coupler validates the rest).
pub fn load_case(path: &Path) -> Result<Case> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let v: toml::Value = toml::from_str(&text).with_context(|| path.display().to_string())?;
    let particles = v
        .get("particles")
        .ok_or_else(|| anyhow!("{}: no [particles] table", path.display()))?;
    let config: DemConfig = particles.clone().try_into()?;
    let gravity: Vec<f64> = v
        .get("gravity")
        .cloned()
        .ok_or_else(|| anyhow!("{}: no gravity", path.display()))?
        .try_into()?;
    let end = v
        .get("time")
        .and_then(|t| t.get("end"))
        .and_then(|e| e.as_float())
        .ok_or_else(|| anyhow!("{}: no time.end", path.display()))?;
    Ok(Case {
        config,
        gravity,
        end,
    })
}

/// A `quantity,value` file of the reference outputs.
pub fn read_quantities(path: &Path) -> Result<BTreeMap<String, f64>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut map = BTreeMap::new();
    for line in text.lines().skip(1) {
        let (k, v) = line
            .split_once(',')
            .ok_or_else(|| anyhow!("{}: bad line {line:?}", path.display()))?;
        map.insert(k.to_string(), v.parse::<f64>().unwrap_or(f64::NAN));
    }
    Ok(map)
}

/// A recorded quantity, or an error naming the file.
pub fn quantity(map: &BTreeMap<String, f64>, key: &str) -> Result<f64> {
    map.get(key)
        .copied()
        .ok_or_else(|| anyhow!("the reference has no {key:?}"))
}

/// One measured impact.
#[derive(Debug, Clone, Copy)]
pub struct Impact {
    /// Relative normal speed one step before the first contact, m/s.
    pub impact_speed: f64,
    /// Relative normal speed one step after separation, m/s.
    pub rebound_speed: f64,
    /// Steps with an overlap, times Δt, s.
    pub contact_duration: f64,
}

impl Impact {
    /// Rebound over impact speed.
    pub fn restitution(&self) -> f64 {
        self.rebound_speed / self.impact_speed
    }
}

/// Steps `dem` until its first contact has ended. `gap` gives (gap, relative normal velocity,
/// positive when separating).
pub fn measure_impact<S: Space>(
    dem: &mut Dem<S>,
    gap: &dyn Fn(&Dem<S>) -> (f64, f64),
    t_max: f64,
) -> Result<Impact> {
    let dt = dem.dt;
    let mut before = f64::NAN;
    let mut steps_in_contact = 0usize;
    while dem.time() < t_max {
        let (g, v) = gap(dem);
        if steps_in_contact == 0 && g > 0.0 {
            before = v;
        }
        dem.step(dt);
        let (g, v) = gap(dem);
        if g < 0.0 {
            steps_in_contact += 1;
        } else if steps_in_contact > 0 {
            return Ok(Impact {
                impact_speed: -before,
                rebound_speed: v,
                contact_duration: steps_in_contact as f64 * dt,
            });
        }
    }
    bail!("no complete impact before t = {t_max} s")
}

/// The damped Hertz impact of the law LIGGGHTS and we implement (`model hertz`), solved as an
/// ordinary differential equation with RK4 at 1 ns: m* δ'' = m* g_n − ⁴⁄₃ Y* √R* δ^{3/2} − γ_n(δ) δ',
/// starting at δ = 0 with approach speed `speed`. Returns (duration, rebound speed). This is the
/// theory of a damped impact; the closed-form Hertz duration holds only for e = 1.
pub fn damped_hertz_impact(
    c: &PairCoefficients,
    reff: f64,
    meff: f64,
    speed: f64,
    gravity_along_approach: f64,
) -> (f64, f64) {
    let h = 1e-9;
    let accel = |d: f64, v: f64| {
        if d <= 0.0 {
            return gravity_along_approach;
        }
        let k = hertz::coefficients(c, reff, meff, d);
        gravity_along_approach - (k.kn * d + k.gamma_n * v) / meff
    };
    let (mut d, mut v, mut t) = (0.0f64, speed, 0.0f64);
    loop {
        let (k1d, k1v) = (v, accel(d, v));
        let (k2d, k2v) = (
            v + 0.5 * h * k1v,
            accel(d + 0.5 * h * k1d, v + 0.5 * h * k1v),
        );
        let (k3d, k3v) = (
            v + 0.5 * h * k2v,
            accel(d + 0.5 * h * k2d, v + 0.5 * h * k2v),
        );
        let (k4d, k4v) = (v + h * k3v, accel(d + h * k3d, v + h * k3v));
        let d1 = d + h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
        let v1 = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if d1 <= 0.0 && t > 0.0 {
            // Interpolate the return to δ = 0.
            let f = d / (d - d1);
            return (t + f * h, -(v + f * (v1 - v)));
        }
        d = d1;
        v = v1;
        t += h;
    }
}

/// Relative deviation a / b − 1.
pub fn rel(a: f64, b: f64) -> f64 {
    a / b - 1.0
}

/// The first time after the peak at which a sampled energy falls below `fraction` of its
/// peak, interpolated linearly between samples (as the reference post-processor does).
pub fn time_below_fraction_of_peak(samples: &[(f64, f64)], fraction: f64) -> Option<f64> {
    let (peak_at, &(_, peak)) = samples
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    let threshold = fraction * peak;
    for k in peak_at + 1..samples.len() {
        let (t1, e1) = samples[k];
        if e1 < threshold {
            let (t0, e0) = samples[k - 1];
            return Some(t0 + (threshold - e0) / (e1 - e0) * (t1 - t0));
        }
    }
    None
}
