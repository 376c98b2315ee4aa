//! The golden cross-target check: a fixed world, seed and action sequence, hashed over 500
//! steps of fused frames and poses, must give the same digest natively, in wasm under node and
//! in the browser (each has a test calling [`run`]). If it changes after a deliberate change to
//! the simulator, every seeded run changes too: update [`GOLDEN`] in the same commit and say why.

use mdrl_core::{
    Action, ActionConfig, Body, ContinuousAction, Digest, DiscreteAction, FusionConfig, Rng, fuse,
};

use crate::{SimBody, SimConfig, shipped};

/// The digest of [`run`]; the same constant must hold on every target.
pub const GOLDEN: u64 = 0xfceb_5e37_c1ac_9e74;

/// 500 steps in `simple` with noise on: random discrete actions, then continuous ones.
/// Returns the digest and the collision count.
pub fn run() -> (u64, u64) {
    let world = shipped::world("simple").unwrap().unwrap();
    let mut body = SimBody::new(world, SimConfig::default(), 2024).unwrap();
    let mut actions = Rng::new(99);
    let (fusion, action_config) = (FusionConfig::default(), ActionConfig::default());
    let mut digest = Digest::new();
    for step in 0..500 {
        let sensors = body.sense().unwrap();
        digest.bytes(fuse(&sensors, &fusion).as_bytes());
        let action = if step < 300 {
            // Forward twice as often as each turn, so the robot travels and hits things.
            Action::Discrete(
                [
                    DiscreteAction::Left,
                    DiscreteAction::Right,
                    DiscreteAction::Forward,
                    DiscreteAction::Forward,
                ][actions.below(4) as usize],
            )
        } else {
            Action::Continuous(ContinuousAction::new(
                2.0 * actions.next_f32() - 1.0,
                actions.next_f32(),
            ))
        };
        let outcome = body.drive(action.to_twist(&action_config)).unwrap();
        let pose = body.pose();
        digest.f32(pose.x);
        digest.f32(pose.y);
        digest.f32(pose.yaw);
        digest.bytes(&[u8::from(outcome.collided)]);
    }
    (digest.finish(), body.stats().collisions)
}
