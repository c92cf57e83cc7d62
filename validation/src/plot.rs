//! PNG line plots (plotters).

use anyhow::{anyhow, bail, Result};
use plotters::prelude::*;
use std::path::Path;

/// One curve: label, points, and whether to draw markers instead of a line.
pub struct Curve<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Markers (data) instead of a line (simulation).
    pub markers: bool,
}

/// Draws the curves into a PNG with axis labels; `log` makes both axes logarithmic.
///
/// Points with a NaN or infinite coordinate are not drawn. With `log`, a point at or below zero
/// is an error (a logarithmic axis cannot show it), and so is a plot with no point to draw.
pub fn lines(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    curves: &[Curve],
    log: bool,
) -> Result<()> {
    let all = curves
        .iter()
        .flat_map(|c| c.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in all {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    if !(x0 <= x1 && y0 <= y1) {
        bail!("{}: no finite point to plot", path.display());
    }
    if log && (x0 <= 0.0 || y0 <= 0.0) {
        bail!(
            "{}: a logarithmic axis cannot show the smallest value (x {x0}, y {y0})",
            path.display()
        );
    }
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
    let colors = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(xlabel)
                .y_desc(ylabel)
                .draw()
                .map_err(|e| anyhow!("{e:?}"))?;
            for (k, c) in curves.iter().enumerate() {
                let col = colors[k % colors.len()];
                let pts: Vec<(f64, f64)> = c
                    .points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect();
                if c.markers {
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))
                        .map_err(|e| anyhow!("{e:?}"))?
                        .label(c.label)
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, col.filled()));
                } else {
                    chart
                        .draw_series(LineSeries::new(pts, col.stroke_width(2)))
                        .map_err(|e| anyhow!("{e:?}"))?
                        .label(c.label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                        });
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| anyhow!("{e:?}"))?;
        }};
    }
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60);
    if log {
        draw!(builder
            .build_cartesian_2d(
                (x0 * 0.8..x1 * 1.25).log_scale(),
                (y0 * 0.8..y1 * 1.25).log_scale()
            )
            .map_err(|e| anyhow!("{e:?}"))?);
    } else {
        let (dx, dy) = ((x1 - x0).max(1e-12) * 0.05, (y1 - y0).max(1e-12) * 0.05);
        draw!(builder
            .build_cartesian_2d(x0 - dx..x1 + dx, y0 - dy..y1 + dy)
            .map_err(|e| anyhow!("{e:?}"))?);
    }
    root.present().map_err(|e| anyhow!("{e:?}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A zero on a logarithmic axis is refused (plotters loops forever on it), and no file is
    /// left behind; the same points draw on linear axes.
    #[test]
    fn log_axes_refuse_zero() {
        let dir = std::env::temp_dir().join(format!("plot_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("zero.png");
        let c = [Curve {
            label: "run",
            points: vec![(0.03, 0.0), (1.0, 0.5)],
            markers: false,
        }];
        let e = lines(&path, "t", "x", "y", &c, true).unwrap_err();
        assert!(e.to_string().contains("logarithmic"), "{e}");
        assert!(!path.exists());
        lines(&path, "t", "x", "y", &c, false).unwrap();
        assert!(path.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
