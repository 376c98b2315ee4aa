//! Times one training step of each agent (sample a batch from a full replay, forward and
//! backward of the online networks, target forward, Adam, soft update) and one batch-1 action,
//! on each backend asked for in `MDRL_BENCH_BACKENDS` (default `flex`; `tch_cpu`, `tch_cuda`
//! and `wgpu` in builds with those features), then each convolution through burn's conv2d and
//! through `fast_conv`. `cargo bench -p mdrl-learn --bench train_step`; figures in
//! docs/BENCHMARKS.md. `MDRL_BENCH_STEPS` sets the timed steps (default 30); each figure is the
//! median call, with the mean beside it.
//!
//! When PyTorch is importable (by `MDRL_TORCH_PYTHON`, default `python3`), the DQN step, the DQN
//! act and the DDPG step alternate with the same steps of `benches/reference/train_step.py` in
//! `MDRL_BENCH_ROUNDS` rounds (default 5) and each ratio is printed with its rounds' range. Then
//! the fully connected layers at half a batch, against gemm's products for them.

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

/// The PyTorch reference (`benches/reference/train_step.py --serve`), kept running so that its
/// calls can alternate with ours in short rounds.
struct Reference {
    child: std::process::Child,
    input: std::process::ChildStdin,
    output: std::io::BufReader<std::process::ChildStdout>,
}

impl Reference {
    /// Starts the reference by `MDRL_TORCH_PYTHON` (default `python3`) and waits until it has
    /// built its networks; `None`, with the reason printed, where PyTorch is not there.
    fn start() -> Option<Self> {
        use std::io::BufRead;
        use std::process::{Command, Stdio};
        let python = std::env::var("MDRL_TORCH_PYTHON").unwrap_or_else(|_| "python3".into());
        let script = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../benches/reference/train_step.py"
        );
        let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "2".into());
        let mut child = match Command::new(&python)
            .args([script, "--serve", "--threads", &threads])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
        {
            Ok(child) => child,
            Err(e) => {
                println!("(no PyTorch reference: {python}: {e})");
                return None;
            }
        };
        let input = child.stdin.take()?;
        let mut output = std::io::BufReader::new(child.stdout.take()?);
        let mut line = String::new();
        if output.read_line(&mut line).ok()? == 0 || line.trim() != "ready" {
            println!("(no PyTorch reference: {python} could not run {script} with torch)");
            let _ = child.wait();
            return None;
        }
        Some(Self {
            child,
            input,
            output,
        })
    }

    /// `count` calls of the reference's measurement `label`, each in milliseconds.
    fn calls(&mut self, label: &str, count: usize) -> Vec<f64> {
        use std::io::{BufRead, Write};
        writeln!(self.input, "{label}\t{count}").expect("the reference reads its input");
        let mut line = String::new();
        self.output
            .read_line(&mut line)
            .expect("the reference answers");
        let (answered, calls) = line
            .trim_end()
            .split_once('\t')
            .expect("an answer is <label>\\t<calls>");
        assert_eq!(answered, label, "the reference answers what was asked");
        calls
            .split(',')
            .map(|ms| ms.parse().expect("a call's milliseconds"))
            .collect()
    }
}

impl Drop for Reference {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The median of some call times.
fn median(calls: &mut [f64]) -> f64 {
    calls.sort_by(f64::total_cmp);
    calls[calls.len() / 2]
}

/// How many rounds a paired measurement alternates (`MDRL_BENCH_ROUNDS`, default 5).
fn rounds() -> usize {
    std::env::var("MDRL_BENCH_ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&r| r > 0)
        .unwrap_or(5)
}

/// Times `f` against the reference's `label` in alternating rounds: ours `per_round` calls,
/// then the reference's, `rounds()` times, after three calls of ours for warm-up. Prints the
/// median of all our calls, of all the reference's, their ratio, and the lowest and highest of
/// the rounds' own ratios. A burst of the machine's neighbours falls on both sides alike, where
/// one block of ours followed by one block of theirs minutes later let it fall on one side only:
/// the same binary's ratio then moved by 0.2 to 0.3 between runs (docs/BENCHMARKS.md).
fn paired(label: &str, per_round: usize, reference: &mut Reference, f: &mut dyn FnMut()) {
    for _ in 0..3 {
        f();
    }
    let (mut ours, mut theirs, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds() {
        let mut round = calls_ms(per_round, f);
        let mut other = reference.calls(label, per_round);
        ratios.push(median(&mut round) / median(&mut other));
        ours.extend(round);
        theirs.extend(other);
    }
    let (ours, theirs) = (median(&mut ours), median(&mut theirs));
    let (low, high) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &r| (l.min(r), h.max(r)));
    println!(
        "{label:<48} {ours:8.2} ms   PyTorch {theirs:8.2} ms   ratio {:.2} (rounds {low:.2} to {high:.2})",
        ours / theirs
    );
}

/// `count` calls of `f`, each timed, in milliseconds.
fn calls_ms(count: usize, f: &mut dyn FnMut()) -> Vec<f64> {
    (0..count)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1000.0
        })
        .collect()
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
    let mut calls = calls_ms(steps, f);
    let mean = calls.iter().sum::<f64>() / steps as f64;
    (median(&mut calls), mean)
}

/// Prints the median and the mean of `steps` calls of `f`; returns the median.
fn time(label: &str, steps: usize, mut f: impl FnMut()) -> f64 {
    let (median, mean) = median_and_mean(steps, &mut f);
    println!("{label:<48} {median:8.2} ms   (mean {mean:.2})");
    median
}

/// `steps` calls of `f`: alternated with the PyTorch reference's calls of the same `label` in
/// rounds ([`paired`]) where the reference runs, else alone ([`time`]).
fn measure(label: &str, steps: usize, reference: &mut Option<Reference>, f: &mut dyn FnMut()) {
    match reference {
        Some(reference) => paired(label, steps.div_ceil(rounds()), reference, f),
        None => {
            time(label, steps, f);
        }
    }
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

/// The DQN's fully connected layers at half a batch (16 rows, what each half of an update runs)
/// on one thread, as each half runs them: burn's `Linear` forward alone, and forward + backward
/// under autodiff (weight, bias and input gradients), against the three matrix products that
/// pass needs, done by the convolutions' own gemm call on the same thread (forward, weight
/// gradient, input gradient): the floor for these shapes.
fn linear_layers(steps: usize, device: &Device) {
    use burn::nn::LinearConfig;
    use burn::tensor::{Distribution, Tensor};
    use mdrl_learn::fast_conv::kernels::{Matrix, Product, matmul_as};
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    println!("\nfully connected layers, 16 rows on one thread (burn / three gemm products)");
    for (label, inputs, outputs) in [("fc1 1536→512", 1536, 512), ("fc2 512→256", 512, 256)] {
        let rows = 16;
        let train = device.clone().autodiff();
        let layer = LinearConfig::new(inputs, outputs).init(&train);
        let plain = layer.valid();
        let x = Tensor::<2>::random([rows, inputs], Distribution::Uniform(0.0, 1.0), device);
        let quiet = |f: &mut (dyn FnMut() + Send)| pool.install(|| median_and_mean(steps, f).0);
        let fwd = quiet(&mut || drop(plain.forward(x.clone()).into_data()));
        let xt = || Tensor::<2>::from_data(x.clone().into_data(), &train).require_grad();
        let bwd = quiet(&mut || drop(layer.forward(xt()).sum().backward()));
        let a = vec![0.5f32; rows * inputs];
        let w = vec![0.25f32; inputs * outputs];
        let g = vec![1.0f32; rows * outputs];
        let mut y = vec![0.0f32; rows * outputs];
        let mut gw = vec![0.0f32; inputs * outputs];
        let mut gx = vec![0.0f32; rows * inputs];
        let (k, n) = (inputs, outputs);
        // The convolutions' own product (`fast_conv::kernels`), on this thread only.
        let one_thread = Product {
            threaded: false,
            accumulate: false,
        };
        let raw = quiet(&mut || {
            // Views (data, rows, cols, row stride, column stride) of x, W and g, row-major.
            let (x, x_t) = (
                Matrix::new(&a, rows, k, k, 1),
                Matrix::new(&a, k, rows, 1, k),
            );
            let (w_view, w_t) = (Matrix::new(&w, k, n, n, 1), Matrix::new(&w, n, k, 1, n));
            matmul_as(one_thread, x, w_view, &mut y); // x·W
            matmul_as(one_thread, x_t, Matrix::new(&g, rows, n, n, 1), &mut gw); // xᵀ·g
            matmul_as(one_thread, Matrix::new(&g, rows, n, n, 1), w_t, &mut gx); // g·Wᵀ
        });
        println!(
            "  {label:<28} forward {fwd:6.3} ms   forward + backward {bwd:6.3} ms   three gemm products {raw:6.3} ms"
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return; // `cargo bench -- --list` (libtest's protocol): nothing to list
    }
    // As `mdrl` does at its start, so that the step is timed as a run takes it.
    mdrl_learn::allocator::keep_freed_memory();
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
    let mut reference = Reference::start();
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
        measure(
            "DQN train step (batch 32, n = 8)",
            steps,
            &mut reference,
            &mut || {
                dqn_memory.sample(&mut rng, 32, &mut batch);
                dqn.learn(&mut batch);
            },
        );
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
        measure(
            "DQN act (batch 1, n = 8)",
            steps * 10,
            &mut reference,
            &mut || {
                std::hint::black_box(dqn.q_values(&state));
            },
        );

        let mut ddpg = DdpgAgent::new(DdpgConfig::default(), 1, &device, &mut rng);
        measure(
            "DDPG train step (batch 64, n = 1)",
            steps,
            &mut reference,
            &mut || {
                ddpg_memory.sample(&mut rng, 64, &mut batch);
                ddpg.learn(&mut batch);
            },
        );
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
    linear_layers(steps, &cpu_device());

    // Long-term memory at the paper's size, filled, and what the process holds at its peak.
    let full = replay(8, 50_000);
    println!(
        "replay of {} transitions, n = 8: {:.0} MB allocated; process peak RSS {}",
        full.len(),
        full.allocated_bytes() as f64 / 1e6,
        peak_rss().unwrap_or_else(|| "unknown".into())
    );
    drop(full);
}
