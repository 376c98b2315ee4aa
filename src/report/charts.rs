//! The curve figures: one chart per metric, one line per config (the mean over seeds) in a
//! shaded 95 % bootstrap band, as SVG and PNG.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::curves::{CurveMetric, CurvePoint};

/// Draws `curves` (a config's name and its points) into `OUT.svg` and `OUT.png`.
pub fn draw_curves(
    out: &Path,
    metric: CurveMetric,
    curves: &[(String, Vec<CurvePoint>)],
) -> Result<(), String> {
    let svg = out.with_extension("svg");
    let png = out.with_extension("png");
    draw(
        SVGBackend::new(&svg, (960, 540)).into_drawing_area(),
        metric,
        curves,
    )
    .map_err(|e| format!("{}: {e}", svg.display()))?;
    draw(
        BitMapBackend::new(&png, (960, 540)).into_drawing_area(),
        metric,
        curves,
    )
    .map_err(|e| format!("{}: {e}", png.display()))
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    metric: CurveMetric,
    curves: &[(String, Vec<CurvePoint>)],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let points = curves.iter().flat_map(|(_, c)| c.iter());
    let (mut lo, mut hi, mut last_step) = (f64::INFINITY, f64::NEG_INFINITY, 1.0f64);
    for p in points {
        lo = lo.min(p.estimate.low);
        hi = hi.max(p.estimate.high);
        last_step = last_step.max(p.step as f64);
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    let mut chart = ChartBuilder::on(&root)
        .caption(metric.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..last_step, (lo - pad)..(hi + pad))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("training step")
        .y_desc("mean over seeds, 95 % bootstrap band")
        .draw()
        .map_err(err)?;
    for (i, (name, points)) in curves.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let upper = points.iter().map(|p| (p.step as f64, p.estimate.high));
        let lower = points.iter().rev().map(|p| (p.step as f64, p.estimate.low));
        chart
            .draw_series(std::iter::once(Polygon::new(
                upper.chain(lower).collect::<Vec<_>>(),
                color.mix(0.18).filled(),
            )))
            .map_err(err)?;
        let seeds = points.iter().map(|p| p.runs).max().unwrap_or(0);
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|p| (p.step as f64, p.estimate.value)),
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!("{name} ({seeds} seeds)"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}
