//! What this process may allocate: the least of the system's available
//! memory (`MemAvailable` of `/proc/meminfo`), the room left under its
//! cgroup's memory limit (v2 `memory.max` or v1 `memory.limit_in_bytes`,
//! less what the cgroup uses beyond its reclaimable page cache), and the
//! room left under `RLIMIT_AS` (`ulimit -v`: the limit less the address
//! space already mapped, less what each worker thread's malloc arena
//! reserves). Where none is known (not Linux) nothing is refused.

use std::path::Path;

/// A malloc arena's reservation of address space per thread (glibc:
/// `HEAP_MAX_SIZE`, 64 MiB on 64-bit), counted against `RLIMIT_AS` only.
const ARENA: u64 = 64 << 20;

/// What the process may allocate, and which limit says so.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Available {
    /// Bytes; `u64::MAX` when no limit is known.
    pub bytes: u64,
    /// The limit that binds.
    pub limit: Limit,
}

/// The limits [`available`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// The system's `MemAvailable`.
    System,
    /// The process's cgroup memory limit.
    Cgroup,
    /// `RLIMIT_AS` (`ulimit -v`).
    AddressSpace,
    /// None known.
    Unknown,
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Limit::System => "the system's available memory",
            Limit::Cgroup => "room under the cgroup's memory limit",
            Limit::AddressSpace => "room under the address-space limit (ulimit -v)",
            Limit::Unknown => "no known limit",
        })
    }
}

/// What this process may allocate now: the least of the system's available
/// memory, the room under its cgroup's limit and under `RLIMIT_AS`.
pub fn available() -> Available {
    let threads = rayon::current_num_threads() as u64;
    let candidates = [
        (meminfo_available(), Limit::System),
        (cgroup_room(), Limit::Cgroup),
        (address_space_room(threads), Limit::AddressSpace),
    ];
    candidates
        .into_iter()
        .filter_map(|(bytes, limit)| bytes.map(|bytes| Available { bytes, limit }))
        .min_by_key(|a| a.bytes)
        .unwrap_or(Available {
            bytes: u64::MAX,
            limit: Limit::Unknown,
        })
}

/// A `key:   123 kB` line's value in bytes.
fn kib_field(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let rest = line[key.len()..].trim_start_matches(':').trim();
    let kib: u64 = rest.split_whitespace().next()?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

fn meminfo_available() -> Option<u64> {
    kib_field(
        &std::fs::read_to_string("/proc/meminfo").ok()?,
        "MemAvailable",
    )
}

/// The limit less the address space this process has mapped
/// (`VmSize`), less one malloc arena per worker thread and the main one.
fn address_space_room(threads: u64) -> Option<u64> {
    let limit = crate::os::address_space_limit()?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let mapped = kib_field(&status, "VmSize")?;
    let arenas = ARENA.saturating_mul(threads + 1);
    Some(limit.saturating_sub(mapped).saturating_sub(arenas))
}

/// The peak resident memory of this process so far (`VmHWM`), in bytes.
pub fn peak_resident() -> Option<u64> {
    kib_field(&std::fs::read_to_string("/proc/self/status").ok()?, "VmHWM")
}

/// The room under this process's cgroup memory limit: the limit less
/// what the cgroup uses beyond its inactive page cache (which the kernel
/// reclaims first). `None` without a limit.
fn cgroup_room() -> Option<u64> {
    let cgroups = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let root = Path::new("/sys/fs/cgroup");
    let read = |dir: &Path, file: &str| std::fs::read_to_string(dir.join(file)).ok();
    for (v2, path) in cgroup_paths(&cgroups) {
        // The process's own folder, or (in a container, where the mount
        // is the cgroup itself) the mount's root.
        let base = if v2 {
            root.to_path_buf()
        } else {
            root.join("memory")
        };
        let dirs = [base.join(path.trim_start_matches('/')), base];
        let (limit, usage, stat) = if v2 {
            ("memory.max", "memory.current", "inactive_file")
        } else {
            (
                "memory.limit_in_bytes",
                "memory.usage_in_bytes",
                "total_inactive_file",
            )
        };
        for dir in dirs.iter() {
            let Some(max) = read(dir, limit).and_then(|s| s.trim().parse::<u64>().ok()) else {
                continue;
            };
            // v1 writes "no limit" as a page-rounded i64::MAX.
            if max >= 1 << 60 {
                break;
            }
            let used = read(dir, usage).and_then(|s| s.trim().parse::<u64>().ok());
            let cache = read(dir, "memory.stat").and_then(|s| stat_field(&s, stat));
            let used = used.unwrap_or(0).saturating_sub(cache.unwrap_or(0));
            return Some(max.saturating_sub(used));
        }
    }
    None
}

/// `(is v2, path)` of the memory cgroups in `/proc/self/cgroup`: the v2
/// line `0::/path` and a v1 line whose controllers include `memory`.
fn cgroup_paths(text: &str) -> Vec<(bool, &str)> {
    text.lines()
        .filter_map(|line| {
            let mut f = line.splitn(3, ':');
            let (id, controllers, path) = (f.next()?, f.next()?, f.next()?);
            if id == "0" && controllers.is_empty() {
                Some((true, path))
            } else if controllers.split(',').any(|c| c == "memory") {
                Some((false, path))
            } else {
                None
            }
        })
        .collect()
}

/// A `key value` line of a cgroup's `memory.stat`.
fn stat_field(text: &str, key: &str) -> Option<u64> {
    text.lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(' ')?.trim().parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proc_fields_parse() {
        let status = "Name:\tphongref\nVmPeak:\t  2000 kB\nVmSize:\t  1500 kB\nVmHWM:\t 12 kB\n";
        assert_eq!(kib_field(status, "VmSize"), Some(1500 * 1024));
        assert_eq!(kib_field(status, "VmHWM"), Some(12 * 1024));
        assert_eq!(
            kib_field("MemAvailable:   23531492 kB\n", "MemAvailable"),
            Some(23531492 * 1024)
        );
        assert_eq!(kib_field(status, "VmSwap"), None);
        let stat = "cache 10\ninactive_file 4096\ntotal_inactive_file 8192\n";
        assert_eq!(stat_field(stat, "inactive_file"), Some(4096));
        assert_eq!(stat_field(stat, "total_inactive_file"), Some(8192));
    }

    #[test]
    fn cgroup_lines_name_the_memory_controller() {
        let v1 = "9:name=systemd:/\n4:memory:/box/1\n3:cpu,cpuacct:/x\n0::/\n";
        assert_eq!(cgroup_paths(v1), vec![(false, "/box/1"), (true, "/")]);
        let v2 = "0::/user.slice/session-1.scope\n";
        assert_eq!(
            cgroup_paths(v2),
            vec![(true, "/user.slice/session-1.scope")]
        );
        assert_eq!(cgroup_paths("2:cpu,memory:/a\n"), vec![(false, "/a")]);
    }
}
