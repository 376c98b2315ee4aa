//! An update split in two halves at once (`mdrl_learn::data_parallel`, flex's default) moves the
//! networks as one pass over the whole batch does, up to float rounding, and does so the same
//! way every time for a seed.

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;
use mdrl_core::{FRAME_LEN, Frame, Rng};
use mdrl_learn::{Batch, DdpgAgent, DdpgConfig, DqnAgent, DqnConfig, Replay, cpu_device};

/// A replay of `capacity` transitions of random frames and actions.
fn replay(stack: usize, capacity: usize, continuous: bool) -> Replay {
    let mut rng = Rng::new(11);
    let mut replay = Replay::new(capacity, stack).unwrap();
    let frame = |rng: &mut Rng| {
        Frame::from_bytes(
            &(0..FRAME_LEN)
                .map(|_| rng.below(256) as u8)
                .collect::<Vec<u8>>(),
        )
        .unwrap()
    };
    replay.push_first_frame(&frame(&mut rng));
    for _ in 0..capacity {
        let action = if continuous {
            [rng.next_f32() * 2.0 - 1.0, rng.next_f32()]
        } else {
            [rng.below(3) as f32, 0.0]
        };
        let reward = rng.next_f32() * 4.0 - 1.0;
        let next = frame(&mut rng);
        replay.push(action, reward, &next);
    }
    replay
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

/// The largest difference between two parameter lists, against the largest parameter moved.
fn relative_gap(a: &[f32], b: &[f32], start: &[f32]) -> f32 {
    let gap = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    let moved = a
        .iter()
        .zip(start)
        .map(|(x, s)| (x - s).abs())
        .fold(0.0, f32::max);
    assert!(moved > 0.0, "the updates moved the network");
    gap / moved
}

fn dqn_after(
    split: bool,
    updates: usize,
    (band, recurrent, weighted): (f32, bool, bool),
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let memory = replay(4, 300, false);
    let device = cpu_device();
    let mut agent = DqnAgent::new(
        DqnConfig {
            double: true,
            band_prediction_weight: band,
            recurrent,
            ..DqnConfig::default()
        },
        4,
        &device,
        &mut Rng::new(5),
    );
    agent.set_split(split);
    let start = parameters(agent.online());
    let (mut rng, mut batch, mut losses) = (Rng::new(9), Batch::default(), Vec::new());
    for _ in 0..updates {
        memory.sample(&mut rng, 32, &mut batch);
        if weighted {
            // Prioritised replay's importance weights, unequal across the halves.
            batch.weights = (0..32).map(|i| (1 + i % 4) as f32 / 4.0).collect();
        }
        let losses_now = agent.learn(&mut batch);
        assert_eq!(losses_now.band.is_some(), band > 0.0);
        assert_eq!(losses_now.td_errors.len(), if weighted { 32 } else { 0 });
        losses.push(losses_now.td);
        losses.extend(losses_now.band);
        losses.extend(losses_now.td_errors);
    }
    (start, parameters(agent.online()), losses)
}

/// The paper's network, with the band head (`dqn.band_prediction_weight`), whose loss the
/// halves also average, recurrent (`dqn.recurrent`), and with importance weights
/// (`dqn.priority_alpha`), whose TD errors come back in batch order.
#[test]
fn a_dqn_update_in_halves_is_the_whole_batch_update() {
    for variant in [
        (0.0, false, false),
        (1.0, false, false),
        (0.0, true, false),
        (0.0, false, true),
    ] {
        let (start, whole, whole_losses) = dqn_after(false, 3, variant);
        let (_, halves, half_losses) = dqn_after(true, 3, variant);
        let gap = relative_gap(&whole, &halves, &start);
        // Adam divides each gradient by its own running size, so a component near zero, which
        // reassociating the sum changes most, moves by a visible share of a step; the band
        // head's 61,440 weights bring more of them (gaps of 0.0005 to 0.0024 over 1 to 3
        // updates where the paper's network's are 0.0007 to 0.001; the losses agree to 1e-7).
        // Unequal importance weights leave more near-cancelling gradient components (gaps of
        // 0.017 to 0.026 over 1 to 3 updates; with every weight 1 the gaps are the unweighted
        // network's, bit for bit), while the TD errors they report agree to 1e-6.
        let bound = match variant {
            (_, _, true) => 4e-2,
            (band, _, _) if band > 0.0 => 5e-3,
            _ => 1e-3,
        };
        assert!(
            gap < bound,
            "the halves' updates drift from the whole batch's: {gap} (band weight, recurrent, \
             weighted: {variant:?})"
        );
        assert_eq!(whole_losses.len(), half_losses.len());
        for (a, b) in whole_losses.iter().zip(&half_losses) {
            assert!(
                (a - b).abs() <= 1e-4 * a.abs().max(1.0),
                "loss {a} against {b} ({variant:?})"
            );
        }
        let (_, again, again_losses) = dqn_after(true, 3, variant);
        assert!(
            halves == again,
            "the same seed makes the same updates, bit for bit"
        );
        assert_eq!(half_losses, again_losses);
    }
}

fn ddpg_after(split: bool, updates: usize) -> (Vec<f32>, Vec<f32>, Vec<(f32, f32)>) {
    let memory = replay(1, 300, true);
    let device = cpu_device();
    let mut agent = DdpgAgent::new(DdpgConfig::default(), 1, &device, &mut Rng::new(6));
    agent.set_split(split);
    let mut start = parameters(agent.actor());
    start.extend(parameters(agent.critic()));
    let (mut rng, mut batch, mut losses) = (Rng::new(10), Batch::default(), Vec::new());
    for _ in 0..updates {
        memory.sample(&mut rng, 64, &mut batch);
        losses.push(agent.learn(&mut batch));
    }
    let mut end = parameters(agent.actor());
    end.extend(parameters(agent.critic()));
    (start, end, losses)
}

#[test]
fn a_ddpg_update_in_halves_is_the_whole_batch_update() {
    let (start, whole, whole_losses) = ddpg_after(false, 3);
    let (_, halves, half_losses) = ddpg_after(true, 3);
    let gap = relative_gap(&whole, &halves, &start);
    assert!(
        gap < 1e-3,
        "the halves' updates drift from the whole batch's: {gap}"
    );
    for ((critic_a, actor_a), (critic_b, actor_b)) in whole_losses.iter().zip(&half_losses) {
        assert!((critic_a - critic_b).abs() <= 1e-4 * critic_a.abs().max(1.0));
        assert!((actor_a - actor_b).abs() <= 1e-4 * actor_a.abs().max(1.0));
    }
    let (_, again, _) = ddpg_after(true, 3);
    assert!(
        halves == again,
        "the same seed makes the same updates, bit for bit"
    );
}
