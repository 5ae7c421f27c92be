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

use hawk_agent::decide::{tick_into, Layer, Memory, Stopwatch};
use hawk_model::msg::{
    AgentFinal, AgentReport, DecisionLatency, LatencyStats, Observation, PeerMessage,
};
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
    // Auto-resize makes recording infallible for any value below u64::MAX / 2.
    let _ = h.record(sample_ns(d));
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

/// Ticks of samples an agent keeps in [`AgentTimings`] before it folds them into its
/// histograms.
const BATCH: usize = 64;

/// The spans timed per decision, in the order of a pending row of [`AgentTimings`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timed {
    /// The CBBA allocation layer.
    Allocation,
    /// Target selection.
    Selection,
    /// The guidance law.
    Guidance,
    /// The safety filter.
    Safety,
    /// The whole decision, wall clock.
    Decide,
    /// The whole decision, the thread's CPU time.
    DecideCpu,
    /// From the observation in hand to the state published.
    ObserveToPublish,
}

impl Timed {
    /// Every span, in the order of a pending row.
    pub const ALL: [Timed; 7] = [
        Timed::Allocation,
        Timed::Selection,
        Timed::Guidance,
        Timed::Safety,
        Timed::Decide,
        Timed::DecideCpu,
        Timed::ObserveToPublish,
    ];
}

/// One agent's timings over a run: a histogram per span, and the samples of the last ticks
/// not yet in them.
///
/// A decision's seven samples go to one row of `pending` (56 bytes), and the rows are folded
/// into the histograms 64 ticks at a time. Recorded one by one, each sample was a
/// read-modify-write at a random place of a count array of ~100 KB, a cache miss in a process
/// that other processes ran before it (38 % of the instrumentation's samples in `perf` at
/// N = 6, ~2 µs an agent-tick); folded together, samples of similar durations share their
/// cache lines. The histograms hold the same counts either way ([`AgentTimings::account`]
/// folds what is pending first).
#[derive(Debug, Clone)]
pub struct AgentTimings {
    /// The CBBA allocation layer of each decision, (21)–(23).
    allocation: Histogram<u64>,
    /// Target selection, (24)–(31).
    selection: Histogram<u64>,
    /// The guidance law, (32)–(46).
    guidance: Histogram<u64>,
    /// The safety filter.
    safety: Histogram<u64>,
    /// The whole decision, wall clock.
    decide: Histogram<u64>,
    /// The same decisions, the thread's CPU time (empty without the clock).
    decide_cpu: Histogram<u64>,
    /// From the observation in hand to the state published.
    observe_to_publish: Histogram<u64>,
    /// One row per tick not yet folded, ns by [`Timed`]; 0 is "not timed" (a sample is at
    /// least 1 ns, see [`record`]).
    pending: Vec<[u64; 7]>,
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
            pending: Vec::with_capacity(BATCH),
        }
    }
}

/// A span's nanoseconds as [`record`] records them (at least 1, at most u64::MAX / 4).
fn sample_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos())
        .unwrap_or(u64::MAX)
        .clamp(1, u64::MAX / 4)
}

impl AgentTimings {
    /// Starts the row of a new decision (folding the pending rows first when there are
    /// [`BATCH`] of them).
    fn start_row(&mut self) {
        if self.pending.len() >= BATCH {
            self.fold();
        }
        self.pending.push([0; 7]);
    }

    /// Records `d` as the current decision's `span` (a new row if none was started).
    pub fn put(&mut self, span: Timed, d: Duration) {
        if self.pending.is_empty() {
            self.pending.push([0; 7]);
        }
        let row = self.pending.len() - 1;
        self.pending[row][span as usize] = sample_ns(d);
    }

    /// Moves the pending samples into the histograms.
    fn fold(&mut self) {
        let rows = std::mem::take(&mut self.pending);
        // Span by span, so that one histogram's counts are touched together.
        for span in Timed::ALL {
            let h = self.histogram_mut(span);
            for ns in rows
                .iter()
                .map(|row| row[span as usize])
                .filter(|&ns| ns > 0)
            {
                // Auto-resize makes recording infallible below u64::MAX / 2.
                let _ = h.record(ns);
            }
        }
        self.pending = rows;
        self.pending.clear();
    }

    fn histogram_mut(&mut self, span: Timed) -> &mut Histogram<u64> {
        match span {
            Timed::Allocation => &mut self.allocation,
            Timed::Selection => &mut self.selection,
            Timed::Guidance => &mut self.guidance,
            Timed::Safety => &mut self.safety,
            Timed::Decide => &mut self.decide,
            Timed::DecideCpu => &mut self.decide_cpu,
            Timed::ObserveToPublish => &mut self.observe_to_publish,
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
        let span = match finished {
            Layer::Allocation => Timed::Allocation,
            Layer::Selection => Timed::Selection,
            Layer::Guidance => Timed::Guidance,
            Layer::Safety => Timed::Safety,
        };
        self.t.put(span, now - self.last);
        self.last = now;
    }
}

impl AgentTimings {
    /// [`hawk_agent::decide::tick_into`], timing each layer and the whole decision (with the
    /// integration of the own dynamics) on the wall clock and in CPU time.
    pub fn tick_into(
        &mut self,
        obs: &Observation,
        inbox: &[PeerMessage],
        mem: &mut Memory,
        report: &mut AgentReport,
    ) -> PeerMessage {
        self.start_row();
        let span = Span::start();
        // The layers start after the CPU clock's read, so they do not carry its cost.
        let mut clock = LayerClock {
            last: Instant::now(),
            t: self,
        };
        let out = tick_into(obs, inbox, mem, &mut clock, report);
        let (wall, cpu) = span.stop();
        self.put(Timed::Decide, wall);
        if let Some(cpu) = cpu {
            self.put(Timed::DecideCpu, cpu);
        }
        out
    }

    /// The account an agent sends the world at the end ([`AgentFinal`]), without the
    /// transport's counters (the caller adds them).
    pub fn account(&self, agent: u32, peak_rss_kib: Option<u64>) -> AgentFinal {
        if !self.pending.is_empty() {
            let mut all = self.clone();
            all.fold();
            return all.account(agent, peak_rss_kib);
        }
        AgentFinal {
            agent,
            timings: DecisionLatency {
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
            },
            rejected: Vec::new(),
            skipped_ticks: 0,
            missing_peers: 0,
            lost_wakeups: 0,
            peak_rss_kib,
            cpu: None,
        }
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
        for (wall, cpu) in [(10, Some(8)), (20, Some(9)), (30, None)] {
            t.start_row();
            t.put(Timed::Decide, Duration::from_micros(wall));
            if let Some(cpu) = cpu {
                t.put(Timed::DecideCpu, Duration::from_micros(cpu));
            }
        }
        assert_eq!(
            t.account(0, None).timings.decide_cpu,
            LatencyStats::default()
        );
        t.put(Timed::DecideCpu, Duration::from_micros(25));
        let a = t.account(0, None).timings;
        assert_eq!(a.decide_cpu.count, 3);
        assert_eq!(a.decide.count, 3);
        assert!(a.decide_cpu.p50 <= a.decide.p50, "{a:?}");
    }

    mod batching {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// Folded BATCH ticks at a time (and what is pending when read), the histograms
            /// hold what recording every sample at once gives: the same counts, the same
            /// account, for any number of ticks and any spans missing.
            #[test]
            fn batched_samples_count_as_direct_records(
                ticks in prop::collection::vec(
                    prop::collection::vec(prop::option::weighted(0.9, 0u64..5_000_000_000), 7),
                    0..300,
                ),
            ) {
                let mut batched = AgentTimings::default();
                let mut direct: Vec<Histogram<u64>> = (0..7).map(|_| new_histogram()).collect();
                for tick in &ticks {
                    batched.start_row();
                    for (i, ns) in tick.iter().enumerate() {
                        if let Some(ns) = ns {
                            let d = Duration::from_nanos(*ns);
                            batched.put(Timed::ALL[i], d);
                            record(&mut direct[i], d);
                        }
                    }
                }
                let a = batched.account(3, None).timings;
                let want: Vec<LatencyStats> = direct.iter().map(stats).collect();
                prop_assert_eq!(a.allocation, want[0]);
                prop_assert_eq!(a.selection, want[1]);
                prop_assert_eq!(a.guidance, want[2]);
                prop_assert_eq!(a.safety, want[3]);
                prop_assert_eq!(a.decide, want[4]);
                if want[5].count == want[4].count {
                    prop_assert_eq!(a.decide_cpu, want[5]);
                }
                prop_assert_eq!(a.observe_to_publish, want[6]);
                batched.fold();
                for (span, h) in Timed::ALL.into_iter().zip(&direct) {
                    prop_assert!(*batched.histogram_mut(span) == *h, "{span:?}");
                }
            }
        }
    }
}
