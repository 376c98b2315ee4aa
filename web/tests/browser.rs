//! wasm-bindgen tests in headless Chromium (`scripts/test.sh` installs Debian's chromium and
//! chromedriver): the simulator's golden digest holds in the browser build, and the shipped
//! policy loads and acts there through the same `Viewer` the page uses. (The policy on WebGPU is
//! checked against flex in the page, by the end-to-end test: tests/e2e/browser.mjs.)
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
    // The shipped DQN stacks one frame (explore-dqn-novelty-led-n1, web/models/README.md).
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
