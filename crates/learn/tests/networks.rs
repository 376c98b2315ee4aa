//! The networks' shapes, a DQN update moving Q toward its target, and soft target updates.

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;
use mdrl_core::{FRAME_LEN, Rng};
use mdrl_learn::dqn::TdLoss;
use mdrl_learn::networks::{ActorConfig, CriticConfig, DqnNetConfig};
use mdrl_learn::soft_update::soft_update;
use mdrl_learn::{Batch, DqnAgent, DqnConfig, cpu_device};

fn input(batch: usize, n: usize, device: &Device) -> Tensor<4> {
    let mut rng = Rng::new(n as u64);
    let values: Vec<f32> = (0..batch * n * FRAME_LEN).map(|_| rng.next_f32()).collect();
    Tensor::from_data(TensorData::new(values, [batch, n, 60, 80]), device)
}

#[test]
fn dqn_outputs_three_q_values_for_any_memory_size() {
    let device = cpu_device();
    for n in [1, 5, 8, 16] {
        let net = DqnNetConfig::new(n).init(&device);
        assert_eq!(net.forward(input(2, n, &device)).dims(), [2, 3], "n = {n}");
    }
}

#[test]
fn actor_actions_are_in_range_and_critic_scores_one_value() {
    let device = cpu_device();
    let actor = ActorConfig::new().init(&device);
    let actions = actor.forward(input(4, 1, &device));
    assert_eq!(actions.dims(), [4, 2]);
    let values: Vec<f32> = actions.clone().into_data().try_into_vec().unwrap();
    for pair in values.chunks(2) {
        assert!(
            (-1.0..=1.0).contains(&pair[0]),
            "turn through tanh: {}",
            pair[0]
        );
        assert!(
            (0.0..=1.0).contains(&pair[1]),
            "gas through sigmoid: {}",
            pair[1]
        );
    }
    let critic = CriticConfig::new().with_stack_frames(5).init(&device);
    let q = critic.forward(input(4, 5, &device), actions);
    assert_eq!(q.dims(), [4, 1]);
}

/// All parameters of a module, flattened, in visiting order.
fn parameters<M: Module>(module: &M) -> Vec<f32> {
    struct Collect(Vec<f32>);
    impl ModuleVisitor for Collect {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.0
                .extend(param.val().into_data().try_into_vec::<f32>().unwrap());
        }
    }
    let mut collect = Collect(Vec::new());
    module.visit(&mut collect);
    collect.0
}

#[test]
fn soft_update_with_tau_one_copies_and_with_tau_zero_keeps() {
    let device = cpu_device();
    let online = DqnNetConfig::new(2).init(&device);
    let target = DqnNetConfig::new(2).init(&device);
    let (p_online, p_target) = (parameters(&online), parameters(&target));
    assert_ne!(p_online, p_target, "two initialisations differ");
    assert_eq!(
        parameters(&soft_update(target.clone(), &online, 1.0)),
        p_online
    );
    assert_eq!(
        parameters(&soft_update(target.clone(), &online, 0.0)),
        p_target
    );
    let half = parameters(&soft_update(target, &online, 0.5));
    for ((h, o), t) in half.iter().zip(&p_online).zip(&p_target) {
        assert!((h - 0.5 * (o + t)).abs() < 1e-6);
    }
}

#[test]
fn a_dqn_update_moves_q_toward_its_target() {
    let device = cpu_device();
    let n = 2;
    let config = DqnConfig {
        batch_size: 4,
        gamma: 0.0,
        learning_rate: 1e-3,
        ..DqnConfig::default()
    };
    let mut agent = DqnAgent::new(config, n, &device, &mut Rng::new(1));
    let states: Vec<f32> = {
        let mut rng = Rng::new(5);
        (0..4 * n * FRAME_LEN).map(|_| rng.next_f32()).collect()
    };
    // With γ = 0 the target of each transition is its reward: 5.
    let batch = Batch {
        states: states.clone(),
        next_states: states.clone(),
        actions: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 0.0]],
        rewards: vec![5.0; 4],
        size: 4,
        discounts: Vec::new(),
        next_forward_closed: Vec::new(),
        forward_closed: Vec::new(),
        weights: Vec::new(),
    };
    let q_taken = |agent: &DqnAgent| -> Vec<f32> {
        (0..4)
            .map(|b| {
                agent.q_values(&states[b * n * FRAME_LEN..(b + 1) * n * FRAME_LEN])
                    [batch.actions[b][0] as usize]
            })
            .collect()
    };
    let error = |q: &[f32]| q.iter().map(|v| (v - 5.0).powi(2)).sum::<f32>();
    let before = error(&q_taken(&agent));
    let mut first_loss = None;
    for _ in 0..5 {
        let loss = agent.learn(&mut batch.clone()).td;
        first_loss.get_or_insert(loss);
    }
    let after = error(&q_taken(&agent));
    assert!(
        after < before,
        "squared TD error must fall: {before} → {after}"
    );
    assert!(
        (first_loss.unwrap() - before / 4.0).abs() < 1e-3 * before.max(1.0),
        "loss is the mean squared TD error"
    );
}

/// Multi-step returns hand each transition its own bootstrap discount γ^m
/// (`Batch::discounts`, from `Replay::sample_returns`), which replaces γ: an update with
/// discounts of 0 moves Q as γ = 0 does, and one with discounts of γ as one-step targets do.
#[test]
fn a_dqn_update_bootstraps_with_each_transitions_own_discount() {
    let device = cpu_device();
    let n = 1;
    let states: Vec<f32> = {
        let mut rng = Rng::new(9);
        (0..4 * n * FRAME_LEN).map(|_| rng.next_f32()).collect()
    };
    let next_states: Vec<f32> = states.iter().rev().copied().collect();
    let batch = |discounts: Vec<f32>| Batch {
        states: states.clone(),
        next_states: next_states.clone(),
        actions: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.0]],
        rewards: vec![1.0, -2.0, 3.0, 0.5],
        size: 4,
        discounts,
        next_forward_closed: Vec::new(),
        forward_closed: Vec::new(),
        weights: Vec::new(),
    };
    let q_after_one_update = |gamma: f32, discounts: Vec<f32>| -> Vec<[f32; 3]> {
        let config = DqnConfig {
            batch_size: 4,
            gamma,
            ..DqnConfig::default()
        };
        let mut agent = DqnAgent::new(config, n, &device, &mut Rng::new(4));
        agent.learn(&mut batch(discounts));
        (0..4)
            .map(|b| agent.q_values(&states[b * FRAME_LEN..(b + 1) * FRAME_LEN]))
            .collect()
    };
    let one_step = q_after_one_update(0.9, Vec::new());
    assert_eq!(q_after_one_update(0.5, vec![0.9; 4]), one_step);
    assert_eq!(
        q_after_one_update(0.9, vec![0.0; 4]),
        q_after_one_update(0.0, Vec::new())
    );
    assert_ne!(
        q_after_one_update(0.9, vec![0.0; 4]),
        one_step,
        "the bootstrap counts"
    );
}

#[test]
fn a_ddpg_update_changes_both_actor_and_critic() {
    let device = cpu_device();
    let config = mdrl_learn::DdpgConfig {
        batch_size: 4,
        ..mdrl_learn::DdpgConfig::default()
    };
    let mut agent = mdrl_learn::DdpgAgent::new(config, 1, &device, &mut Rng::new(2));
    let (actor_before, critic_before) = (parameters(agent.actor()), parameters(agent.critic()));
    let states: Vec<f32> = {
        let mut rng = Rng::new(6);
        (0..4 * FRAME_LEN).map(|_| rng.next_f32()).collect()
    };
    let mut batch = Batch {
        states: states.clone(),
        next_states: states,
        actions: vec![[0.5, 0.5]; 4],
        rewards: vec![1.0; 4],
        size: 4,
        discounts: Vec::new(),
        next_forward_closed: Vec::new(),
        forward_closed: Vec::new(),
        weights: Vec::new(),
    };
    let (critic_loss, actor_loss) = agent.learn(&mut batch);
    assert!(critic_loss.is_finite() && actor_loss.is_finite());
    assert_ne!(
        parameters(agent.actor()),
        actor_before,
        "the critic's gradient reaches the actor through the action"
    );
    assert_ne!(parameters(agent.critic()), critic_before);
}

/// The TD loss an update reports, worked out by hand from the networks' Q values before it.
fn expected_loss(agent: &DqnAgent, batch: &Batch, n: usize, double: bool) -> f32 {
    let device = cpu_device();
    let per_state = n * FRAME_LEN;
    let gamma = agent.config().gamma;
    (0..batch.size)
        .map(|b| {
            let state = &batch.states[b * per_state..(b + 1) * per_state];
            let next = &batch.next_states[b * per_state..(b + 1) * per_state];
            let target_q = mdrl_learn::dqn::q_values(agent.target(), next, n, &device);
            let next_value = if double {
                target_q[mdrl_learn::dqn::greedy(agent.q_values(next)).index()]
            } else {
                target_q.into_iter().fold(f32::MIN, f32::max)
            };
            let y = batch.rewards[b] + gamma * next_value;
            let q = agent.q_values(state)[batch.actions[b][0] as usize];
            (q - y).powi(2)
        })
        .sum::<f32>()
        / batch.size as f32
}

#[test]
fn double_dqn_values_the_online_networks_choice_with_the_target_network() {
    let device = cpu_device();
    let n = 1;
    let mut rng = Rng::new(9);
    let mut values = |len: usize| (0..len).map(|_| rng.next_f32()).collect::<Vec<f32>>();
    let batch = Batch {
        states: values(8 * FRAME_LEN),
        next_states: values(8 * FRAME_LEN),
        actions: (0..8).map(|i| [(i % 3) as f32, 0.0]).collect(),
        rewards: values(8),
        size: 8,
        discounts: Vec::new(),
        next_forward_closed: Vec::new(),
        forward_closed: Vec::new(),
        weights: Vec::new(),
    };
    for double in [false, true] {
        let config = DqnConfig {
            batch_size: 8,
            learning_rate: 1e-2,
            double,
            ..DqnConfig::default()
        };
        let mut agent = DqnAgent::new(config, n, &device, &mut Rng::new(2));
        // A few updates move the online network away from its (slowly following) target, so
        // the two kinds of target differ.
        for _ in 0..5 {
            agent.learn(&mut batch.clone());
        }
        let (mine, other) = (
            expected_loss(&agent, &batch, n, double),
            expected_loss(&agent, &batch, n, !double),
        );
        assert!(
            (mine - other).abs() > 1e-4,
            "the test batch tells them apart"
        );
        let reported = agent.learn(&mut batch.clone()).td;
        assert!(
            (reported - mine).abs() < 1e-3 * mine.max(1.0),
            "double = {double}: loss {reported}, expected {mine} (the other target gives {other})"
        );
    }
}

/// The band head (`dqn.band_prediction_weight`): its loss is the mean squared error between
/// the band it predicts for each transition's taken action and the top row of s′'s newest
/// frame, and updates bring that error down.
#[test]
fn the_band_loss_is_the_taken_actions_error_on_the_next_band_and_falls() {
    let device = cpu_device();
    let n = 2;
    let config = DqnConfig {
        batch_size: 4,
        band_prediction_weight: 1.0,
        ..DqnConfig::default()
    };
    let mut agent = DqnAgent::new(config, n, &device, &mut Rng::new(3));
    let (states, next_states): (Vec<f32>, Vec<f32>) = {
        let mut rng = Rng::new(8);
        let mut draw = || -> Vec<f32> { (0..4 * n * FRAME_LEN).map(|_| rng.next_f32()).collect() };
        (draw(), draw())
    };
    let actions = [0usize, 2, 1, 2];
    let batch = Batch {
        states: states.clone(),
        next_states: next_states.clone(),
        actions: actions.iter().map(|&a| [a as f32, 0.0]).collect(),
        rewards: vec![0.0; 4],
        size: 4,
        discounts: Vec::new(),
        next_forward_closed: Vec::new(),
        forward_closed: Vec::new(),
        weights: Vec::new(),
    };
    // By hand: the head's 80 outputs for the taken action against s′'s first row.
    let band_error = |agent: &DqnAgent| -> f32 {
        let input =
            Tensor::<4>::from_data(TensorData::new(states.clone(), [4, n, 60, 80]), &device);
        let (_, band) = agent.online().valid().forward_with_band(input);
        let band: Vec<f32> = band
            .expect("a band head")
            .into_data()
            .try_into_vec()
            .unwrap();
        let mut sum = 0.0;
        for (b, &a) in actions.iter().enumerate() {
            let target = &next_states[b * n * FRAME_LEN..b * n * FRAME_LEN + 80];
            let predicted = &band[(b * 3 + a) * 80..(b * 3 + a + 1) * 80];
            sum += predicted
                .iter()
                .zip(target)
                .map(|(p, t)| (p - t).powi(2))
                .sum::<f32>();
        }
        sum / (4.0 * 80.0)
    };
    let before = band_error(&agent);
    let first = agent.learn(&mut batch.clone());
    let band = first.band.expect("the head's loss is reported");
    assert!(
        (band - before).abs() < 1e-4 * before.max(1.0),
        "the band loss {band} is the taken actions' mean squared error {before}"
    );
    for _ in 0..20 {
        agent.learn(&mut batch.clone());
    }
    let after = band_error(&agent);
    assert!(
        after < 0.5 * before,
        "the band error must fall: {before} → {after}"
    );

    // Without the weight there is no head and no band loss.
    let mut plain = DqnAgent::new(
        DqnConfig {
            batch_size: 4,
            ..DqnConfig::default()
        },
        n,
        &device,
        &mut Rng::new(3),
    );
    assert!(!plain.online().predicts_band());
    assert_eq!(plain.learn(&mut batch.clone()).band, None);
}

/// Prioritised replay's importance weights (`dqn.priority_alpha`): the update reports each
/// transition's TD error y − Q(s, a), and its loss is the weighted mean of their squares (or of
/// their Huber losses), as computed here by hand from the Q values before the update.
#[test]
fn a_weighted_batch_reports_its_td_errors_and_weighs_their_squares() {
    let device = cpu_device();
    let n = 1;
    let states: Vec<f32> = {
        let mut rng = Rng::new(21);
        (0..4 * n * FRAME_LEN).map(|_| rng.next_f32()).collect()
    };
    let rewards = vec![0.5, -2.0, 3.0, 1.5];
    let weights = vec![1.0, 0.25, 0.5, 0.75];
    // With γ = 0 each target is its reward.
    let batch = Batch {
        states: states.clone(),
        next_states: states.clone(),
        actions: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 0.0]],
        rewards: rewards.clone(),
        size: 4,
        weights: weights.clone(),
        ..Batch::default()
    };
    for loss in [TdLoss::Mse, TdLoss::Huber] {
        let mut agent = DqnAgent::new(
            DqnConfig {
                gamma: 0.0,
                batch_size: 4,
                loss,
                ..DqnConfig::default()
            },
            n,
            &device,
            &mut Rng::new(4),
        );
        let errors: Vec<f32> = (0..4)
            .map(|b| {
                let q = agent.q_values(&states[b * FRAME_LEN..(b + 1) * FRAME_LEN]);
                rewards[b] - q[batch.actions[b][0] as usize]
            })
            .collect();
        let per_row = |e: f32| match loss {
            TdLoss::Mse => e * e,
            TdLoss::Huber if e.abs() <= 1.0 => 0.5 * e * e,
            TdLoss::Huber => e.abs() - 0.5,
        };
        let expected: f32 = errors
            .iter()
            .zip(&weights)
            .map(|(&e, &w)| w * per_row(e))
            .sum::<f32>()
            / 4.0;
        let losses = agent.learn(&mut batch.clone());
        for (reported, mine) in losses.td_errors.iter().zip(&errors) {
            assert!(
                (reported - mine).abs() < 1e-5,
                "{loss:?}: {reported} against {mine}"
            );
        }
        assert_eq!(losses.td_errors.len(), 4);
        assert!(
            (losses.td - expected).abs() < 1e-5 * expected.max(1.0),
            "{loss:?}: loss {} against the weighted mean {expected}",
            losses.td
        );
        // Without weights the batch's loss is the plain mean and no errors come back.
        let plain = agent.learn(&mut Batch {
            weights: Vec::new(),
            ..batch.clone()
        });
        assert!(plain.td_errors.is_empty());
    }
}
