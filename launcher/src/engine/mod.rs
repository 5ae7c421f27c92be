//! The engine: one lockstep loop ([`lockstep::play`]) that plays a scenario with the agents
//! behind any transport, the one agent step ([`step::AgentStep`]) every agent runs, and the
//! in-process transport ([`in_process::InProcess`]) that puts every agent in this thread.
//! The multi-process runtime ([`crate::runtime`]) drives the same loop over iceoryx2 with a
//! supervisor of its processes; both write the same bytes for the same scenario and seed.

pub mod in_process;
pub mod lockstep;
pub mod recorder;
pub mod step;

pub use in_process::{InProcess, NoTap, Tap};
pub use lockstep::{play, Pace, Played, Supervisor, Unsupervised};
pub use recorder::{MemoryRecorder, NullRecorder, Recorder};

use crate::latency::{stats, AgentTimings};
use crate::pace::Pacer;
use crate::summary::{AgentLatency, LatencySection};
use anyhow::Result;
use hawk_agent::decide::{AgentConfig, Memory};
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use hawk_world::{World, WorldConfig};
use hdrhistogram::Histogram;

/// Everything a run is defined by.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// The scenario, final: file, `--set`s and fault flags applied.
    pub scenario: Scenario,
    /// The seed of the initial state and of every fault decision.
    pub seed: u64,
    /// The safety method every agent runs.
    pub method: SafetyMethod,
    /// Sim time to play at most (s).
    pub duration: f64,
}

impl RunSpec {
    /// The scenario as this run played it: its own, with the run's method, seed and
    /// duration, so that a run folder's `scenario.toml` replays the run whatever flags chose
    /// them.
    pub fn played_scenario(&self) -> Scenario {
        let mut s = self.scenario.clone();
        s.safety = self.method;
        s.seed = self.seed;
        s.duration = self.duration;
        s
    }

    /// The world's configuration ([`WorldConfig::of_scenario`]).
    pub fn world_config(&self) -> WorldConfig {
        WorldConfig::of_scenario(&self.scenario, self.duration, self.seed)
    }

    /// The configuration of agent `id` in a swarm of `n_agents`.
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

/// What the in-process engine timed (wall clock).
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
            unit: "us".to_owned(),
            timed: true,
            world_tick: stats(&self.world_tick),
            agents: self
                .agents
                .iter()
                .enumerate()
                .map(|(i, t)| AgentLatency {
                    id: i as u32,
                    timings: t.account(i as u32, None).timings,
                    deadline_misses: 0,
                    peak_rss_kib: None,
                })
                .collect(),
            world_peak_rss_kib: None,
            cpu: None,
        }
    }
}

/// Runs one scenario in this process; returns the final world. Reads no clock per agent
/// (nobody would see the timings): the same bytes as [`run_in_process_timed`], without its
/// ~8 clock reads and histogram records per agent-tick. A scenario whose threats are still
/// to be placed on the nominal paths is an error: resolve it first
/// ([`crate::pilot::resolve_threats`]).
pub fn run_in_process(spec: &RunSpec, rec: &mut dyn Recorder) -> Result<World> {
    run_in_process_tapped(spec, rec, &mut NoTap)
}

/// [`run_in_process`], showing `tap` what every agent heard and sent.
pub fn run_in_process_tapped(
    spec: &RunSpec,
    rec: &mut dyn Recorder,
    tap: &mut dyn Tap,
) -> Result<World> {
    run(spec, rec, tap, None, false).map(|(world, _)| world)
}

/// [`run_in_process`], timing every tick and decision; with `pacer`, on the wall clock
/// (`--realtime`).
pub fn run_in_process_timed(
    spec: &RunSpec,
    rec: &mut dyn Recorder,
    pacer: Option<Pacer>,
) -> Result<(World, EngineTimings)> {
    run(spec, rec, &mut NoTap, pacer, true)
}

/// [`run_in_process_timed`] when `timed`, else the same run reading no clock per tick (on
/// the wall clock only with `pacer`): `hawk run --in-process [--no-latency]`. The timings
/// are empty when not timed.
pub fn run_in_process_with(
    spec: &RunSpec,
    rec: &mut dyn Recorder,
    pacer: Option<Pacer>,
    timed: bool,
) -> Result<(World, EngineTimings)> {
    run(spec, rec, &mut NoTap, pacer, timed)
}

fn run(
    spec: &RunSpec,
    rec: &mut dyn Recorder,
    tap: &mut dyn Tap,
    pacer: Option<Pacer>,
    timed: bool,
) -> Result<(World, EngineTimings)> {
    crate::placement::ensure_resolved(&spec.scenario)?;
    let init = spec.scenario.initial_state(spec.seed);
    let n = init.uavs.len();
    let hold = pacer.is_some();
    let mut port = InProcess::new(
        &init,
        spec.scenario.faults.max_delay(),
        |id, s| Memory::new(spec.agent_config(id, n), *s),
        hold,
        timed,
        tap,
    );
    let pace = Pace {
        deadline: std::time::Duration::ZERO,
        pacer,
        timed,
    };
    let played = play(spec, &mut port, &mut Unsupervised, rec, pace)?;
    let timings = EngineTimings {
        world_tick: played.world_tick,
        agents: port.timings(),
        late_ticks: played.pacer.map_or(0, |p| p.late_ticks),
    };
    Ok((played.world, timings))
}
