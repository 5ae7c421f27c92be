//! `hawk bench`'s results: one row per N, as bench.json, bench.md and a terminal table.
//! Absent figures are `null` / "n/a", never guessed.

use super::floor::FloorRun;
use super::measure::{median, percentile, InProcess, Runtime};
use super::probe::Machine;
use anyhow::Context;
use hawk_model::msg::{DecisionLatency, LatencyStats};
use hawk_output::json_file::{self, JsonFileError};
use hawk_output::summary::LatencySection;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// `bench.json`: everything one `hawk bench` measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bench {
    /// The machine it ran on.
    pub machine: Machine,
    /// Sim time of each run (s).
    pub duration_s: f64,
    /// Repeats of each leg; the figures are medians over them.
    pub repeat: usize,
    /// One row per swarm size, in `--n` order.
    pub rows: Vec<Row>,
    /// Where the zenoh worlds listened (`--listen`; none: 127.0.0.1, unkeyed); off loopback
    /// the legs were keyed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub listen: Option<String>,
    /// What each floor and runtime agent was started after (`--agents-via`, agent i the
    /// (i mod k)-th): a bench across hosts says where its agents ran.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub agents_via: Vec<String>,
}

impl Bench {
    /// One line on where the processes ran, when not all on this host's loopback.
    fn placement(&self) -> Option<String> {
        if self.listen.is_none() && self.agents_via.is_empty() {
            return None;
        }
        let mut line = String::new();
        if let Some(ip) = &self.listen {
            let keyed = ip
                .parse::<std::net::IpAddr>()
                .is_ok_and(|a| !a.is_loopback());
            let how = if keyed { "keyed" } else { "unkeyed" };
            let _ = write!(line, "zenoh worlds listened on {ip} ({how}); ");
        }
        match self.agents_via.as_slice() {
            [] => line.push_str("agents on this host"),
            via => {
                let _ = write!(line, "agents started via {}", via.join(" | "));
            }
        }
        Some(line)
    }
}

/// Frame sizes of one swarm size (bytes), as the runtime encodes them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frames {
    /// The largest tick frame (world → agent) of the world's first tick.
    pub tick_bytes: usize,
    /// The largest encoded agent report (agent → world), sampled in the in-process run.
    pub report_bytes: usize,
    /// The largest encoded peer message (agent → agent, the radio), sampled in the in-process
    /// run.
    pub radio_bytes: usize,
}

/// The iceoryx2 floor leg: the bare lockstep barrier with frames of the runtime's sizes and no
/// work ([`super::floor`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloorFigures {
    /// Median over repeats.
    #[serde(deserialize_with = "json_file::nan_if_null")]
    pub ticks_per_s: f64,
    /// Tick critical path (publish → every reply in), p50 (µs), median over repeats.
    pub tick_p50_us: Option<f64>,
    /// The same, p99 (µs), median over repeats.
    pub tick_p99_us: Option<f64>,
    /// CPU time per tick of the world thread and all agents (µs), median over repeats.
    pub cpu_per_tick_us: Option<f64>,
    /// Of which all agents' (µs per tick), median over repeats.
    pub cpu_agents_per_tick_us: Option<f64>,
    /// The largest floor-agent process's peak RSS over the repeats (KiB).
    pub agent_peak_rss_kib: Option<u64>,
}

/// The multi-process runtime leg: `hawk run` of the scenario as a child, read back from its
/// summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuntimeFigures {
    /// Median over repeats: ticks / the world loop's wall time.
    #[serde(deserialize_with = "json_file::nan_if_null")]
    pub ticks_per_s: f64,
    /// From the world's start until every agent was connected (s, `processes.startup_s`),
    /// median over repeats.
    pub startup_s: Option<f64>,
    /// From summary.json `latency` (µs), median over repeats.
    pub tick_p50_us: Option<f64>,
    /// The world's tick p99 (µs, `latency.world_tick`), median over repeats.
    pub tick_p99_us: Option<f64>,
    /// From summary.json `latency.cpu`: CPU time per tick of the world and all agents (µs).
    pub cpu_per_tick_us: Option<f64>,
    /// Of which all agents'.
    pub cpu_agents_per_tick_us: Option<f64>,
    /// Median over agents of each agent's decide p50; worst agent's p99.
    pub decide_p50_us: Option<f64>,
    /// The worst agent's decide p99 (µs), median over repeats.
    pub decide_p99_us: Option<f64>,
    /// The same two figures of the decisions' CPU time (`decide_cpu`): free of preemption.
    pub decide_cpu_p50_us: Option<f64>,
    /// The worst agent's `decide_cpu` p99 (µs), median over repeats.
    pub decide_cpu_p99_us: Option<f64>,
    /// The summary's figure when present, else sampled from /proc (VmHWM).
    pub world_peak_rss_kib: Option<u64>,
    /// The largest agent's.
    pub agent_peak_rss_kib: Option<u64>,
}

/// The in-process engine leg: the same scenario played in this process, with no recorder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InProcessFigures {
    /// Ticks per wall second, median over repeats.
    #[serde(deserialize_with = "json_file::nan_if_null")]
    pub ticks_per_s: f64,
    /// Wall time per agent per tick (µs): 10⁶ / (`ticks_per_s` · N).
    #[serde(deserialize_with = "json_file::nan_if_null")]
    pub us_per_agent_tick: f64,
}

/// The runtime's CPU time against the floor's and the engine's, per tick: what of the ratio
/// is the arithmetic of the paper (which the floor, by design, does not do) and what is hawk's
/// own overhead (codec, transport code, instrumentation, and the dearer wake-ups and colder
/// caches of processes that do work). BENCHMARKS.md, "what the floor cannot see".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Split {
    /// The least `runtime_over_floor_cpu` any multi-process runtime doing the engine's
    /// arithmetic could reach: (floor CPU per tick + the in-process tick) / floor CPU per tick,
    /// the in-process tick being the world step and all N decisions on hot caches in one
    /// thread (N × `in_process.us_per_agent_tick`).
    pub cpu_bound: Option<f64>,
    /// `runtime_over_floor_cpu` − `cpu_bound`: hawk's overhead in units of the floor.
    pub cpu_overhead: Option<f64>,
    /// An agent process's CPU per tick (µs): all agents' / N, runtime.
    pub agent_us: Option<f64>,
    /// The same of a floor agent.
    pub floor_agent_us: Option<f64>,
    /// Of the runtime agent's: its decision (`decide_cpu_p50_us`, the median agent's).
    pub decide_us: Option<f64>,
    /// The rest: runtime agent − floor agent − decision (µs).
    pub agent_overhead_us: Option<f64>,
    /// The world process's CPU per tick, runtime (µs).
    pub world_us: Option<f64>,
    /// The floor world's (µs).
    pub floor_world_us: Option<f64>,
}

impl Split {
    fn new(
        n: usize,
        floor: &FloorFigures,
        rt: &RuntimeFigures,
        ip: &InProcessFigures,
        runtime_over_floor_cpu: Option<f64>,
    ) -> Split {
        let per_agent = |x: Option<f64>| x.map(|v| v / n as f64);
        let engine_tick_us = ip.us_per_agent_tick * n as f64;
        let cpu_bound = floor
            .cpu_per_tick_us
            .filter(|f| *f > 0.0 && engine_tick_us.is_finite())
            .map(|f| (f + engine_tick_us) / f);
        let agent_us = per_agent(rt.cpu_agents_per_tick_us);
        let floor_agent_us = per_agent(floor.cpu_agents_per_tick_us);
        Split {
            cpu_bound,
            cpu_overhead: sub(runtime_over_floor_cpu, cpu_bound),
            agent_us,
            floor_agent_us,
            decide_us: rt.decide_cpu_p50_us,
            agent_overhead_us: sub(sub(agent_us, floor_agent_us), rt.decide_cpu_p50_us),
            world_us: sub(rt.cpu_per_tick_us, rt.cpu_agents_per_tick_us),
            floor_world_us: sub(floor.cpu_per_tick_us, floor.cpu_agents_per_tick_us),
        }
    }
}

/// Every figure of one swarm size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Swarm size N: UAVs, and agent processes in the floor and runtime legs.
    pub n: usize,
    /// The transport of the floor and runtime legs (`iceoryx2`, `zenoh`).
    pub transport: String,
    /// Ticks each run played (the in-process run's count; the floor plays as many).
    pub ticks: u64,
    /// Sizes of the frames the floor reproduces.
    pub frames: Frames,
    /// The floor leg.
    pub floor: FloorFigures,
    /// The multi-process runtime leg.
    pub runtime: RuntimeFigures,
    /// The in-process leg.
    pub in_process: InProcessFigures,
    /// Median over repeats of (runtime mean tick time / floor mean tick time), each pair
    /// measured back to back.
    #[serde(deserialize_with = "json_file::nan_if_null")]
    pub runtime_over_floor: f64,
    /// The same with the p50 tick times, when the runtime reports them.
    pub runtime_over_floor_p50: Option<f64>,
    /// The same with the CPU time per tick: what the runtime's work adds to the transport's,
    /// whatever else the machine was doing.
    pub runtime_over_floor_cpu: Option<f64>,
    /// Multi-process mean tick time / in-process mean tick time.
    #[serde(deserialize_with = "json_file::nan_if_null")]
    pub multi_over_in_process: f64,
    /// Where the runtime's CPU goes, against the floor's, per agent and tick.
    pub split: Split,
    /// First tick at which every agent's CBBA allocation was conflict-free (one CBBA round
    /// per tick); null when not reached within the run.
    pub cbba_rounds: Option<u64>,
}

/// A distribution that holds samples; none of `count` 0 (nothing was timed: `--no-latency`,
/// or `decide_cpu` without a CPU clock), which is no figure.
fn timed(s: &LatencyStats) -> Option<&LatencyStats> {
    (s.count > 0).then_some(s)
}

/// Figure `pick` of the world's tick distribution.
fn world_tick(l: &Option<LatencySection>, pick: fn(&LatencyStats) -> f64) -> Option<f64> {
    timed(&l.as_ref()?.world_tick).map(pick)
}

/// Figure `pick` of the CPU section.
fn cpu(
    l: &Option<LatencySection>,
    pick: fn(&hawk_output::summary::CpuSection) -> f64,
) -> Option<f64> {
    l.as_ref()?.cpu.as_ref().map(pick)
}

/// Per agent, figure `pick` of its distribution `of`, one per agent that has samples.
fn per_agent(
    l: &Option<LatencySection>,
    of: fn(&DecisionLatency) -> &LatencyStats,
    pick: fn(&LatencyStats) -> f64,
) -> Vec<f64> {
    l.iter()
        .flat_map(|l| &l.agents)
        .filter_map(|a| timed(of(&a.timings)).map(pick))
        .collect()
}

fn sub(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(a? - b?)
}

fn max(xs: &[f64]) -> Option<f64> {
    xs.iter().copied().reduce(f64::max)
}

fn med_opt(xs: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Vec<f64> = xs.flatten().collect();
    median(&v)
}

impl Row {
    /// The row of size `n` from its legs: the in-process run, and the floor and runtime runs
    /// repeat by repeat (a floor and a runtime run at the same index were measured back to
    /// back).
    pub fn new(
        n: usize,
        transport: &'static str,
        ip: &InProcess,
        floors: &[FloorRun],
        rts: &[Runtime],
    ) -> Row {
        let ticks = ip.ticks;
        let floor_tps: Vec<f64> = floors.iter().map(|f| f.ticks as f64 / f.wall_s).collect();
        let rt_tps: Vec<f64> = rts.iter().map(|r| r.ticks as f64 / r.wall_s).collect();
        let ip_tps: Vec<f64> = ip.wall_s.iter().map(|w| ticks as f64 / w).collect();
        let floor_p50: Vec<Option<f64>> =
            floors.iter().map(|f| percentile(&f.tick_us, 0.5)).collect();
        let rt_p50: Vec<Option<f64>> = rts
            .iter()
            .map(|r| world_tick(&r.latency, |s| s.p50))
            .collect();
        let pair_mean: Vec<f64> = floor_tps.iter().zip(&rt_tps).map(|(f, r)| f / r).collect();
        let pair_p50: Vec<f64> = floor_p50
            .iter()
            .zip(&rt_p50)
            .filter_map(|(f, r)| Some(r.as_ref()? / f.as_ref()?))
            .collect();
        let rt_cpu: Vec<Option<f64>> = rts
            .iter()
            .map(|r| cpu(&r.latency, |c| c.per_tick_us))
            .collect();
        let pair_cpu: Vec<f64> = floors
            .iter()
            .zip(&rt_cpu)
            .filter_map(|(f, r)| Some(r.as_ref()? / f.cpu_per_tick_us?))
            .collect();
        let median_or_nan = |v: &[f64]| median(v).unwrap_or(f64::NAN);
        let rt_med = median_or_nan(&rt_tps);
        let ip_med = median_or_nan(&ip_tps);
        let agent_rss = |r: &Runtime| {
            r.latency
                .iter()
                .flat_map(|l| &l.agents)
                .filter_map(|a| a.peak_rss_kib)
                .max()
                .or(r.sampled_agent_rss_kib)
        };
        let world_rss = |r: &Runtime| {
            r.latency
                .as_ref()
                .and_then(|l| l.world_peak_rss_kib)
                .or(r.sampled_world_rss_kib)
        };
        let floor = FloorFigures {
            ticks_per_s: median_or_nan(&floor_tps),
            tick_p50_us: med_opt(floor_p50.iter().copied()),
            tick_p99_us: med_opt(floors.iter().map(|f| percentile(&f.tick_us, 0.99))),
            cpu_per_tick_us: med_opt(floors.iter().map(|f| f.cpu_per_tick_us)),
            cpu_agents_per_tick_us: med_opt(floors.iter().map(|f| f.cpu_agents_per_tick_us)),
            agent_peak_rss_kib: floors.iter().filter_map(|f| f.agent_peak_rss_kib).max(),
        };
        let in_process = InProcessFigures {
            ticks_per_s: ip_med,
            us_per_agent_tick: 1e6 / (ip_med * n as f64),
        };
        let runtime_over_floor_cpu = median(&pair_cpu);
        let runtime = RuntimeFigures {
            ticks_per_s: rt_med,
            startup_s: med_opt(rts.iter().map(|r| r.startup_s)),
            tick_p50_us: med_opt(rt_p50.iter().copied()),
            tick_p99_us: med_opt(rts.iter().map(|r| world_tick(&r.latency, |s| s.p99))),
            cpu_per_tick_us: med_opt(rt_cpu.iter().copied()),
            cpu_agents_per_tick_us: med_opt(
                rts.iter()
                    .map(|r| cpu(&r.latency, |c| c.agents_per_tick_us)),
            ),
            decide_p50_us: med_opt(
                rts.iter()
                    .map(|r| median(&per_agent(&r.latency, |t| &t.decide, |s| s.p50))),
            ),
            decide_p99_us: med_opt(
                rts.iter()
                    .map(|r| max(&per_agent(&r.latency, |t| &t.decide, |s| s.p99))),
            ),
            decide_cpu_p50_us: med_opt(
                rts.iter()
                    .map(|r| median(&per_agent(&r.latency, |t| &t.decide_cpu, |s| s.p50))),
            ),
            decide_cpu_p99_us: med_opt(
                rts.iter()
                    .map(|r| max(&per_agent(&r.latency, |t| &t.decide_cpu, |s| s.p99))),
            ),
            world_peak_rss_kib: rts.iter().filter_map(world_rss).max(),
            agent_peak_rss_kib: rts.iter().filter_map(agent_rss).max(),
        };
        let split = Split::new(n, &floor, &runtime, &in_process, runtime_over_floor_cpu);
        Row {
            n,
            transport: transport.to_owned(),
            ticks,
            frames: Frames {
                tick_bytes: ip.frames.ticks.iter().map(Vec::len).max().unwrap_or(0),
                report_bytes: ip.frames.report_bytes,
                radio_bytes: ip.frames.radio_bytes,
            },
            floor,
            in_process,
            runtime,
            split,
            runtime_over_floor: median_or_nan(&pair_mean),
            runtime_over_floor_p50: median(&pair_p50),
            runtime_over_floor_cpu,
            multi_over_in_process: ip_med / rt_med,
            cbba_rounds: ip.cbba_converged_tick,
        }
    }
}

fn f(x: Option<f64>, digits: usize) -> String {
    x.filter(|v| v.is_finite())
        .map_or_else(|| "n/a".to_owned(), |v| format!("{v:.digits$}"))
}

fn mib(x: Option<u64>) -> String {
    x.map_or_else(|| "n/a".to_owned(), |k| format!("{:.1}", k as f64 / 1024.0))
}

const HEADER: [&str; 20] = [
    "N",
    "transport",
    "floor ticks/s",
    "runtime ticks/s",
    "in-process ticks/s",
    "runtime/floor (mean)",
    "runtime/floor (p50)",
    "runtime/floor (CPU)",
    "CPU µs/tick runtime (floor)",
    "CPU bound floor+engine (rest)",
    "agent CPU µs = floor + decide + rest",
    "multi/in-process",
    "tick p50/p99 µs",
    "floor tick p50/p99 µs",
    "decide p50/p99 µs",
    "decide CPU p50/p99 µs",
    "world RSS MiB",
    "agent RSS MiB (floor)",
    "in-process µs/agent-tick",
    "CBBA rounds",
];

fn cells(r: &Row) -> Vec<String> {
    vec![
        r.n.to_string(),
        r.transport.to_owned(),
        f(Some(r.floor.ticks_per_s), 0),
        f(Some(r.runtime.ticks_per_s), 0),
        f(Some(r.in_process.ticks_per_s), 0),
        format!("{}×", f(Some(r.runtime_over_floor), 2)),
        r.runtime_over_floor_p50
            .map_or_else(|| "n/a".to_owned(), |x| format!("{x:.2}×")),
        r.runtime_over_floor_cpu
            .map_or_else(|| "n/a".to_owned(), |x| format!("{x:.2}×")),
        format!(
            "{} ({})",
            f(r.runtime.cpu_per_tick_us, 0),
            f(r.floor.cpu_per_tick_us, 0)
        ),
        format!(
            "{}× (+{})",
            f(r.split.cpu_bound, 2),
            f(r.split.cpu_overhead, 2)
        ),
        format!(
            "{} = {} + {} + {}",
            f(r.split.agent_us, 1),
            f(r.split.floor_agent_us, 1),
            f(r.split.decide_us, 1),
            f(r.split.agent_overhead_us, 1)
        ),
        format!("{}×", f(Some(r.multi_over_in_process), 2)),
        format!(
            "{} / {}",
            f(r.runtime.tick_p50_us, 0),
            f(r.runtime.tick_p99_us, 0)
        ),
        format!(
            "{} / {}",
            f(r.floor.tick_p50_us, 0),
            f(r.floor.tick_p99_us, 0)
        ),
        format!(
            "{} / {}",
            f(r.runtime.decide_p50_us, 1),
            f(r.runtime.decide_p99_us, 1)
        ),
        format!(
            "{} / {}",
            f(r.runtime.decide_cpu_p50_us, 1),
            f(r.runtime.decide_cpu_p99_us, 1)
        ),
        mib(r.runtime.world_peak_rss_kib),
        format!(
            "{} ({})",
            mib(r.runtime.agent_peak_rss_kib),
            mib(r.floor.agent_peak_rss_kib)
        ),
        f(Some(r.in_process.us_per_agent_tick), 2),
        r.cbba_rounds
            .map_or_else(|| "not reached".to_owned(), |k| k.to_string()),
    ]
}

/// The terminal table (plain columns).
pub fn table(b: &Bench) -> String {
    let rows: Vec<Vec<String>> = b.rows.iter().map(cells).collect();
    let widths: Vec<usize> = (0..HEADER.len())
        .map(|c| {
            rows.iter()
                .map(|r| r[c].chars().count())
                .chain([HEADER[c].chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    let line = |cols: &[String], out: &mut String| {
        let parts: Vec<String> = cols
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:>w$}"))
            .collect();
        let _ = writeln!(out, "{}", parts.join("  "));
    };
    let header: Vec<String> = HEADER.iter().map(|s| (*s).to_owned()).collect();
    line(&header, &mut out);
    for r in &rows {
        line(r, &mut out);
    }
    let _ = writeln!(
        out,
        "{} s of sim time per run, median of {} repeat(s); load average {} → {}",
        b.duration_s,
        b.repeat,
        f(b.machine.load_start, 2),
        f(b.machine.load_end, 2)
    );
    if let Some(line) = b.placement() {
        let _ = writeln!(out, "{line}");
    }
    out
}

/// The same table in Markdown.
pub fn markdown(b: &Bench) -> String {
    let mut out = String::new();
    let m = &b.machine;
    let _ = writeln!(
        out,
        "# hawk bench\n\n{} × {}, {} MiB, Linux {}; load average {} → {}; {} s of sim time per run, median of {} repeat(s).\n",
        m.nproc,
        m.cpu,
        m.mem_total_kib.map_or(0, |k| k / 1024),
        m.kernel,
        f(m.load_start, 2),
        f(m.load_end, 2),
        b.duration_s,
        b.repeat
    );
    if let Some(line) = b.placement() {
        let _ = writeln!(out, "{line}.\n");
    }
    let _ = writeln!(out, "| {} |", HEADER.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(HEADER.len()));
    for r in &b.rows {
        let _ = writeln!(out, "| {} |", cells(r).join(" | "));
    }
    let _ = writeln!(out, "\nFrame sizes (bytes): ");
    for r in &b.rows {
        let _ = writeln!(
            out,
            "- N = {}: tick {}, report {}, radio {}",
            r.n, r.frames.tick_bytes, r.frames.report_bytes, r.frames.radio_bytes
        );
    }
    out
}

impl Bench {
    /// Reads the `bench.json` at `path`; an error names the file and the key.
    pub fn read(path: &Path) -> Result<Bench, JsonFileError> {
        json_file::read(path)
    }
}

/// Writes `bench.json` and `bench.md` into `dir`. `bench.json` keeps its fields in the order
/// the types declare them (it is not written through [`json_file::to_sorted_text`]).
pub fn write(b: &Bench, dir: &Path) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(b).context("serialising bench.json")?;
    std::fs::write(dir.join("bench.json"), json + "\n").context("writing bench.json")?;
    std::fs::write(dir.join("bench.md"), markdown(b)).context("writing bench.md")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floor(cpu: Option<f64>, agents: Option<f64>) -> FloorFigures {
        FloorFigures {
            ticks_per_s: 1000.0,
            tick_p50_us: None,
            tick_p99_us: None,
            cpu_per_tick_us: cpu,
            cpu_agents_per_tick_us: agents,
            agent_peak_rss_kib: None,
        }
    }

    fn runtime(cpu: Option<f64>, agents: Option<f64>, decide: Option<f64>) -> RuntimeFigures {
        RuntimeFigures {
            ticks_per_s: 300.0,
            startup_s: None,
            tick_p50_us: None,
            tick_p99_us: None,
            cpu_per_tick_us: cpu,
            cpu_agents_per_tick_us: agents,
            decide_p50_us: None,
            decide_p99_us: None,
            decide_cpu_p50_us: decide,
            decide_cpu_p99_us: None,
            world_peak_rss_kib: None,
            agent_peak_rss_kib: None,
        }
    }

    /// An in-process leg of `us` per agent-tick.
    fn engine_at(us: f64) -> InProcessFigures {
        InProcessFigures {
            ticks_per_s: 10_000.0,
            us_per_agent_tick: us,
        }
    }

    /// `bench.json` as hawk wrote it.
    const BENCH: &str = include_str!("../../tests/data/bench.json");

    #[test]
    fn bench_json_reads_back_into_its_bytes() {
        let b: Bench = json_file::from_text(Path::new("bench.json"), BENCH).unwrap();
        assert_eq!(serde_json::to_string_pretty(&b).unwrap() + "\n", BENCH);
        assert_eq!(b.rows.len(), 1);
    }

    #[test]
    fn an_unmeasured_ratio_reads_back_as_nan() {
        let text = BENCH.replacen(
            "\"runtime_over_floor\": ",
            "\"runtime_over_floor\": null, \"was\": ",
            1,
        );
        let b: Bench = json_file::from_text(Path::new("bench.json"), &text).unwrap();
        assert!(b.rows[0].runtime_over_floor.is_nan());
    }

    #[test]
    fn the_runtime_figures_come_from_the_typed_latency_section() {
        let path = Path::new("summary.json");
        let text = include_str!("../../../output/tests/data/summary-multi-process.json");
        let lat = json_file::from_text::<hawk_output::summary::Summary>(path, text)
            .unwrap()
            .latency;
        let l = lat.as_ref().unwrap();
        assert_eq!(world_tick(&lat, |s| s.p99), Some(l.world_tick.p99));
        assert_eq!(
            cpu(&lat, |c| c.per_tick_us),
            l.cpu.as_ref().map(|c| c.per_tick_us)
        );
        let p50 = per_agent(&lat, |t| &t.decide, |s| s.p50);
        assert_eq!(p50.len(), l.agents.len());
        // Nothing timed (`--no-latency`): no figure, not a zero.
        let mut untimed = lat.clone();
        for a in &mut untimed.as_mut().unwrap().agents {
            a.timings.decide = LatencyStats::default();
        }
        untimed.as_mut().unwrap().world_tick = LatencyStats::default();
        assert!(per_agent(&untimed, |t| &t.decide, |s| s.p50).is_empty());
        assert_eq!(world_tick(&untimed, |s| s.p50), None);
        assert_eq!(world_tick(&None, |s| s.p50), None);
    }

    #[test]
    fn split_adds_up() {
        // N = 4: floor 100 µs a tick (world 20, agents 80 = 20 each); runtime 400 (world 80,
        // agents 320 = 80 each, of which 30 deciding); the engine's tick 4 × 25 = 100 µs.
        let ip = engine_at(25.0);
        let s = Split::new(
            4,
            &floor(Some(100.0), Some(80.0)),
            &runtime(Some(400.0), Some(320.0), Some(30.0)),
            &ip,
            Some(4.0),
        );
        assert_eq!(s.cpu_bound, Some(2.0));
        assert_eq!(s.cpu_overhead, Some(2.0));
        assert_eq!(s.agent_us, Some(80.0));
        assert_eq!(s.floor_agent_us, Some(20.0));
        assert_eq!(s.decide_us, Some(30.0));
        assert_eq!(s.agent_overhead_us, Some(30.0));
        assert_eq!((s.world_us, s.floor_world_us), (Some(80.0), Some(20.0)));
    }

    #[test]
    fn split_without_figures_is_none_not_guessed() {
        let ip = engine_at(25.0);
        // No CPU clock on the floor, no decide timing (--no-latency).
        let s = Split::new(
            4,
            &floor(None, None),
            &runtime(Some(400.0), Some(320.0), None),
            &ip,
            None,
        );
        assert_eq!(s.cpu_bound, None);
        assert_eq!(s.cpu_overhead, None);
        assert_eq!(s.agent_overhead_us, None);
        assert_eq!(s.agent_us, Some(80.0));
        assert_eq!(s.world_us, Some(80.0));
    }
}
