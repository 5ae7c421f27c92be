//! The in-process engine: the world and every agent stepped in lockstep by one thread,
//! through the in-memory transport — the same messages, in the same order, as the
//! multi-process runtime, so both write the same bytes for the same scenario and seed.
//!
//! Agent faults in-process: a killed agent is simply never ticked again from its kill time
//! on; a stalled agent is not ticked (sends nothing, hears nothing) during its stall and then
//! resumes with its own memory, its kinematic state re-synchronised from the world's truth
//! (the airframe flew on straight while its guidance was stalled). The world notices both only
//! through the missing reports, as it would a dead process.

use anyhow::{anyhow, Result};
use hawk_agent::decide::{tick as agent_tick, AgentConfig, Memory};
use hawk_bus::memory::MemoryBus;
use hawk_bus::transport::{AgentPort, WorldPort};
use hawk_model::msg::{PeerMessage, Telemetry, WorldRow};
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use hawk_world::referee::Outcome;
use hawk_world::{World, WorldConfig, LOST_AFTER_MISSED_DEFAULT};
use std::time::Duration;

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

/// Runs one scenario in this process; returns the final world.
pub fn run_in_process(spec: &RunSpec, rec: &mut dyn Recorder) -> Result<World> {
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
    while !world.is_done() {
        rec.world_rows(&world.world_rows());
        let ticks = world.begin_tick();
        wport.publish(&ticks)?;
        let k = world.tick();
        let t = world.time();
        let mut ran = Vec::with_capacity(ticks.len());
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
            let (tick, inbox) = port.next(no_wait)?;
            rec.deliveries(k, id, &tick.deliver_from);
            rec.late_deliveries(k, id, &tick.late);
            rec.inbox(k, id, &inbox);
            let (report, peer) = agent_tick(&tick.observation, &inbox, mem);
            rec.agent_row(&report.telemetry);
            rec.peer_message(&peer);
            port.send(&report, &peer)?;
            ran.push(id);
        }
        let reports = wport.collect(k, &ran, no_wait)?;
        if reports.len() != ran.len() {
            return Err(anyhow!(
                "tick {k}: {} of {} agents reported",
                reports.len(),
                ran.len()
            ));
        }
        world.end_tick(&reports);
    }
    Ok(world)
}
