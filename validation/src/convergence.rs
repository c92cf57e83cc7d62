//! Observed order of convergence from a grid study whose results scatter from run to run.
//!
//! The textbook order p = log2(|φ_h − φ_h/2| / |φ_h/2 − φ_h/4|) takes three values as exact. A
//! dam-break front is not exact: runs that differ only in their step sequence differ by as much
//! as the resolutions do (validation/README.md), so each resolution is run several times and
//! the order must come with how well the means determine it. This fits φ(h) = φ₀ + α h^p to the
//! means by weighted least squares, each weighted by the inverse square of its standard error (the
//! least-squares version of the order estimate of Eça & Hoekstra 2014, J. Comput. Phys. 262,
//! 104–130, with weights from the ensembles instead of from the fit), and gives the range of p
//! over which χ² stays within 1 of its least value: the 68% interval for one parameter when the
//! standard errors are right. A range that reaches the end of the scanned p says that the data
//! do not bound the order on that side.
//!
//! For a fixed p the fit is linear in φ₀ and α, so p is found by scanning χ²(p): no starting
//! guess, and the same answer for the same data; the scan's best point is refined by golden
//! section between its neighbours.

/// The results at one resolution: spacing, mean over the runs, and standard error of the mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    /// Spacing h (any unit: only ratios matter).
    pub h: f64,
    /// Mean of the runs.
    pub mean: f64,
    /// Standard error of the mean (sample standard deviation / √runs), > 0.
    pub standard_error: f64,
}

/// A fit φ(h) = φ₀ + α h^p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderFit {
    /// The order p of least χ² within the scanned range.
    pub p: f64,
    /// φ₀, the value extrapolated to h = 0.
    pub phi0: f64,
    /// α of the fit, in the units of φ per h^p.
    pub alpha: f64,
    /// χ² at p: Σ ((φ_i − fit_i) / se_i)².
    pub chi2: f64,
    /// Degrees of freedom: levels less three.
    pub dof: isize,
    /// The least p with χ² ≤ χ²_min + 1, contiguous with the best p; `None` where that
    /// interval reaches the end of the scanned range.
    pub p_low: Option<f64>,
    /// The largest such p; `None` where it reaches the end of the scanned range.
    pub p_high: Option<f64>,
}

/// Steps of the scan of p.
const SCAN_STEPS: usize = 2000;

/// χ², φ₀ and α of the weighted linear fit φ = φ₀ + α' x with x = (h / h_max)^p.
fn linear_fit(levels: &[Level], p: f64) -> (f64, f64, f64) {
    let h_max = levels.iter().map(|l| l.h).fold(0.0, f64::max);
    let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for l in levels {
        let w = l.standard_error.powi(-2);
        let x = (l.h / h_max).powf(p);
        sw += w;
        sx += w * x;
        sy += w * l.mean;
        sxx += w * x * x;
        sxy += w * x * l.mean;
    }
    let det = sw * sxx - sx * sx;
    let slope = (sw * sxy - sx * sy) / det;
    let phi0 = (sy - slope * sx) / sw;
    let chi2 = levels
        .iter()
        .map(|l| {
            let x = (l.h / h_max).powf(p);
            ((l.mean - phi0 - slope * x) / l.standard_error).powi(2)
        })
        .sum();
    (chi2, phi0, slope / h_max.powf(p))
}

/// Fits φ(h) = φ₀ + α h^p to `levels` with `p_range.0 ≤ p ≤ p_range.1` (0 < p_range.0 <
/// p_range.1). `None` with fewer than three levels, two levels of the same h, or a standard
/// error that is not positive and finite (a resolution whose runs are all alike has no
/// measured scatter, and would weigh infinitely).
pub fn fit_order(levels: &[Level], p_range: (f64, f64)) -> Option<OrderFit> {
    let (p_min, p_max) = p_range;
    if levels.len() < 3 || !(p_min > 0.0 && p_max > p_min) {
        return None;
    }
    let valid = |v: f64| v.is_finite() && v > 0.0;
    if levels
        .iter()
        .any(|l| !valid(l.h) || !valid(l.standard_error) || !l.mean.is_finite())
    {
        return None;
    }
    let mut hs: Vec<f64> = levels.iter().map(|l| l.h).collect();
    hs.sort_by(f64::total_cmp);
    if hs.windows(2).any(|w| w[0] == w[1]) {
        return None;
    }
    let p_at = |k: usize| p_min + (p_max - p_min) * k as f64 / SCAN_STEPS as f64;
    let chi2: Vec<f64> = (0..=SCAN_STEPS)
        .map(|k| linear_fit(levels, p_at(k)).0)
        .collect();
    let best = (0..=SCAN_STEPS)
        .min_by(|&a, &b| chi2[a].total_cmp(&chi2[b]))
        .expect("the scan has points");
    let within = |k: usize| chi2[k] <= chi2[best] + 1.0;
    let mut low = best;
    while low > 0 && within(low - 1) {
        low -= 1;
    }
    let mut high = best;
    while high < SCAN_STEPS && within(high + 1) {
        high += 1;
    }
    // The least χ² between the scan's neighbours of the best point, by golden section.
    let (mut a, mut b) = (
        p_at(best.saturating_sub(1)),
        p_at((best + 1).min(SCAN_STEPS)),
    );
    // Each step keeps one interior point and its χ², and evaluates the other.
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let chi2_at = |p: f64| linear_fit(levels, p).0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (chi2_at(c), chi2_at(d));
    for _ in 0..60 {
        if fc <= fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = chi2_at(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = chi2_at(d);
        }
    }
    let p = 0.5 * (a + b);
    let (chi2_best, phi0, alpha) = linear_fit(levels, p);
    Some(OrderFit {
        p,
        phi0,
        alpha,
        chi2: chi2_best,
        dof: levels.len() as isize - 3,
        p_low: (low > 0).then(|| p_at(low)),
        p_high: (high < SCAN_STEPS).then(|| p_at(high)),
    })
}

/// The orders the least-squares fit of the reports scans.
pub const P_SCAN: (f64, f64) = (0.1, 6.0);

/// The level of the runs `values` at resolution n (spacing 1/n): their mean and the standard
/// error of the mean. `None` for fewer than two runs or runs that are all alike (at a/10 the
/// dam break's step is `dt_max` at every factor): they have no scatter to weigh the mean by,
/// and the rounding of the mean would give one.
pub fn level_of_runs(n: f64, values: &[f64]) -> Option<Level> {
    if values.len() < 2 || values.iter().all(|&v| v == values[0]) {
        return None;
    }
    let (mean, sd) = crate::mean_sd(values);
    Some(Level {
        h: 1.0 / n,
        mean,
        standard_error: sd / (values.len() as f64).sqrt(),
    })
}

/// One line on the fit of [`fit_order`] over [`P_SCAN`] to `levels` (spacings 1/n, shown as
/// a/n), naming the resolutions `left_out` (those without a scatter); `symbol` names the
/// measure in φ(h → 0).
pub fn report_fit(levels: &[Level], left_out: &[String], symbol: &str) -> String {
    let left_out = if left_out.is_empty() {
        String::new()
    } else {
        format!(
            " ({} left out: no scatter among its runs to weigh it by)",
            left_out.join(", ")
        )
    };
    let Some(f) = fit_order(levels, P_SCAN) else {
        return format!("least-squares order: too few resolutions with a scatter{left_out}");
    };
    let bound = |b: Option<f64>, side: &str, end: f64| match b {
        Some(p) => format!("{p:.2}"),
        None => format!("{side} {end} (unbounded)"),
    };
    let used: Vec<String> = levels
        .iter()
        .map(|l| format!("a/{}", (1.0 / l.h).round()))
        .collect();
    format!(
        "least-squares order over {}{left_out}: p = {:.2}, χ² within 1 of its least for \
         p from {} to {}; {symbol}(h → 0) = {:.3}, χ² = {:.2} with {} degrees of freedom",
        used.join(", "),
        f.p,
        bound(f.p_low, "below", P_SCAN.0),
        bound(f.p_high, "above", P_SCAN.1),
        f.phi0,
        f.chi2,
        f.dof
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn levels(phi: impl Fn(f64) -> f64, se: &[f64]) -> Vec<Level> {
        se.iter()
            .enumerate()
            .map(|(k, &s)| {
                let h = 0.5f64.powi(k as i32);
                Level {
                    h,
                    mean: phi(h),
                    standard_error: s,
                }
            })
            .collect()
    }

    #[test]
    fn exact_second_order_data_give_p_2_and_the_limit() {
        let l = levels(|h| 2.0 + 0.3 * h * h, &[1e-3; 4]);
        let f = fit_order(&l, (0.1, 6.0)).unwrap();
        assert!((f.p - 2.0).abs() < 1e-6, "{f:?}");
        assert!(
            (f.phi0 - 2.0).abs() < 1e-4 && (f.alpha - 0.3).abs() < 1e-3,
            "{f:?}"
        );
        assert_eq!(f.dof, 1);
        // Differences of 0.225, 0.056 and 0.014 against standard errors of 0.001 bound p
        // closely on both sides.
        let (lo, hi) = (f.p_low.unwrap(), f.p_high.unwrap());
        assert!(lo < 2.0 && hi > 2.0 && hi - lo < 0.2, "{lo} … {hi}");
    }

    #[test]
    fn differences_within_the_scatter_leave_the_order_unbounded() {
        // Three means that differ by less than their standard errors: any order fits.
        let mut l = levels(|_| 1.0, &[0.01; 3]);
        l[1].mean = 1.004;
        l[2].mean = 0.998;
        let f = fit_order(&l, (0.1, 6.0)).unwrap();
        assert!(f.p_low.is_none() && f.p_high.is_none(), "{f:?}");
    }

    #[test]
    fn one_order_from_three_exact_means_is_the_textbook_one() {
        // With three levels the fit goes through them: p = log2(d1 / d2).
        let l = levels(|h| 1.0 + h.powf(1.3), &[1e-3; 3]);
        let f = fit_order(&l, (0.1, 6.0)).unwrap();
        assert!((f.p - 1.3).abs() < 1e-6 && f.chi2 < 1e-9, "{f:?}");
    }

    #[test]
    fn a_level_weighs_its_mean_by_the_standard_error_of_its_runs() {
        let l = level_of_runs(40.0, &[2.0, 2.2, 2.4, 2.6]).unwrap();
        // sd = √(0.2 / 3) over four runs.
        let se = (0.2f64 / 3.0).sqrt() / 2.0;
        assert!(
            (l.h - 0.025).abs() < 1e-15 && (l.mean - 2.3).abs() < 1e-12,
            "{l:?}"
        );
        assert!((l.standard_error - se).abs() < 1e-12, "{l:?}");
        assert!(level_of_runs(10.0, &[2.5, 2.5, 2.5]).is_none());
        assert!(level_of_runs(10.0, &[2.5]).is_none());
    }

    #[test]
    fn no_fit_without_a_measured_scatter_or_with_too_few_levels() {
        let l = levels(|h| 1.0 + h, &[1e-3, 0.0, 1e-3]);
        assert!(fit_order(&l, (0.1, 6.0)).is_none());
        let l = levels(|h| 1.0 + h, &[1e-3; 2]);
        assert!(fit_order(&l, (0.1, 6.0)).is_none());
    }
}
