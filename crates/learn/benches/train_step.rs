//! Times one training step of each agent (sample a batch from a full replay, forward and
//! backward of the online networks, target forward, Adam, soft update) and one batch-1 action,
//! on the flex backend. `cargo bench -p mdrl-learn --bench train_step`; figures in
//! docs/BENCHMARKS.md. `MDRL_BENCH_STEPS` sets the timed steps (default 30).

use std::time::Instant;

use burn::module::Module;

use mdrl_core::{FRAME_LEN, Frame, Rng};
use mdrl_learn::{Batch, DdpgAgent, DdpgConfig, DqnAgent, DqnConfig, Replay, cpu_device};

fn replay(n: usize, capacity: usize) -> Replay {
    let mut rng = Rng::new(7);
    let mut frame = || {
        Frame::from_bytes(
            &(0..FRAME_LEN)
                .map(|_| rng.below(256) as u8)
                .collect::<Vec<u8>>(),
        )
        .unwrap()
    };
    let mut replay = Replay::new(capacity, n).unwrap();
    replay.push_first_frame(&frame());
    for i in 0..capacity {
        replay.push([(i % 3) as f32, 0.5], 1.0, &frame());
    }
    replay
}

fn time(label: &str, steps: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..3 {
        f(); // warm-up: allocations, lazy initialisation
    }
    let start = Instant::now();
    for _ in 0..steps {
        f();
    }
    let ms = start.elapsed().as_secs_f64() * 1000.0 / steps as f64;
    println!("{label:<48} {ms:8.2} ms");
    ms
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return; // `cargo bench -- --list` (libtest's protocol): nothing to list
    }
    let steps: usize = std::env::var("MDRL_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    let device = cpu_device();
    let mut rng = Rng::new(1);
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "default".into());
    println!("backend flex, RAYON_NUM_THREADS={threads}, {steps} timed steps each");

    let n = 8;
    let dqn_memory = replay(n, 2_000);
    let mut dqn = DqnAgent::new(DqnConfig::default(), n, &device, &mut rng);
    let mut batch = Batch::default();
    time("DQN train step (batch 32, n = 8)", steps, || {
        dqn_memory.sample(&mut rng, 32, &mut batch);
        dqn.learn(&mut batch);
    });
    let online = dqn.online().valid();
    let mut target = dqn.target().clone();
    time("  of which: soft target update (DQN)", steps, || {
        target = mdrl_learn::soft_update::soft_update(target.clone(), &online, 0.005);
    });
    let state = vec![0.5f32; n * FRAME_LEN];
    time("DQN act (batch 1, n = 8)", steps * 10, || {
        std::hint::black_box(dqn.q_values(&state));
    });

    let memory = replay(1, 2_000);
    let mut ddpg = DdpgAgent::new(DdpgConfig::default(), 1, &device, &mut rng);
    time("DDPG train step (batch 64, n = 1)", steps, || {
        memory.sample(&mut rng, 64, &mut batch);
        ddpg.learn(&mut batch);
    });
    let state = vec![0.5f32; FRAME_LEN];
    time("DDPG act (batch 1, n = 1)", steps * 10, || {
        std::hint::black_box(ddpg.policy(&state));
    });
    time(
        "replay sample (batch 32, n = 8, into f32)",
        steps * 10,
        || {
            dqn_memory.sample(&mut rng, 32, &mut batch);
        },
    );
}
