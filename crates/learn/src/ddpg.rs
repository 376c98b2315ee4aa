//! Pixel DDPG for continuous actions (paper section 2.3; Algorithm 1, lines 42 to 59; SPEC
//! section 8), read top to bottom: act with the actor plus Gaussian noise, then on a sampled
//! batch regress the critic onto r + γ · Q′(s′, μ′(s′)), push the actor up the critic's
//! gradient (paper eq. 4), and move both target networks softly.

use burn::nn::loss::{MseLoss, Reduction};
use burn::optim::{GradientsParams, ModuleOptimizer};
use std::ops::Range;

use burn::prelude::*;
use mdrl_core::{ConfigError, ContinuousAction, DiscreteAction, Rng};
use serde::{Deserialize, Serialize};

use crate::dqn::{trainable, unit_interval};
use crate::grad_clip::clip_by_global_norm;
use crate::init::seeded_init;
use crate::networks::{Actor, ActorConfig, Critic, CriticConfig, state_input};
use crate::replay::Batch;
use crate::soft_update::soft_update;

/// DDPG hyperparameters; defaults from SPEC section 8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(default, deny_unknown_fields)]
pub struct DdpgConfig {
    /// Adam learning rate of the actor (1e-4, the DDPG paper).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub actor_learning_rate: f64,
    /// Adam learning rate of the critic (1e-3).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub critic_learning_rate: f64,
    /// Discount γ (0.99).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, exclusive_maximum = 1.0))]
    pub gamma: f32,
    /// Transitions per update (64).
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 4096))]
    pub batch_size: usize,
    /// Soft target update rate τ (0.005).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub tau: f32,
    /// σ of the Gaussian exploration noise added to each action component (0.2, the paper).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub noise_sigma: f32,
    /// Clip the critic's and the actor's gradients each to this global L2 norm
    /// (`crate::grad_clip`). 0, the default and every preset's, leaves them unclipped.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub max_grad_norm: f32,
}

impl Default for DdpgConfig {
    fn default() -> Self {
        Self {
            actor_learning_rate: 1e-4,
            critic_learning_rate: 1e-3,
            gamma: 0.99,
            batch_size: 64,
            tau: 0.005,
            noise_sigma: 0.2,
            max_grad_norm: 0.0,
        }
    }
}

impl DdpgConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (field, lr) in [
            ("actor_learning_rate", self.actor_learning_rate),
            ("critic_learning_rate", self.critic_learning_rate),
        ] {
            if !(lr.is_finite() && lr > 0.0) {
                return Err(ConfigError::new(
                    field,
                    format!("must be positive, got {lr}"),
                ));
            }
        }
        crate::dqn::discount("gamma", self.gamma)?;
        crate::dqn::max_grad_norm("max_grad_norm", self.max_grad_norm)?;
        unit_interval("tau", self.tau)?;
        if !(self.noise_sigma.is_finite() && self.noise_sigma >= 0.0) {
            return Err(ConfigError::new(
                "noise_sigma",
                format!("must be ≥ 0, got {}", self.noise_sigma),
            ));
        }
        if !(1..=4096).contains(&self.batch_size) {
            return Err(ConfigError::new(
                "batch_size",
                format!("must be from 1 to 4096, got {}", self.batch_size),
            ));
        }
        Ok(())
    }
}

/// The DDPG agent: actor and critic, their targets and their optimisers.
pub struct DdpgAgent {
    config: DdpgConfig,
    stack_frames: usize,
    train_device: Device,
    device: Device,
    actor: Actor,
    critic: Critic,
    actor_target: Actor,
    critic_target: Critic,
    actor_optimizer: ModuleOptimizer,
    critic_optimizer: ModuleOptimizer,
    /// One pass or two halves at once per update ([`crate::data_parallel`]).
    halves: crate::data_parallel::Halves,
}

impl DdpgAgent {
    /// A fresh agent; targets start as copies (Algorithm 1, line 45). `device` is plain.
    /// Weights are drawn from `init_rng` ([`crate::init::seeded_init`]).
    pub fn new(
        config: DdpgConfig,
        stack_frames: usize,
        device: &Device,
        init_rng: &mut Rng,
    ) -> Self {
        let train_device = device.clone().autodiff();
        let actor = seeded_init(
            ActorConfig::new()
                .with_stack_frames(stack_frames)
                .init(&train_device),
            init_rng,
        );
        let critic = seeded_init(
            CriticConfig::new()
                .with_stack_frames(stack_frames)
                .init(&train_device),
            init_rng,
        );
        Self {
            config,
            stack_frames,
            device: device.clone(),
            actor_target: actor.valid(),
            critic_target: critic.valid(),
            actor,
            critic,
            train_device,
            actor_optimizer: crate::fused_adam::adam(),
            critic_optimizer: crate::fused_adam::adam(),
            halves: crate::data_parallel::Halves::for_device(device),
        }
    }

    /// The hyperparameters.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }

    /// μ(s) for one state, without noise.
    pub fn policy(&self, state: &[f32]) -> ContinuousAction {
        actor_action(&self.actor.valid(), state, self.stack_frames, &self.device)
    }

    /// μ(s) + N(0, σ²) on each component, clipped to its range (Algorithm 1, line 48), with the
    /// noiseless action.
    pub fn act(
        &self,
        state: &[f32],
        sigma: f32,
        rng: &mut Rng,
    ) -> (ContinuousAction, ContinuousAction) {
        let clean = self.policy(state);
        (explore(clean, sigma, rng), clean)
    }

    /// One update of critic and actor on `batch`; returns (critic loss, actor loss). On flex each
    /// of the two takes its gradient from the batch's two halves at once, one per core, and its
    /// step applies their sum ([`crate::data_parallel`]).
    pub fn learn(&mut self, batch: &mut Batch) -> (f32, f32) {
        use crate::data_parallel::{fresh_leaves, weighted_sum};
        let size = batch.size;
        let (states, next_states) =
            batch.take_states(self.stack_frames, &self.device, &self.device);
        let actions: Vec<f32> = batch.actions.iter().flat_map(|a| *a).collect();
        let actions = Tensor::<2>::from_data(TensorData::new(actions, [size, 2]), &self.device);
        let rewards = Tensor::<2>::from_data(
            TensorData::new(batch.rewards.clone(), [size, 1]),
            &self.device,
        );
        let parts = self.halves.parts(size);
        let split = parts.len() > 1;
        let rows_of =
            |t: &Tensor<2>, rows: &Range<usize>| t.clone().narrow(0, rows.start, rows.len());
        let states_of =
            |t: &Tensor<4>, rows: &Range<usize>| t.clone().narrow(0, rows.start, rows.len());
        let closed_of = |closed: &'_ [bool], rows: &Range<usize>| -> Vec<bool> {
            if closed.is_empty() {
                Vec::new()
            } else {
                closed[rows.clone()].to_vec()
            }
        };
        let weight = |rows: &Range<usize>| rows.len() as f32 / size as f32;

        // Critic: y = r + γ Q′(s′, μ′(s′)) (paper eq. 3), minimise (Q(s, a) − y)² (eq. 2).
        // Where the bumper shield closes the gas in s′, μ′(s′) is driven with gas 0.
        let (critic, actor_target, critic_target) =
            (&self.critic, &self.actor_target, &self.critic_target);
        let gamma = self.config.gamma;
        let critic_parts = self.halves.run(parts.len(), |k| {
            let rows = &parts[k];
            let critic = if split {
                fresh_leaves(critic)
            } else {
                critic.clone()
            };
            let next_states = states_of(&next_states, rows);
            let next_actions = shielded(
                actor_target.forward(next_states.clone()),
                &closed_of(&batch.next_forward_closed, rows),
            );
            let next_q = critic_target.forward(next_states, next_actions);
            let targets = (rows_of(&rewards, rows) + next_q.mul_scalar(gamma)).autodiff();
            let loss = MseLoss::new().forward(
                critic.forward(
                    states_of(&states, rows).autodiff(),
                    rows_of(&actions, rows).autodiff(),
                ),
                targets,
                Reduction::Mean,
            );
            let value = loss.clone().into_scalar::<f32>();
            (
                weight(rows),
                value,
                GradientsParams::from_grads(loss.backward(), &critic),
            )
        });
        let critic_loss_value = critic_parts.iter().map(|(w, value, _)| w * value).sum();
        let mut grads = weighted_sum(
            &self.critic,
            critic_parts
                .into_iter()
                .map(|(w, _, grads)| (w, grads))
                .collect(),
        );
        clip_by_global_norm(&self.critic, &mut grads, self.config.max_grad_norm);
        // The optimisers and the soft updates write the weights in place when nothing else
        // holds their buffers, so each gets the net itself, not a clone of it (a clone would
        // make flex copy every buffer first); a net of other buffers stands in meanwhile.
        let critic = std::mem::replace(&mut self.critic, self.critic_target.clone());
        self.critic = self
            .critic_optimizer
            .step(self.config.critic_learning_rate, critic, grads);

        // Actor: ascend Q(s, μ(s)) (eq. 4). The critic's weights are held fixed (a plain copy), so
        // the gradient reaches only the actor, through the action.
        // Where the shield closes the gas in s, the critic scores the action as driven, gas 0, and
        // no gradient reaches the gas there.
        let critic = self.critic.valid();
        let actor = &self.actor;
        let actor_parts = self.halves.run(parts.len(), |k| {
            let rows = &parts[k];
            let actor = if split {
                fresh_leaves(actor)
            } else {
                actor.clone()
            };
            let states = states_of(&states, rows).autodiff();
            let actions = shielded(
                actor.forward(states.clone()),
                &closed_of(&batch.forward_closed, rows),
            );
            let loss = critic.forward(states, actions).mean().neg();
            let value = loss.clone().into_scalar::<f32>();
            (
                weight(rows),
                value,
                GradientsParams::from_grads(loss.backward(), &actor),
            )
        });
        let actor_loss_value = actor_parts.iter().map(|(w, value, _)| w * value).sum();
        let mut grads = weighted_sum(
            &self.actor,
            actor_parts
                .into_iter()
                .map(|(w, _, grads)| (w, grads))
                .collect(),
        );
        clip_by_global_norm(&self.actor, &mut grads, self.config.max_grad_norm);
        let actor = std::mem::replace(&mut self.actor, self.actor_target.clone());
        self.actor = self
            .actor_optimizer
            .step(self.config.actor_learning_rate, actor, grads);

        let actor_target = std::mem::replace(&mut self.actor_target, self.actor.valid());
        self.actor_target = soft_update(actor_target, &self.actor.valid(), self.config.tau);
        let critic_target = std::mem::replace(&mut self.critic_target, critic.clone());
        self.critic_target = soft_update(critic_target, &critic, self.config.tau);
        (critic_loss_value, actor_loss_value)
    }

    /// Runs the updates in one pass over the whole batch (`false`) or as two halves at once
    /// (`true`, flex's default): for comparing the two (tests, the bench).
    pub fn set_split(&mut self, split: bool) {
        self.halves = crate::data_parallel::Halves::new(split);
    }

    /// The actor, as trained.
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// The critic, as trained.
    pub fn critic(&self) -> &Critic {
        &self.critic
    }

    /// The target networks (actor, critic).
    pub fn targets(&self) -> (&Actor, &Critic) {
        (&self.actor_target, &self.critic_target)
    }

    /// The optimisers (actor, critic).
    pub fn optimizers(&self) -> (&ModuleOptimizer, &ModuleOptimizer) {
        (&self.actor_optimizer, &self.critic_optimizer)
    }

    /// Replaces networks and optimiser states, as read from a checkpoint.
    pub fn restore(
        &mut self,
        nets: (Actor, Critic, Actor, Critic),
        optimizers: (ModuleOptimizer, ModuleOptimizer),
    ) {
        let (actor, critic) = self.blank_networks(&self.train_device);
        self.actor = trainable(actor, &nets.0);
        self.critic = trainable(critic, &nets.1);
        self.actor_target = nets.2.valid();
        self.critic_target = nets.3.valid();
        (self.actor_optimizer, self.critic_optimizer) = optimizers;
    }

    /// Starts from trained weights: networks and targets become them, the optimisers start
    /// afresh.
    pub fn start_from(&mut self, actor: Actor, critic: Critic) {
        self.restore(
            (actor.clone(), critic.clone(), actor, critic),
            (crate::fused_adam::adam(), crate::fused_adam::adam()),
        );
    }

    /// Blank networks of this agent's shape on `device`, to load records into.
    pub fn blank_networks(&self, device: &Device) -> (Actor, Critic) {
        (
            ActorConfig::new()
                .with_stack_frames(self.stack_frames)
                .init(device),
            CriticConfig::new()
                .with_stack_frames(self.stack_frames)
                .init(device),
        )
    }
}

/// `actions` (`[batch, 2]`, turn and gas) with the gas set to 0 in the rows `closed` marks: the
/// bumper shield's closed gas (`actions.bumper_shield`). Unchanged when nothing is closed.
fn shielded(actions: Tensor<2>, closed: &[bool]) -> Tensor<2> {
    if !closed.contains(&true) {
        return actions;
    }
    let open: Vec<f32> = closed
        .iter()
        .flat_map(|&c| [1.0, if c { 0.0 } else { 1.0 }])
        .collect();
    let open = Tensor::from_data(TensorData::new(open, [closed.len(), 2]), &actions.device());
    actions * open
}

/// The gas the bumper shield leaves `action` (`actions.bumper_shield`): none while `contact`,
/// so the turn is driven in place.
pub fn shield_gas(action: ContinuousAction, contact: bool) -> ContinuousAction {
    if contact {
        ContinuousAction::new(action.turn, 0.0)
    } else {
        action
    }
}

/// The side `action` commits a run to (`actions.turn_commit_steps`): Left for a positive turn,
/// Right for a negative one, when the action mostly turns ([`ContinuousAction::is_turning`]: the
/// turn outweighs the gas), as a discrete Left or Right turns in place. An action that mostly
/// drives commits to nothing, whatever its steering.
pub fn turn_side(action: ContinuousAction) -> Option<DiscreteAction> {
    if !action.is_turning() {
        None
    } else if action.turn > 0.0 {
        Some(DiscreteAction::Left)
    } else {
        Some(DiscreteAction::Right)
    }
}

/// The turn commitment for continuous actions, the DQN's counterpart (`actions.turn_commit_steps`,
/// which closes the opposite turn and leaves Forward open): while a run is committed to
/// `committed`, an action that mostly turns the other way is driven as the same turn towards the
/// committed side; one that mostly drives keeps its steering. Why: `explore-ddpg-visits`' seed 4
/// reached a contact, where the shield closes the gas, and alternated its turn between +1 and −1
/// every step from then on, a left bumper answered by a right turn and a centre bumper by a left
/// one (docs/DECISIONS.md, "The continuous turn commitment").
pub fn commit_turn(
    action: ContinuousAction,
    committed: Option<DiscreteAction>,
) -> ContinuousAction {
    match (committed, turn_side(action)) {
        (Some(DiscreteAction::Left), Some(DiscreteAction::Right))
        | (Some(DiscreteAction::Right), Some(DiscreteAction::Left)) => {
            ContinuousAction::new(-action.turn, action.gas)
        }
        _ => action,
    }
}

/// The exploration noise (Algorithm 1, line 48) on an actor's action computed anywhere: by
/// [`DdpgAgent::act`], or by the same weights on another device (the browser's WebGPU).
pub fn explore(clean: ContinuousAction, sigma: f32, rng: &mut Rng) -> ContinuousAction {
    ContinuousAction::new(
        clean.turn + sigma * rng.normal(),
        clean.gas + sigma * rng.normal(),
    )
}

/// μ(s) of one state through `actor` on `device`.
pub fn actor_action(
    actor: &Actor,
    state: &[f32],
    stack_frames: usize,
    device: &Device,
) -> ContinuousAction {
    let out: Vec<f32> = actor
        .forward(state_input(state, stack_frames, device))
        .into_data()
        .try_into_vec::<f32>()
        .expect("f32 output");
    ContinuousAction::new(out[0], out[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_commitment_turns_only_an_opposite_turn_in_place_back_to_its_side() {
        use DiscreteAction::{Left, Right};
        let a = |turn, gas| ContinuousAction::new(turn, gas);
        // Turning in place the other way: driven as the same turn towards the committed side.
        assert_eq!(commit_turn(a(-1.0, 0.0), Some(Left)), a(1.0, 0.0));
        assert_eq!(commit_turn(a(0.6, 0.2), Some(Right)), a(-0.6, 0.2));
        // The committed side, or no commitment: unchanged.
        assert_eq!(commit_turn(a(0.6, 0.2), Some(Left)), a(0.6, 0.2));
        assert_eq!(commit_turn(a(-1.0, 0.0), None), a(-1.0, 0.0));
        // Mostly driving (gas at least the turn), whatever the steering: unchanged, as the DQN's
        // commitment leaves Forward open.
        assert_eq!(commit_turn(a(-0.9, 1.0), Some(Left)), a(-0.9, 1.0));
        assert_eq!(commit_turn(a(-0.5, 0.5), Some(Left)), a(-0.5, 0.5));
        // Which side an action commits to.
        assert_eq!(turn_side(a(0.3, 0.1)), Some(Left));
        assert_eq!(turn_side(a(-0.3, 0.1)), Some(Right));
        assert_eq!(turn_side(a(0.3, 0.3)), None);
        assert_eq!(turn_side(a(0.0, 0.0)), None);
    }

    #[test]
    fn the_shield_zeroes_only_the_gas_of_closed_rows() {
        let device = crate::cpu_device();
        let actions = Tensor::<2>::from_data(
            TensorData::new(vec![0.5f32, 0.8, -0.3, 0.9, 0.1, 0.4], [3, 2]),
            &device,
        );
        let open: Vec<f32> = shielded(actions.clone(), &[false, false, false])
            .into_data()
            .try_into_vec()
            .unwrap();
        assert_eq!(open, vec![0.5, 0.8, -0.3, 0.9, 0.1, 0.4]);
        let closed: Vec<f32> = shielded(actions, &[false, true, false])
            .into_data()
            .try_into_vec()
            .unwrap();
        assert_eq!(closed, vec![0.5, 0.8, -0.3, 0.0, 0.1, 0.4]);
        let driven = shield_gas(ContinuousAction::new(-0.3, 0.9), true);
        assert_eq!((driven.turn, driven.gas), (-0.3, 0.0));
        let free = shield_gas(ContinuousAction::new(-0.3, 0.9), false);
        assert_eq!((free.turn, free.gas), (-0.3, 0.9));
    }
}
