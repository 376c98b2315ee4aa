//! The evaluation half of a sweep: choosing a run's weights by the sweep's checkpoint rule (in
//! the training world only), evaluating them on every world × seed × ε of the protocol, and
//! running the baselines on the same worlds and seeds. Each drive is one file, written when it
//! ends, so an interrupted evaluation continues where it stopped.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use mdrl_core::{BaselinePolicy, Rng};
use mdrl_learn::run_dir::files;
use mdrl_learn::{Policy, RunConfig};

use super::layout::{self, Candidate, Choice};
use super::spec::{CheckpointRule, SweepSpec};
use crate::commands::eval::read_policy;
use crate::evaluation::{Evaluation, LearntRun, evaluate_baseline, evaluate_policy};
use crate::world_arg;

/// Raised when the sweep is asked to stop between two drives.
pub const INTERRUPTED: &str = "interrupted";

fn check(stop: &AtomicBool) -> Result<(), String> {
    if stop.load(Ordering::SeqCst) {
        Err(INTERRUPTED.to_string())
    } else {
        Ok(())
    }
}

/// The evaluation in `path`, or, when there is none yet, the one `drive` makes (then saved).
fn cached(
    path: &Path,
    drive: impl FnOnce() -> Result<Evaluation, String>,
) -> Result<Evaluation, String> {
    if let Some(done) = layout::read_json::<Evaluation>(path) {
        return Ok(done);
    }
    let result = drive()?;
    layout::write_json(path, &result)?;
    Ok(result)
}

/// The weights at `path`, read the first time a drive needs them: each run's weights file is
/// read once, and not at all when every drive is already on disk.
fn loaded<'a>(slot: &'a mut Option<Policy>, path: &Path) -> Result<&'a Policy, String> {
    if slot.is_none() {
        *slot = Some(read_policy(path)?);
    }
    Ok(slot.as_ref().expect("just filled"))
}

/// Drives `policy` in `world`.
fn drive_learnt(policy: &Policy, world: &str, learnt: LearntRun) -> Result<Evaluation, String> {
    evaluate_policy(policy, world_arg::resolve(world)?, learnt)
}
/// The steps of the kept checkpoints' weights in `run`, in order.
fn kept_steps(run: &Path) -> Vec<u64> {
    let folder = run.join(files::WEIGHTS_HISTORY);
    let mut steps: Vec<u64> = std::fs::read_dir(folder)
        .into_iter()
        .flatten()
        .filter_map(|entry| {
            let name = entry.ok()?.file_name().into_string().ok()?;
            name.strip_prefix("step-")?
                .strip_suffix(".mdrl")?
                .parse()
                .ok()
        })
        .collect();
    steps.sort_unstable();
    steps
}

/// The kept weights the rule chooses among: the scheduled checkpoints from `from_step` on
/// (every `checkpoint_every` steps, and the last). A stop saves one wherever it falls, and when a
/// sweep happened to be stopped must not change what its rule chooses from.
fn candidate_steps(run: &Path, config: &RunConfig, from_step: u64) -> Vec<u64> {
    kept_steps(run)
        .into_iter()
        .filter(|&s| {
            s >= from_step && (s.is_multiple_of(config.checkpoint_every) || s == config.steps)
        })
        .collect()
}

/// Chooses the weights of the trained run in `run` by the sweep's rule, and records why in
/// `choice.json` (kept: a second call reads it back).
pub fn choose(
    spec: &SweepSpec,
    run: &Path,
    config: &RunConfig,
    stop: &AtomicBool,
) -> Result<Choice, String> {
    let path = run.join(layout::CHOICE);
    if let Some(choice) = layout::read_json::<Choice>(&path) {
        return Ok(choice);
    }
    let choice = match &spec.checkpoint {
        CheckpointRule::Final => Choice {
            rule: "final".into(),
            step: config.steps,
            weights: files::WEIGHTS.into(),
            candidates: Vec::new(),
            reason: "the final weights".into(),
        },
        CheckpointRule::BestValidation {
            seeds,
            steps,
            epsilon,
            max_collisions_per_1k,
            from_step,
        } => {
            let mut candidates = Vec::new();
            for step in candidate_steps(run, config, *from_step) {
                let weights = files::weights_at(step);
                let mut policy = None;
                let mut candidate = Candidate {
                    step,
                    min_coverage: f32::INFINITY,
                    max_collisions_per_1k: 0.0,
                };
                for &seed in seeds {
                    check(stop)?;
                    let learnt = LearntRun {
                        steps: *steps,
                        seed,
                        exploration: Some(*epsilon),
                        learn: false,
                        choice: spec.evaluation.drive_override(),
                    };
                    // The run's own training world: nothing is chosen on an evaluation world.
                    let result = cached(&layout::validation_file(run, step, seed), || {
                        drive_learnt(
                            loaded(&mut policy, &run.join(&weights))?,
                            &config.world,
                            learnt,
                        )
                    })?;
                    candidate.min_coverage = candidate.min_coverage.min(result.coverage);
                    candidate.max_collisions_per_1k = candidate
                        .max_collisions_per_1k
                        .max(result.collisions_per_1k);
                }
                candidates.push(candidate);
            }
            let best = candidates
                .iter()
                .filter(|c| c.max_collisions_per_1k <= *max_collisions_per_1k)
                // The earliest of equal scores.
                .fold(None::<&Candidate>, |best, c| match best {
                    Some(b) if b.min_coverage >= c.min_coverage => Some(b),
                    _ => Some(c),
                });
            let (step, weights, reason) = match best {
                Some(c) => (
                    c.step,
                    files::weights_at(c.step),
                    format!(
                        "the highest lowest coverage ({:.1} %) of the {} checkpoints at or under {max_collisions_per_1k} collisions per 1,000 steps on every validation seed",
                        c.min_coverage,
                        candidates
                            .iter()
                            .filter(|c| c.max_collisions_per_1k <= *max_collisions_per_1k)
                            .count()
                    ),
                ),
                None => (
                    config.steps,
                    files::WEIGHTS.to_string(),
                    format!(
                        "no checkpoint stayed at or under {max_collisions_per_1k} collisions per 1,000 steps on every validation seed: the final weights"
                    ),
                ),
            };
            Choice {
                rule: "best_validation".into(),
                step,
                weights,
                candidates,
                reason,
            }
        }
    };
    layout::write_json(&path, &choice)?;
    Ok(choice)
}

/// Evaluates a run's chosen weights on every world × ε × seed of the protocol.
pub fn evaluate_run(
    spec: &SweepSpec,
    run: &Path,
    choice: &Choice,
    stop: &AtomicBool,
) -> Result<(), String> {
    let protocol = &spec.evaluation;
    let mut policy = None;
    for world in &protocol.worlds {
        for &epsilon in &protocol.epsilons {
            for &seed in &protocol.seeds {
                check(stop)?;
                let learnt = LearntRun {
                    steps: protocol.steps,
                    seed,
                    exploration: Some(epsilon),
                    learn: false,
                    choice: spec.evaluation.drive_override(),
                };
                cached(&layout::eval_file(run, world, epsilon, seed), || {
                    drive_learnt(
                        loaded(&mut policy, &run.join(&choice.weights))?,
                        world,
                        learnt,
                    )
                })?;
            }
        }
    }
    Ok(())
}

/// The seed of a baseline replica's own random choices on one evaluation seed: distinct for
/// every pair of training seed and evaluation seed.
pub fn baseline_policy_seed(training_seed: u64, evaluation_seed: u64) -> u64 {
    Rng::for_stream(training_seed, evaluation_seed).next_u64()
}

/// Runs one baseline replica (the one of `training_seed`) on every world × seed of the
/// protocol. The sensor noise is seeded by the evaluation seed, as for the learnt policies.
pub fn evaluate_baseline_replica(
    spec: &SweepSpec,
    sweep: &Path,
    policy: BaselinePolicy,
    training_seed: u64,
    stop: &AtomicBool,
) -> Result<(), String> {
    let replica = layout::baseline_dir(sweep, policy.name(), training_seed);
    let protocol = &spec.evaluation;
    for world in &protocol.worlds {
        for &seed in &protocol.seeds {
            check(stop)?;
            cached(&layout::baseline_eval_file(&replica, world, seed), || {
                evaluate_baseline(
                    policy,
                    world_arg::resolve(world)?,
                    protocol.steps,
                    seed,
                    baseline_policy_seed(training_seed, seed),
                )
            })?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpoint_a_stop_saved_off_schedule_is_no_candidate() {
        let run = std::env::temp_dir().join(format!("mdrl-candidates-{}", std::process::id()));
        let kept = run.join(files::WEIGHTS_HISTORY);
        std::fs::create_dir_all(&kept).unwrap();
        for step in [100, 137, 200, 250, 300] {
            std::fs::write(kept.join(format!("step-{step:07}.mdrl")), b"").unwrap();
        }
        let config = RunConfig {
            steps: 250,
            checkpoint_every: 100,
            ..RunConfig::default()
        };
        assert_eq!(candidate_steps(&run, &config, 150), vec![200, 250, 300]);
        assert_eq!(candidate_steps(&run, &config, 0), vec![100, 200, 250, 300]);
        std::fs::remove_dir_all(&run).unwrap();
    }
}
