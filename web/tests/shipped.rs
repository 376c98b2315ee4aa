//! The shipped weights (`web/models/`): each decodes into the current networks (a file made by
//! an older network fails here, so a stale model cannot reach the page), and each shipped model
//! beats a random policy on coverage and on collisions in `simple` over a fixed seeded run.
#![cfg(not(target_arch = "wasm32"))]

use mdrl_core::{BaselineAgent, BaselinePolicy, Body};
use mdrl_learn::{Algorithm, Policy, cpu_device};
use mdrl_sim::{SimBody, SimConfig, shipped};
use mdrl_web::Viewer;

const STEPS: u64 = 2_000;
/// Not a seed the checkpoints were chosen with (the sweeps' validation seeds 901 and 902), so the
/// test does not grade its own pick.
const SEED: u64 = 3;

fn model(name: &str) -> Policy {
    let path = format!("{}/models/{name}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    Policy::from_bytes(&bytes, &cpu_device()).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn every_shipped_model_decodes_into_the_current_networks() {
    // The shipped DQN is a run of the config follow20-rt-clearance-hold3 (web/models/README.md):
    // explore-dqn-novelty-led-n1 with the planner band, its heading reward, re-targeting, the
    // clearance view and a turn held 3 steps. Its header carries that preset and the sweep's
    // pinned config, field for field.
    let dqn = model("dqn-simple.mdrl");
    assert_eq!(
        (dqn.header.algorithm, dqn.stack_frames()),
        (Algorithm::Dqn, 1)
    );
    assert_eq!(dqn.header.preset, "explore-dqn-novelty-led-n1");
    let pinned = mdrl_learn::RunConfig::from_json(include_str!(
        "../../results/explore-dqn-follow20-rt-clearance-hold3/configs/follow20-rt-clearance-hold3.json"
    ))
    .unwrap();
    let trained = dqn.run_config();
    assert_eq!(trained.reward, pinned.reward);
    assert_eq!(trained.fusion, pinned.fusion);
    assert_eq!(trained.actions, pinned.actions);
    assert_eq!(trained.actions.turn_hold_steps, 3);
    // That config is the preset explore-dqn-planner-n1, named once its memory comparison ran.
    let preset = mdrl_learn::RunConfig::preset("explore-dqn-planner-n1").unwrap();
    assert_eq!(
        (&trained.reward, &trained.fusion, &trained.actions),
        (&preset.reward, &preset.fusion, &preset.actions)
    );
    let ddpg = model("ddpg-simple.mdrl");
    assert_eq!(
        (ddpg.header.algorithm, ddpg.stack_frames()),
        (Algorithm::Ddpg, 1)
    );
    for policy in [dqn, ddpg] {
        let (action, _) = policy
            .act(&vec![0.5; policy.stack_frames() * mdrl_core::FRAME_LEN])
            .unwrap();
        let twist = action.to_twist(&mdrl_core::ActionConfig::default());
        assert!(twist.linear.is_finite() && twist.angular.is_finite());
    }
}

/// Drives `model` in `simple` for [`STEPS`] steps in the page's viewer, and a random policy on
/// the same seed: the model must cover more floor and collide less.
fn covers_more_than_random_and_collides_less(model_file: &str, what: &str) {
    let world = shipped::world("simple").unwrap().unwrap();
    let mut viewer = Viewer::from_parts(world.clone(), model(model_file), SEED).unwrap();
    for k in 0..STEPS {
        viewer.step_at(k as f64 * 0.2).unwrap();
    }
    let learnt = viewer.trainer().body().coverage().fraction();
    let learnt_collisions = viewer.trainer().body().stats().collisions;

    let mut body = SimBody::new(world, SimConfig::default(), SEED).unwrap();
    let mut random = BaselineAgent::new(BaselinePolicy::Random, SEED);
    let mut collided = false;
    for _ in 0..STEPS {
        let sensors = body.sense().unwrap();
        let action = mdrl_core::Action::Discrete(random.act(&sensors, body.pose(), collided));
        collided = body
            .drive(action.to_twist(&mdrl_core::ActionConfig::default()))
            .unwrap()
            .collided;
    }
    let random = body.coverage().fraction();
    assert!(
        learnt > random,
        "the shipped {what} covered {:.1} % of simple, a random policy {:.1} %",
        100.0 * learnt,
        100.0 * random
    );
    let random_collisions = body.stats().collisions;
    assert!(
        learnt_collisions < random_collisions,
        "the shipped {what} collided {learnt_collisions} times, a random policy {random_collisions}"
    );
}

#[test]
fn the_shipped_dqn_covers_more_of_simple_than_a_random_policy_and_collides_less() {
    covers_more_than_random_and_collides_less("dqn-simple.mdrl", "DQN");
}

/// The shipped DDPG is an exploring one: the early file it replaced circled on 1.1 % of the
/// floor and would fail here.
#[test]
fn the_shipped_ddpg_covers_more_of_simple_than_a_random_policy_and_collides_less() {
    covers_more_than_random_and_collides_less("ddpg-simple.mdrl", "DDPG");
}
