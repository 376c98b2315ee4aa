//! The golden cross-target test (see `mdrl_sim::golden`): natively and in wasm under node.

use mdrl_sim::golden::{GOLDEN, run};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

#[test]
fn golden_digest_of_500_steps_is_stable() {
    let (digest, collisions) = run();
    assert!(collisions > 0, "the sequence should exercise collisions");
    assert_eq!(
        digest, GOLDEN,
        "digest {digest:#018x} differs from the committed golden value"
    );
}
