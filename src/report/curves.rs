//! Learning curves over seeds (the paper's Figures 7 and 8): at each metrics window, the mean of
//! the training seeds that reached it, with a 95 % bootstrap band over the seeds.

use mdrl_core::Rng;
use mdrl_learn::MetricRecord;

use super::load::Group;
use crate::stats::{self, Estimate};

/// A metric drawn as a curve.
#[derive(Debug, Clone, Copy)]
pub struct CurveMetric {
    /// Its file name part and CSV column (`reward_window`).
    pub key: &'static str,
    /// Its title on the chart.
    pub title: &'static str,
    /// Its value in one record.
    pub value: fn(&MetricRecord) -> f32,
}

/// The curves of a report: both panels of the paper's Figure 7, then what shows exploration.
pub const CURVE_METRICS: [CurveMetric; 5] = [
    CurveMetric {
        key: "reward_window",
        title: "reward summed per window (paper Fig. 7 and 8, right)",
        value: |r| r.reward_window,
    },
    CurveMetric {
        key: "reward_mean",
        title: "mean reward per step since the start (paper Fig. 7, left)",
        value: |r| r.reward_mean,
    },
    CurveMetric {
        key: "coverage",
        title: "coverage of the training world so far (% of free floor)",
        value: |r| r.coverage,
    },
    CurveMetric {
        key: "collisions_per_1k",
        title: "collisions per 1,000 steps in the window",
        value: |r| r.collisions_per_1k,
    },
    CurveMetric {
        key: "turn_fraction",
        title: "share of the window's steps that turned",
        value: |r| r.turn_fraction,
    },
];

/// One window of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// The window's last step.
    pub step: u64,
    /// Training seeds that reached it.
    pub runs: usize,
    /// Their mean, with its bootstrap band.
    pub estimate: Estimate,
}

/// The curve of `metric` over a group's runs.
pub fn curve(group: &Group, metric: CurveMetric, rng: &mut Rng) -> Vec<CurvePoint> {
    let mut steps: Vec<u64> = group
        .runs
        .iter()
        .flat_map(|run| run.metrics.iter().map(|r| r.step))
        .collect();
    steps.sort_unstable();
    steps.dedup();
    steps
        .into_iter()
        .map(|step| {
            let values: Vec<f64> = group
                .runs
                .iter()
                .filter_map(|run| run.metrics.iter().find(|r| r.step == step))
                .map(|r| f64::from((metric.value)(r)))
                .collect();
            CurvePoint {
                step,
                runs: values.len(),
                estimate: stats::bootstrap(&values, stats::mean, rng),
            }
        })
        .collect()
}
