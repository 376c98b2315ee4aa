//! The report's `summary.md`: the protocol, the configs, the runs' provenance, the figures and
//! the tables, all from the run files. `docs/RESULTS.md` is stitched from these.

use std::fmt::Write as _;

use super::curves::CurveMetric;
use super::load::Sweep;
use super::tables::{EvalRow, Improvement, Pooled, YARDSTICK};
use crate::commands::train::format_duration;
use crate::stats::{BOOTSTRAP_RESAMPLES, Estimate, REPORT_SEED};
use crate::sweep::spec::CheckpointRule;

fn interval(e: Estimate, decimals: usize) -> String {
    format!(
        "{:.d$} [{:.d$}, {:.d$}]",
        e.value,
        e.low,
        e.high,
        d = decimals
    )
}

/// A comparison's cells from ε on: ε, X, Y, their runs and P(X > Y) with its interval.
fn comparison_cells(i: &Improvement) -> String {
    format!(
        "{} | {} | {} | {} and {} | {}",
        i.epsilon,
        i.x,
        i.y,
        i.runs.0,
        i.runs.1,
        interval(i.probability, 2)
    )
}

/// A table's policy cell: a learnt config in bold, a baseline marked as one.
fn policy_name(policy: &str, baseline: bool) -> String {
    if baseline {
        format!("{policy} (baseline)")
    } else {
        format!("**{policy}**")
    }
}

fn list<T: ToString>(items: &[T]) -> String {
    items
        .iter()
        .map(T::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The Markdown summary.
pub fn summary(
    sweep: &Sweep,
    figures: &[(CurveMetric, String)],
    rows: &[EvalRow],
    improvements: &[Improvement],
    pooled: Option<&Pooled>,
) -> String {
    let spec = &sweep.spec;
    let protocol = &spec.evaluation;
    let mut md = String::new();
    let _ = writeln!(md, "# Sweep `{}`\n", spec.name);
    if !spec.description.is_empty() {
        let _ = writeln!(md, "{}\n", spec.description);
    }
    let _ = writeln!(
        md,
        "Made with `mdrl sweep SWEEP.json` (in this repository `sweeps/{}.json`; the file as it started is \
         `sweep.json` in the sweep directory) and drawn with `mdrl report {}`. Every number below is read \
         from the run files.\n",
        spec.name,
        sweep.dir.display()
    );

    let _ = writeln!(md, "## Protocol (fixed before training)\n");
    match &spec.checkpoint {
        CheckpointRule::Final => {
            let _ = writeln!(md, "- Checkpoint rule: the final weights of each run.");
        }
        CheckpointRule::BestValidation {
            seeds,
            steps,
            epsilon,
            max_collisions_per_1k,
            from_step,
        } => {
            let _ = writeln!(
                md,
                "- Checkpoint rule: every kept checkpoint from step {from_step} on drives {steps} steps frozen at ε = {epsilon} \
                 in the run's own training world with validation seeds {}; among those at or under \
                 {max_collisions_per_1k} collisions per 1,000 steps on every seed, the one with the highest lowest coverage \
                 (the final weights when none is eligible).",
                list(seeds)
            );
        }
    }
    let _ = writeln!(
        md,
        "- Evaluation: frozen, {} steps from each world's start pose, in {} × evaluation seeds {} × ε {}.",
        protocol.steps,
        list(&protocol.worlds),
        list(&protocol.seeds),
        list(&protocol.epsilons)
    );
    if let Some(window) = protocol.visit_window_steps {
        let held = if window == 0 {
            "for the whole drive".to_string()
        } else {
            format!("for {window} steps")
        };
        let _ = writeln!(
            md,
            "- Visit memory: every drive of a learnt policy, validation included, holds a cell as visited {held} \
             (`evaluation.visit_window_steps`) instead of its training window."
        );
    }
    if !spec.baselines.is_empty() {
        let _ = writeln!(
            md,
            "- Baselines: {} on the same worlds and evaluation seeds, one replica per training seed (its own random \
             choices seeded by the pair of seeds), so their scores form the same runs × seeds matrix.",
            list(&spec.baselines)
        );
    }
    let _ = writeln!(
        md,
        "- Statistics: the interquartile mean (IQM) over runs × evaluation seeds with 95 % stratified-bootstrap \
         intervals (runs resampled within each evaluation seed; Agarwal et al. 2021); curves are the mean over \
         training seeds with 95 % percentile-bootstrap bands. {BOOTSTRAP_RESAMPLES} resamples, each interval from its own stream of seed {REPORT_SEED} (keyed by its table, row and column).\n"
    );

    let _ = writeln!(md, "## Configs\n");
    let _ = writeln!(
        md,
        "| config | run config (a preset and what changes from it) |\n| --- | --- |"
    );
    for named in &spec.configs {
        let _ = writeln!(md, "| {} | `{}` |", named.name, named.config);
    }

    let _ = writeln!(md, "\n## Runs\n");
    let _ = writeln!(
        md,
        "| config | runs trained | wall time per run (median, range) | machines | commits |\n| --- | --- | --- | --- | --- |"
    );
    for group in sweep.groups.iter().filter(|g| !g.baseline) {
        let records: Vec<_> = group
            .runs
            .iter()
            .filter_map(|r| r.record.as_ref())
            .collect();
        let finished: Vec<_> = records.iter().filter(|r| r.finished).collect();
        let mut walls: Vec<f64> = finished.iter().map(|r| r.wall_s).collect();
        walls.sort_by(f64::total_cmp);
        let wall = if walls.is_empty() {
            "–".to_string()
        } else {
            format!(
                "{} ({} to {})",
                format_duration(walls[walls.len() / 2]),
                format_duration(walls[0]),
                format_duration(walls[walls.len() - 1])
            )
        };
        let mut machines: Vec<String> = records
            .iter()
            .flat_map(|r| r.segments.iter())
            .map(|s| format!("{} ({} cores)", s.machine.cpu, s.machine.cores))
            .collect();
        machines.sort();
        machines.dedup();
        let mut commits: Vec<String> = records
            .iter()
            .flat_map(|r| r.segments.iter())
            .map(|s| {
                let short: String = s.commit.chars().take(12).collect();
                if s.commit.ends_with("-dirty") {
                    format!("{short}-dirty")
                } else {
                    short
                }
            })
            .collect();
        commits.sort();
        commits.dedup();
        let _ = writeln!(
            md,
            "| {} | {} of {} | {wall} | {} | {} |",
            group.name,
            finished.len(),
            spec.seeds.len(),
            machines.join("; "),
            commits.join(", ")
        );
    }

    if !figures.is_empty() {
        let _ = writeln!(
            md,
            "\n## Learning curves (training world, during training)\n"
        );
        for (metric, stem) in figures {
            let _ = writeln!(md, "![{}]({stem}.svg)\n", metric.title);
        }
    }

    let _ = writeln!(md, "## Evaluation\n");
    if rows.is_empty() {
        let _ = writeln!(md, "No run has finished its evaluation yet.\n");
    }
    for world in &protocol.worlds {
        let label = crate::sweep::layout::world_label(world);
        for &epsilon in &protocol.epsilons {
            let these: Vec<_> = rows
                .iter()
                .filter(|r| r.world == label && r.epsilon == epsilon)
                .collect();
            if these.is_empty() {
                continue;
            }
            let _ = writeln!(
                md,
                "### `{label}`, learnt policies at ε = {epsilon}\n\n| policy | runs × seeds | coverage, % (IQM [95 % CI]) | collisions per 1,000 steps | turning share | distance, m | coverage a metre, % |\n| --- | --- | --- | --- | --- | --- | --- |"
            );
            for r in these {
                let name = policy_name(&r.policy, r.baseline);
                let _ = writeln!(
                    md,
                    "| {name} | {} × {} | {} | {} | {} | {} | {} |",
                    r.runs,
                    r.tasks,
                    interval(r.coverage, 1),
                    interval(r.collisions, 1),
                    interval(r.turning, 2),
                    interval(r.distance, 0),
                    interval(r.per_metre, 3)
                );
            }
            let _ = writeln!(md);
        }
    }

    if let Some(pooled) = pooled.filter(|p| !p.rows.is_empty()) {
        pooled_section(&mut md, pooled, protocol.seeds.len());
    }

    if !improvements.is_empty() {
        let _ = writeln!(
            md,
            "## Probability of improvement\n\nP(a run of X covers more of the world than a run of Y on an evaluation seed), averaged over \
             the seeds, with a 95 % stratified-bootstrap interval. 0.5 is no difference; an interval that excludes 0.5 is a \
             difference these runs can tell.\n\n| world | ε | X | Y | runs | P(X > Y) |\n| --- | --- | --- | --- | --- | --- |"
        );
        for i in improvements {
            let _ = writeln!(md, "| {} | {} |", i.world, comparison_cells(i));
        }
        let _ = writeln!(md);
    }

    if let Some(pooled) = pooled.filter(|p| !p.improvements.is_empty()) {
        let _ = writeln!(
            md,
            "### Across the worlds not trained in ({})\n\nThe same, over every world and seed of the table across worlds: P(a run of X covers more \
             than a run of Y on a world and seed), averaged over them.\n\n| ε | X | Y | runs | P(X > Y) |\n| --- | --- | --- | --- | --- |",
            pooled.worlds.join(", ")
        );
        for i in &pooled.improvements {
            let _ = writeln!(md, "| {} |", comparison_cells(i));
        }
        let _ = writeln!(md);
    }

    let chosen: Vec<_> = sweep
        .groups
        .iter()
        .filter(|g| !g.baseline)
        .flat_map(|g| {
            g.runs
                .iter()
                .filter_map(move |r| Some((g, r.seed, r.choice.as_ref()?)))
        })
        .collect();
    if !chosen.is_empty() {
        let _ = writeln!(
            md,
            "## Chosen weights\n\n| config | seed | step | why |\n| --- | --- | --- | --- |"
        );
        for (group, seed, choice) in chosen {
            let _ = writeln!(
                md,
                "| {} | {seed} | {} | {} |",
                group.name, choice.step, choice.reason
            );
        }
        let _ = writeln!(md);
    }
    md
}

/// The table across the worlds not trained in: coverage as a multiple of the yardstick's.
fn pooled_section(md: &mut String, pooled: &Pooled, seeds: usize) {
    let worlds = pooled
        .worlds
        .iter()
        .map(|w| format!("`{w}`"))
        .collect::<Vec<_>>()
        .join(", ");
    let _ = writeln!(
        md,
        "### Across the worlds not trained in ({worlds}): coverage as a multiple of `{YARDSTICK}`'s\n\n\
         Each drive's coverage divided by `{YARDSTICK}`'s mean coverage in the same world (over its replicas and the \
         same seeds), then pooled: the IQM over runs × ({} worlds × {seeds} seeds), with a 95 % stratified-bootstrap \
         interval (runs resampled within each world and seed). 1 is `{YARDSTICK}`'s coverage; the issue's DQN target is \
         1.5 in each unseen world.\n",
        pooled.worlds.len()
    );
    let mut epsilons: Vec<f32> = pooled.rows.iter().map(|r| r.epsilon).collect();
    epsilons.dedup();
    for epsilon in epsilons {
        let _ = writeln!(
            md,
            "| policy, learnt at ε = {epsilon} | runs × tasks | coverage ÷ `{YARDSTICK}`'s (IQM [95 % CI]) |\n| --- | --- | --- |"
        );
        for r in pooled.rows.iter().filter(|r| r.epsilon == epsilon) {
            let name = policy_name(&r.policy, r.baseline);
            let _ = writeln!(
                md,
                "| {name} | {} × {} | {} |",
                r.runs,
                r.tasks,
                interval(r.relative, 2)
            );
        }
        let _ = writeln!(md);
    }
}
