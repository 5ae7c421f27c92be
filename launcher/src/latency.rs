//! Timing of a run: every agent's per-tick layers, whole decision and observation → publish
//! span, and the world's tick critical path, as HDR histograms (hdrhistogram).
//!
//! The guidance library never reads a clock ([`hawk_agent::decide::Stopwatch`]); the clock
//! lives here, in the process shells (the engine, the agent process, the world process).
//! Samples are recorded in nanoseconds with 3 significant digits and reported in
//! microseconds.

use hawk_agent::decide::{tick_timed, Layer, Memory, Stopwatch};
use hawk_model::msg::{AgentFinal, AgentReport, LatencyStats, Observation, PeerMessage};
use hdrhistogram::Histogram;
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

/// One agent's timings over a run.
#[derive(Debug, Clone)]
pub struct AgentTimings {
    pub allocation: Histogram<u64>,
    pub selection: Histogram<u64>,
    pub guidance: Histogram<u64>,
    pub safety: Histogram<u64>,
    pub decide: Histogram<u64>,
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
    /// integration of the own dynamics).
    pub fn tick(
        &mut self,
        obs: &Observation,
        inbox: &[PeerMessage],
        mem: &mut Memory,
    ) -> (AgentReport, PeerMessage) {
        let start = Instant::now();
        let mut clock = LayerClock {
            last: start,
            t: self,
        };
        let out = tick_timed(obs, inbox, mem, &mut clock);
        record(&mut self.decide, start.elapsed());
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
            observe_to_publish: stats(&self.observe_to_publish),
            rejected: Vec::new(),
            skipped_ticks: 0,
            missing_peers: 0,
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

    #[test]
    fn this_process_has_a_peak_rss() {
        assert!(peak_rss_kib().is_some_and(|k| k > 0));
    }
}
