//! Up-front checks of what a batch asks of the machine, so that a request that cannot fit is
//! refused with a clear error instead of aborting the process half-way (an allocation failure
//! aborts a Rust program) or starting thousands of OS threads.

use crate::error::{Result, SimError};

/// Most worker threads per core a pool may have: beyond a few per core threads only add
/// switching, and thousands of them exhaust the process's limits.
pub const THREADS_PER_CORE: usize = 4;

/// Memory one env holds (its rapier world, contact caches and buffers), bytes: the resident set
/// grew by 0.25–0.29 MiB per env over 300–2,000 h1_walking, far_reach and box_push envs after
/// 20–500 steps; rounded up to leave room for what grows later.
pub const ENV_BYTES: u64 = 512 << 10;

/// Cores this process may use.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The largest thread count a pool accepts.
pub fn max_threads() -> usize {
    THREADS_PER_CORE * cores()
}

/// Refuses a thread count above [`max_threads`].
pub fn check_threads(threads: usize) -> Result<()> {
    let max = max_threads();
    if threads > max {
        return Err(SimError::Config(format!(
            "threads = {threads} is more than the maximum of {max} ({THREADS_PER_CORE} per core, {} cores here)",
            cores()
        )));
    }
    Ok(())
}

/// Memory a new allocation can get, bytes: MemAvailable of /proc/meminfo, or less where a cgroup
/// limit (a container) leaves less. None where neither can be read (the check is then skipped).
pub fn available_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
        line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kib| kib * 1024)
    });
    let read = |p: &str| std::fs::read_to_string(p).ok().and_then(|s| s.trim().parse::<u64>().ok());
    let cgroup = match (read("/sys/fs/cgroup/memory.max"), read("/sys/fs/cgroup/memory.current")) {
        (Some(max), Some(used)) => Some(max.saturating_sub(used)),
        _ => None, // no cgroup v2 limit ("max" does not parse)
    };
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Refuses `n` items of about `each` bytes that would not fit in the available memory.
pub fn check_memory(what: &str, n: usize, each: u64) -> Result<()> {
    let need = each.saturating_mul(n as u64);
    match available_memory() {
        Some(available) if need > available => Err(SimError::Memory(format!(
            "{what} would need about {} ({} each), but {} is available",
            size(need),
            size(each),
            size(available)
        ))),
        _ => Ok(()),
    }
}

fn size(bytes: u64) -> String {
    let gib = bytes as f64 / (1u64 << 30) as f64;
    if gib >= 1.0 {
        format!("{gib:.1} GiB")
    } else {
        format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_what_cannot_fit_and_says_how_much() {
        if available_memory().is_none() {
            eprintln!("skipped: no /proc/meminfo");
            return;
        }
        let e = check_memory("10000000 h1_walking envs", 10_000_000, ENV_BYTES).unwrap_err().to_string();
        assert!(e.contains("would need about 4882.8 GiB (0.5 MiB each), but") && e.contains("available"), "{e}");
        check_memory("4 envs", 4, ENV_BYTES).unwrap();
    }

    #[test]
    fn caps_threads() {
        check_threads(max_threads()).unwrap();
        let e = check_threads(10_000).unwrap_err().to_string();
        assert!(e.contains("threads = 10000 is more than the maximum"), "{e}");
    }
}
