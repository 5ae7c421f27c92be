//! hawk's engine: one lockstep loop ([`lockstep::play`]) that plays a scenario with the agents
//! behind any transport, the one agent step ([`step::AgentStep`]) every agent runs, and the
//! in-process transport ([`in_process::InProcess`]) that puts every agent in this thread;
//! around them, what the loop needs of the shell: pacing on the wall clock ([`pace`]), the
//! timing of ticks and decisions ([`latency`]), the process meters ([`meter`]), and the
//! placing of nominal-path threats on a pilot flight ([`pilot`], [`placement`]).
//!
//! The multi-process runtime (`hawk-runtime`) drives the same loop over iceoryx2 or zenoh with
//! a supervisor of its processes; both write the same bytes for the same scenario and seed.
//! Nothing here knows the output schema (`hawk-output`) or a process (`hawk-runtime`).
//!
//! The one lockstep loop over the in-process port, as `hawk run --in-process` plays it:
//!
//! ```
//! use hawk_engine::{run_in_process, MemoryRecorder, RunSpec};
//! use hawk_model::scenario::Scenario;
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
//! let scenario = Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
//! let spec = RunSpec {
//!     method: scenario.safety,
//!     seed: 3,
//!     duration: 2.0,
//!     scenario,
//! };
//! let mut rec = MemoryRecorder::default();
//! let world = run_in_process(&spec, &mut rec).unwrap();
//! assert!(world.time() >= 2.0 || world.is_done());
//! // Same seed, same bytes.
//! let mut again = MemoryRecorder::default();
//! run_in_process(&spec, &mut again).unwrap();
//! assert_eq!(rec.agents, again.agents);
//! ```

#![warn(missing_docs)]

pub mod env;
pub mod in_process;
pub mod latency;
pub mod lockstep;
pub mod meter;
pub mod pace;
pub mod pilot;
pub mod placement;
pub mod recorder;
pub mod step;

pub use in_process::{InProcess, Tap};
pub use lockstep::{play, Pace, Played, Supervisor};
pub use recorder::{MemoryRecorder, Recorder};

use anyhow::Result;
use hawk_agent::decide::{AgentConfig, Memory};
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use hawk_world::{World, WorldConfig};
use hdrhistogram::Histogram;
use latency::AgentTimings;
use pace::Pacer;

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

/// How an in-process run is played beyond its spec; the default reads no clock, keeps no
/// wall-clock pace and taps nothing.
#[derive(Default)]
pub struct InProcessOptions<'t> {
    /// Tick on the wall clock (`--realtime`).
    pub pacer: Option<Pacer>,
    /// Time every tick and decision. Off, no clock is read per agent (nobody would see the
    /// timings): the same bytes, without ~8 clock reads and histogram records per
    /// agent-tick.
    pub timed: bool,
    /// Shown what every agent heard and sent.
    pub tap: Option<&'t mut dyn Tap>,
}

/// Runs one scenario in this process, untimed and untapped; returns the final world. A
/// scenario whose threats are still to be placed on the nominal paths is an error: resolve it
/// first ([`crate::pilot::resolve_threats`]).
pub fn run_in_process(spec: &RunSpec, rec: &mut dyn Recorder) -> Result<World> {
    run_in_process_with(spec, rec, InProcessOptions::default()).map(|(world, _)| world)
}

/// [`run_in_process`] as `opts` say (`hawk run --in-process [--realtime] [--no-latency]`);
/// the timings are empty when not timed.
pub fn run_in_process_with(
    spec: &RunSpec,
    rec: &mut dyn Recorder,
    opts: InProcessOptions,
) -> Result<(World, EngineTimings)> {
    let InProcessOptions { pacer, timed, tap } = opts;
    let mut untapped = ();
    let tap: &mut dyn Tap = match tap {
        Some(tap) => tap,
        None => &mut untapped,
    };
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
    let played = play(spec, &mut port, &mut (), rec, pace)?;
    let timings = EngineTimings {
        world_tick: played.world_tick,
        agents: port.timings(),
        late_ticks: played.pacer.map_or(0, |p| p.late_ticks),
    };
    Ok((played.world, timings))
}
