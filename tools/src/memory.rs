//! The memory this process may still take, so that work too large for the machine is
//! refused with an error that says so, before it starts, rather than ended by an
//! allocation failure (an abort) or the kernel's OOM killer: the kernel's estimate of the
//! memory available without swapping (`MemAvailable` in `/proc/meminfo`), and under a
//! cgroup v2 memory limit (a farm's job, a container) what the limit leaves.

/// Free memory in bytes, and what said so.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Free {
    pub bytes: u64,
    pub source: &'static str,
}

/// The memory this process may still take: the smaller of `MemAvailable` and what its
/// cgroup's `memory.max` leaves over `memory.current`. `None` when neither can be read
/// (not Linux), and no check is made.
pub fn free() -> Option<Free> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let available = meminfo
        .as_deref()
        .and_then(mem_available)
        .map(|bytes| Free {
            bytes,
            source: "MemAvailable",
        });
    let limit = cgroup_left().map(|bytes| Free {
        bytes,
        source: "the cgroup's memory.max",
    });
    match (available, limit) {
        (Some(a), Some(l)) => Some(if l.bytes < a.bytes { l } else { a }),
        (a, l) => a.or(l),
    }
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// What this process's cgroup v2 memory limit leaves, in bytes (`None` without a limit).
fn cgroup_left() -> Option<u64> {
    let cgroup = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let path = cgroup.lines().find_map(|l| l.strip_prefix("0::"))?;
    let dir = std::path::Path::new("/sys/fs/cgroup").join(path.trim_start_matches('/'));
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).ok();
    let max: u64 = read("memory.max")?.trim().parse().ok()?; // "max": no limit
    let current: u64 = read("memory.current")
        .and_then(|c| c.trim().parse().ok())
        .unwrap_or(0);
    Some(max.saturating_sub(current))
}

/// `bytes` for people: "62.4 GB", "512 MB".
pub fn shown(bytes: u64) -> String {
    let gb = bytes as f64 / 1e9;
    if gb >= 1.0 {
        format!("{gb:.1} GB")
    } else {
        format!("{:.0} MB", bytes as f64 / 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mem_available_is_read_in_bytes() {
        let text =
            "MemTotal:       24571336 kB\nMemFree:         1000 kB\nMemAvailable:   24200284 kB\n";
        assert_eq!(mem_available(text), Some(24_200_284 * 1024));
        assert_eq!(mem_available("MemTotal: 5 kB\n"), None);
        assert_eq!(shown(62_400_000_000), "62.4 GB");
        assert_eq!(shown(512_000_000), "512 MB");
    }
}
