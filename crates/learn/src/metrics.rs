//! Training metrics with stable names, the same in the run directory's `metrics.jsonl`, the
//! server's API and SSE events, and the charts. One record per window of steps: 500 for DQN
//! and 100 for DDPG, the windows of the paper's Figures 7 and 8.

use serde::{Deserialize, Serialize};

/// The stable metric names.
pub mod names {
    /// Steps taken when the record was written (the window's last step).
    pub const STEP: &str = "step";
    /// Mean reward per step over the window.
    pub const REWARD: &str = "charts/reward";
    /// Mean reward per step since the run started (paper Fig. 7, left).
    pub const REWARD_MEAN: &str = "charts/reward_mean";
    /// Reward summed over the window (paper Fig. 7 and 8, right).
    pub const REWARD_WINDOW: &str = "charts/reward_window";
    /// Share of the free floor covered so far, percent.
    pub const COVERAGE: &str = "charts/coverage";
    /// Collisions per 1,000 steps over the window.
    pub const COLLISIONS_PER_1K: &str = "charts/collisions_per_1k";
    /// Fraction of the window's steps that turned.
    pub const TURN_FRACTION: &str = "charts/turn_fraction";
    /// Distance travelled since the run started, metres.
    pub const DISTANCE: &str = "charts/distance_m";
    /// Steps per second over the window.
    pub const SPS: &str = "charts/SPS";
    /// Exploration ε (DQN) or noise σ (DDPG) at the window's end.
    pub const EPSILON: &str = "charts/epsilon";
    /// Mean TD loss of the window's updates (the critic's for DDPG).
    pub const TD_LOSS: &str = "losses/td_loss";
    /// Mean actor loss of the window's updates (DDPG only).
    pub const ACTOR_LOSS: &str = "losses/actor_loss";
    /// Mean band-prediction loss of the window's updates, before its weight (a DQN with
    /// `dqn.band_prediction_weight` above 0 only; a record leaves it out otherwise).
    pub const BAND_LOSS: &str = "losses/band_loss";

    /// Every name, in the order of a record's fields (the columns of a CSV export).
    pub const ALL: [&str; 13] = [
        STEP,
        REWARD,
        REWARD_MEAN,
        REWARD_WINDOW,
        COVERAGE,
        COLLISIONS_PER_1K,
        TURN_FRACTION,
        DISTANCE,
        SPS,
        EPSILON,
        TD_LOSS,
        ACTOR_LOSS,
        BAND_LOSS,
    ];
}

/// One line of `metrics.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct MetricRecord {
    /// See [`names::STEP`].
    pub step: u64,
    /// See [`names::REWARD`].
    #[serde(rename = "charts/reward")]
    pub reward: f32,
    /// See [`names::REWARD_MEAN`].
    #[serde(rename = "charts/reward_mean")]
    pub reward_mean: f32,
    /// See [`names::REWARD_WINDOW`].
    #[serde(rename = "charts/reward_window")]
    pub reward_window: f32,
    /// See [`names::COVERAGE`].
    #[serde(rename = "charts/coverage")]
    pub coverage: f32,
    /// See [`names::COLLISIONS_PER_1K`].
    #[serde(rename = "charts/collisions_per_1k")]
    pub collisions_per_1k: f32,
    /// See [`names::TURN_FRACTION`].
    #[serde(rename = "charts/turn_fraction")]
    pub turn_fraction: f32,
    /// See [`names::DISTANCE`].
    #[serde(rename = "charts/distance_m")]
    pub distance_m: f32,
    /// See [`names::SPS`].
    #[serde(rename = "charts/SPS")]
    pub sps: f32,
    /// See [`names::EPSILON`].
    #[serde(rename = "charts/epsilon")]
    pub epsilon: f32,
    /// See [`names::TD_LOSS`]; absent before learning starts.
    #[serde(rename = "losses/td_loss")]
    pub td_loss: Option<f32>,
    /// See [`names::ACTOR_LOSS`]; absent for DQN and before learning starts.
    #[serde(rename = "losses/actor_loss")]
    pub actor_loss: Option<f32>,
    /// See [`names::BAND_LOSS`]; left out of the record where absent, so the records of runs
    /// without the band head read as they always have.
    #[serde(
        rename = "losses/band_loss",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub band_loss: Option<f32>,
}

/// Sums over the current window and over the whole run, from which records are made.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricAccumulator {
    window_steps: u64,
    window_reward: f64,
    window_collisions: u64,
    window_turns: u64,
    td_loss_sum: f64,
    td_losses: u64,
    actor_loss_sum: f64,
    actor_losses: u64,
    // Absent from the checkpoints of runs saved before the band head existed.
    #[serde(default)]
    band_loss_sum: f64,
    #[serde(default)]
    band_losses: u64,
    total_reward: f64,
    total_steps: u64,
    window_started_s: Option<f64>,
}

/// What happened in one step, for the accumulator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSample {
    /// The step's reward.
    pub reward: f32,
    /// Whether its move collided.
    pub collided: bool,
    /// Whether its action turned.
    pub turned: bool,
    /// The TD (critic) loss of its update, if it learned.
    pub td_loss: Option<f32>,
    /// The actor loss of its update, if any.
    pub actor_loss: Option<f32>,
    /// The band-prediction loss of its update, if the network has the band head.
    pub band_loss: Option<f32>,
}

/// Run-wide values read from the body and the agent when a record is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    /// Steps taken so far.
    pub step: u64,
    /// Coverage so far, 0 to 1.
    pub coverage: f32,
    /// Distance so far, metres.
    pub distance_m: f32,
    /// ε or σ now.
    pub epsilon: f32,
    /// The caller's clock, seconds.
    pub now_s: f64,
}

impl MetricAccumulator {
    /// Adds one step.
    pub fn add(&mut self, sample: StepSample, now_s: f64) {
        self.window_started_s.get_or_insert(now_s);
        self.window_steps += 1;
        self.window_reward += f64::from(sample.reward);
        self.window_collisions += u64::from(sample.collided);
        self.window_turns += u64::from(sample.turned);
        if let Some(loss) = sample.td_loss {
            self.td_loss_sum += f64::from(loss);
            self.td_losses += 1;
        }
        if let Some(loss) = sample.actor_loss {
            self.actor_loss_sum += f64::from(loss);
            self.actor_losses += 1;
        }
        if let Some(loss) = sample.band_loss {
            self.band_loss_sum += f64::from(loss);
            self.band_losses += 1;
        }
        self.total_reward += f64::from(sample.reward);
        self.total_steps += 1;
    }

    /// Steps in the current window.
    pub fn window_steps(&self) -> u64 {
        self.window_steps
    }

    /// Closes the window: the record of its steps, and a fresh window.
    pub fn finish_window(&mut self, snapshot: Snapshot) -> MetricRecord {
        let steps = self.window_steps.max(1) as f64;
        let seconds = snapshot.now_s - self.window_started_s.unwrap_or(snapshot.now_s);
        let mean = |sum: f64, n: u64| (n > 0).then(|| (sum / n as f64) as f32);
        let record = MetricRecord {
            step: snapshot.step,
            reward: (self.window_reward / steps) as f32,
            reward_mean: (self.total_reward / self.total_steps.max(1) as f64) as f32,
            reward_window: self.window_reward as f32,
            coverage: 100.0 * snapshot.coverage,
            collisions_per_1k: (1000.0 * self.window_collisions as f64 / steps) as f32,
            turn_fraction: (self.window_turns as f64 / steps) as f32,
            distance_m: snapshot.distance_m,
            sps: if seconds > 0.0 {
                (self.window_steps as f64 / seconds) as f32
            } else {
                0.0
            },
            epsilon: snapshot.epsilon,
            td_loss: mean(self.td_loss_sum, self.td_losses),
            actor_loss: mean(self.actor_loss_sum, self.actor_losses),
            band_loss: mean(self.band_loss_sum, self.band_losses),
        };
        let (total_reward, total_steps) = (self.total_reward, self.total_steps);
        *self = Self {
            total_reward,
            total_steps,
            window_started_s: Some(snapshot.now_s),
            ..Self::default()
        };
        record
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_sums_and_averages_its_steps() {
        let mut acc = MetricAccumulator::default();
        for i in 0..10 {
            let sample = StepSample {
                reward: 1.0 + i as f32,
                collided: i == 3,
                turned: i % 2 == 0,
                td_loss: (i >= 5).then_some(2.0),
                actor_loss: None,
                band_loss: (i >= 8).then_some(0.5 * i as f32),
            };
            acc.add(sample, i as f64 * 0.5);
        }
        let snapshot = Snapshot {
            step: 10,
            coverage: 0.25,
            distance_m: 3.0,
            epsilon: 0.9,
            now_s: 5.0,
        };
        let record = acc.finish_window(snapshot);
        assert_eq!(record.reward_window, 55.0);
        assert_eq!(record.reward, 5.5);
        assert_eq!(record.collisions_per_1k, 100.0);
        assert_eq!(record.turn_fraction, 0.5);
        assert_eq!(record.coverage, 25.0);
        assert_eq!(record.td_loss, Some(2.0));
        assert_eq!(record.actor_loss, None);
        assert_eq!(record.band_loss, Some(4.25), "the mean of 4.0 and 4.5");
        assert_eq!(record.sps, 2.0, "10 steps in 5 s");
        // The running mean carries over; the window starts afresh.
        acc.add(
            StepSample {
                reward: 0.0,
                collided: false,
                turned: false,
                td_loss: None,
                actor_loss: None,
                band_loss: None,
            },
            6.0,
        );
        let next = acc.finish_window(Snapshot {
            step: 11,
            now_s: 6.0,
            ..snapshot
        });
        assert_eq!(next.reward_window, 0.0);
        assert_eq!(next.reward_mean, 5.0, "55 over 11 steps");
        assert_eq!(next.band_loss, None, "the window's sums start afresh");
    }

    #[test]
    fn records_use_the_stable_names() {
        let mut acc = MetricAccumulator::default();
        acc.add(
            StepSample {
                reward: 1.0,
                collided: false,
                turned: false,
                td_loss: None,
                actor_loss: None,
                band_loss: None,
            },
            0.0,
        );
        let json = serde_json::to_value(acc.finish_window(Snapshot {
            step: 1,
            coverage: 0.0,
            distance_m: 0.0,
            epsilon: 1.0,
            now_s: 0.0,
        }))
        .unwrap();
        let keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        // The band loss is left out where there is none; every other name is there.
        assert_eq!(keys.len(), names::ALL.len() - 1, "{json}");
        for name in names::ALL {
            assert_eq!(
                json.get(name).is_some(),
                name != names::BAND_LOSS,
                "{name} in {json}"
            );
        }
    }
}
