//! The sweep file: a grid of run configs × training seeds, and the evaluation protocol fixed
//! before anything trains (the checkpoint rule, the worlds, seeds and ε of the evaluation, and
//! the baselines run on exactly the same worlds and seeds). Every error names its field as a
//! dotted path (`configs[1].config.dqn.gamma`).

use std::collections::BTreeSet;

use mdrl_core::BaselinePolicy;
use mdrl_learn::RunConfig;
use serde::{Deserialize, Serialize};

/// A sweep, as its file gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The sweep's name: its folder under `results/` by default.
    pub name: String,
    /// What the sweep is for, in one or two sentences (shown at the top of the report).
    #[serde(default)]
    pub description: String,
    /// The run configs: each a preset with overrides, as `mdrl train --config` takes them.
    pub configs: Vec<NamedConfig>,
    /// Training seeds: every config trains once with each.
    pub seeds: Vec<u64>,
    /// Which weights of a run are evaluated.
    pub checkpoint: CheckpointRule,
    /// Where and how the chosen weights and the baselines are evaluated.
    pub evaluation: EvaluationProtocol,
    /// Hand-written policies evaluated on the same worlds and seeds.
    #[serde(default)]
    pub baselines: Vec<String>,
    /// Pairs of config names `[x, y]` for which the report gives P(x covers more than y).
    #[serde(default)]
    pub comparisons: Vec<[String; 2]>,
}

/// One config of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NamedConfig {
    /// Short name used in folders, legends and tables (`dqn-n8`).
    pub name: String,
    /// A run config (every field optional, a `preset` to start from), without `seed`.
    pub config: serde_json::Value,
}

/// How the weights to evaluate are chosen, using the training world only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case", deny_unknown_fields)]
pub enum CheckpointRule {
    /// The weights at the end of training.
    Final,
    /// Among every checkpoint's weights, evaluated frozen in the run's own training world on
    /// validation seeds, those at or under `max_collisions_per_1k` on every seed, the one whose
    /// lowest coverage over the seeds is highest. When none is eligible, the final weights.
    BestValidation {
        /// Validation seeds: none may be an evaluation seed.
        seeds: Vec<u64>,
        /// Steps of each validation drive.
        steps: u64,
        /// ε (or σ) of the validation drives.
        epsilon: f32,
        /// The collision limit for a checkpoint to be chosen.
        max_collisions_per_1k: f32,
        /// Only checkpoints at or after this step are candidates (0: all).
        #[serde(default)]
        from_step: u64,
    },
}

/// The evaluation of every run and baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationProtocol {
    /// Worlds: shipped names or world files.
    pub worlds: Vec<String>,
    /// Evaluation seeds (sensor noise and ε choices).
    pub seeds: Vec<u64>,
    /// Exploration of the learnt policies: ε for DQN, σ for DDPG (0 is greedy).
    pub epsilons: Vec<f32>,
    /// Control steps per evaluation.
    pub steps: u64,
    /// How many steps the visit memory of a learnt policy's drive holds a cell (what its visit
    /// band shows and its novelty bonus pays from), instead of the runs' own
    /// `reward.novelty_window_steps`; 0: the whole drive. Absent: the runs' own. It applies to
    /// every drive the sweep makes of a learnt policy, the checkpoint rule's validation drives
    /// included, so that the rule chooses weights as they will be driven. Baselines keep no
    /// visit memory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub visit_window_steps: Option<u64>,
}

impl EvaluationProtocol {
    /// How every drive of a learnt policy differs from how it trained.
    pub fn drive_override(&self) -> crate::evaluation::ChoiceOverride {
        crate::evaluation::ChoiceOverride {
            visit_window_steps: self.visit_window_steps,
            ..Default::default()
        }
    }
}

/// A sweep file's error: the dotted field and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    /// The field, e.g. `evaluation.seeds`; empty for the whole file.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl core::fmt::Display for SpecError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.field, self.message)
        }
    }
}

fn error(field: impl Into<String>, message: impl Into<String>) -> SpecError {
    SpecError {
        field: field.into(),
        message: message.into(),
    }
}

/// A name that is safe as a folder name and reads well in a table.
fn check_name(field: &str, name: &str) -> Result<(), SpecError> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
        && !name.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(error(
            field,
            format!(
                "\"{name}\" must be 1 to 64 letters, digits, '-', '_' or '.', not starting with '.'"
            ),
        ))
    }
}

fn check_unique<T: Ord + core::fmt::Debug + Clone>(
    field: &str,
    items: &[T],
) -> Result<(), SpecError> {
    if items.is_empty() {
        return Err(error(field, "must not be empty"));
    }
    let mut seen = BTreeSet::new();
    for (i, item) in items.iter().enumerate() {
        if !seen.insert(item.clone()) {
            return Err(error(
                format!("{field}[{i}]"),
                format!("{item:?} appears twice"),
            ));
        }
    }
    Ok(())
}

impl SweepSpec {
    /// A sweep from the text of its file, checked; `resolve_world` says whether a world name or
    /// file can be loaded (the command line's `--world` rules).
    pub fn from_json(
        text: &str,
        resolve_world: impl Fn(&str) -> Result<(), String>,
    ) -> Result<Self, SpecError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| error("", format!("not valid JSON: {e}")))?;
        if !value.is_object() {
            return Err(error("", "a sweep file must be a JSON object"));
        }
        let spec: Self = serde_path_to_error::deserialize(value).map_err(|e| {
            error(
                e.path().to_string().trim_start_matches('.'),
                e.inner().to_string(),
            )
        })?;
        spec.validate(resolve_world)?;
        Ok(spec)
    }

    /// Checks every field against the others.
    pub fn validate(
        &self,
        resolve_world: impl Fn(&str) -> Result<(), String>,
    ) -> Result<(), SpecError> {
        check_name("name", &self.name)?;
        if self.configs.is_empty() {
            return Err(error("configs", "must name at least one config"));
        }
        let names: Vec<String> = self.configs.iter().map(|c| c.name.clone()).collect();
        check_unique("configs", &names)
            .map_err(|e| error(e.field.replace(']', "].name"), e.message))?;
        for (i, named) in self.configs.iter().enumerate() {
            check_name(&format!("configs[{i}].name"), &named.name)?;
            let config = self.run_config(i, self.seeds.first().copied().unwrap_or(1))?;
            resolve_world(&config.world)
                .map_err(|e| error(format!("configs[{i}].config.world"), e))?;
        }
        check_unique("seeds", &self.seeds)?;
        let evaluation = &self.evaluation;
        check_unique("evaluation.worlds", &evaluation.worlds)?;
        for (i, world) in evaluation.worlds.iter().enumerate() {
            resolve_world(world).map_err(|e| error(format!("evaluation.worlds[{i}]"), e))?;
        }
        check_unique("evaluation.seeds", &evaluation.seeds)?;
        if evaluation.epsilons.is_empty() {
            return Err(error("evaluation.epsilons", "must not be empty"));
        }
        for (i, epsilon) in evaluation.epsilons.iter().enumerate() {
            if !(0.0..=1.0).contains(epsilon) {
                return Err(error(
                    format!("evaluation.epsilons[{i}]"),
                    "must be within 0 to 1",
                ));
            }
            if evaluation.epsilons[..i].contains(epsilon) {
                return Err(error(format!("evaluation.epsilons[{i}]"), "appears twice"));
            }
        }
        if evaluation.steps == 0 {
            return Err(error("evaluation.steps", "must be at least 1"));
        }
        if let CheckpointRule::BestValidation {
            seeds,
            steps,
            epsilon,
            max_collisions_per_1k,
            ..
        } = &self.checkpoint
        {
            check_unique("checkpoint.seeds", seeds)?;
            if let Some(i) = seeds.iter().position(|s| evaluation.seeds.contains(s)) {
                return Err(error(
                    format!("checkpoint.seeds[{i}]"),
                    "is also an evaluation seed: a checkpoint must not be chosen on what it is evaluated on",
                ));
            }
            if *steps == 0 {
                return Err(error("checkpoint.steps", "must be at least 1"));
            }
            if !(0.0..=1.0).contains(epsilon) {
                return Err(error("checkpoint.epsilon", "must be within 0 to 1"));
            }
            if !(max_collisions_per_1k.is_finite() && *max_collisions_per_1k >= 0.0) {
                return Err(error(
                    "checkpoint.max_collisions_per_1k",
                    "must be a number at or above 0",
                ));
            }
        }
        for (i, name) in self.baselines.iter().enumerate() {
            if BaselinePolicy::from_name(name).is_none() {
                return Err(error(
                    format!("baselines[{i}]"),
                    format!("\"{name}\" is not a baseline ({})", BaselinePolicy::names()),
                ));
            }
            if self.baselines[..i].contains(name) {
                return Err(error(format!("baselines[{i}]"), "appears twice"));
            }
        }
        for (i, pair) in self.comparisons.iter().enumerate() {
            for (j, name) in pair.iter().enumerate() {
                if !names.contains(name) {
                    return Err(error(
                        format!("comparisons[{i}][{j}]"),
                        format!(
                            "\"{name}\" is not one of the configs ({})",
                            names.join(", ")
                        ),
                    ));
                }
            }
            if pair[0] == pair[1] {
                return Err(error(
                    format!("comparisons[{i}]"),
                    "compares a config with itself",
                ));
            }
        }
        Ok(())
    }

    /// The run config of `configs[index]` with `seed`, and the settings the sweep needs
    /// (every checkpoint's weights kept when the rule chooses among them).
    pub fn run_config(&self, index: usize, seed: u64) -> Result<RunConfig, SpecError> {
        let field = format!("configs[{index}].config");
        let given = &self.configs[index].config;
        let serde_json::Value::Object(fields) = given else {
            return Err(error(field, "must be a JSON object (a run config)"));
        };
        if fields.contains_key("seed") {
            return Err(error(
                format!("{field}.seed"),
                "is set by the sweep's `seeds`",
            ));
        }
        let mut config = RunConfig::from_json(&given.to_string()).map_err(|e| {
            if e.field.is_empty() {
                error(field.clone(), e.message)
            } else {
                error(format!("{field}.{}", e.field), e.message)
            }
        })?;
        config.seed = seed;
        if matches!(self.checkpoint, CheckpointRule::BestValidation { .. }) {
            config.keep_weights = true;
        }
        Ok(config)
    }

    /// Pairs of configs that differ in their step budget alone, as `(shorter, longer)`
    /// names: every schedule (ε, learning starts, checkpoints) runs on absolute steps, so the
    /// longer run's first steps are the shorter run's, the same seed's choices and all, and a
    /// rule that chooses a checkpoint both reach picks the same weights for both. The sweep
    /// says so before it trains (sweeps/FINDINGS.md, `dev-wide-lr`).
    pub fn lengthened_configs(&self) -> Vec<(String, String)> {
        let seed = self.seeds.first().copied().unwrap_or(0);
        let configs: Vec<Option<RunConfig>> = (0..self.configs.len())
            .map(|index| self.run_config(index, seed).ok())
            .collect();
        let mut pairs = Vec::new();
        for (i, a) in configs.iter().enumerate() {
            for (j, b) in configs.iter().enumerate().skip(i + 1) {
                let (Some(a), Some(b)) = (a, b) else { continue };
                if a.steps != b.steps
                    && (RunConfig {
                        steps: b.steps,
                        ..a.clone()
                    }) == *b
                {
                    let (short, long) = if a.steps < b.steps { (i, j) } else { (j, i) };
                    pairs.push((
                        self.configs[short].name.clone(),
                        self.configs[long].name.clone(),
                    ));
                }
            }
        }
        pairs
    }

    /// The baselines, parsed (checked by [`SweepSpec::validate`]).
    pub fn baseline_policies(&self) -> Vec<BaselinePolicy> {
        self.baselines
            .iter()
            .filter_map(|name| BaselinePolicy::from_name(name))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"{
        "name": "tiny",
        "configs": [
            {"name": "n1", "config": {"preset": "dqn-n1", "steps": 300}},
            {"name": "n8", "config": {"preset": "dqn-n8", "steps": 300}}
        ],
        "seeds": [1, 2],
        "checkpoint": {"rule": "best_validation", "seeds": [900], "steps": 100, "epsilon": 0.05,
                       "max_collisions_per_1k": 10},
        "evaluation": {"worlds": ["simple", "complex"], "seeds": [7, 8], "epsilons": [0, 0.05], "steps": 200},
        "baselines": ["random", "wander"],
        "comparisons": [["n8", "n1"]]
    }"#;

    fn any_world(_: &str) -> Result<(), String> {
        Ok(())
    }

    fn field_of(text: &str) -> String {
        SweepSpec::from_json(text, |w| {
            if w == "nowhere" {
                Err("no such world".into())
            } else {
                Ok(())
            }
        })
        .unwrap_err()
        .field
    }

    fn with(replace: &str, by: &str) -> String {
        assert!(GOOD.contains(replace), "{replace}");
        GOOD.replace(replace, by)
    }

    #[test]
    fn a_good_sweep_parses_and_keeps_weights_for_its_rule() {
        let spec = SweepSpec::from_json(GOOD, any_world).unwrap();
        assert_eq!(spec.configs.len(), 2);
        let config = spec.run_config(1, 2).unwrap();
        assert_eq!(
            (config.seed, config.steps, config.memory.stack_frames),
            (2, 300, 8)
        );
        assert!(
            config.keep_weights,
            "the best-validation rule needs every checkpoint"
        );
        assert_eq!(
            spec.baseline_policies(),
            vec![BaselinePolicy::Random, BaselinePolicy::Wander]
        );
    }

    #[test]
    fn a_visit_window_for_the_drives_is_optional_and_kept_out_of_older_sweep_files() {
        // Absent: the runs' own window, and the pinned copy is written without the field, so a
        // sweep pinned before it existed still reads back as the same protocol.
        let spec = SweepSpec::from_json(GOOD, any_world).unwrap();
        assert_eq!(spec.evaluation.drive_override().visit_window_steps, None);
        let pinned = serde_json::to_string(&spec).unwrap();
        assert!(!pinned.contains("visit_window_steps"), "{pinned}");
        let whole = with(
            "\"steps\": 200}",
            "\"steps\": 200, \"visit_window_steps\": 0}",
        );
        let spec = SweepSpec::from_json(&whole, any_world).unwrap();
        assert_eq!(spec.evaluation.drive_override().visit_window_steps, Some(0));
        assert_eq!(
            field_of(&with(
                "\"steps\": 200}",
                "\"steps\": 200, \"visit_window_steps\": -1}"
            )),
            "evaluation.visit_window_steps"
        );
    }

    #[test]
    fn configs_that_differ_only_in_their_steps_are_named() {
        let spec = SweepSpec::from_json(GOOD, any_world).unwrap();
        assert!(
            spec.lengthened_configs().is_empty(),
            "n1 and n8 differ in n"
        );
        let longer = with(
            r#"{"name": "n8", "config": {"preset": "dqn-n8", "steps": 300}}"#,
            r#"{"name": "n1-long", "config": {"preset": "dqn-n1", "steps": 600}}"#,
        )
        .replace(r#"[["n8", "n1"]]"#, r#"[["n1-long", "n1"]]"#);
        let spec = SweepSpec::from_json(&longer, any_world).unwrap();
        assert_eq!(
            spec.lengthened_configs(),
            vec![("n1".to_string(), "n1-long".to_string())]
        );
        // Longer and with another learning rate: a run of its own from the first step.
        let other = longer.replace(
            r#""steps": 600}"#,
            r#""steps": 600, "dqn": {"learning_rate": 0.0001}}"#,
        );
        let spec = SweepSpec::from_json(&other, any_world).unwrap();
        assert!(spec.lengthened_configs().is_empty());
    }

    #[test]
    fn bad_sweeps_name_the_field() {
        assert_eq!(field_of("[1]"), "");
        assert_eq!(field_of(&with("\"tiny\"", "\"../up\"")), "name");
        assert_eq!(
            field_of(&with("\"seeds\": [1, 2]", "\"seeds\": []")),
            "seeds"
        );
        assert_eq!(
            field_of(&with("\"seeds\": [1, 2]", "\"seeds\": [1, 1]")),
            "seeds[1]"
        );
        assert_eq!(
            field_of(&with("\"seeds\": [1, 2]", "\"seeds\": [1, -2]")),
            "seeds[1]"
        );
        assert_eq!(
            field_of(&with("\"name\": \"n8\"", "\"name\": \"n1\"")),
            "configs[1].name"
        );
        assert_eq!(
            field_of(&with(
                "\"steps\": 300}}\n",
                "\"steps\": 300, \"dqn\": {\"gamma\": 2}}}\n"
            )),
            "configs[1].config.dqn.gamma"
        );
        assert_eq!(
            field_of(&with(
                "\"preset\": \"dqn-n1\"",
                "\"preset\": \"dqn-n1\", \"seed\": 4"
            )),
            "configs[0].config.seed"
        );
        assert_eq!(
            field_of(&with(
                "\"preset\": \"dqn-n1\"",
                "\"preset\": \"dqn-n1\", \"world\": \"nowhere\""
            )),
            "configs[0].config.world"
        );
        assert_eq!(
            field_of(&with("\"complex\"]", "\"nowhere\"]")),
            "evaluation.worlds[1]"
        );
        assert_eq!(
            field_of(&with("[0, 0.05]", "[0, 1.5]")),
            "evaluation.epsilons[1]"
        );
        assert_eq!(
            field_of(&with("\"seeds\": [900]", "\"seeds\": [8]")),
            "checkpoint.seeds[0]"
        );
        assert_eq!(
            field_of(&with("\"best_validation\"", "\"best\"")),
            "checkpoint.rule"
        );
        assert_eq!(field_of(&with("\"wander\"", "\"spin\"")), "baselines[1]");
        assert_eq!(
            field_of(&with("[\"n8\", \"n1\"]", "[\"n8\", \"n5\"]")),
            "comparisons[0][1]"
        );
        assert_eq!(
            field_of(&with("\"steps\": 200", "\"steps\": 0")),
            "evaluation.steps"
        );
        assert_eq!(
            field_of(&with("\"steps\": 200", "\"steps\": 200, \"step\": 1")),
            "evaluation.step"
        );
    }
}
