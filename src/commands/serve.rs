//! `mdrl serve`: the server of the browser demo and of training runs (see `server/`).

use std::path::PathBuf;

use mdrl_robot::control::RobotPorts;
use mdrl_server::{RobotStartup, ServeOptions};

use crate::cli::ServeArgs;

pub fn run(args: ServeArgs) -> Result<(), String> {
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
