//! The golden cross-target test: a fixed world, seed and action sequence, hashed over 500 steps
//! of fused frames and poses, must equal a committed constant natively and in wasm. If this
//! fails after a deliberate change to the simulator, every seeded run changes too: update the
//! constant in the same commit and say why.

use mdrl_core::{
    Action, ActionConfig, Body, ContinuousAction, Digest, DiscreteAction, FusionConfig, Rng, fuse,
};
use mdrl_sim::{SimBody, SimConfig, shipped};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

/// The digest of [`run`]; the same constant must hold on every target.
const GOLDEN: u64 = 0x246b_3ebc_fb72_6ca8;

/// 500 steps in `simple` with noise on: random discrete actions, then continuous ones.
fn run() -> (u64, u64) {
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

#[test]
fn golden_digest_of_500_steps_is_stable() {
    let (digest, collisions) = run();
    assert!(collisions > 0, "the sequence should exercise collisions");
    assert_eq!(
        digest, GOLDEN,
        "digest {digest:#018x} differs from the committed golden value"
    );
}
