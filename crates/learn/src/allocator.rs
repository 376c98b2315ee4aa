//! How a training process keeps the memory it frees (issue 16).
//!
//! Every update allocates and frees buffers of megabytes: the sampled batch's stacked states
//! (4.9 MB each for s and s′ at n = 8), the first layer's weight gradient (3 MB), and what the
//! autodiff graph holds between the passes. glibc's allocator hands blocks that large out as
//! fresh mappings and gives them back to the kernel when freed, so the next update touches new
//! pages: in a profile of a real `dqn-n8` run, page faults took 5.8 % of the samples and `free`
//! (the unmapping) 3 % (docs/BENCHMARKS.md). Raised thresholds keep those blocks in the heap,
//! where the next update reuses them already mapped.

/// Blocks up to this size come from the heap, not from a mapping of their own: glibc's largest
/// allowed value on 64-bit targets (`DEFAULT_MMAP_THRESHOLD_MAX`), above every per-update buffer.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HEAP_UP_TO: i32 = 32 << 20;

/// The heap gives memory back to the kernel only when this much lies free at its top: several
/// times the buffers one update frees (above), so a process keeps what the next update asks for.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const TRIM_ABOVE: i32 = 256 << 20;

/// Makes freed blocks of up to 32 MiB stay in the process for reuse, on Linux with glibc; a
/// no-op elsewhere (no other platform was profiled, and the browser does not train). Returns whether the allocator took both settings. Call it once, at the start of the
/// process, before the threads that train exist.
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes the allocator's thresholds; it is thread-safe and takes
        // effect for later allocations. Both values are within glibc's documented bounds.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, HEAP_UP_TO) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_ABOVE) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// glibc accepts both thresholds (a value above its bounds makes mallopt return 0).
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_both_thresholds() {
        assert!(keep_freed_memory());
    }
}
