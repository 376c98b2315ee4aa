//! Times one training step of each agent (sample a batch from a full replay, forward and
//! backward of the online networks, target forward, Adam, soft update) and one batch-1 action,
//! on each backend asked for in `MDRL_BENCH_BACKENDS` (default `flex`; `tch_cpu`, `tch_cuda`
//! and `wgpu` in builds with those features), then each convolution through burn's conv2d and
//! through `fast_conv`. `cargo bench -p mdrl-learn --bench train_step`; figures in
//! docs/BENCHMARKS.md. `MDRL_BENCH_STEPS` sets the timed steps (default 30); each figure is the
//! median call, with the mean beside it.
//!
//! When PyTorch is importable (by `MDRL_TORCH_PYTHON`, default `python3`), the same steps are
//! timed by `benches/reference/train_step.py` in the same session and the ratios printed.

use std::time::Instant;

use burn::module::Module;
use burn::prelude::Device;

use mdrl_core::{FRAME_LEN, Frame, Rng};
use mdrl_learn::{
    BackendKind, Batch, DdpgAgent, DdpgConfig, DqnAgent, DqnConfig, Replay, cpu_device,
};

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

/// Runs the PyTorch reference, if PyTorch is there: `label → milliseconds`.
fn pytorch_reference(steps: usize) -> Option<Vec<(String, f64)>> {
    let python = std::env::var("MDRL_TORCH_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../benches/reference/train_step.py"
    );
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "2".into());
    let output = std::process::Command::new(python)
        .args([script, "--steps", &steps.to_string(), "--threads", &threads])
        .output()
        .ok()?;
    if !output.status.success() {
        println!(
            "(no PyTorch reference: {})",
            String::from_utf8_lossy(&output.stderr)
                .lines()
                .last()
                .unwrap_or("it failed")
        );
        return None;
    }
    let text = String::from_utf8_lossy(&output.stdout).into_owned();
    Some(
        text.lines()
            .filter_map(|l| l.split_once('\t'))
            .filter_map(|(k, v)| Some((k.to_string(), v.trim().parse().ok()?)))
            .collect(),
    )
}

/// The process's peak resident memory (Linux `VmHWM`).
fn peak_rss() -> Option<String> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(format!("{:.0} MB", kb / 1024.0))
}

/// Times `steps` calls of `f` one by one, after three for warm-up (allocations, lazy
/// initialisation): the median and the mean, in milliseconds. The median is the figure,
/// because this machine's neighbours slow a run down in bursts: a few calls of several times
/// the usual length move the mean by 10 to 20 % between runs of the same binary, and the
/// median much less (docs/BENCHMARKS.md).
fn median_and_mean(steps: usize, f: &mut dyn FnMut()) -> (f64, f64) {
    for _ in 0..3 {
        f();
    }
    let mut calls: Vec<f64> = (0..steps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1000.0
        })
        .collect();
    let mean = calls.iter().sum::<f64>() / steps as f64;
    calls.sort_by(f64::total_cmp);
    (calls[steps / 2], mean)
}

/// Prints the median and the mean of `steps` calls of `f`; returns the median.
fn time(label: &str, steps: usize, mut f: impl FnMut()) -> f64 {
    let (median, mean) = median_and_mean(steps, &mut f);
    println!("{label:<48} {median:8.2} ms   (mean {mean:.2})");
    median
}

/// Each convolution of the DQN (batch 32, n = 8) through burn's conv2d and through the custom
/// operation of `mdrl_learn::fast_conv`: forward alone, and forward + backward under autodiff
/// (weight and bias gradients; the input's too for the second and third layers).
fn conv_layers(steps: usize, device: &Device) {
    use burn::nn::conv::{Conv2d, Conv2dConfig};
    use burn::tensor::{Distribution, Tensor};
    use mdrl_learn::fast_conv::conv2d;
    let layers = [
        ("conv1 8→32 8×8/4 on 60×80", [8, 32], 8, 4, [60, 80]),
        ("conv2 32→64 4×4/2 on 14×19", [32, 64], 4, 2, [14, 19]),
        ("conv3 64→64 3×3/1 on 6×8", [64, 64], 3, 1, [6, 8]),
    ];
    println!(
        "\nconvolutions, batch 32 ({:>9} / {:>9})",
        "burn", "fast_conv"
    );
    for (label, channels, kernel, stride, [h, w]) in layers {
        let train = device.clone().autodiff();
        let layer: Conv2d = Conv2dConfig::new(channels, [kernel, kernel])
            .with_stride([stride, stride])
            .init(&train);
        let plain = layer.valid();
        let x = Tensor::<4>::random(
            [32, channels[0], h, w],
            Distribution::Uniform(0.0, 1.0),
            device,
        );
        let quiet = |f: &mut dyn FnMut()| median_and_mean(steps, f).0;
        let fwd_burn = quiet(&mut || drop(plain.forward(x.clone()).into_data()));
        let fwd_fast = quiet(&mut || drop(conv2d(&plain, x.clone()).into_data()));
        let input_grad = stride != 4; // the first layer's input is the state: no gradient
        let xt = || {
            let xt = Tensor::<4>::from_data(x.clone().into_data(), &train);
            if input_grad { xt.require_grad() } else { xt }
        };
        let bwd_burn = quiet(&mut || drop(layer.forward(xt()).sum().backward()));
        let bwd_fast = quiet(&mut || drop(conv2d(&layer, xt()).sum().backward()));
        println!(
            "  {label:<28} forward {fwd_burn:6.2} / {fwd_fast:6.2} ms   forward + backward {bwd_burn:6.2} / {bwd_fast:6.2} ms"
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return; // `cargo bench -- --list` (libtest's protocol): nothing to list
    }
    let steps: usize = std::env::var("MDRL_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "default".into());
    println!("{}", mdrl_learn::machine::describe());
    println!("RAYON_NUM_THREADS={threads}, {steps} timed steps each");
    let mut rng = Rng::new(1);
    let n = 8;
    let dqn_memory = replay(n, 2_000);
    let ddpg_memory = replay(1, 2_000);
    let mut batch = Batch::default();

    // Every backend asked for (`MDRL_BENCH_BACKENDS=flex,tch_cpu,wgpu`) that this build has.
    let asked = std::env::var("MDRL_BENCH_BACKENDS").unwrap_or_else(|_| "flex".into());
    let mut ours: Vec<(String, &str, f64)> = Vec::new();
    for name in asked.split(',') {
        let Some(kind) = BackendKind::from_name(name.trim()) else {
            println!("(no backend named {name})");
            continue;
        };
        let device = match kind.device() {
            Ok(device) => device,
            Err(e) => {
                println!("({}: {})", kind.name(), e.message);
                continue;
            }
        };
        println!("\nbackend {}", kind.name());
        let mut dqn = DqnAgent::new(DqnConfig::default(), n, &device, &mut rng);
        let ms = time("DQN train step (batch 32, n = 8)", steps, || {
            dqn_memory.sample(&mut rng, 32, &mut batch);
            dqn.learn(&mut batch);
        });
        ours.push((kind.name().into(), "DQN train step (batch 32, n = 8)", ms));
        if kind == BackendKind::Flex {
            // flex's default is two half-batch passes at once (data_parallel); the one pass
            // over the whole batch, with flex's per-operation threads, for comparison.
            dqn.set_split(false);
            time("  the same as one pass (no halves)", steps, || {
                dqn_memory.sample(&mut rng, 32, &mut batch);
                dqn.learn(&mut batch);
            });
            dqn.set_split(true);
        }
        let online = dqn.online().valid();
        let mut target = Some(dqn.target().valid());
        time("  of which: soft target update (DQN)", steps, || {
            let blended =
                mdrl_learn::soft_update::soft_update(target.take().unwrap(), &online, 0.005);
            target = Some(blended);
        });
        let state = vec![0.5f32; n * FRAME_LEN];
        let ms = time("DQN act (batch 1, n = 8)", steps * 10, || {
            std::hint::black_box(dqn.q_values(&state));
        });
        ours.push((kind.name().into(), "DQN act (batch 1, n = 8)", ms));

        let mut ddpg = DdpgAgent::new(DdpgConfig::default(), 1, &device, &mut rng);
        let ms = time("DDPG train step (batch 64, n = 1)", steps, || {
            ddpg_memory.sample(&mut rng, 64, &mut batch);
            ddpg.learn(&mut batch);
        });
        ours.push((kind.name().into(), "DDPG train step (batch 64, n = 1)", ms));
        if kind == BackendKind::Flex {
            ddpg.set_split(false);
            time("  the same as one pass (no halves)", steps, || {
                ddpg_memory.sample(&mut rng, 64, &mut batch);
                ddpg.learn(&mut batch);
            });
            ddpg.set_split(true);
        }
        let state = vec![0.5f32; FRAME_LEN];
        time("DDPG act (batch 1, n = 1)", steps * 10, || {
            std::hint::black_box(ddpg.policy(&state));
        });
    }
    println!();
    time(
        "replay sample (batch 32, n = 8, into f32)",
        steps * 10,
        || {
            dqn_memory.sample(&mut rng, 32, &mut batch);
        },
    );

    conv_layers(steps, &cpu_device());

    // Long-term memory at the paper's size, filled, and what the process holds at its peak.
    let full = replay(8, 50_000);
    println!(
        "replay of {} transitions, n = 8: {:.0} MB allocated; process peak RSS {}",
        full.len(),
        full.allocated_bytes() as f64 / 1e6,
        peak_rss().unwrap_or_else(|| "unknown".into())
    );
    drop(full);

    if let Some(reference) = pytorch_reference(steps) {
        println!("\nPyTorch reference on the CPU, same session:");
        for (backend, label, ms) in &ours {
            if let Some((_, torch_ms)) = reference.iter().find(|(l, _)| l == label) {
                println!(
                    "{label:<48} {torch_ms:8.2} ms   {backend} / PyTorch = {:.2}",
                    ms / torch_ms
                );
            }
        }
    }
}
