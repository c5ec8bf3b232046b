//! The memory this process may still take, so that work too large for the machine is
//! refused with an error that says so, before it starts, rather than ended by an
//! allocation failure (an abort) or the kernel's OOM killer: the kernel's estimate of the
//! memory available without swapping (`MemAvailable` in `/proc/meminfo`), and under a
//! cgroup memory limit (a farm's job, a container; v2, or v1's memory controller) what the
//! limit leaves, and under an address-space limit (`ulimit -v`, which Grid Engine's
//! `h_vmem` sets) what it leaves over the process's virtual size.

/// Free memory in bytes, and what said so.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Free {
    pub bytes: u64,
    pub source: &'static str,
}

/// The memory this process may still take: the smallest of `MemAvailable`, what its
/// cgroup's memory limit leaves over its usage ([`cgroup_left`]) and what its address-space
/// limit leaves over its virtual size ([`address_space_left`]). `None` when none can be
/// read (not Linux), and no check is made.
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
        source: "the cgroup's memory limit",
    });
    let space = address_space_left().map(|bytes| Free {
        bytes,
        source: "the address-space limit (ulimit -v)",
    });
    [available, limit, space]
        .into_iter()
        .flatten()
        .min_by_key(|f| f.bytes)
}

/// What this process's address-space limit (`RLIMIT_AS`: `ulimit -v`, Grid Engine's
/// `h_vmem`) leaves over its virtual size (`VmSize` in `/proc/self/status`), in bytes;
/// `None` without a limit. Every allocation counts against it, resident or not, so past it
/// an allocation fails (an abort) however much memory the machine has free.
fn address_space_left() -> Option<u64> {
    // SAFETY: getrlimit writes only into the struct it is given.
    let mut limit: libc::rlimit = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut limit) } != 0
        || limit.rlim_cur == libc::RLIM_INFINITY
    {
        return None;
    }
    let status = std::fs::read_to_string("/proc/self/status").ok();
    let size = status.as_deref().and_then(|s| status_kb(s, "VmSize:"));
    Some(limit.rlim_cur.saturating_sub(size.unwrap_or(0)))
}

/// A `/proc` status or meminfo field's value given in kB (`key` with its colon), in bytes.
fn status_kb(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// What is free when `need` bytes exceed it (the work should be refused), `None` when they
/// fit or nothing can be known.
pub fn short_of(need: u64) -> Option<Free> {
    free().filter(|f| need > f.bytes)
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    status_kb(meminfo, "MemAvailable:")
}

/// What this process's cgroup memory limit leaves, in bytes (`None` without a limit):
/// cgroup v2's `memory.max` over `memory.current`, or on a v1 (or hybrid) hierarchy the
/// memory controller's `memory.limit_in_bytes` over `memory.usage_in_bytes`.
fn cgroup_left() -> Option<u64> {
    let cgroup = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let read = |path: std::path::PathBuf| std::fs::read_to_string(path).ok();
    let root = std::path::Path::new("/sys/fs/cgroup");
    let (v2, v1) = cgroup_paths(&cgroup);
    let v2 = v2.and_then(|p| {
        let dir = root.join(p);
        limit_left(
            read(dir.join("memory.max"))?,
            read(dir.join("memory.current")),
        )
    });
    v2.or_else(|| {
        let dir = root.join("memory").join(v1?);
        limit_left(
            read(dir.join("memory.limit_in_bytes"))?,
            read(dir.join("memory.usage_in_bytes")),
        )
    })
}

/// The cgroup v2 path and the v1 memory controller's path (relative, without the leading
/// `/`) in a `/proc/self/cgroup` text.
fn cgroup_paths(text: &str) -> (Option<&str>, Option<&str>) {
    let v2 = text.lines().find_map(|l| l.strip_prefix("0::"));
    let v1 = text.lines().find_map(|l| {
        let mut f = l.splitn(3, ':');
        let (_, controllers, path) = (f.next()?, f.next()?, f.next()?);
        controllers
            .split(',')
            .any(|c| c == "memory")
            .then_some(path)
    });
    (
        v2.map(|p| p.trim_start_matches('/')),
        v1.map(|p| p.trim_start_matches('/')),
    )
}

/// What a limit's text leaves over a usage's text: `None` for no limit (v2's `max`, v1's
/// page-counter maximum, anything from 2^62 bytes).
fn limit_left(limit: String, usage: Option<String>) -> Option<u64> {
    let limit: u64 = limit.trim().parse().ok().filter(|&l| l < 1 << 62)?;
    let usage: u64 = usage.and_then(|u| u.trim().parse().ok()).unwrap_or(0);
    Some(limit.saturating_sub(usage))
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
        let status = "Name:\tplume\nVmPeak:\t  300 kB\nVmSize:\t  250112 kB\nVmRSS:\t 9 kB\n";
        assert_eq!(status_kb(status, "VmSize:"), Some(250_112 * 1024));
        assert_eq!(shown(62_400_000_000), "62.4 GB");
        assert_eq!(shown(512_000_000), "512 MB");
    }

    #[test]
    fn cgroup_limits_are_found_on_v2_and_v1_hierarchies() {
        let hybrid = "5:devices:/\n4:memory:/process_api/1406\n1:cpu,cpuacct:/\n0::/\n";
        assert_eq!(cgroup_paths(hybrid), (Some(""), Some("process_api/1406")));
        let v2 = "0::/system.slice/job.scope\n";
        assert_eq!(cgroup_paths(v2), (Some("system.slice/job.scope"), None));
        assert_eq!(cgroup_paths("3:cpu,memory,pids:/farm\n").1, Some("farm"));
        let left = |l: &str, u: &str| limit_left(l.into(), Some(u.into()));
        assert_eq!(left("1000\n", "300\n"), Some(700));
        assert_eq!(left("max\n", "300\n"), None);
        assert_eq!(left("9223372036854771712\n", "300\n"), None);
        assert_eq!(left("100", "300"), Some(0));
        assert_eq!(limit_left("1000".into(), None), Some(1000));
    }
}
