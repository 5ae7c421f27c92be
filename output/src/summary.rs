//! `summary.json`: the outcome of one run.
//!
//! Everything in it replays exactly for the same scenario and seed — in either mode —
//! except the wall-clock fields: `wall_time_s`, `latency`, `bus` (which frames raced which
//! is timing), `processes` (pids, startup time, when a dead process was seen) and
//! `realtime`. Compare summaries without those ([`WALL_CLOCK_FIELDS`]).

use crate::json_file::{self, JsonFileError};
use hawk_engine::latency::stats;
use hawk_engine::pace::Pacer;
use hawk_engine::EngineTimings;
use hawk_model::msg::{DecisionLatency, LatencyStats};
use hawk_model::scenario::{Faults, GilbertElliott};
use hawk_world::{MessageCounts, World, WorldEvent, WorldEventKind};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One injected agent fault and what the world made of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultRecord {
    /// `kill` or `stall`.
    pub kind: String,
    /// The agent (and UAV) it was injected into.
    pub agent: u32,
    /// When it was injected (s).
    pub at_s: f64,
    /// Stall length (s); `null` for a kill.
    pub duration_s: Option<f64>,
    /// When the world declared the agent lost (s), if it did.
    pub detected_s: Option<f64>,
    /// When the agent was re-admitted (s), if it was.
    pub readmitted_s: Option<f64>,
}

/// The radio faults of the run (`[faults]` link settings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkFaults {
    /// `faults.drop_probability`: independent loss of each message on each link, in [0, 1].
    pub drop_probability: f64,
    /// `[faults.gilbert_elliott]`: the bursty two-state loss channel per directed link; `null`
    /// when not configured.
    pub gilbert_elliott: Option<GilbertElliott>,
    /// `[min, max]` delay in ticks.
    pub delay_ticks: [u64; 2],
}

/// One UAV's outcome (`uavs[]` of `summary.json`); replays exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UavSummary {
    /// The UAV's id, the same as its agent's.
    pub id: u32,
    /// Its status at the end: `flying`, `arrived`, `killed`, `collided` or `lost`
    /// ([`UavStatus`](hawk_world::referee::UavStatus)).
    pub status: String,
    /// The last anchor its agent reported (−1: none): its CBBA allocation, the paper's (21)–(23).
    pub anchor: i32,
    /// The last target its agent reported (−1: none): its selection, (24)–(31), the only target
    /// it can arrive at.
    pub target: i32,
    /// Sim time of its arrival (s), interpolated within the tick; `null` if it never arrived.
    pub arrival_time_s: Option<f64>,
    /// Closest approach to any threat over the run; `null` when the run has no threats.
    pub min_threat_distance_m: Option<f64>,
    /// Closest approach to any other UAV; `null` for a single UAV.
    pub min_uav_distance_m: Option<f64>,
    /// The id of the threat that killed it; `null` unless it was killed.
    pub killed_by_threat: Option<u32>,
    /// The UAV it collided with (the lowest id if several in one tick); `null` unless it
    /// collided.
    pub collided_with: Option<u32>,
    /// Its closest pass of the target it flew for, and the last dodge begun by then
    /// ([`crate::diagnose`]): for a UAV that missed, why. `null` without a target.
    pub pass: Option<crate::diagnose::Pass>,
}

/// `summary.json`: the outcome of one run. Every field replays for the same scenario and
/// seed except those of [`WALL_CLOCK_FIELDS`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The scenario's `name`.
    pub scenario: String,
    /// The run's seed: of the initial state and of every fault decision.
    pub seed: u64,
    /// `in-process` or `multi-process` (one process per UAV and one for the world).
    pub mode: String,
    /// The safety method played, by name (`--safety`: `proposed`, `none`, `apf`, …).
    pub method: String,
    /// Whether the mission succeeded: no failure cause, i.e. every UAV arrived, each at a
    /// target no other UAV arrived at ([`World::success`]).
    pub success: bool,
    /// Why the mission failed, in words; `null` on success.
    pub failure: Option<String>,
    /// Sim time when the run ended (s).
    pub end_time_s: f64,
    /// Ticks played, each `dt` of sim time.
    pub ticks: u64,
    /// Last arrival − first arrival (s): how well the time-to-go consensus (40)–(46)
    /// synchronised the encirclement; `null` when no UAV arrived.
    pub arrival_spread_s: Option<f64>,
    /// Every UAV's outcome, in id order.
    pub uavs: Vec<UavSummary>,
    /// The radio's peer-message counts ([`MessageCounts`]): sent, delivered (and of those,
    /// late), dropped out of range or by faults, expired, and still in flight at the end.
    pub messages: MessageCounts,
    /// Radio faults; `null` when the links are clean.
    pub link_faults: Option<LinkFaults>,
    /// Every injected kill and stall, with its detection.
    pub faults: Vec<FaultRecord>,
    /// Every `lost` / `readmitted` event of the world, in order.
    pub events: Vec<WorldEvent>,
    /// Wall-clock duration of the run (s). A wall-clock field: it does not replay.
    pub wall_time_s: f64,
    /// Decision and tick latency (wall clock).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latency: Option<LatencySection>,
    /// What the transport saw (multi-process only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bus: Option<BusSection>,
    /// How a `--realtime` run kept time; absent for a lockstep run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realtime: Option<Realtime>,
    /// The processes of a multi-process run; absent for an in-process run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub processes: Option<Processes>,
    /// The run folder is still being written: its `summary.json` says `true` until every other
    /// file is in place, so a folder left by a kill mid-write says so.
    pub interrupted: bool,
}

/// The fields of `summary.json` that depend on the wall clock, not on the scenario and seed.
pub const WALL_CLOCK_FIELDS: [&str; 5] = ["wall_time_s", "latency", "bus", "processes", "realtime"];

/// `latency`: microseconds, per agent and for the world's tick. A wall-clock section: it does
/// not replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencySection {
    /// Always `"us"`.
    pub unit: String,
    /// Whether ticks and decisions were timed; `false` under `--no-latency`, where every
    /// distribution below has `count` 0 and only the CPU and peak-RSS figures are measured.
    pub timed: bool,
    /// The world's critical path of each tick: observations built and published, every
    /// report collected, the world stepped.
    pub world_tick: LatencyStats,
    /// One entry per agent whose timings reached the world (a killed process's are lost).
    pub agents: Vec<AgentLatency>,
    /// Peak RSS of the world process (KiB); in-process, of the one process.
    pub world_peak_rss_kib: Option<u64>,
    /// CPU time the ticks took; `null` in-process and without `/proc`.
    pub cpu: Option<CpuSection>,
}

impl LatencySection {
    /// The summary's `latency` section of an in-process run (no deadline misses: the agents
    /// run in the world's own thread; no RSS: one process holds everything).
    pub fn of_engine(timings: &EngineTimings) -> LatencySection {
        LatencySection {
            unit: "us".to_owned(),
            timed: true,
            world_tick: stats(&timings.world_tick),
            agents: timings
                .agents
                .iter()
                .enumerate()
                .map(|(i, t)| AgentLatency {
                    id: i as u32,
                    timings: t.account(i as u32, None).timings,
                    deadline_misses: 0,
                    peak_rss_kib: None,
                    host: None,
                    cpu_per_tick_us: None,
                })
                .collect(),
            world_peak_rss_kib: None,
            cpu: None,
        }
    }
}

/// CPU time of the run's processes while the ticks were played, per tick (µs), from the
/// scheduler's accounts (`/proc/<pid>/schedstat`, the world's and each agent's main thread,
/// read when the first tick starts and when the last one ends). Tick *times* on a shared
/// machine move with whatever else runs; what a tick costs in CPU moves far less.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CpuSection {
    /// World and agents together.
    pub per_tick_us: f64,
    /// The world process's main thread alone.
    pub world_per_tick_us: f64,
    /// All agents together.
    pub agents_per_tick_us: f64,
    /// Agent processes read at both ends (a killed or crashed one is not counted at all).
    pub agents_read: usize,
    /// Agents on other hosts, by their own accounts (their processes' CPU time over the
    /// ticks they served, every thread), per tick of the run; included in `per_tick_us`, not
    /// in `agents_per_tick_us`.
    #[serde(default)]
    pub remote_agents_per_tick_us: f64,
    /// Agents on other hosts whose account arrived.
    #[serde(default)]
    pub remote_agents_read: usize,
}

impl CpuSection {
    /// The section of the CPU time `used` over `ticks` ticks; `None` when no tick was played.
    pub fn new(used: &hawk_engine::meter::CpuUse, ticks: u64) -> Option<CpuSection> {
        if ticks == 0 {
            return None;
        }
        let per = |ns: u64| ns as f64 / 1e3 / ticks as f64;
        Some(CpuSection {
            per_tick_us: per(used.own_ns + used.others_ns),
            world_per_tick_us: per(used.own_ns),
            agents_per_tick_us: per(used.others_ns),
            agents_read: used.others_read,
            remote_agents_per_tick_us: 0.0,
            remote_agents_read: 0,
        })
    }

    /// Adds the CPU time of agents on other hosts, `ns` in all over the run's `ticks`, from
    /// `read` of their accounts.
    pub fn add_remote(&mut self, ns: u64, read: usize, ticks: u64) {
        if ticks == 0 {
            return;
        }
        let us = ns as f64 / 1e3 / ticks as f64;
        self.remote_agents_per_tick_us += us;
        self.remote_agents_read += read;
        self.per_tick_us += us;
    }
}

/// One agent's timings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentLatency {
    /// The agent's id (the UAV it flies).
    pub id: u32,
    /// Its decisions' timings, as its [`AgentFinal`](hawk_model::msg::AgentFinal) carried
    /// them (inline in the JSON, beside `id`).
    #[serde(flatten)]
    pub timings: DecisionLatency,
    /// Ticks whose report missed the world's deadline (real time: the tick period; lockstep:
    /// the `--deadline` of the world process).
    pub deadline_misses: u64,
    /// Peak RSS of the agent's process (KiB); `null` in-process.
    pub peak_rss_kib: Option<u64>,
    /// The host the agent ran on, as it told the world (`null` in-process and over
    /// iceoryx2, where it is the world's).
    pub host: Option<String>,
    /// The CPU time of the agent's process (every thread) per tick it served, by its own
    /// account (µs); `null` in-process.
    pub cpu_per_tick_us: Option<f64>,
}

/// `bus`: the transport's counters, world side and each agent's side. A wall-clock section
/// (which frames raced which is timing): it does not replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BusSection {
    /// The world process's side.
    pub world: WorldBus,
    /// Each agent process's side, as it reported at the end of the run.
    pub agents: Vec<AgentBus>,
}

/// [`hawk_bus::ipc::WorldStats`] as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldBus {
    /// Report frames rejected, by cause.
    pub rejected: BTreeMap<String, u64>,
    /// Valid reports of an older tick than the one collected.
    pub stale_reports: u64,
    /// Agents that missed a collect deadline (summed over collect calls).
    pub missed: u64,
    /// Reports the world found only by re-checking, not by the agent's wake-up: iceoryx2
    /// notifications that were lost (each cost the run up to 100 ms, not a stall).
    pub lost_wakeups: u64,
}

/// [`hawk_bus::ipc::AgentStats`] of one agent as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentBus {
    /// The agent's id.
    pub id: u32,
    /// Tick and peer frames rejected, by cause.
    pub rejected: BTreeMap<String, u64>,
    /// Ticks skipped because a newer one was already waiting (the agent fell behind).
    pub skipped_ticks: u64,
    /// Peer messages a tick listed for delivery (on time or late) that had not arrived: the
    /// sender was late or dead.
    pub missing_peers: u64,
    /// Ticks this agent found only by re-checking, not by the world's wake-up.
    pub lost_wakeups: u64,
}

/// `realtime`: the world ticked on the wall clock. A wall-clock section: it does not replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Realtime {
    /// Simulated seconds per wall second.
    pub speed: f64,
    /// Wall time of one tick, dt / speed (s): the agents' deadline.
    pub tick_period_s: f64,
    /// Ticks the world started later than scheduled (it was still busy with the previous).
    pub late_ticks: u64,
    /// Agent-ticks flown on the agent's last reported command because its report missed the
    /// deadline (the per-agent counts are `latency.agents[].deadline_misses`).
    pub held_commands: u64,
}

impl Realtime {
    /// The section of a run paced by `pacer` at `speed`, with `held_commands` agent-ticks
    /// flown on a held command.
    pub fn from_pacer(pacer: &Pacer, speed: f64, held_commands: u64) -> Realtime {
        Realtime {
            speed,
            tick_period_s: pacer.period().as_secs_f64(),
            late_ticks: pacer.late_ticks,
            held_commands,
        }
    }
}

/// `processes`: who took part in a multi-process run. A wall-clock section (pids, startup
/// time, when a dead process was seen): it does not replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Processes {
    /// The run's id: its iceoryx2 namespace, or the prefix of its zenoh keys.
    pub run_id: String,
    /// The transport between the processes: `iceoryx2` or `zenoh`.
    pub transport: String,
    /// Process id of the `hawk run` launcher.
    pub launcher_pid: u32,
    /// Process id of the world process (`hawk world`).
    pub world_pid: u32,
    /// Process id of agent i at index i.
    pub agent_pids: Vec<u32>,
    /// Per agent, the host its process runs on, when it told (over zenoh; empty over
    /// iceoryx2: all on the world's host).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub agent_hosts: Vec<String>,
    /// From the world's start until every agent was connected (s).
    pub startup_s: f64,
    /// Agent processes the world saw dead (iceoryx2 node state), in order.
    pub deaths: Vec<ProcessDeath>,
}

/// An agent process that died during the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessDeath {
    /// The agent's id.
    pub agent: u32,
    /// Its process id.
    pub pid: u32,
    /// The world killed it for a scheduled `[[faults.kill]]` (else it crashed).
    pub scheduled: bool,
    /// The tick being played when its node was found dead.
    pub detected_tick: u64,
    /// Wall time from the world's first tick to the detection (s).
    pub detected_wall_s: f64,
    /// Its stale iceoryx2 resources were removed.
    pub cleaned: bool,
}

fn finite_min(d: f64) -> Option<f64> {
    (d < f64::MAX).then_some(d)
}

impl Summary {
    /// The text of `summary.json` ([`json_file::to_sorted_text`]: keys in lexical order).
    pub fn to_text(&self) -> serde_json::Result<String> {
        json_file::to_sorted_text(self)
    }

    /// Reads the `summary.json` at `path`; an error names the file and the key.
    pub fn read(path: &Path) -> Result<Summary, JsonFileError> {
        json_file::read(path)
    }

    /// Fills each UAV's `pass` from the run's rows.
    pub fn with_passes(mut self, passes: &[Option<crate::diagnose::Pass>]) -> Summary {
        for (u, p) in self.uavs.iter_mut().zip(passes) {
            u.pass = *p;
        }
        self
    }

    /// The summary of `world` at its end, with `wall_time_s` (s): everything that replays. The
    /// wall-clock sections (`latency`, `bus`, `realtime`, `processes`) are left `None` for the
    /// caller to fill, and each UAV's `pass` for [`Summary::with_passes`].
    pub fn from_world(
        scenario: &str,
        seed: u64,
        mode: &'static str,
        method: &str,
        world: &World,
        wall_time_s: f64,
    ) -> Summary {
        let uavs: Vec<UavSummary> = world
            .uavs()
            .iter()
            .map(|u| UavSummary {
                id: u.id,
                status: u.status.name().to_owned(),
                anchor: u.anchor,
                target: u.target,
                arrival_time_s: u.arrival_time,
                min_threat_distance_m: finite_min(u.min_threat_distance),
                min_uav_distance_m: finite_min(u.min_uav_distance),
                killed_by_threat: u.killed_by,
                collided_with: u.collided_with,
                pass: None,
            })
            .collect();
        let success = world.success();
        let messages = world.counts();
        let failure = (!success).then(|| failure_reason(&uavs, &messages, &world.shared_targets()));
        let faults = &world.config().faults;
        Summary {
            scenario: scenario.to_string(),
            seed,
            mode: mode.to_owned(),
            method: method.to_string(),
            success,
            failure,
            end_time_s: world.time(),
            ticks: world.tick(),
            arrival_spread_s: world.arrival_spread(),
            uavs,
            messages,
            link_faults: link_faults(faults),
            faults: fault_records(faults, world.events()),
            events: world.events().to_vec(),
            wall_time_s,
            latency: None,
            bus: None,
            realtime: None,
            processes: None,
            interrupted: false,
        }
    }
}

fn link_faults(f: &Faults) -> Option<LinkFaults> {
    f.has_link_faults().then(|| {
        let (lo, hi) = f.delay_ticks.bounds();
        LinkFaults {
            drop_probability: f.drop_probability,
            gilbert_elliott: f.gilbert_elliott,
            delay_ticks: [lo, hi],
        }
    })
}

/// Pairs each injected kill / stall with the first `lost` event of that agent at or after
/// the injection, and (for a stall) the first re-admission after that.
pub fn fault_records(f: &Faults, events: &[WorldEvent]) -> Vec<FaultRecord> {
    let first = |agent: u32, kind: WorldEventKind, after: f64| {
        events
            .iter()
            .find(|e| e.agent == agent && e.kind == kind && e.t >= after - 1e-9)
            .map(|e| e.t)
    };
    let kills = f.kill.iter().map(|k| FaultRecord {
        kind: "kill".to_owned(),
        agent: k.agent,
        at_s: k.at_s,
        duration_s: None,
        detected_s: first(k.agent, WorldEventKind::Lost, k.at_s),
        readmitted_s: None,
    });
    let stalls = f.stall.iter().map(|s| {
        let detected = first(s.agent, WorldEventKind::Lost, s.from_s)
            .filter(|&t| t <= s.from_s + s.duration_s + 1e-9);
        FaultRecord {
            kind: "stall".to_owned(),
            agent: s.agent,
            at_s: s.from_s,
            duration_s: Some(s.duration_s),
            detected_s: detected,
            readmitted_s: detected.and_then(|t| first(s.agent, WorldEventKind::Readmitted, t)),
        }
    });
    let mut out: Vec<FaultRecord> = kills.chain(stalls).collect();
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s).then(a.agent.cmp(&b.agent)));
    out
}

fn failure_reason(uavs: &[UavSummary], m: &MessageCounts, shared: &[(i32, Vec<u32>)]) -> String {
    let list = |status: &str| -> Vec<String> {
        uavs.iter()
            .filter(|u| u.status == status)
            .map(|u| u.id.to_string())
            .collect()
    };
    let mut parts = Vec::new();
    for (status, what) in [
        ("killed", "killed by a threat"),
        ("collided", "collided with another UAV"),
        ("lost", "lost (stopped reporting: killed or stalled)"),
        ("flying", "still flying when the duration ran out"),
    ] {
        let ids = list(status);
        if !ids.is_empty() {
            parts.push(format!("UAV {} {what}", ids.join(", ")));
        }
    }
    for (target, ids) in shared {
        let ids: Vec<String> = ids.iter().map(u32::to_string).collect();
        parts.push(format!(
            "UAV {} captured the same target {target}",
            ids.join(", ")
        ));
    }
    if m.sent > 0 && m.delivered == 0 {
        parts.push(format!(
            "no peer message was delivered ({} sent: {} dropped by faults, {} out of range), so the UAVs could neither share anchors nor synchronise",
            m.sent, m.dropped_fault, m.dropped_range
        ));
    } else if m.dropped_fault > 0 && m.dropped_fault * 2 >= m.sent {
        parts.push(format!(
            "the radio lost {} of {} peer messages to faults",
            m.dropped_fault, m.sent
        ));
    }
    parts.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `summary.json` files as hawk wrote them: a multi-process run in real time with a kill, a
    /// stall, lossy links and a dodge; an in-process run.
    const FILES: [(&str, &str); 2] = [
        (
            "summary-multi-process.json",
            include_str!("../tests/data/summary-multi-process.json"),
        ),
        (
            "summary-in-process.json",
            include_str!("../tests/data/summary-in-process.json"),
        ),
    ];

    #[test]
    fn summary_json_reads_back_into_the_bytes_it_was_read_from() {
        for (name, text) in FILES {
            let file: Summary = json_file::from_text(Path::new(name), text).unwrap();
            let written = file.to_text().unwrap();
            assert_eq!(written, text, "{name}");
            let again: Summary = json_file::from_text(Path::new(name), &written).unwrap();
            assert_eq!(again, file, "{name}");
        }
        let (name, text) = FILES[0];
        let s = json_file::from_text::<Summary>(Path::new(name), text).unwrap();
        assert!(s.realtime.is_some() && s.bus.is_some() && !s.faults.is_empty());
        let lat = s.latency.expect("a latency section");
        assert!(lat.agents.iter().all(|a| a.timings.decide.count > 0));
    }

    #[test]
    fn a_malformed_summary_is_refused_naming_the_file_and_the_key() {
        let (name, text) = FILES[0];
        let bad = text.replacen("\"ticks\": 75,", "\"ticks\": \"75\",", 1);
        let e = json_file::from_text::<Summary>(Path::new(name), &bad).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with(&format!("{name}: key `ticks`: invalid type: string \"75\"")),
            "{msg}"
        );
        let bad = text.replacen("\"deadline_misses\": ", "\"deadline_missed\": ", 1);
        let msg = json_file::from_text::<Summary>(Path::new(name), &bad)
            .unwrap_err()
            .to_string();
        assert!(
            msg.starts_with(&format!("{name}: key `latency.agents[0]"))
                && msg.contains("missing field `deadline_misses`"),
            "{msg}"
        );
    }
}
