//! One tick at a time, with the lower layer's command from outside: what a learning
//! environment steps (the Python package's PettingZoo environment).
//!
//! [`Env`] plays the lockstep loop of [`crate::play`] by hand over the in-memory bus: the world
//! builds the tick, the radio delivers what the scenario's range and faults let through, and
//! every agent runs hawk's three layers ([`decide`]) on what it observes and hears. Then
//! [`Env::act`] takes each UAV's command from the caller instead of hawk's safety filter —
//! [`ActionMode::Command`] (the command itself) or [`ActionMode::Correction`] (added to the
//! nominal command u_nom) — bounds it by a_uav,max, flies it, and ends the tick. A UAV given
//! no action flies hawk's own command, so an episode without actions is a hawk run, to the bit.
//!
//! Pure like the loop: no clock, no file, no thread. A seed gives the same episode.

use crate::RunSpec;
use anyhow::{bail, Result};
use hawk_agent::decide::{decide, Decision, Memory};
use hawk_agent::safety::constraint::bound;
use hawk_bus::memory::{MemoryAgent, MemoryBus, MemoryWorld};
use hawk_bus::transport::{AgentPort, AgentTick, WorldPort};
use hawk_model::msg::{AgentReport, Observation, PeerMessage, StateMsg};
use hawk_model::{dynamics, Vec3};
use hawk_world::{TickResult, UavStatus, World};
use std::time::Duration;

/// What an action means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActionMode {
    /// The acceleration command u itself (m/s², z-down).
    Command,
    /// A correction added to the guidance layer's nominal command: u = u_nom + action (the
    /// action stands in for hawk's safety layer, u_safe).
    #[default]
    Correction,
}

/// What one UAV observes and hears at the tick being played, and what hawk's layers made of
/// it.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentView {
    /// The observation the world sent (the targets, the threats within D_det,uav).
    pub observation: Observation,
    /// The peer messages the radio delivered this tick (range D_com, drops and delays).
    pub heard: Vec<PeerMessage>,
    /// Own position and velocity at the start of the tick.
    pub pos: Vec3,
    /// Own velocity at the start of the tick.
    pub vel: Vec3,
    /// The guidance layer's nominal command.
    pub u_nom: Vec3,
    /// hawk's own command (after its safety filter of the run's method).
    pub u_hawk: Vec3,
}

/// A run played one tick at a time.
pub struct Env {
    spec: RunSpec,
    world: World,
    port: MemoryWorld,
    agents: Vec<(MemoryAgent, Memory)>,
    ticks: Vec<AgentTick>,
    tick: AgentTick,
    /// Decisions of the tick being played, held until [`Env::act`].
    pending: Vec<(u32, Decision)>,
    views: Vec<AgentView>,
    reports: Vec<AgentReport>,
    expected: Vec<u32>,
    observed: bool,
}

impl Env {
    /// The run of `spec` before its first tick. Its threats must be placed already
    /// ([`crate::pilot::resolve_threats`]).
    pub fn new(spec: RunSpec) -> Result<Env> {
        crate::placement::ensure_resolved(&spec.scenario)?;
        let init = spec.scenario.initial_state(spec.seed);
        let n = init.uavs.len();
        let bus = MemoryBus::with_max_delay(n, spec.scenario.faults.max_delay());
        let agents = init
            .uavs
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let id = i as u32;
                (bus.agent(id), Memory::new(spec.agent_config(id, n), *s))
            })
            .collect();
        Ok(Env {
            world: World::new(spec.world_config(), &init),
            port: bus.world(),
            agents,
            spec,
            ticks: Vec::new(),
            tick: AgentTick::default(),
            pending: Vec::with_capacity(n),
            views: Vec::with_capacity(n),
            reports: Vec::with_capacity(n),
            expected: Vec::with_capacity(n),
            observed: false,
        })
    }

    /// The run this episode plays.
    pub fn spec(&self) -> &RunSpec {
        &self.spec
    }

    /// The world: ground truth, statuses, events.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Whether the run is over (every UAV stopped flying, or the duration is reached).
    pub fn is_done(&self) -> bool {
        self.world.is_done()
    }

    /// Starts the next tick: the world observes, the radio delivers, every agent that gets a
    /// tick (alive, not silenced by a fault) decides with hawk's layers. Returns their views,
    /// by agent id; calling it again before [`Env::act`] returns the same views.
    pub fn observe(&mut self) -> Result<&[AgentView]> {
        if self.observed {
            return Ok(&self.views);
        }
        if self.world.is_done() {
            bail!("the episode is over: reset it");
        }
        let t = self.world.time();
        self.world.begin_tick_into(&mut self.ticks);
        let faults = &self.spec.scenario.faults;
        self.ticks
            .retain(|tk| !faults.silent(tk.observation.agent, t));
        self.port.publish(&self.ticks)?;
        self.expected.clear();
        self.expected
            .extend(self.ticks.iter().map(|tk| tk.observation.agent));
        self.pending.clear();
        self.views.clear();
        let mut inbox = Vec::new();
        for &id in &self.expected {
            let (port, mem) = &mut self.agents[id as usize];
            port.next_into(Duration::ZERO, &mut self.tick, &mut inbox)?;
            let (pos, vel) = (mem.state.pos, mem.state.velocity());
            let d = decide(&self.tick.observation, &inbox, mem);
            self.views.push(AgentView {
                observation: self.tick.observation.clone(),
                heard: inbox.clone(),
                pos,
                vel,
                u_nom: Vec3::from(d.telemetry.u_nom),
                u_hawk: d.u,
            });
            self.pending.push((id, d));
        }
        self.observed = true;
        Ok(&self.views)
    }

    /// Ends the tick with these commands: `actions[i]` for agent `i` (as `mode` says), hawk's
    /// own command where it is `None` or the agent has no entry. A command is bounded by
    /// a_uav,max; a non-finite one is an error, and the tick is not played.
    pub fn act(&mut self, actions: &[Option<Vec3>], mode: ActionMode) -> Result<TickResult> {
        self.observe()?;
        for (id, _) in &self.pending {
            if let Some(Some(a)) = actions.get(*id as usize) {
                if !a.iter().all(|x| x.is_finite()) {
                    bail!("the action of UAV {id} is not finite: {:?}", a.as_slice());
                }
            }
        }
        let k = self.world.tick();
        self.reports.clear();
        for (id, d) in self.pending.drain(..) {
            let (port, mem) = &mut self.agents[id as usize];
            let p = &mem.cfg.params;
            let u_nom = Vec3::from(d.telemetry.u_nom);
            let u = match actions.get(id as usize).copied().flatten() {
                None => d.u,
                Some(a) => {
                    let wanted = match mode {
                        ActionMode::Command => a,
                        ActionMode::Correction => u_nom + a,
                    };
                    bound(&wanted, None, p.a_uav_max).u
                }
            };
            let mut telemetry = d.telemetry;
            if u != d.u {
                telemetry.u = u.into();
                telemetry.u_safe = (u - u_nom).into();
            }
            mem.state = dynamics::step(&mem.state, &u, mem.cfg.dt, p);
            let report = AgentReport {
                agent: id,
                tick: k,
                telemetry,
                next: StateMsg::from(&mem.state),
            };
            port.send(&report, &d.message)?;
            mem.recycle(d.message);
        }
        self.port
            .collect_into(k, &self.expected, Duration::ZERO, &mut self.reports)?;
        self.reports.sort_by_key(|r| r.agent);
        self.observed = false;
        Ok(self.world.end_tick(&self.reports))
    }

    /// The reports of the last tick played, by agent id: the telemetry rows of `agents.csv`.
    pub fn reports(&self) -> &[AgentReport] {
        &self.reports
    }

    /// Each UAV's status.
    pub fn statuses(&self) -> Vec<UavStatus> {
        self.world.uavs().iter().map(|u| u.status).collect()
    }
}
