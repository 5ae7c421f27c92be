//! The process meters of a run, from the kernel's accounts: whether a process is alive, the
//! peak resident set of this process, and the CPU time of a set of processes over the ticks played
//! (`/proc/<pid>/schedstat`). The timing of decisions and ticks is [`crate::latency`]'s.

use nix::errno::Errno;
use nix::sys::signal::kill;
use nix::unistd::Pid;

/// Whether process `pid` exists (under any user). A pid no process can have is not alive.
pub fn pid_alive(pid: u32) -> bool {
    let Ok(raw) = i32::try_from(pid) else {
        return false;
    };
    // Signal 0 only checks; EPERM means it exists under another user.
    !matches!(kill(Pid::from_raw(raw), None), Err(Errno::ESRCH))
}

/// Peak resident set size of this process (KiB): `VmHWM` from /proc/self/status, else
/// getrusage's `ru_maxrss` (KiB on Linux).
pub fn peak_rss_kib() -> Option<u64> {
    if let Ok(status) = std::fs::read_to_string("/proc/self/status") {
        let hwm = status.lines().find_map(|l| {
            l.strip_prefix("VmHWM:")
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        });
        if hwm.is_some() {
            return hwm;
        }
    }
    use nix::sys::resource::{getrusage, UsageWho};
    getrusage(UsageWho::RUSAGE_SELF)
        .ok()
        .and_then(|u| u64::try_from(u.max_rss()).ok())
}

/// Nanoseconds the thread has run on a CPU, from `/proc/<path>/schedstat` (its first field:
/// the scheduler's own account, ns resolution, preemption and waits excluded).
fn schedstat_ns(path: &str) -> Option<u64> {
    std::fs::read_to_string(path)
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// CPU time of a set of processes over a span: the calling thread (the one that plays the
/// ticks) and the main threads of `pids`, read from the scheduler's accounts at
/// [`CpuMeter::start`] and [`CpuMeter::finish`]. What a tick costs the machine whatever the
/// load: on a shared 2-core machine tick *times* move with the other work, CPU time far less.
#[derive(Debug, Clone)]
pub struct CpuMeter {
    own: Option<u64>,
    pids: Vec<u32>,
    others: Vec<Option<u64>>,
    /// Every thread of each process (and of this one) is counted, not only one.
    threads: bool,
}

/// The CPU time of every thread of process `pid` ("self" for this one), ns.
fn process_schedstat_ns(pid: &str) -> Option<u64> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    Some(
        tasks
            .filter_map(|t| {
                let t = t.ok()?;
                schedstat_ns(&format!("{}/schedstat", t.path().display()))
            })
            .sum(),
    )
}

/// What a [`CpuMeter`] measured, in ns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpuUse {
    /// The calling thread's.
    pub own_ns: u64,
    /// The other processes', summed over those read at both ends.
    pub others_ns: u64,
    /// How many of the other processes were read at both ends (one that died meanwhile is not).
    pub others_read: usize,
}

impl CpuMeter {
    /// Reads the CPU time of the calling thread and of each process of `pids` now
    /// (`/proc/…/schedstat`).
    pub fn start(pids: &[u32]) -> CpuMeter {
        CpuMeter {
            own: schedstat_ns("/proc/thread-self/schedstat"),
            pids: pids.to_vec(),
            others: pids
                .iter()
                .map(|p| schedstat_ns(&format!("/proc/{p}/schedstat")))
                .collect(),
            threads: false,
        }
    }

    /// As [`CpuMeter::start`], counting every thread of this process and of each of `pids`:
    /// for processes whose transport works on threads of its own (zenoh's runtime).
    pub fn start_all_threads(pids: &[u32]) -> CpuMeter {
        CpuMeter {
            own: process_schedstat_ns("self"),
            pids: pids.to_vec(),
            others: pids
                .iter()
                .map(|p| process_schedstat_ns(&p.to_string()))
                .collect(),
            threads: true,
        }
    }

    fn own_now(&self) -> Option<u64> {
        if self.threads {
            process_schedstat_ns("self")
        } else {
            schedstat_ns("/proc/thread-self/schedstat")
        }
    }

    fn other_now(&self, pid: u32) -> Option<u64> {
        if self.threads {
            process_schedstat_ns(&pid.to_string())
        } else {
            schedstat_ns(&format!("/proc/{pid}/schedstat"))
        }
    }

    /// None when the calling thread's account cannot be read (no /proc).
    pub fn finish(&self) -> Option<CpuUse> {
        let own_ns = self.own_now()?.checked_sub(self.own?)?;
        let mut others_ns = 0;
        let mut others_read = 0;
        for (p, start) in self.pids.iter().zip(&self.others) {
            let end = self.other_now(*p);
            if let (Some(s), Some(e)) = (*start, end) {
                others_ns += e.saturating_sub(s);
                others_read += 1;
            }
        }
        Some(CpuUse {
            own_ns,
            others_ns,
            others_read,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spin(iters: u64) -> u64 {
        (0..iters).fold(1u64, |acc, i| {
            std::hint::black_box(acc.wrapping_mul(31) ^ i)
        })
    }

    #[test]
    fn a_live_process_exists_and_a_huge_pid_does_not() {
        assert!(pid_alive(std::process::id()));
        assert!(!pid_alive(u32::MAX));
    }

    #[test]
    fn this_process_has_a_peak_rss() {
        assert!(peak_rss_kib().is_some_and(|k| k > 0));
    }

    #[test]
    fn the_cpu_meter_counts_this_threads_work_and_skips_the_dead() {
        // A pid that cannot exist (above the kernel's pid_max limit of 2^22).
        let meter = CpuMeter::start(&[std::process::id(), 1 << 23]);
        // Spin until the scheduler's own account shows 20 ms more (its granularity is the
        // tick, so a fixed iteration count could finish inside one account update).
        let own = || schedstat_ns("/proc/thread-self/schedstat").unwrap();
        let start = own();
        let mut sink = 0u64;
        while own() < start + 20_000_000 {
            sink ^= spin(100_000);
        }
        std::hint::black_box(sink);
        let used = meter.finish().expect("/proc is readable");
        assert!(used.own_ns >= 20_000_000, "{used:?}");
        // The process's main thread is this test's or another one: read, whatever it did.
        assert_eq!(used.others_read, 1, "{used:?}");
    }
}
