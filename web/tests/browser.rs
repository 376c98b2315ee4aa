//! wasm-bindgen tests in headless Chromium (`scripts/test.sh` installs Debian's chromium and
//! chromedriver): the simulator's golden digest holds in the browser build, and the shipped
//! policy (and a recurrent network) loads and acts there through the same `Viewer` the page
//! uses. (The shipped policy on WebGPU is checked against flex in the page, by the end-to-end
//! test: tests/e2e/browser.mjs.)
#![cfg(target_arch = "wasm32")]

use mdrl_web::Viewer;
use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

wasm_bindgen_test_configure!(run_in_browser);

const SHIPPED_DQN: &[u8] = include_bytes!("../models/dqn-simple.mdrl");
const SIMPLE: &str = include_str!("../../worlds/simple.json");

#[wasm_bindgen_test]
fn the_golden_digest_holds_in_the_browser() {
    let (digest, collisions) = mdrl_sim::golden::run();
    assert!(collisions > 0);
    assert_eq!(
        digest,
        mdrl_sim::golden::GOLDEN,
        "digest {digest:#018x} in the browser"
    );
}

#[wasm_bindgen_test]
fn the_shipped_policy_loads_and_acts_in_the_browser() {
    let mut viewer = Viewer::new(SIMPLE, SHIPPED_DQN, 7).expect("the shipped weights load");
    // The shipped DQN stacks one frame (explore-dqn-planner-n1, web/models/README.md).
    assert_eq!(viewer.stack_frames(), 1);
    for k in 0..20 {
        viewer.step(f64::from(k) * 200.0).expect("a step");
    }
    let status: serde_json::Value = serde_json::from_str(&viewer.status()).unwrap();
    assert_eq!(status["step"], 20);
    assert!(
        ["left", "right", "forward"].contains(&status["action"].as_str().unwrap()),
        "{status}"
    );
    let q = &status["outputs"]["q"];
    assert!(q["forward"].as_f64().unwrap().is_finite(), "{status}");
    assert_eq!(viewer.trainer().steps(), 20);
}

/// A recurrent DQN (`dqn.recurrent`, one-channel trunk and a GRU over the frames), as a run
/// started through the REST API may train, loads from its file and acts through the same
/// `Viewer`. Its weights are fresh: what is checked is the network, not a policy.
#[wasm_bindgen_test]
fn a_recurrent_policy_loads_and_acts_in_the_browser() {
    use mdrl_learn::weights::{Policy, TrainingSettings, WeightsHeader};
    use mdrl_learn::{Agent, DqnAgent, RunConfig};

    let mut config = RunConfig::preset("explore-dqn-novelty-led-n5").unwrap();
    config.dqn.recurrent = true;
    config.validate().unwrap();
    let device = mdrl_learn::cpu_device();
    let agent = Agent::Dqn(DqnAgent::new(
        config.dqn.clone(),
        5,
        &device,
        &mut mdrl_core::Rng::new(3),
    ));
    let header = WeightsHeader {
        format: mdrl_learn::weights::WEIGHTS_FORMAT,
        algorithm: config.algorithm,
        stack_frames: 5,
        trained_steps: 0,
        world: "simple".into(),
        seed: 3,
        preset: config.preset.clone(),
        fusion: config.fusion.clone(),
        training: Some(TrainingSettings::of(&config)),
    };
    let bytes = Policy::from_agent(&agent, header, &device).to_bytes();
    let mut viewer = Viewer::new(SIMPLE, &bytes, 7).expect("the recurrent weights load");
    assert_eq!(viewer.stack_frames(), 5);
    for k in 0..8 {
        viewer.step(f64::from(k) * 200.0).expect("a step");
    }
    let status: serde_json::Value = serde_json::from_str(&viewer.status()).unwrap();
    assert_eq!(status["step"], 8);
    let q = &status["outputs"]["q"];
    for action in ["left", "right", "forward"] {
        assert!(q[action].as_f64().unwrap().is_finite(), "{status}");
    }
}
