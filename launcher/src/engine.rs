//! The in-process engine: the world and every agent stepped in lockstep by one thread,
//! through the in-memory transport — the same messages, in the same order, as the
//! multi-process runtime, so both write the same bytes for the same scenario and seed.

use anyhow::{anyhow, Result};
use hawk_agent::decide::{tick as agent_tick, AgentConfig, Memory};
use hawk_bus::memory::MemoryBus;
use hawk_bus::transport::{AgentPort, WorldPort};
use hawk_model::msg::{Telemetry, WorldRow};
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use hawk_world::referee::Outcome;
use hawk_world::{World, WorldConfig};
use std::time::Duration;

/// Where the rows of a run go (files, memory, nowhere).
pub trait Recorder {
    fn world_rows(&mut self, rows: &[WorldRow]);
    fn agent_row(&mut self, row: &Telemetry);
    /// The radio delivered to `receiver` at `tick` the messages `from` sent at tick − 1.
    fn deliveries(&mut self, _tick: u64, _receiver: u32, _from: &[u32]) {}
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
    let n = init.uavs.len();
    let mut world = World::new(spec.world_config(), &init);
    let bus = MemoryBus::new(n);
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
    let no_wait = Duration::ZERO;
    while !world.is_done() {
        rec.world_rows(&world.world_rows());
        let ticks = world.begin_tick();
        wport.publish(&ticks)?;
        let k = world.tick();
        let flying = world.flying();
        for &id in &flying {
            let (port, mem) = &mut agents[id as usize];
            let (tick, inbox) = port.next(no_wait)?;
            rec.deliveries(k, id, &tick.deliver_from);
            let (report, peer) = agent_tick(&tick.observation, &inbox, mem);
            rec.agent_row(&report.telemetry);
            port.send(&report, &peer)?;
        }
        let reports = wport.collect(k, &flying, no_wait)?;
        if reports.len() != flying.len() {
            return Err(anyhow!(
                "tick {k}: {} of {} agents reported",
                reports.len(),
                flying.len()
            ));
        }
        world.end_tick(&reports);
    }
    Ok(world)
}
