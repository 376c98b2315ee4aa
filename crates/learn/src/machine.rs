//! What a timing ran on, for benchmarks to print beside their figures (issue 16: these machines
//! come as an Intel Xeon with AVX-512 or an AMD EPYC with AVX2 only, and a figure means little
//! without which one, and which kernels the matrix products chose at run time).

/// The CPU's model name from `/proc/cpuinfo`, or `unknown` where there is none.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines()
                .find(|line| line.starts_with("model name"))
                .and_then(|line| line.split(':').nth(1))
                .map(|name| name.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// The kernels gemm (flex's matrix products and `fast_conv`'s) chooses on this CPU at run time:
/// its `x86-v4` AVX-512 kernels where the CPU has AVX-512F (this crate turns the feature on),
/// else its AVX2 and FMA kernels, else its generic ones.
pub fn gemm_kernels() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "AVX-512 (gemm x86-v4)";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return "AVX2 + FMA (gemm x86-v3)";
        }
    }
    "generic (no AVX2)"
}

/// One line: the CPU, its logical cores, and the kernels chosen.
pub fn describe() -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!(
        "cpu: {} ({cores} logical cores); matrix kernels: {}",
        cpu_model(),
        gemm_kernels()
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_description_names_the_cpu_and_the_kernels() {
        let line = super::describe();
        assert!(
            line.starts_with("cpu: ") && line.contains("matrix kernels: "),
            "{line}"
        );
        assert!(!super::cpu_model().is_empty());
    }
}
