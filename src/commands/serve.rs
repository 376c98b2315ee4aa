//! `mdrl serve`: the server of the browser demo and of training runs (see `server/`).

use std::path::PathBuf;

use mdrl_robot::control::RobotPorts;
use mdrl_server::{RobotStartup, ServeOptions};

use crate::cli::{Executor, ServeArgs};

/// How often the server asks Slurm about a run's job and reads its new metrics.
const SLURM_POLL: std::time::Duration = std::time::Duration::from_secs(1);

pub fn run(args: ServeArgs) -> Result<(), String> {
    let slurm = slurm_executor(&args)?;
    let site_root = args
        .site
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    if !site_root.join("index.html").is_file() {
        return Err(format!("--site: {} has no index.html", site_root.display()));
    }
    tracing_subscriber::fmt()
        .with_target(false)
        .with_writer(std::io::stderr)
        .init();
    let robot = match (
        args.robot_kobuki,
        args.robot_ranges,
        args.robot_depth,
        args.robot_weights,
    ) {
        (Some(kobuki), Some(ranges), Some(depth), Some(weights)) => Some(RobotStartup {
            ports: RobotPorts {
                kobuki,
                ranges,
                depth,
                depth_size: args.robot_depth_size,
            },
            weights,
            learn: args.robot_learn,
        }),
        _ => None, // clap requires all four together
    };
    let options = ServeOptions {
        addr: args.addr,
        data_dir: args.data,
        site_root,
        max_concurrent_runs: args.max_runs as usize,
        robot,
        token: args.token,
        slurm,
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the async runtime: {e}"))?;
    runtime
        .block_on(mdrl_server::serve(options.clone()))
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::AddrInUse {
                format!("--addr: {} is in use", options.addr)
            } else {
                format!("serving: {e}")
            }
        })
}

/// The Slurm executor `--executor slurm` asks for, checked before the server starts: its
/// options, sbatch on PATH, and the binary the jobs run. Slurm's flags alone are refused.
fn slurm_executor(args: &ServeArgs) -> Result<Option<mdrl_server::SlurmExecutor>, String> {
    if args.executor == Executor::Local {
        return match args.slurm.first_given() {
            Some(flag) => Err(format!("{flag} is for --executor slurm")),
            None => Ok(None),
        };
    }
    let options = args.slurm.options();
    options.check()?;
    if mdrl_slurm::client::find_on_path("sbatch").is_none() {
        return Err(
            "--executor slurm: sbatch is not on PATH (run the server on a Slurm login node)"
                .to_string(),
        );
    }
    let data = std::path::absolute(&args.data).map_err(|e| format!("--data: {e}"))?;
    if data.display().to_string().chars().any(char::is_whitespace) {
        return Err(format!(
            "--data {}: with --executor slurm the data dir may not contain spaces (sbatch splits its #SBATCH lines on them)",
            data.display()
        ));
    }
    Ok(Some(mdrl_server::SlurmExecutor {
        options,
        mdrl: std::env::current_exe().map_err(|e| format!("this binary's path: {e}"))?,
        poll: SLURM_POLL,
    }))
}
