//! The in-process engine: the world and every agent stepped in lockstep by one thread,
//! through the in-memory transport — the same messages, in the same order, as the
//! multi-process runtime, so both write the same bytes for the same scenario and seed.
//!
//! Agent faults in-process: a killed agent is simply never ticked again from its kill time
//! on; a stalled agent is not ticked (sends nothing, hears nothing) during its stall and then
//! resumes with its own memory, its kinematic state re-synchronised from the world's truth
//! (the airframe flew on straight while its guidance was stalled). The world notices both only
//! through the missing reports, as it would a dead process.

use crate::latency::{new_histogram, record, stats, AgentTimings};
use crate::pace::Pacer;
use crate::summary::{AgentLatency, LatencySection};
use anyhow::{anyhow, Result};
use hawk_agent::decide::{AgentConfig, Memory};
use hawk_bus::memory::MemoryBus;
use hawk_bus::transport::{AgentPort, WorldPort};
use hawk_model::msg::{AgentTick, PeerMessage, Telemetry, WorldRow};
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use hawk_world::referee::Outcome;
use hawk_world::{World, WorldConfig, LOST_AFTER_MISSED_DEFAULT};
use hdrhistogram::Histogram;
use std::time::{Duration, Instant};

/// Where the rows of a run go (files, memory, nowhere).
pub trait Recorder {
    fn world_rows(&mut self, rows: &[WorldRow]);
    fn agent_row(&mut self, row: &Telemetry);
    /// The radio delivered to `receiver` at `tick` the messages `from` sent at tick − 1.
    fn deliveries(&mut self, _tick: u64, _receiver: u32, _from: &[u32]) {}
    /// The radio delivered to `receiver` at `tick` the delayed messages `late` (sender, tick
    /// sent), each sent before tick − 1.
    fn late_deliveries(&mut self, _tick: u64, _receiver: u32, _late: &[(u32, u64)]) {}
    /// The bus handed `receiver` these peer messages for `tick` (on-time and late).
    fn inbox(&mut self, _tick: u64, _receiver: u32, _inbox: &[PeerMessage]) {}
    /// An agent broadcast this peer message.
    fn peer_message(&mut self, _msg: &PeerMessage) {}
}

/// Keeps nothing: for campaigns and benchmarks.
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn world_rows(&mut self, _rows: &[WorldRow]) {}
    fn agent_row(&mut self, _row: &Telemetry) {}
}

/// Keeps every row in memory.
#[derive(Default)]
pub struct MemoryRecorder {
    pub world: Vec<WorldRow>,
    pub agents: Vec<Telemetry>,
}

impl Recorder for MemoryRecorder {
    fn world_rows(&mut self, rows: &[WorldRow]) {
        self.world.extend_from_slice(rows);
    }
    fn agent_row(&mut self, row: &Telemetry) {
        self.agents.push(row.clone());
    }
}

/// Everything a run is defined by.
#[derive(Debug, Clone)]
pub struct RunSpec {
    pub scenario: Scenario,
    pub seed: u64,
    pub method: SafetyMethod,
    pub duration: f64,
}

impl RunSpec {
    pub fn world_config(&self) -> WorldConfig {
        let s = &self.scenario;
        WorldConfig {
            params: s.params.clone(),
            outcome: Outcome {
                kill_radius: s.outcome.kill_radius,
                capture_radius: s.outcome.capture_radius,
                collision_radius: s.outcome.collision_radius,
            },
            dt: s.dt,
            duration: self.duration,
            faults: s.faults.clone(),
            seed: self.seed,
            lost_after_missed: LOST_AFTER_MISSED_DEFAULT,
        }
    }

    pub fn agent_config(&self, id: u32, n_agents: usize) -> AgentConfig {
        AgentConfig {
            id,
            n_agents,
            dt: self.scenario.dt,
            params: self.scenario.params.clone(),
            method: self.method,
        }
    }
}

/// What the engine timed (wall clock).
#[derive(Debug, Clone)]
pub struct EngineTimings {
    /// Each tick's critical path: ticks built and published, every agent decided and
    /// reported, the world stepped.
    pub world_tick: Histogram<u64>,
    /// Agent i's timings at index i.
    pub agents: Vec<AgentTimings>,
    /// With a pacer: ticks the engine started later than due.
    pub late_ticks: u64,
}

impl EngineTimings {
    /// The summary's `latency` section of an in-process run (no deadline misses: the agents
    /// run in the world's own thread; no RSS: one process holds everything).
    pub fn section(&self) -> LatencySection {
        LatencySection {
            unit: "us",
            world_tick: stats(&self.world_tick),
            agents: self
                .agents
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    let a = t.account(i as u32, None);
                    AgentLatency {
                        id: i as u32,
                        allocation: a.allocation,
                        selection: a.selection,
                        guidance: a.guidance,
                        safety: a.safety,
                        decide: a.decide,
                        decide_cpu: a.decide_cpu,
                        observe_to_publish: a.observe_to_publish,
                        deadline_misses: 0,
                        peak_rss_kib: None,
                    }
                })
                .collect(),
            world_peak_rss_kib: None,
            cpu: None,
        }
    }
}

/// Runs one scenario in this process; returns the final world. Reads no clock (nobody would
/// see the timings): the same bytes as [`run_in_process_timed`], without its ~8 clock reads
/// and histogram records per agent-tick. A scenario whose threats are still to be placed on
/// the nominal paths is an error: resolve it first ([`crate::pilot::resolve_threats`]).
pub fn run_in_process(spec: &RunSpec, rec: &mut dyn Recorder) -> Result<World> {
    run(spec, rec, None, false).map(|(world, _)| world)
}

/// [`run_in_process`], timing every tick; with `pacer`, on the wall clock (`--realtime`).
pub fn run_in_process_timed(
    spec: &RunSpec,
    rec: &mut dyn Recorder,
    pacer: Option<Pacer>,
) -> Result<(World, EngineTimings)> {
    run(spec, rec, pacer, true)
}

/// The lockstep loop. Every buffer of the hot path (ticks, inbox, reports, rows) lives across
/// ticks, so a steady run allocates nothing per tick. Without `timed` the returned timings
/// are empty.
fn run(
    spec: &RunSpec,
    rec: &mut dyn Recorder,
    mut pacer: Option<Pacer>,
    timed: bool,
) -> Result<(World, EngineTimings)> {
    crate::pilot::ensure_resolved(&spec.scenario)?;
    let init = spec.scenario.initial_state(spec.seed);
    let faults = &spec.scenario.faults;
    let n = init.uavs.len();
    let mut world = World::new(spec.world_config(), &init);
    let bus = MemoryBus::with_max_delay(n, faults.max_delay());
    let mut wport = bus.world();
    let mut agents: Vec<_> = init
        .uavs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let id = i as u32;
            (bus.agent(id), Memory::new(spec.agent_config(id, n), *s))
        })
        .collect();
    let mut was_silent = vec![false; n];
    let no_wait = Duration::ZERO;
    let mut timings = EngineTimings {
        world_tick: new_histogram(),
        agents: vec![AgentTimings::default(); n],
        late_ticks: 0,
    };
    let mut rows = Vec::new();
    let mut ticks = Vec::new();
    // One agent decides at a time: one tick and one inbox buffer serve them all.
    let mut tick = AgentTick::default();
    let mut inbox = Vec::new();
    let mut ran = Vec::with_capacity(n);
    let mut reports = Vec::with_capacity(n);
    while !world.is_done() {
        world.world_rows_into(&mut rows);
        rec.world_rows(&rows);
        if let Some(p) = &mut pacer {
            p.wait_for(world.tick());
        }
        let tick_start = timed.then(Instant::now);
        world.begin_tick_into(&mut ticks);
        wport.publish(&ticks)?;
        let k = world.tick();
        let t = world.time();
        ran.clear();
        for id in ticks.iter().map(|tk| tk.observation.agent) {
            let i = id as usize;
            if faults.silent(id, t) {
                was_silent[i] = true;
                continue;
            }
            let (port, mem) = &mut agents[i];
            if std::mem::take(&mut was_silent[i]) {
                mem.state = world.uavs()[i].state;
            }
            port.next_into(no_wait, &mut tick, &mut inbox)?;
            let (report, peer) = if timed {
                let observed = Instant::now();
                let clock = &mut timings.agents[i];
                let out = clock.tick(&tick.observation, &inbox, mem);
                port.send(&out.0, &out.1)?;
                record(&mut clock.observe_to_publish, observed.elapsed());
                out
            } else {
                let out = hawk_agent::decide::tick(&tick.observation, &inbox, mem);
                port.send(&out.0, &out.1)?;
                out
            };
            rec.deliveries(k, id, &tick.deliver_from);
            rec.late_deliveries(k, id, &tick.late);
            rec.inbox(k, id, &inbox);
            rec.agent_row(&report.telemetry);
            rec.peer_message(&peer);
            mem.recycle(peer);
            ran.push(id);
        }
        wport.collect_into(k, &ran, &mut reports);
        if reports.len() != ran.len() {
            return Err(anyhow!(
                "tick {k}: {} of {} agents reported",
                reports.len(),
                ran.len()
            ));
        }
        world.end_tick(&reports);
        if let Some(start) = tick_start {
            record(&mut timings.world_tick, start.elapsed());
        }
    }
    if let Some(p) = &mut pacer {
        p.wait_for(world.tick());
    }
    timings.late_ticks = pacer.map_or(0, |p| p.late_ticks);
    Ok((world, timings))
}
