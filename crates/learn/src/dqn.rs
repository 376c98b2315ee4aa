//! DQN with the short-term memory of stacked frames (paper section 2.2; Algorithm 1, lines
//! 28 to 41; SPEC section 8), read top to bottom: act ε-greedily, then on a sampled batch
//! regress Q(s, a) onto r + γ · max Q′(s′, ·) and move the target network softly.

use burn::nn::loss::{HuberLossConfig, MseLoss, Reduction};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use mdrl_core::{ConfigError, DiscreteAction, Rng};
use serde::{Deserialize, Serialize};

use crate::grad_clip::clip_by_global_norm;
use crate::init::seeded_init;
use crate::networks::{DqnNet, DqnNetConfig, state_input};
use crate::replay::Batch;
use crate::schedule::linear_schedule;
use crate::soft_update::soft_update;

/// The TD loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum TdLoss {
    /// Mean squared TD error, as in the paper (Algorithm 1, line 39).
    Mse,
    /// Huber (smooth L1) with δ = 1, less sensitive to large TD errors.
    Huber,
}

/// DQN hyperparameters; defaults from SPEC section 8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(default, deny_unknown_fields)]
pub struct DqnConfig {
    /// Adam learning rate (1e-3, the paper).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub learning_rate: f64,
    /// Discount γ (0.99).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, exclusive_maximum = 1.0))]
    pub gamma: f32,
    /// Transitions per update (32).
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 4096))]
    pub batch_size: usize,
    /// Soft target update rate τ (0.005).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub tau: f32,
    /// ε at the first step (1.0).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub epsilon_start: f32,
    /// ε after annealing (0.1).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub epsilon_end: f32,
    /// Steps over which ε falls linearly from start to end (50,000).
    #[cfg_attr(feature = "openapi", schema(minimum = 0))]
    pub epsilon_anneal_steps: u64,
    /// The TD loss (mse, as in the paper, or huber).
    pub loss: TdLoss,
    /// Double DQN targets (van Hasselt et al. 2016): the online network picks the next action
    /// and the target network values it, instead of the target's own max. The max of noisy
    /// estimates overrates actions, and here two of the three actions turn, so plain targets
    /// overrate turning. Off in the paper's presets; one more forward pass per update.
    pub double: bool,
    /// Clip each update's gradient to this global L2 norm (`crate::grad_clip`; SB3's DQN
    /// uses 10). 0, the default and every preset's, leaves it unclipped.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub max_grad_norm: f32,
    /// Multi-step returns (Sutton 1988; Rainbow, Hessel et al. 2018): regress onto
    /// r_k + γ r_k+1 + … + γ^(m−1) r_k+m−1 + γ^m max Q′(s_k+m, ·) with m this many steps, or
    /// fewer where the stream stops ([`crate::replay::Replay::sample_returns`]). A reward that
    /// comes a few steps after the choice that earned it (new floor entered after a turn) then
    /// reaches that choice in one update instead of n. 1, the paper's one-step target and
    /// every preset's, leaves the update as it was.
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 10))]
    pub n_step: usize,
    /// Mirror augmentation ([`crate::mirror`]): every second transition of each batch is learnt
    /// as its left–right mirror image (frames flipped, Left and Right swapped), so the one
    /// training room is learnt in its mirror image too. Off in every preset; off leaves the
    /// update as it was.
    pub mirror: bool,
    /// A dueling head (Wang et al. 2016; [`crate::networks::DqnNetConfig::dueling`]): the
    /// network values the state once and each action by its advantage over the others. Here
    /// the state's value (how open the room is ahead) is most of every Q value, and what new
    /// floor a turn leads to is a small difference between actions, which one output per
    /// action has to learn three times over. Off in every preset; off leaves the network the
    /// paper's.
    pub dueling: bool,
    /// Weight of the visit-band prediction loss (our extension; docs/DECISIONS.md, "Predicting
    /// the visit band"), 0 for none, as in every preset. Above 0 the network grows a second
    /// head on its FC 256 features that predicts, for each action, the visit band
    /// (`fusion.visit_rows`) of the frame that action leads to, and each update adds this
    /// weight times that prediction's mean squared error for the action taken to the TD loss.
    /// The band is in the input already, but Q is free to ignore it, and the trained weights
    /// did (a blinded band left their coverage as it was); a head that must predict where new
    /// floor lies after each action makes the shared features carry it (the auxiliary tasks of
    /// Jaderberg et al. 2017, UNREAL). Needs `fusion.visit_rows` above 0.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub band_prediction_weight: f32,
    /// A recurrent Q network (our extension; DRQN, Hausknecht and Stone 2015;
    /// [`crate::networks::DqnNetConfig::recurrent`]; docs/DECISIONS.md, "A recurrent Q
    /// network"): the layers up to FC 256 read each of the state's n frames alone and a GRU
    /// folds them, oldest to newest, into the features the Q values come from. The paper's
    /// first convolution mixes the n frames linearly in one 8 × 8 window, before the network
    /// has found anything in any of them; a recurrence first reads each frame and then
    /// combines what it found. The state stays the last n frames, so a policy still acts on
    /// its state alone, and the memory is as long as the frame stack's. Needs n of 2 or more.
    /// Off in every preset; off leaves the network the paper's.
    pub recurrent: bool,
    /// Prioritised replay's α (Schaul et al. 2016; [`crate::priorities`]; docs/DECISIONS.md,
    /// "Prioritised replay"): transitions are drawn in proportion to their last TD error to
    /// this power, so the few that enter new floor, whose errors are large, are learnt from
    /// more often than the many that drive along floor the robot has covered. 0, the default
    /// and every preset's, draws uniformly as the paper does; Schaul et al. use 0.6.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub priority_alpha: f32,
    /// Prioritised replay's β at the first update: each transition's squared TD error is
    /// weighed by (N · P(i))^−β over the batch's largest such weight, which undoes the bias of
    /// the prioritised draw in full at β = 1. It rises linearly to 1 by the run's last step,
    /// as Schaul et al. anneal it (0.4, theirs). Read only where `priority_alpha` is above 0.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub priority_beta: f32,
}

/// The most steps a multi-step return may take (`dqn.n_step`): Rainbow uses 3, and by 10
/// γ^n of the bootstrap is under 0.35 at γ = 0.9, so the target is mostly the behaviour's.
pub const MAX_N_STEP: usize = 10;

impl Default for DqnConfig {
    fn default() -> Self {
        Self {
            learning_rate: 1e-3,
            gamma: 0.99,
            batch_size: 32,
            tau: 0.005,
            epsilon_start: 1.0,
            epsilon_end: 0.1,
            epsilon_anneal_steps: 50_000,
            loss: TdLoss::Mse,
            double: false,
            max_grad_norm: 0.0,
            n_step: 1,
            mirror: false,
            dueling: false,
            band_prediction_weight: 0.0,
            recurrent: false,
            priority_alpha: 0.0,
            priority_beta: 0.4,
        }
    }
}

impl DqnConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(ConfigError::new(
                "learning_rate",
                format!("must be positive, got {}", self.learning_rate),
            ));
        }
        discount("gamma", self.gamma)?;
        unit_interval("tau", self.tau)?;
        unit_interval("epsilon_start", self.epsilon_start)?;
        unit_interval("epsilon_end", self.epsilon_end)?;
        if !(1..=4096).contains(&self.batch_size) {
            return Err(ConfigError::new(
                "batch_size",
                format!("must be from 1 to 4096, got {}", self.batch_size),
            ));
        }
        max_grad_norm("max_grad_norm", self.max_grad_norm)?;
        if !(1..=MAX_N_STEP).contains(&self.n_step) {
            return Err(ConfigError::new(
                "n_step",
                format!(
                    "must be from 1 (one-step targets) to {MAX_N_STEP}, got {}",
                    self.n_step
                ),
            ));
        }
        if !(self.band_prediction_weight.is_finite() && self.band_prediction_weight >= 0.0) {
            return Err(ConfigError::new(
                "band_prediction_weight",
                format!(
                    "must be 0 (no band prediction) or a positive weight, got {}",
                    self.band_prediction_weight
                ),
            ));
        }
        unit_interval("priority_alpha", self.priority_alpha)?;
        unit_interval("priority_beta", self.priority_beta)?;
        Ok(())
    }

    /// Whether transitions are drawn by priority (`priority_alpha` above 0).
    pub fn prioritised(&self) -> bool {
        self.priority_alpha > 0.0
    }

    /// Whether the network carries the band-prediction head (`band_prediction_weight` above 0).
    pub fn predicts_band(&self) -> bool {
        self.band_prediction_weight > 0.0
    }

    /// The shape of network these hyperparameters train, for states of `stack_frames` frames.
    pub fn net_config(&self, stack_frames: usize) -> DqnNetConfig {
        DqnNetConfig::new(stack_frames)
            .with_dueling(self.dueling)
            .with_band_head(self.predicts_band())
            .with_recurrent(self.recurrent)
    }

    /// ε at `step` (linear annealing, then constant).
    pub fn epsilon(&self, step: u64) -> f32 {
        linear_schedule(
            self.epsilon_start,
            self.epsilon_end,
            self.epsilon_anneal_steps,
            step,
        )
    }
}

/// A gradient-norm bound: 0 (off) or a positive, finite norm.
pub(crate) fn max_grad_norm(field: &str, value: f32) -> Result<(), ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!("must be 0 (no clipping) or a positive norm, got {value}"),
        ))
    }
}

/// A discount γ in [0, 1). The paper's task never ends (learning never resets the robot), so
/// with γ = 1 the returns have no bound and Q grows without limit.
pub(crate) fn discount(field: &str, value: f32) -> Result<(), ConfigError> {
    if (0.0..1.0).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!(
                "must be within [0, 1) (a task that never ends has unbounded returns at 1), got {value}"
            ),
        ))
    }
}

pub(crate) fn unit_interval(field: &str, value: f32) -> Result<(), ConfigError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!("must be within [0, 1], got {value}"),
        ))
    }
}

/// What one update's losses were.
#[derive(Debug, Clone, PartialEq)]
pub struct DqnLosses {
    /// The TD loss (Algorithm 1, line 39).
    pub td: f32,
    /// The band head's mean squared error, before its weight; `None` without the head.
    pub band: Option<f32>,
    /// Each transition's TD error y − Q(s, a), in batch order, for prioritised replay's new
    /// priorities; empty for a batch without importance weights (a uniform draw).
    pub td_errors: Vec<f32>,
}

/// The band the head predicted for each row's taken action: `[batch, actions, 80]` and
/// `[batch, 1]` action indices to `[batch, 80]`.
fn taken_band(band: Tensor<3>, taken: Tensor<2, Int>) -> Tensor<2> {
    let [batch, _, columns] = band.dims();
    let index = taken
        .reshape([batch, 1, 1])
        .repeat_dim(2, columns)
        .autodiff();
    band.gather(1, index).reshape([batch, columns])
}

/// The visit band of each state's newest frame, `[batch, n, 60, 80]` to `[batch, 80]`: its top
/// row, which [`mdrl_core::visit_band`] writes (every band row holds the same values).
fn next_band(next_states: Tensor<4>) -> Tensor<2> {
    let [batch, _, _, columns] = next_states.dims();
    next_states
        .narrow(1, 0, 1)
        .narrow(2, 0, 1)
        .reshape([batch, columns])
}

/// The DQN agent: online and target networks and the online network's optimiser.
pub struct DqnAgent {
    config: DqnConfig,
    stack_frames: usize,
    /// The device gradients are taken on (the plain device with autodiff).
    train_device: Device,
    /// The device of the target network and of inference.
    device: Device,
    online: DqnNet,
    target: DqnNet,
    optimizer: ModuleOptimizer,
    /// One pass or two halves at once per update ([`crate::data_parallel`]).
    halves: crate::data_parallel::Halves,
}

impl DqnAgent {
    /// A fresh agent for states of `stack_frames` frames; the target starts as a copy of the
    /// online network (Algorithm 1, line 30). `device` is a plain device (no autodiff).
    /// Weights are drawn from `init_rng` ([`crate::init::seeded_init`]).
    pub fn new(
        config: DqnConfig,
        stack_frames: usize,
        device: &Device,
        init_rng: &mut Rng,
    ) -> Self {
        let train_device = device.clone().autodiff();
        let online = seeded_init(
            config.net_config(stack_frames).init(&train_device),
            init_rng,
        );
        let target = online.valid();
        Self {
            config,
            stack_frames,
            train_device,
            device: device.clone(),
            online,
            target,
            optimizer: crate::fused_adam::adam(),
            halves: crate::data_parallel::Halves::for_device(device),
        }
    }

    /// The hyperparameters.
    pub fn config(&self) -> &DqnConfig {
        &self.config
    }

    /// Q values of one state (`[n, 60, 80]` floats), in action order Left, Right, Forward.
    pub fn q_values(&self, state: &[f32]) -> [f32; 3] {
        q_values(&self.online.valid(), state, self.stack_frames, &self.device)
    }

    /// ε-greedy action (Algorithm 1, line 33), with the Q values it was chosen from.
    pub fn act(&self, state: &[f32], epsilon: f32, rng: &mut Rng) -> (DiscreteAction, [f32; 3]) {
        let q = self.q_values(state);
        (explore(q, epsilon, rng), q)
    }

    /// One gradient step on `batch` (Algorithm 1, lines 38 to 40); returns its losses. On flex
    /// the batch's two halves take their gradients at once, one per core, and the step applies
    /// their sum ([`crate::data_parallel`]).
    pub fn learn(&mut self, batch: &mut Batch) -> DqnLosses {
        let size = batch.size;
        let (states, next_states) =
            batch.take_states(self.stack_frames, &self.device, &self.device);
        let actions: Vec<i64> = batch.actions.iter().map(|a| a[0] as i64).collect();
        let actions =
            Tensor::<2, Int>::from_data(TensorData::new(actions, [size, 1]), &self.device);
        let rewards = Tensor::<2>::from_data(
            TensorData::new(batch.rewards.clone(), [size, 1]),
            &self.device,
        );
        let closed = forward_closed_offsets(&batch.next_forward_closed, &self.device);
        // γ^m of each bootstrap where the batch holds multi-step returns (`n_step`), else γ.
        let discounts = (!batch.discounts.is_empty()).then(|| {
            Tensor::<2>::from_data(
                TensorData::new(batch.discounts.clone(), [size, 1]),
                &self.device,
            )
        });

        // Prioritised replay's importance weights ([`crate::priorities`]), where the batch has
        // them: each squared error is weighed before the mean.
        let weights = (!batch.weights.is_empty()).then(|| {
            Tensor::<2>::from_data(
                TensorData::new(batch.weights.clone(), [size, 1]),
                &self.device,
            )
        });

        let parts = self.halves.parts(size);
        let split = parts.len() > 1;
        let (online, target, config) = (&self.online, &self.target, &self.config);
        let losses = self.halves.run(parts.len(), |k| {
            let rows = parts[k].clone();
            let part = |t: &Tensor<2>| t.clone().narrow(0, rows.start, rows.len());
            let online = if split {
                crate::data_parallel::fresh_leaves(online)
            } else {
                online.clone()
            };
            let next_states = next_states.clone().narrow(0, rows.start, rows.len());
            let states = states.clone().narrow(0, rows.start, rows.len()).autodiff();
            // The band head's targets: the band of s′'s newest frame (with multi-step returns,
            // the band m steps on).
            let band_targets = config
                .predicts_band()
                .then(|| next_band(next_states.clone()).autodiff());

            // y = r + γ max_a Q′(s′, a): no terminal states, learning never resets (section
            // 3.2). Double DQN: y = r + γ Q′(s′, argmax_a Q(s′, a)). Where the bumper shield
            // closes Forward in s′, the max leaves it out. With multi-step returns r is the
            // discounted sum of m rewards, s′ is m steps on and γ is γ^m.
            let open_only = |q: Tensor<2>| match &closed {
                Some(offsets) => q + part(offsets),
                None => q,
            };
            let next_q = if config.double {
                let best = open_only(online.valid().forward(next_states.clone())).argmax(1); // [part, 1]
                target.forward(next_states).gather(1, best)
            } else {
                open_only(target.forward(next_states)).max_dim(1) // [part, 1]
            };
            let discounted = match &discounts {
                Some(discounts) => next_q * part(discounts),
                None => next_q.mul_scalar(config.gamma),
            };
            let targets = (part(&rewards) + discounted).autodiff();
            let taken = actions.clone().narrow(0, rows.start, rows.len());
            let (q, band) = online.forward_with_band(states);
            let q_taken = q.gather(1, taken.clone().autodiff()); // [part, 1]
            let (td_loss, td_errors) = match &weights {
                None => {
                    let loss = match config.loss {
                        TdLoss::Mse => MseLoss::new().forward(q_taken, targets, Reduction::Mean),
                        TdLoss::Huber => HuberLossConfig::new(1.0).init().forward(
                            q_taken,
                            targets,
                            Reduction::Mean,
                        ),
                    };
                    (loss, Vec::new())
                }
                Some(weights) => {
                    let errors = targets.clone() - q_taken.clone();
                    let td_errors = errors.clone().into_data().try_to_vec::<f32>();
                    let per_row = match config.loss {
                        TdLoss::Mse => errors.powi_scalar(2),
                        TdLoss::Huber => HuberLossConfig::new(1.0).init().forward_residuals(errors),
                    };
                    let loss = (per_row * part(weights).autodiff()).mean();
                    (loss, td_errors.expect("f32 errors"))
                }
            };
            // The band head's error on the band the taken action led to.
            let band_loss = band.zip(band_targets).map(|(band, targets)| {
                MseLoss::new().forward(taken_band(band, taken), targets, Reduction::Mean)
            });
            let weight = rows.len() as f32 / size as f32;
            let td_value = td_loss.clone().into_scalar::<f32>();
            let (loss, band_value) = match band_loss {
                Some(band_loss) => {
                    let band_value = band_loss.clone().into_scalar::<f32>();
                    (
                        td_loss + band_loss.mul_scalar(config.band_prediction_weight),
                        Some(band_value),
                    )
                }
                None => (td_loss, None),
            };
            (
                weight,
                (td_value, band_value, td_errors),
                GradientsParams::from_grads(loss.backward(), &online),
            )
        });
        let td = losses
            .iter()
            .map(|(weight, (td, _, _), _)| weight * td)
            .sum();
        let band = losses
            .iter()
            .map(|(weight, (_, band, _), _)| band.map(|band| weight * band))
            .sum();
        let mut td_errors = Vec::new();
        let mut grads = crate::data_parallel::weighted_sum(
            &self.online,
            losses
                .into_iter()
                .map(|(weight, (_, _, errors), grads)| {
                    td_errors.extend(errors);
                    (weight, grads)
                })
                .collect(),
        );
        clip_by_global_norm(&self.online, &mut grads, self.config.max_grad_norm);
        // The optimiser and the soft update write the weights in place when nothing else holds
        // their buffers, so each gets the net itself, not a clone of it (a clone would make
        // flex copy every buffer first); a net of other buffers stands in meanwhile.
        let online = std::mem::replace(&mut self.online, self.target.clone());
        self.online = self
            .optimizer
            .step(self.config.learning_rate, online, grads);
        let target = std::mem::replace(&mut self.target, self.online.valid());
        self.target = soft_update(target, &self.online.valid(), self.config.tau);
        DqnLosses {
            td,
            band,
            td_errors,
        }
    }

    /// Runs the updates in one pass over the whole batch (`false`) or as two halves at once
    /// (`true`, flex's default): for comparing the two (tests, the bench).
    pub fn set_split(&mut self, split: bool) {
        self.halves = crate::data_parallel::Halves::new(split);
    }

    /// The online network, as trained.
    pub fn online(&self) -> &DqnNet {
        &self.online
    }

    /// The target network.
    pub fn target(&self) -> &DqnNet {
        &self.target
    }

    /// The optimiser (for checkpoints).
    pub fn optimizer(&self) -> &ModuleOptimizer {
        &self.optimizer
    }

    /// Replaces networks and optimiser state, as read from a checkpoint.
    pub fn restore(&mut self, online: DqnNet, target: DqnNet, optimizer: ModuleOptimizer) {
        self.online = trainable(self.blank_network(&self.train_device), &online);
        self.target = target.valid();
        self.optimizer = optimizer;
    }

    /// Starts from trained weights: online and target become `net`, the optimiser starts afresh.
    pub fn start_from(&mut self, net: DqnNet) {
        self.target = net.valid();
        self.online = trainable(self.blank_network(&self.train_device), &net);
        self.optimizer = crate::fused_adam::adam();
    }

    /// A blank network of this agent's shape on `device`, to load records into.
    pub fn blank_network(&self, device: &Device) -> DqnNet {
        self.config.net_config(self.stack_frames).init(device)
    }
}

/// `blank` (made on the training device) with the parameter values of `trained`: a module whose
/// leaves take gradients, which a module loaded on a plain device and moved over would not.
pub(crate) fn trainable<M: Module>(blank: M, trained: &M) -> M {
    blank.load_record(trained.clone().into_record())
}

/// The action with the largest Q value (the first on ties).
pub fn greedy(q: [f32; 3]) -> DiscreteAction {
    let mut best = 0;
    for i in 1..3 {
        if q[i] > q[best] {
            best = i;
        }
    }
    DiscreteAction::ALL[best]
}

/// The ε-greedy choice (Algorithm 1, line 33) from Q values computed anywhere: by
/// [`DqnAgent::act`], or by the same weights on another device (the browser's WebGPU).
pub fn explore(q: [f32; 3], epsilon: f32, rng: &mut Rng) -> DiscreteAction {
    if rng.next_f32() < epsilon {
        DiscreteAction::ALL[rng.below(3) as usize]
    } else {
        greedy(q)
    }
}

/// A `[batch, 3]` tensor that takes Forward out of a max where `closed` says so (a large
/// negative offset there, 0 elsewhere), or `None` when nothing is closed.
fn forward_closed_offsets(closed: &[bool], device: &Device) -> Option<Tensor<2>> {
    if !closed.contains(&true) {
        return None;
    }
    let forward = DiscreteAction::Forward.index();
    let offsets: Vec<f32> = closed
        .iter()
        .flat_map(|&c| (0..3).map(move |a| if c && a == forward { -1.0e9 } else { 0.0 }))
        .collect();
    Some(Tensor::<2>::from_data(
        TensorData::new(offsets, [closed.len(), 3]),
        device,
    ))
}

/// [`explore`] with the actions `closed` marks (in Q order) taken out of the choice: the
/// greedy action is the best of the open ones, and ε's random action is drawn from them
/// (`actions.turn_commit_steps`, `actions.bumper_shield`). At least one must be open.
pub fn explore_without(
    q: [f32; 3],
    closed: [bool; 3],
    epsilon: f32,
    rng: &mut Rng,
) -> DiscreteAction {
    choose_without(q, closed, epsilon, rng).action
}

/// One ε-greedy decision and how it came about: the action taken, the best open action by Q,
/// and whether ε's draw picked the action (it may pick the best one too).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Choice {
    /// The action taken.
    pub action: DiscreteAction,
    /// The open action with the largest Q value (the first on ties): the greedy choice.
    pub best: DiscreteAction,
    /// Whether ε's draw chose `action`.
    pub random: bool,
}

/// [`explore_without`], saying how the action came about (for traces: `mdrl eval --trace`).
/// It draws from `rng` exactly as [`explore`] does when nothing is closed (one uniform draw
/// against ε, then one of the open actions), so a run's actions do not depend on which is
/// called.
pub fn choose_without(q: [f32; 3], closed: [bool; 3], epsilon: f32, rng: &mut Rng) -> Choice {
    let open: Vec<DiscreteAction> = DiscreteAction::ALL
        .into_iter()
        .filter(|a| !closed[a.index()])
        .collect();
    assert!(!open.is_empty(), "at least one action stays open");
    let mut best = open[0];
    for &a in &open[1..] {
        if q[a.index()] > q[best.index()] {
            best = a;
        }
    }
    if rng.next_f32() < epsilon {
        let action = open[rng.below(open.len() as u32) as usize];
        Choice {
            action,
            best,
            random: true,
        }
    } else {
        Choice {
            action: best,
            best,
            random: false,
        }
    }
}

/// Q values of one state through `net` on `device`.
pub fn q_values(net: &DqnNet, state: &[f32], stack_frames: usize, device: &Device) -> [f32; 3] {
    let q: Vec<f32> = net
        .forward(state_input(state, stack_frames, device))
        .into_data()
        .try_into_vec::<f32>()
        .expect("f32 output");
    [q[0], q[1], q[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_actions_are_never_chosen_greedily_or_at_random() {
        let q = [3.0, 1.0, 5.0]; // Forward best, then Left
        let mut rng = Rng::new(7);
        assert_eq!(
            explore_without(q, [false; 3], 0.0, &mut rng),
            DiscreteAction::Forward
        );
        assert_eq!(
            explore_without(q, [false, false, true], 0.0, &mut rng),
            DiscreteAction::Left
        );
        assert_eq!(
            explore_without(q, [true, false, true], 0.0, &mut rng),
            DiscreteAction::Right
        );
        let mut seen = [0; 3];
        for _ in 0..300 {
            seen[explore_without(q, [true, false, false], 1.0, &mut rng).index()] += 1;
        }
        assert_eq!(seen[0], 0, "Left is closed");
        assert!(
            seen[1] > 100 && seen[2] > 100,
            "the open two are drawn alike: {seen:?}"
        );
    }

    #[test]
    fn a_choice_says_how_it_came_about_and_draws_as_explore_does() {
        // The same draws as `explore` with nothing closed, so a traced drive is the drive.
        let (mut a, mut b) = (Rng::new(11), Rng::new(11));
        let mut random = 0;
        for i in 0..2_000 {
            let q = [(i % 7) as f32, (i % 5) as f32, (i % 3) as f32 * 2.0];
            let choice = choose_without(q, [false; 3], 0.3, &mut a);
            assert_eq!(choice.action, explore(q, 0.3, &mut b), "draw {i}");
            assert_eq!(choice.best, greedy(q), "draw {i}");
            if choice.random {
                random += 1;
            } else {
                assert_eq!(choice.action, choice.best, "draw {i}");
            }
        }
        assert!((500..700).contains(&random), "about 0.3 of 2,000: {random}");
        // The best open action, where the best of all is closed.
        let choice = choose_without([3.0, 1.0, 5.0], [false, false, true], 0.0, &mut a);
        assert_eq!(
            (choice.action, choice.best, choice.random),
            (DiscreteAction::Left, DiscreteAction::Left, false)
        );
        let choice = choose_without([3.0, 1.0, 5.0], [false, false, true], 1.0, &mut a);
        assert!(choice.random && choice.best == DiscreteAction::Left);
    }

    #[test]
    fn the_target_max_leaves_forward_out_only_where_it_is_closed() {
        let device = crate::cpu_device();
        assert!(forward_closed_offsets(&[false, false], &device).is_none());
        let offsets = forward_closed_offsets(&[false, true], &device).unwrap();
        let q = Tensor::<2>::from_data(
            TensorData::new(vec![1.0f32, 2.0, 9.0, 1.0, 2.0, 9.0], [2, 3]),
            &device,
        );
        let best: Vec<f32> = (q.clone() + offsets.clone())
            .max_dim(1)
            .into_data()
            .try_into_vec()
            .unwrap();
        assert_eq!(
            best,
            vec![9.0, 2.0],
            "Forward's 9 counts only in the open state"
        );
        let argmax: Vec<i64> = (q + offsets).argmax(1).into_data().iter::<i64>().collect();
        assert_eq!(argmax, vec![2, 1]);
    }
}
