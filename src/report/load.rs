//! Reading a sweep directory back: the pinned sweep file, and for every run and baseline
//! replica whatever files it has so far. A sweep still running reports what is finished.

use std::path::{Path, PathBuf};

use mdrl_learn::MetricRecord;
use mdrl_learn::run_dir::RunDir;

use crate::evaluation::Evaluation;
use crate::sweep::layout::{self, Choice, RunRecord, SPEC_FILE};
use crate::sweep::spec::SweepSpec;

/// One training run's files.
#[derive(Debug, Clone)]
pub struct RunFiles {
    /// Training seed.
    pub seed: u64,
    /// Its metrics records, in order.
    pub metrics: Vec<MetricRecord>,
    /// Its provenance, once it has a checkpoint.
    pub record: Option<RunRecord>,
    /// Its checkpoint choice, once trained.
    pub choice: Option<Choice>,
    /// Its evaluations so far.
    pub evaluations: Vec<Evaluation>,
}

/// A config's runs, or a baseline's replicas.
#[derive(Debug, Clone)]
pub struct Group {
    /// The config's or the baseline's name.
    pub name: String,
    /// Whether it is a baseline.
    pub baseline: bool,
    /// One entry per training seed of the sweep that has a folder.
    pub runs: Vec<RunFiles>,
}

/// A sweep as its directory holds it.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The directory.
    pub dir: PathBuf,
    /// The pinned sweep file.
    pub spec: SweepSpec,
    /// The learnt configs, in the sweep file's order, then the baselines.
    pub groups: Vec<Group>,
}

fn evaluations_in(folder: &Path) -> Vec<Evaluation> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(folder.join("eval"))
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    paths.iter().filter_map(|p| layout::read_json(p)).collect()
}

impl Sweep {
    /// Reads the sweep in `dir`.
    pub fn load(dir: &Path) -> Result<Self, String> {
        let spec_path = dir.join(SPEC_FILE);
        let text = std::fs::read_to_string(&spec_path).map_err(|e| {
            format!(
                "SWEEP_DIR {}: no readable {SPEC_FILE} ({e}); is it a folder `mdrl sweep` made?",
                dir.display()
            )
        })?;
        let spec: SweepSpec = serde_json::from_str(&text)
            .map_err(|e| format!("SWEEP_DIR {}: {SPEC_FILE}: {e}", spec_path.display()))?;
        let mut groups = Vec::new();
        for named in &spec.configs {
            let mut runs = Vec::new();
            for &seed in &spec.seeds {
                let folder = layout::run_dir(dir, &named.name, seed);
                if !folder.is_dir() {
                    continue;
                }
                let metrics = RunDir::existing(&folder)
                    .and_then(|d| d.read_metrics())
                    .map_err(|e| format!("{}: {e}", folder.display()))?;
                runs.push(RunFiles {
                    seed,
                    metrics,
                    record: layout::read_json(&folder.join(layout::RUN_RECORD)),
                    choice: layout::read_json(&folder.join(layout::CHOICE)),
                    evaluations: evaluations_in(&folder),
                });
            }
            groups.push(Group {
                name: named.name.clone(),
                baseline: false,
                runs,
            });
        }
        for policy in &spec.baselines {
            let runs = spec
                .seeds
                .iter()
                .map(|&seed| RunFiles {
                    seed,
                    metrics: Vec::new(),
                    record: None,
                    choice: None,
                    evaluations: evaluations_in(&layout::baseline_dir(dir, policy, seed)),
                })
                .filter(|r| !r.evaluations.is_empty())
                .collect();
            groups.push(Group {
                name: policy.clone(),
                baseline: true,
                runs,
            });
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            spec,
            groups,
        })
    }
}
