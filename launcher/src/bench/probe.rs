//! What `hawk bench` reads from the operating system: peak RSS of processes (sampled from
//! `/proc`, since a grandchild's rusage never reaches us) and the machine it ran on.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the sampler walks the process tree. VmHWM is a high-water mark, so a sample
/// taken any time after the peak still sees it; only the last interval before exit is lost.
const SAMPLE: Duration = Duration::from_millis(20);

fn status_kib(pid: u32, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
}

/// The subcommand a `hawk` process runs (its argv[1]).
fn role(pid: u32) -> Option<String> {
    let raw = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    raw.split(|&b| b == 0)
        .nth(1)
        .map(|s| String::from_utf8_lossy(s).into_owned())
}

fn children(pid: u32) -> Vec<u32> {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for t in tasks.flatten() {
        if let Ok(s) = std::fs::read_to_string(t.path().join("children")) {
            out.extend(s.split_whitespace().filter_map(|p| p.parse::<u32>().ok()));
        }
    }
    out
}

/// Peak RSS (KiB) of every descendant of a process, by role, sampled while it runs.
pub struct RssSampler {
    stop: Arc<AtomicBool>,
    peaks: Arc<Mutex<BTreeMap<u32, (String, u64)>>>,
    thread: Option<JoinHandle<()>>,
}

impl RssSampler {
    /// Starts sampling every descendant of process `root` in a background thread.
    pub fn start(root: u32) -> RssSampler {
        let stop = Arc::new(AtomicBool::new(false));
        let peaks = Arc::new(Mutex::new(BTreeMap::new()));
        let (s, p) = (stop.clone(), peaks.clone());
        let thread = std::thread::spawn(move || {
            while !s.load(Ordering::Relaxed) {
                let mut todo = children(root);
                while let Some(pid) = todo.pop() {
                    todo.extend(children(pid));
                    if let (Some(r), Some(kib)) = (role(pid), status_kib(pid, "VmHWM:")) {
                        let mut map = p.lock().unwrap_or_else(|e| e.into_inner());
                        let e = map.entry(pid).or_insert((r, 0));
                        e.1 = e.1.max(kib);
                    }
                }
                std::thread::sleep(SAMPLE);
            }
        });
        RssSampler {
            stop,
            peaks,
            thread: Some(thread),
        }
    }

    /// Stops sampling; the largest peak of the processes whose role is `role`, if any was seen.
    pub fn finish(mut self) -> BTreeMap<String, u64> {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let map = self.peaks.lock().unwrap_or_else(|e| e.into_inner());
        let mut by_role: BTreeMap<String, u64> = BTreeMap::new();
        for (r, kib) in map.values() {
            let e = by_role.entry(r.clone()).or_insert(0);
            *e = (*e).max(*kib);
        }
        by_role
    }
}

/// The machine a benchmark ran on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// Logical CPUs this process may use.
    pub nproc: usize,
    /// CPU model name from /proc/cpuinfo, or `unknown`.
    pub cpu: String,
    /// MemTotal from /proc/meminfo (KiB).
    pub mem_total_kib: Option<u64>,
    /// Kernel release from /proc/sys/kernel/osrelease, or `unknown`.
    pub kernel: String,
    /// 1-minute load average at the start and at the end of the benchmark.
    pub load_start: Option<f64>,
    /// The same at the end (set after the last swarm size).
    pub load_end: Option<f64>,
}

/// The 1-minute load average from /proc/loadavg; `None` where it cannot be read.
pub fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

impl Machine {
    /// Describes this machine, with the load average of now as `load_start` (`load_end` is left
    /// `None`).
    pub fn probe() -> Machine {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| {
                t.lines()
                    .find_map(|l| l.strip_prefix("model name"))
                    .map(|r| r.trim_start_matches([' ', '\t', ':']).to_owned())
            })
            .unwrap_or_else(|| "unknown".to_owned());
        let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .map(|s| s.trim().to_owned())
            .unwrap_or_else(|_| "unknown".to_owned());
        let mem_total_kib = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
            t.lines()
                .find_map(|l| l.strip_prefix("MemTotal:"))
                .and_then(|r| r.trim().trim_end_matches("kB").trim().parse().ok())
        });
        Machine {
            nproc: std::thread::available_parallelism().map_or(1, |n| n.get()),
            cpu,
            mem_total_kib,
            kernel,
            load_start: load_average(),
            load_end: None,
        }
    }
}
