//! The final evaluation, aggregated: per world and ε, each config's and baseline's
//! interquartile mean over runs × evaluation seeds with stratified-bootstrap 95 % intervals, and
//! the probability of improvement between the sweep's named pairs; and across the worlds no
//! config trains in, coverage as a multiple of [`YARDSTICK`]'s, pooled.

use super::load::{Group, RunFiles, Sweep};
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
/// Distance driven, metres.
pub const DISTANCE: Score = |e| f64::from(e.distance_m);
/// Coverage per metre driven, percent: what separates a policy that finds new floor from one
/// that only drives further. A drive of under a metre counts as one metre, so turning in place
/// scores its few cells rather than dividing by zero.
pub const PER_METRE: Score = |e| f64::from(e.coverage) / f64::from(e.distance_m).max(1.0);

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
    /// Distance driven, metres.
    pub distance: Estimate,
    /// Coverage per metre driven, percent.
    pub per_metre: Estimate,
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

/// P(x > y) over the tasks of score matrices `mx` and `my` (`None` where either is empty), its interval
/// resampled from the stream named `key`.
fn improvement(
    world: String,
    epsilon: f32,
    [x, y]: [&String; 2],
    mx: &[Vec<f64>],
    my: &[Vec<f64>],
    key: &str,
) -> Option<Improvement> {
    if mx.is_empty() || my.is_empty() {
        return None;
    }
    Some(Improvement {
        world,
        epsilon,
        x: x.clone(),
        y: y.clone(),
        runs: (mx.len(), my.len()),
        probability: stats::probability_of_improvement(mx, my, &mut stats::rng_for(key)),
    })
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
        .filter_map(|run| run_scores(group, run, &world, epsilon, seeds, score))
        .collect()
}

/// One run's `score` on each of `seeds` in the world labelled `world` at ε, if all are done.
fn run_scores(
    group: &Group,
    run: &RunFiles,
    world: &str,
    epsilon: f32,
    seeds: &[u64],
    score: Score,
) -> Option<Vec<f64>> {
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
                    distance: stats::iqm_stratified(&of(DISTANCE), &mut rng_of("distance")),
                    per_metre: stats::iqm_stratified(&of(PER_METRE), &mut rng_of("per_metre")),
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
                let key = format!("improvement|{world}|{epsilon}|{x}|{y}");
                let label = crate::sweep::layout::world_label(world);
                out.extend(improvement(label, epsilon, [x, y], &mx, &my, &key));
            }
        }
    }
    out
}

/// The baseline the table across worlds measures coverage against: the issue's targets are
/// multiples of its coverage.
pub const YARDSTICK: &str = "wander";

/// One line of the table across worlds.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledRow {
    /// ε of the learnt policies.
    pub epsilon: f32,
    /// The config's or baseline's name.
    pub policy: String,
    /// Whether it is a baseline.
    pub baseline: bool,
    /// Runs with every world and seed done.
    pub runs: usize,
    /// Worlds × evaluation seeds.
    pub tasks: usize,
    /// Coverage as a multiple of [`YARDSTICK`]'s mean coverage in the same world.
    pub relative: Estimate,
}

/// Coverage across the worlds no config of the sweep trains in, as a multiple of
/// [`YARDSTICK`]'s.
#[derive(Debug, Clone, PartialEq)]
pub struct Pooled {
    /// The worlds pooled, as labels.
    pub worlds: Vec<String>,
    /// Each policy's pooled IQM, ε by ε.
    pub rows: Vec<PooledRow>,
    /// The sweep's comparisons over every world and seed pooled (`world` lists the worlds).
    pub improvements: Vec<Improvement>,
}

/// The world each config trains in, as labels: from the settings pinned when the sweep started
/// (`configs/NAME.json`), else from the sweep file's preset as it is now. `None` when a
/// config's cannot be read, so that no training world is ever pooled as an unseen one.
fn training_worlds(sweep: &Sweep) -> Option<Vec<String>> {
    (0..sweep.spec.configs.len())
        .map(|i| {
            let name = &sweep.spec.configs[i].name;
            let config = match crate::sweep::pinned_configs::pinned(&sweep.dir, name) {
                Ok(Some(config)) => config,
                Ok(None) => sweep.spec.run_config(i, 0).ok()?,
                Err(_) => return None,
            };
            Some(crate::sweep::layout::world_label(&config.world))
        })
        .collect()
}

/// Every drive's coverage in the worlds the sweep's configs never train in, divided by
/// [`YARDSTICK`]'s mean coverage in the same world (over its replicas and the same evaluation
/// seeds), pooled into one runs × (worlds × seeds) matrix per policy and ε: the IQM of that
/// matrix with a stratified-bootstrap interval, and the probability of improvement of each
/// named pair over all its tasks. Normalising first is what lets worlds whose floors are
/// covered to very different degrees be pooled (rliable's normalised scores, Agarwal et al.
/// 2021); pooling is what narrows the intervals of one world's few drives. `None` where the
/// sweep has no such world, or the yardstick has not driven in every one.
pub fn pooled(sweep: &Sweep) -> Option<Pooled> {
    let protocol = &sweep.spec.evaluation;
    let trained = training_worlds(sweep)?;
    let worlds: Vec<String> = protocol
        .worlds
        .iter()
        .map(|w| crate::sweep::layout::world_label(w))
        .filter(|label| !trained.contains(label))
        .collect();
    if worlds.is_empty() {
        return None;
    }
    let yardstick = sweep
        .groups
        .iter()
        .find(|g| g.baseline && g.name == YARDSTICK)?;
    let means = worlds
        .iter()
        .map(|world| {
            // A baseline's drives have no ε of their own: any ε reads the same ones.
            let scores: Vec<f64> = matrix(yardstick, world, 0.0, &protocol.seeds, COVERAGE)
                .into_iter()
                .flatten()
                .collect();
            (!scores.is_empty()).then(|| stats::mean(&scores))
        })
        .collect::<Option<Vec<f64>>>()?;
    // A run's row: its coverage on every world and seed, each divided by the yardstick's mean
    // in that world; only runs with every world and seed done.
    let relative = |group: &Group, epsilon: f32| -> Vec<Vec<f64>> {
        group
            .runs
            .iter()
            .filter_map(|run| {
                let mut row = Vec::new();
                for (world, mean) in worlds.iter().zip(&means) {
                    let scores = run_scores(group, run, world, epsilon, &protocol.seeds, COVERAGE)?;
                    row.extend(scores.into_iter().map(|c| c / mean));
                }
                Some(row)
            })
            .collect()
    };
    // Each policy's matrix at each ε, built once for its row and for every comparison.
    let matrices: Vec<(f32, &Group, Vec<Vec<f64>>)> = protocol
        .epsilons
        .iter()
        .flat_map(|&epsilon| sweep.groups.iter().map(move |g| (epsilon, g)))
        .map(|(epsilon, group)| (epsilon, group, relative(group, epsilon)))
        .filter(|(_, _, scores)| !scores.is_empty())
        .collect();
    let label = worlds.join(" + ");
    let rows = matrices
        .iter()
        .map(|(epsilon, group, scores)| {
            let mut rng = stats::rng_for(&format!("pooled|{label}|{epsilon}|{}", group.name));
            PooledRow {
                epsilon: *epsilon,
                policy: group.name.clone(),
                baseline: group.baseline,
                runs: scores.len(),
                tasks: scores[0].len(),
                relative: stats::iqm_stratified(scores, &mut rng),
            }
        })
        .collect();
    let learnt = |name: &str, epsilon: f32| {
        matrices
            .iter()
            .find(|(e, g, _)| *e == epsilon && !g.baseline && g.name == name)
            .map(|(_, _, scores)| scores.as_slice())
    };
    let mut improvements = Vec::new();
    for [x, y] in &sweep.spec.comparisons {
        for &epsilon in &protocol.epsilons {
            let (Some(mx), Some(my)) = (learnt(x, epsilon), learnt(y, epsilon)) else {
                continue;
            };
            let key = format!("pooled-improvement|{label}|{epsilon}|{x}|{y}");
            improvements.extend(improvement(label.clone(), epsilon, [x, y], mx, my, &key));
        }
    }
    Some(Pooled {
        worlds,
        rows,
        improvements,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::spec::SweepSpec;

    fn drive(world: &str, seed: u64, exploration: Option<f32>, coverage: f32) -> Evaluation {
        Evaluation {
            policy: if exploration.is_some() {
                "learnt"
            } else {
                "wander"
            }
            .into(),
            world: world.into(),
            seed,
            steps: 5000,
            exploration,
            learn: false,
            coverage,
            collisions: 0,
            collisions_per_1k: 0.0,
            turn_fraction: 0.0,
            distance_m: 0.0,
            reward_sum: 0.0,
        }
    }

    /// A run (or replica) with `coverage[world][seed]` in simple, complex and lab, seeds 1
    /// and 2, greedy (or, for a baseline, with no ε).
    fn run(seed: u64, baseline: bool, coverage: [[f32; 2]; 3]) -> RunFiles {
        let exploration = (!baseline).then_some(0.0);
        let evaluations = ["simple", "complex", "lab"]
            .iter()
            .zip(coverage)
            .flat_map(|(world, by_seed)| {
                [1, 2]
                    .into_iter()
                    .zip(by_seed)
                    .map(move |(s, c)| drive(world, s, exploration, c))
            })
            .collect();
        RunFiles {
            seed,
            metrics: Vec::new(),
            record: None,
            choice: None,
            evaluations,
        }
    }

    fn sweep(groups: Vec<Group>) -> Sweep {
        let spec: SweepSpec = serde_json::from_str(
            r#"{"name": "t", "configs": [{"name": "a", "config": {"preset": "dqn-n1"}},
                {"name": "b", "config": {"preset": "dqn-n1"}}], "seeds": [1, 2],
                "checkpoint": {"rule": "final"},
                "evaluation": {"worlds": ["simple", "complex", "lab"], "seeds": [1, 2],
                               "epsilons": [0.0], "steps": 5000},
                "baselines": ["wander"], "comparisons": [["a", "b"]]}"#,
        )
        .unwrap();
        Sweep {
            dir: "results/t".into(),
            spec,
            groups,
        }
    }

    fn group(name: &str, baseline: bool, runs: Vec<RunFiles>) -> Group {
        Group {
            name: name.into(),
            baseline,
            runs,
        }
    }

    /// By hand: `wander` covers 20 % of complex and 40 % of lab on every drive, so its means are
    /// 20 and 40. Run 1 of `a` covers 1.5 times that everywhere, run 2 exactly that: eight
    /// ratios, four of 1.5 and four of 1; the IQM drops two from each end and averages 1, 1,
    /// 1.5, 1.5 = 1.25. `simple` is where the configs train, so its drives (100 %, which would
    /// move every figure) are left out. Run 1 of `b` covers 1.25 times `wander` everywhere: on
    /// each world and seed, a's 1.5 beats it and a's 1 does not, so P(a > b) is 0.5.
    #[test]
    fn coverage_across_untrained_worlds_is_pooled_as_a_multiple_of_wanders() {
        let wander = [[50.0, 50.0], [20.0, 20.0], [40.0, 40.0]];
        let sweep = sweep(vec![
            group(
                "a",
                false,
                vec![
                    run(1, false, [[100.0, 100.0], [30.0, 30.0], [60.0, 60.0]]),
                    run(2, false, [[100.0, 100.0], [20.0, 20.0], [40.0, 40.0]]),
                ],
            ),
            group(
                "b",
                false,
                vec![run(1, false, [[100.0, 100.0], [25.0, 25.0], [50.0, 50.0]])],
            ),
            group(
                "wander",
                true,
                vec![run(1, true, wander), run(2, true, wander)],
            ),
        ]);
        let pooled = pooled(&sweep).expect("complex and lab are not trained in");
        assert_eq!(pooled.worlds, ["complex", "lab"]);
        let row = |name: &str| pooled.rows.iter().find(|r| r.policy == name).unwrap();
        assert_eq!((row("a").runs, row("a").tasks), (2, 4));
        assert!(
            (row("a").relative.value - 1.25).abs() < 1e-12,
            "{:?}",
            row("a")
        );
        assert!((row("b").relative.value - 1.25).abs() < 1e-12);
        assert!((row("wander").relative.value - 1.0).abs() < 1e-12);
        let a = row("a").relative;
        assert!(
            a.low <= 1.25 && 1.25 <= a.high && a.low >= 1.0 && a.high <= 1.5,
            "{a:?}"
        );
        assert_eq!(pooled.improvements.len(), 1);
        assert_eq!(pooled.improvements[0].probability.value, 0.5);
        assert_eq!(pooled.improvements[0].world, "complex + lab");
    }

    /// The training world is read from the settings the sweep pinned when it started: here
    /// both configs were pinned training in `complex`, so only `lab` is pooled, whatever the
    /// preset says today.
    #[test]
    fn the_pinned_training_world_is_left_out() {
        let dir = std::env::temp_dir().join(format!("mdrl-pooled-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("configs")).unwrap();
        for name in ["a", "b"] {
            let file = dir.join("configs").join(format!("{name}.json"));
            std::fs::write(file, r#"{"world": "complex"}"#).unwrap();
        }
        let wander = [[50.0, 50.0], [20.0, 20.0], [40.0, 40.0]];
        let mut sweep = sweep(vec![
            group(
                "a",
                false,
                vec![run(1, false, [[1.0; 2], [1.0; 2], [60.0; 2]])],
            ),
            group("wander", true, vec![run(1, true, wander)]),
        ]);
        sweep.dir = dir.clone();
        let pooled = pooled(&sweep).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(pooled.worlds, ["simple", "lab"]);
        let a = pooled.rows.iter().find(|r| r.policy == "a").unwrap();
        // simple: 1 / 50 twice; lab: 60 / 40 twice. IQM of 4 drops one from each end.
        assert!(
            (a.relative.value - (0.02 + 1.5) / 2.0).abs() < 1e-12,
            "{a:?}"
        );
    }

    /// Coverage a metre: 30 % over 150 m is 0.2 % a metre; a drive that turned in place (0.2 m)
    /// counts as one metre, so its 3 % is 3 % a metre, not 15.
    #[test]
    fn coverage_a_metre_counts_a_short_drive_as_one_metre() {
        let mut e = drive("complex", 1, Some(0.0), 30.0);
        e.distance_m = 150.0;
        assert!((PER_METRE(&e) - 0.2).abs() < 1e-12);
        e.coverage = 3.0;
        e.distance_m = 0.2;
        assert!((PER_METRE(&e) - 3.0).abs() < 1e-6);
        assert_eq!(DISTANCE(&e), f64::from(0.2f32));
    }

    /// Without `wander`'s drives in every untrained world there is nothing to divide by.
    #[test]
    fn no_table_across_worlds_without_the_yardstick() {
        let sweep = sweep(vec![group(
            "a",
            false,
            vec![run(1, false, [[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])],
        )]);
        assert_eq!(pooled(&sweep), None);
    }
}
