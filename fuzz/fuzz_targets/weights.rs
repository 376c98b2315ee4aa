//! Any bytes as a weights file: the header reader and the full reader (networks built on the
//! CPU) may refuse them, never panic, and must agree on the header of a file both take.
#![no_main]

#[path = "sealed.rs"]
mod sealed;

use libfuzzer_sys::fuzz_target;
use mdrl_learn::weights::WEIGHTS;
use mdrl_learn::{Policy, cpu_device};

fuzz_target!(|data: &[u8]| {
    let file = sealed::file_of(&WEIGHTS, data);
    let header = Policy::read_header(&file);
    if let Ok(policy) = Policy::from_bytes(&file, &cpu_device()) {
        assert_eq!(Some(&policy.header), header.as_ref().ok());
    }
});
