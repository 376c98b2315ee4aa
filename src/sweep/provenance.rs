//! Where a run was made: the commit of the binary, the CPU model and the core count, recorded
//! with every run of a sweep so that its wall time can be read against its machine.

use serde::{Deserialize, Serialize};

/// The machine a run (or part of one) ran on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// The CPU's model name, as `/proc/cpuinfo` gives it (`unknown` elsewhere).
    pub cpu: String,
    /// Cores this process may use.
    pub cores: usize,
    /// The host's name, so runs of a sweep spread over machines can be told apart.
    pub host: String,
}

/// The commit the binary was built from (`build.rs`), `-dirty` when the tree had changes.
pub const COMMIT: &str = env!("MDRL_COMMIT");

impl Machine {
    /// This machine.
    pub fn this() -> Self {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let cpu = cpuinfo
            .lines()
            .find_map(|line| {
                let (key, value) = line.split_once(':')?;
                (key.trim() == "model name").then(|| value.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".to_string());
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map(|h| h.trim().to_string())
            .unwrap_or_else(|_| "unknown".to_string());
        Self {
            cpu,
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            host,
        }
    }
}
