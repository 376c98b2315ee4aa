//! Any bytes as a checkpoint, resumed into a trainer over the simulator's `simple` world: it may
//! refuse them, never panic (a config, a replay, a frame stack, optimiser state and a body
//! state, each read from the file, each checked). A file whose replay claims more than the
//! machine holds must be refused before it is allocated; run with `-malloc_limit_mb` above
//! the largest replay a config allows (scripts/fuzz.sh sets it).
#![no_main]

#[path = "sealed.rs"]
mod sealed;

use libfuzzer_sys::fuzz_target;
use mdrl_learn::checkpoint::CHECKPOINT;
use mdrl_learn::{Trainer, cpu_device};
use mdrl_sim::{SimBody, SimConfig};

fuzz_target!(|data: &[u8]| {
    let file = sealed::file_of(&CHECKPOINT, data);
    let world = mdrl_sim::shipped::world("simple")
        .expect("a shipped world")
        .expect("it parses");
    let body = SimBody::new(world, SimConfig::default(), 0).expect("a body in simple");
    let _ = Trainer::resume(&file, body, &cpu_device());
});
