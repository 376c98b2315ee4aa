//! `mdrl report`: everything drawn from a sweep's run files, nothing typed by hand. It writes
//! into the report folder:
//! - `curves-METRIC.svg` and `.png`: the learning curves, mean over seeds with 95 % bootstrap
//!   bands (the paper's Figures 7 and 8, and coverage, collisions and turning beside them);
//! - `curves.csv`: the same numbers;
//! - `evaluations.csv`: every evaluation drive, one per line;
//! - `evaluation.csv`: the IQM table with its stratified-bootstrap intervals;
//! - `improvement.csv`: the probability of improvement of each named pair, per world and
//!   across the worlds not trained in;
//! - `pooled.csv`: coverage across the worlds not trained in, as a multiple of `wander`'s;
//! - `summary.md`: all of it in words and tables, with the protocol and the provenance.

pub mod charts;
pub mod curves;
pub mod load;
pub mod markdown;
pub mod tables;

use std::fmt::Write as _;
use std::path::Path;

use load::Sweep;

/// Draws the report of the sweep in `dir` into `out`; the paths written.
pub fn write_report(dir: &Path, out: &Path) -> Result<Vec<String>, String> {
    let sweep = Sweep::load(dir)?;
    std::fs::create_dir_all(out).map_err(|e| format!("--out {}: {e}", out.display()))?;
    let mut written = Vec::new();
    let save = |written: &mut Vec<String>, name: &str, text: &str| -> Result<(), String> {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|e| format!("--out {}: {e}", path.display()))?;
        written.push(path.display().to_string());
        Ok(())
    };
    let learnt: Vec<_> = sweep
        .groups
        .iter()
        .filter(|g| !g.baseline && !g.runs.is_empty())
        .collect();
    let mut curves_csv = String::from("config,metric,step,seeds,mean,low,high\n");
    let mut figures = Vec::new();
    crate::commands::plot::load_font()?;
    for metric in curves::CURVE_METRICS {
        let drawn: Vec<(String, Vec<curves::CurvePoint>)> = learnt
            .iter()
            .map(|g| {
                let mut rng = crate::stats::rng_for(&format!("curve|{}|{}", g.name, metric.key));
                (g.name.clone(), curves::curve(g, metric, &mut rng))
            })
            .filter(|(_, c)| !c.is_empty())
            .collect();
        for (name, points) in &drawn {
            for p in points {
                let e = p.estimate;
                let _ = writeln!(
                    curves_csv,
                    "{name},{},{},{},{},{},{}",
                    metric.key, p.step, p.runs, e.value, e.low, e.high
                );
            }
        }
        if drawn.is_empty() {
            continue;
        }
        let stem = format!("curves-{}", metric.key);
        charts::draw_curves(&out.join(&stem), metric, &drawn)?;
        written.push(out.join(format!("{stem}.svg")).display().to_string());
        written.push(out.join(format!("{stem}.png")).display().to_string());
        figures.push((metric, stem));
    }
    save(&mut written, "curves.csv", &curves_csv)?;

    let mut drives = String::from(
        "policy,baseline,training_seed,world,epsilon,seed,steps,coverage,collisions_per_1k,turn_fraction,distance_m,reward_sum\n",
    );
    for group in &sweep.groups {
        for run in &group.runs {
            for e in &run.evaluations {
                let epsilon = e.exploration.map_or(String::new(), |x| x.to_string());
                let _ = writeln!(
                    drives,
                    "{},{},{},{},{epsilon},{},{},{},{},{},{},{}",
                    group.name,
                    group.baseline,
                    run.seed,
                    e.world,
                    e.seed,
                    e.steps,
                    e.coverage,
                    e.collisions_per_1k,
                    e.turn_fraction,
                    e.distance_m,
                    e.reward_sum
                );
            }
        }
    }
    save(&mut written, "evaluations.csv", &drives)?;

    let rows = tables::eval_rows(&sweep);
    let mut table_csv = String::from(
        "world,epsilon,policy,baseline,runs,seeds,coverage_iqm,coverage_low,coverage_high,collisions_iqm,collisions_low,collisions_high,turning_iqm,turning_low,turning_high,distance_iqm,distance_low,distance_high,per_metre_iqm,per_metre_low,per_metre_high\n",
    );
    for r in &rows {
        let _ = writeln!(
            table_csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.world,
            r.epsilon,
            r.policy,
            r.baseline,
            r.runs,
            r.tasks,
            r.coverage.value,
            r.coverage.low,
            r.coverage.high,
            r.collisions.value,
            r.collisions.low,
            r.collisions.high,
            r.turning.value,
            r.turning.low,
            r.turning.high,
            r.distance.value,
            r.distance.low,
            r.distance.high,
            r.per_metre.value,
            r.per_metre.low,
            r.per_metre.high
        );
    }
    save(&mut written, "evaluation.csv", &table_csv)?;

    let improvements = tables::improvements(&sweep);
    let pooled = tables::pooled(&sweep);
    let mut pooled_csv = String::from(
        "worlds,epsilon,policy,baseline,runs,tasks,relative_iqm,relative_low,relative_high\n",
    );
    for (p, r) in pooled
        .iter()
        .flat_map(|p| p.rows.iter().map(move |r| (p, r)))
    {
        let _ = writeln!(
            pooled_csv,
            "{},{},{},{},{},{},{},{},{}",
            p.worlds.join("+"),
            r.epsilon,
            r.policy,
            r.baseline,
            r.runs,
            r.tasks,
            r.relative.value,
            r.relative.low,
            r.relative.high
        );
    }
    save(&mut written, "pooled.csv", &pooled_csv)?;
    let mut improvement_csv =
        String::from("world,epsilon,x,y,runs_x,runs_y,probability,low,high\n");
    let pooled_improvements = pooled.iter().flat_map(|p| &p.improvements);
    for i in improvements.iter().chain(pooled_improvements) {
        let p = i.probability;
        let _ = writeln!(
            improvement_csv,
            "{},{},{},{},{},{},{},{},{}",
            i.world, i.epsilon, i.x, i.y, i.runs.0, i.runs.1, p.value, p.low, p.high
        );
    }
    save(&mut written, "improvement.csv", &improvement_csv)?;

    let summary = markdown::summary(&sweep, &figures, &rows, &improvements, pooled.as_ref());
    save(&mut written, "summary.md", &summary)?;
    Ok(written)
}
