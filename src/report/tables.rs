//! The final evaluation, aggregated: per world and ε, each config's and baseline's
//! interquartile mean over runs × evaluation seeds with stratified-bootstrap 95 % intervals, and
//! the probability of improvement between the sweep's named pairs.

use super::load::{Group, Sweep};
use crate::evaluation::Evaluation;
use crate::stats::{self, Estimate};

/// What an evaluation score is read from.
type Score = fn(&Evaluation) -> f64;

/// Coverage, percent.
pub const COVERAGE: Score = |e| f64::from(e.coverage);
/// Collisions per 1,000 steps.
pub const COLLISIONS: Score = |e| f64::from(e.collisions_per_1k);
/// Share of turning steps.
pub const TURNING: Score = |e| f64::from(e.turn_fraction);

/// One line of the evaluation table.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalRow {
    /// The world.
    pub world: String,
    /// ε of the learnt policies (baselines have none of their own and are shown at each).
    pub epsilon: f32,
    /// The config's or baseline's name.
    pub policy: String,
    /// Whether it is a baseline.
    pub baseline: bool,
    /// Runs with every evaluation seed done.
    pub runs: usize,
    /// Evaluation seeds.
    pub tasks: usize,
    /// Coverage, percent.
    pub coverage: Estimate,
    /// Collisions per 1,000 steps.
    pub collisions: Estimate,
    /// Share of turning steps.
    pub turning: Estimate,
}

/// One probability of improvement.
#[derive(Debug, Clone, PartialEq)]
pub struct Improvement {
    /// The world.
    pub world: String,
    /// ε.
    pub epsilon: f32,
    /// The config that should be better.
    pub x: String,
    /// The config it is compared with.
    pub y: String,
    /// Runs of x and of y.
    pub runs: (usize, usize),
    /// P(a run of x covers more than a run of y on an evaluation seed).
    pub probability: Estimate,
}

/// The runs × seeds matrix of `score` for one world and ε: only runs with every seed done.
pub fn matrix(
    group: &Group,
    world: &str,
    epsilon: f32,
    seeds: &[u64],
    score: Score,
) -> Vec<Vec<f64>> {
    let world = crate::sweep::layout::world_label(world);
    group
        .runs
        .iter()
        .filter_map(|run| {
            seeds
                .iter()
                .map(|&seed| {
                    run.evaluations
                        .iter()
                        .find(|e| {
                            e.world == world
                                && e.seed == seed
                                && (group.baseline || e.exploration == Some(epsilon))
                        })
                        .map(score)
                })
                .collect::<Option<Vec<f64>>>()
        })
        .collect()
}

/// Every row of the evaluation table, world by world, ε by ε.
pub fn eval_rows(sweep: &Sweep) -> Vec<EvalRow> {
    let protocol = &sweep.spec.evaluation;
    let mut rows = Vec::new();
    for world in &protocol.worlds {
        for &epsilon in &protocol.epsilons {
            for group in &sweep.groups {
                let of = |score| matrix(group, world, epsilon, &protocol.seeds, score);
                let coverage = of(COVERAGE);
                if coverage.is_empty() {
                    continue;
                }
                let rng_of = |score: &str| {
                    stats::rng_for(&format!("eval|{world}|{epsilon}|{}|{score}", group.name))
                };
                rows.push(EvalRow {
                    world: crate::sweep::layout::world_label(world),
                    epsilon,
                    policy: group.name.clone(),
                    baseline: group.baseline,
                    runs: coverage.len(),
                    tasks: protocol.seeds.len(),
                    coverage: stats::iqm_stratified(&coverage, &mut rng_of("coverage")),
                    collisions: stats::iqm_stratified(&of(COLLISIONS), &mut rng_of("collisions")),
                    turning: stats::iqm_stratified(&of(TURNING), &mut rng_of("turning")),
                });
            }
        }
    }
    rows
}

/// The sweep's comparisons on coverage, world by world, ε by ε.
pub fn improvements(sweep: &Sweep) -> Vec<Improvement> {
    let protocol = &sweep.spec.evaluation;
    let group = |name: &str| sweep.groups.iter().find(|g| !g.baseline && g.name == name);
    let mut out = Vec::new();
    for [x, y] in &sweep.spec.comparisons {
        let (Some(gx), Some(gy)) = (group(x), group(y)) else {
            continue;
        };
        for world in &protocol.worlds {
            for &epsilon in &protocol.epsilons {
                let mx = matrix(gx, world, epsilon, &protocol.seeds, COVERAGE);
                let my = matrix(gy, world, epsilon, &protocol.seeds, COVERAGE);
                if mx.is_empty() || my.is_empty() {
                    continue;
                }
                out.push(Improvement {
                    world: crate::sweep::layout::world_label(world),
                    epsilon,
                    x: x.clone(),
                    y: y.clone(),
                    runs: (mx.len(), my.len()),
                    probability: stats::probability_of_improvement(
                        &mx,
                        &my,
                        &mut stats::rng_for(&format!("improvement|{world}|{epsilon}|{x}|{y}")),
                    ),
                });
            }
        }
    }
    out
}
