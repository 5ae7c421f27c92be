//! Timing of a run: every agent's per-tick layers, whole decision and observation → publish
//! span, and the world's tick critical path, as HDR histograms (hdrhistogram).
//!
//! The guidance library never reads a clock ([`hawk_agent::decide::Stopwatch`]); the clock
//! lives here, in the process shells (the engine, the agent process, the world process).
//! Samples are recorded in nanoseconds with 3 significant digits and reported in
//! microseconds.
//!
//! The whole decision is timed on two clocks: the wall clock (what the swarm waits for, on
//! this machine, preemption included) and the thread's CPU time (what the code costs: an
//! agent descheduled mid-decide — 65 processes on 2 cores — adds wall time, not CPU time).

use hawk_agent::decide::{tick_timed, Layer, Memory, Stopwatch};
use hawk_model::msg::{AgentFinal, AgentReport, LatencyStats, Observation, PeerMessage};
use hdrhistogram::Histogram;
use nix::time::{clock_gettime, ClockId};
use std::time::{Duration, Instant};

/// An auto-resizing histogram of nanoseconds, 3 significant digits.
pub fn new_histogram() -> Histogram<u64> {
    let mut h = Histogram::new(3).expect("3 significant digits is a valid precision");
    h.auto(true);
    h
}

/// Record one span (saturating at u64::MAX ns, i.e. never).
pub fn record(h: &mut Histogram<u64>, d: Duration) {
    let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX).max(1);
    // Auto-resize makes recording infallible for any value below u64::MAX / 2.
    let _ = h.record(ns.min(u64::MAX / 4));
}

/// The percentiles of `h` in µs; all zero for an empty histogram.
pub fn stats(h: &Histogram<u64>) -> LatencyStats {
    if h.is_empty() {
        return LatencyStats::default();
    }
    let us = |ns: u64| ns as f64 / 1000.0;
    let q = |p: f64| us(h.value_at_quantile(p));
    let max = us(h.max());
    // Each percentile is an equivalent-range value; keep them ordered and under max.
    let p50 = q(0.50).min(max);
    let p90 = q(0.90).clamp(p50, max);
    let p99 = q(0.99).clamp(p90, max);
    let p999 = q(0.999).clamp(p99, max);
    LatencyStats {
        count: h.len(),
        p50,
        p90,
        p99,
        p999,
        max,
    }
}

/// This thread's CPU time so far (`CLOCK_THREAD_CPUTIME_ID`: user and kernel time it ran,
/// not the time it waited for a core); `None` where the OS has no such clock.
pub fn thread_cpu_time() -> Option<Duration> {
    clock_gettime(ClockId::CLOCK_THREAD_CPUTIME_ID)
        .ok()
        .map(Duration::from)
}

/// One span timed on both clocks. The CPU-time reads are nested inside the wall-clock reads,
/// so a span's CPU time never exceeds its wall time: the thread cannot run for longer than
/// the interval it ran in. (Each read of the CPU clock is a system call, ~0.1–0.3 µs; the
/// wall span includes both.)
#[derive(Debug, Clone, Copy)]
pub struct Span {
    wall: Instant,
    cpu: Option<Duration>,
}

impl Span {
    /// Starts the span now.
    pub fn start() -> Span {
        let wall = Instant::now();
        Span {
            wall,
            cpu: thread_cpu_time(),
        }
    }

    /// (wall time, CPU time) since [`Span::start`]; no CPU time without the clock.
    pub fn stop(&self) -> (Duration, Option<Duration>) {
        let cpu = thread_cpu_time();
        let wall = self.wall.elapsed();
        let cpu = cpu
            .zip(self.cpu)
            .map(|(end, start)| end.saturating_sub(start));
        (wall, cpu)
    }
}

/// One agent's timings over a run.
#[derive(Debug, Clone)]
pub struct AgentTimings {
    /// The CBBA allocation layer of each decision, (21)–(23).
    pub allocation: Histogram<u64>,
    /// Target selection, (24)–(31).
    pub selection: Histogram<u64>,
    /// The guidance law, (32)–(46).
    pub guidance: Histogram<u64>,
    /// The safety filter.
    pub safety: Histogram<u64>,
    /// The whole decision, wall clock.
    pub decide: Histogram<u64>,
    /// The same decisions, the thread's CPU time (empty without the clock).
    pub decide_cpu: Histogram<u64>,
    /// From the observation in hand to the state published.
    pub observe_to_publish: Histogram<u64>,
}

impl Default for AgentTimings {
    fn default() -> Self {
        AgentTimings {
            allocation: new_histogram(),
            selection: new_histogram(),
            guidance: new_histogram(),
            safety: new_histogram(),
            decide: new_histogram(),
            decide_cpu: new_histogram(),
            observe_to_publish: new_histogram(),
        }
    }
}

/// A [`Stopwatch`] over the real clock: each lap is the time since the previous one.
struct LayerClock<'a> {
    last: Instant,
    t: &'a mut AgentTimings,
}

impl Stopwatch for LayerClock<'_> {
    fn lap(&mut self, finished: Layer) {
        let now = Instant::now();
        let h = match finished {
            Layer::Allocation => &mut self.t.allocation,
            Layer::Selection => &mut self.t.selection,
            Layer::Guidance => &mut self.t.guidance,
            Layer::Safety => &mut self.t.safety,
        };
        record(h, now - self.last);
        self.last = now;
    }
}

impl AgentTimings {
    /// [`hawk_agent::decide::tick`], timing each layer and the whole decision (with the
    /// integration of the own dynamics) on the wall clock and in CPU time.
    pub fn tick(
        &mut self,
        obs: &Observation,
        inbox: &[PeerMessage],
        mem: &mut Memory,
    ) -> (AgentReport, PeerMessage) {
        let span = Span::start();
        // The layers start after the CPU clock's read, so they do not carry its cost.
        let mut clock = LayerClock {
            last: Instant::now(),
            t: self,
        };
        let out = tick_timed(obs, inbox, mem, &mut clock);
        let (wall, cpu) = span.stop();
        record(&mut self.decide, wall);
        if let Some(cpu) = cpu {
            record(&mut self.decide_cpu, cpu);
        }
        out
    }

    /// The account an agent sends the world at the end ([`AgentFinal`]), without the
    /// transport's counters (the caller adds them).
    pub fn account(&self, agent: u32, peak_rss_kib: Option<u64>) -> AgentFinal {
        AgentFinal {
            agent,
            allocation: stats(&self.allocation),
            selection: stats(&self.selection),
            guidance: stats(&self.guidance),
            safety: stats(&self.safety),
            decide: stats(&self.decide),
            // A CPU clock that failed on some tick leaves the distribution short of ticks:
            // report none rather than one over different decisions than `decide`'s.
            decide_cpu: if self.decide_cpu.len() == self.decide.len() {
                stats(&self.decide_cpu)
            } else {
                LatencyStats::default()
            },
            observe_to_publish: stats(&self.observe_to_publish),
            rejected: Vec::new(),
            skipped_ticks: 0,
            missing_peers: 0,
            lost_wakeups: 0,
            peak_rss_kib,
        }
    }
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

    #[test]
    fn stats_are_ordered_and_in_microseconds() {
        let mut h = new_histogram();
        for us in 1..=1000u64 {
            record(&mut h, Duration::from_micros(us));
        }
        let s = stats(&h);
        assert_eq!(s.count, 1000);
        assert!((s.p50 - 500.0).abs() < 1.0, "{s:?}");
        assert!((s.p99 - 990.0).abs() < 2.0, "{s:?}");
        assert!(s.p50 <= s.p90 && s.p90 <= s.p99 && s.p99 <= s.p999 && s.p999 <= s.max);
        assert!((s.max - 1000.0).abs() < 1.0, "{s:?}");
    }

    #[test]
    fn an_empty_histogram_is_all_zero() {
        assert_eq!(stats(&new_histogram()), LatencyStats::default());
    }

    /// Work the optimiser cannot remove.
    fn spin(iters: u64) -> u64 {
        (0..iters).fold(1u64, |acc, i| {
            std::hint::black_box(acc.wrapping_mul(31) ^ i)
        })
    }

    #[test]
    fn a_span_never_has_more_cpu_time_than_wall_time() {
        // Whatever the load: the CPU reads are nested in the wall reads.
        for iters in [0, 10, 1_000, 100_000] {
            for _ in 0..50 {
                let span = Span::start();
                std::hint::black_box(spin(iters));
                let (wall, cpu) = span.stop();
                let cpu = cpu.expect("Linux has a thread CPU-time clock");
                // Slack for the two clocks' rates (NTP slews the wall clock by ppm), not load.
                let slack = wall / 1000 + Duration::from_micros(1);
                assert!(
                    cpu <= wall + slack,
                    "{iters} iterations: cpu {cpu:?} > wall {wall:?}"
                );
            }
        }
    }

    #[test]
    fn a_sleeping_thread_spends_wall_time_not_cpu_time() {
        let span = Span::start();
        std::thread::sleep(Duration::from_millis(20));
        let (wall, cpu) = span.stop();
        let cpu = cpu.expect("Linux has a thread CPU-time clock");
        assert!(wall >= Duration::from_millis(20), "{wall:?}");
        // Entering and leaving the sleep costs microseconds of CPU, never half of it.
        assert!(cpu < wall / 2, "cpu {cpu:?} of wall {wall:?}");
    }

    #[test]
    fn the_thread_cpu_clock_advances_with_work() {
        let before = thread_cpu_time().expect("clock");
        let started = Instant::now();
        let mut x = 0;
        // Busy work until the clock moves (a coarse clock moves in ticks) or a second passes.
        while thread_cpu_time().expect("clock") == before && started.elapsed().as_secs() < 1 {
            x ^= spin(10_000);
        }
        std::hint::black_box(x);
        let after = thread_cpu_time().expect("clock");
        assert!(after > before, "{before:?} → {after:?}");
    }

    #[test]
    fn cpu_time_short_of_the_decisions_is_reported_as_none() {
        let mut t = AgentTimings::default();
        for us in [10, 20, 30] {
            record(&mut t.decide, Duration::from_micros(us));
        }
        for us in [8, 9] {
            record(&mut t.decide_cpu, Duration::from_micros(us));
        }
        assert_eq!(t.account(0, None).decide_cpu, LatencyStats::default());
        record(&mut t.decide_cpu, Duration::from_micros(25));
        let a = t.account(0, None);
        assert_eq!(a.decide_cpu.count, 3);
        assert_eq!(a.decide.count, 3);
        assert!(a.decide_cpu.p50 <= a.decide.p50, "{a:?}");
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
