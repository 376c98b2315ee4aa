//! Any bytes through the container reader of weights and checkpoints: nothing may panic, and a
//! container that reads back must write out to bytes that read back to the same container.
#![no_main]

#[path = "sealed.rs"]
mod sealed;

use libfuzzer_sys::fuzz_target;
use mdrl_learn::checkpoint::CHECKPOINT;
use mdrl_learn::container::Container;
use mdrl_learn::weights::WEIGHTS;

fuzz_target!(|data: &[u8]| {
    for kind in [&WEIGHTS, &CHECKPOINT] {
        let file = sealed::file_of(kind, data);
        if let Ok(container) = Container::from_bytes(&file, kind) {
            let again = Container::from_bytes(&container.to_bytes(kind), kind)
                .expect("a container written out reads back");
            assert_eq!(again, container);
        }
    }
});
