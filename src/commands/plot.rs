//! `mdrl plot RUN...`: reward per window, coverage and collisions of one or several runs on
//! shared axes, in the style of the paper's Figure 7 (several memory sizes on one chart), as
//! SVG and PNG.

use std::path::{Path, PathBuf};

use mdrl_learn::MetricRecord;
use mdrl_learn::run_dir::{RunDir, files};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::cli::PlotArgs;

/// What a panel draws of each record.
type Metric = fn(&MetricRecord) -> f32;

/// The panels: title and the value each record gives.
const PANELS: [(&str, Metric); 3] = [
    ("reward summed per window", |r| r.reward_window),
    ("coverage (% of free floor)", |r| r.coverage),
    ("collisions per 1,000 steps", |r| r.collisions_per_1k),
];

/// TrueType fonts tried for the charts' text, first match wins (`MDRL_FONT` goes first). Both
/// backends lay text out with the font's metrics, so one is needed for SVG too.
const FONT_CANDIDATES: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

pub fn run(args: PlotArgs) -> Result<(), String> {
    let mut runs = Vec::new();
    for path in &args.runs {
        let records = RunDir::existing(path)
            .and_then(|dir| dir.read_metrics())
            .map_err(|e| format!("RUN {}: {e}", path.display()))?;
        if records.is_empty() {
            return Err(format!(
                "RUN {}: no {} records yet",
                path.display(),
                files::METRICS
            ));
        }
        runs.push((label(path), records));
    }
    // Runs of the same preset, world and seed are told apart by their directories' names.
    let labels: Vec<String> = runs.iter().map(|(l, _)| l.clone()).collect();
    for ((label, _), path) in runs.iter_mut().zip(&args.runs) {
        if labels.iter().filter(|l| *l == label).count() > 1 {
            *label = path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
        }
    }
    let svg = args.out.with_extension("svg");
    let png = args.out.with_extension("png");
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| format!("--out {}: {e}", parent.display()))?;
    }
    load_font()?;
    draw(SVGBackend::new(&svg, (960, 960)).into_drawing_area(), &runs)
        .map_err(|e| format!("--out {}: {e}", svg.display()))?;
    println!("wrote {}", svg.display());
    draw(
        BitMapBackend::new(&png, (960, 960)).into_drawing_area(),
        &runs,
    )
    .map_err(|e| format!("--out {}: {e}", png.display()))?;
    println!("wrote {}", png.display());
    Ok(())
}

/// A run's legend: its preset and seed from `config.json`, else its directory's name.
fn label(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    let config = std::fs::read(path.join(files::CONFIG))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok());
    match config {
        Some(c) => format!(
            "{} ({}, seed {})",
            c["preset"].as_str().unwrap_or("run"),
            c["world"].as_str().unwrap_or("?"),
            c["seed"]
        ),
        None => name,
    }
}

/// Registers a TrueType font for the charts' text.
pub fn load_font() -> Result<(), String> {
    let env = std::env::var("MDRL_FONT").ok();
    let path = env
        .iter()
        .map(String::as_str)
        .chain(FONT_CANDIDATES)
        .map(PathBuf::from)
        .find(|p| p.is_file());
    let Some(path) = path else {
        return Err("plots need a TrueType font: install Debian's fonts-dejavu-core or set MDRL_FONT to a .ttf file".into());
    };
    let bytes = std::fs::read(&path).map_err(|e| format!("MDRL_FONT {}: {e}", path.display()))?;
    // plotters keeps fonts for the life of the process.
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| format!("{} is not a usable font", path.display()))
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    runs: &[(String, Vec<MetricRecord>)],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let last_step = runs
        .iter()
        .flat_map(|(_, r)| r.iter().map(|r| r.step))
        .max()
        .unwrap_or(1) as f64;
    for (area, (title, value)) in root.split_evenly((PANELS.len(), 1)).iter().zip(PANELS) {
        let values = runs.iter().flat_map(|(_, r)| r.iter().map(value));
        let (lo, hi) = values.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let pad = ((hi - lo) * 0.05).max(1e-3);
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..last_step, f64::from(lo - pad)..f64::from(hi + pad))
            .map_err(err)?;
        chart.configure_mesh().x_desc("step").draw().map_err(err)?;
        for (i, (name, records)) in runs.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let points = records.iter().map(|r| (r.step as f64, f64::from(value(r))));
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(err)?
                .label(name.as_str())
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
    }
    root.present().map_err(err)
}
