//! The in-process transport: a [`WorldPort`] with every agent behind it in this thread, over
//! the in-memory bus. The lockstep loop drives it exactly as it drives the agent processes:
//! it publishes the ticks, and while it collects, each agent that got a tick reads it from
//! its own in-memory port, answers with the one agent step ([`AgentStep`]) and sends.
//!
//! Agent faults need nothing special here: a killed agent is never ticked again from its
//! kill time on, a stalled one not during its stall (the loop drops their ticks); a resumed
//! agent catches up over the ticks it missed by the step's one re-sync rule. The world
//! notices both only through the missing reports, as it would a dead process.

use super::step::AgentStep;
use crate::latency::AgentTimings;
use hawk_agent::decide::Memory;
use hawk_bus::memory::{MemoryAgent, MemoryBus, MemoryWorld};
use hawk_bus::transport::{AgentPort, AgentTick, TransportError, WorldPort};
use hawk_model::msg::{AgentReport, PeerMessage};
use hawk_model::scenario::InitialState;
use std::time::Duration;

/// What the in-process agents heard and said: only the in-process transport can show it
/// (in a process runtime it never reaches the world), so it is not a [`super::Recorder`]'s.
pub trait Tap {
    /// The bus handed `receiver` these peer messages for `tick` (on-time and late).
    fn inbox(&mut self, _tick: u64, _receiver: u32, _inbox: &[PeerMessage]) {}
    /// An agent broadcast this peer message.
    fn peer_message(&mut self, _msg: &PeerMessage) {}
}

/// Taps nothing.
impl Tap for () {}

/// The world's port of an in-process run, holding every agent.
pub struct InProcess<'t> {
    world: MemoryWorld,
    agents: Vec<(MemoryAgent, AgentStep)>,
    /// The agents published to and not yet run this tick.
    to_run: Vec<bool>,
    // One agent decides at a time: one tick and one inbox buffer serve them all.
    tick: AgentTick,
    inbox: Vec<PeerMessage>,
    tap: &'t mut dyn Tap,
}

impl<'t> InProcess<'t> {
    /// Every agent of `init` on an in-memory bus that keeps messages up to `max_delay` ticks;
    /// `agent(id)` gives each agent's memory. `hold`, `timed`: see [`AgentStep::new`].
    pub fn new(
        init: &InitialState,
        max_delay: u64,
        agent: impl Fn(u32, &hawk_model::UavState) -> Memory,
        hold: bool,
        timed: bool,
        tap: &'t mut dyn Tap,
    ) -> InProcess<'t> {
        let n = init.uavs.len();
        let bus = MemoryBus::with_max_delay(n, max_delay);
        let agents = init
            .uavs
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let id = i as u32;
                (bus.agent(id), AgentStep::new(agent(id, s), hold, timed))
            })
            .collect();
        InProcess {
            world: bus.world(),
            agents,
            to_run: vec![false; n],
            tick: AgentTick::default(),
            inbox: Vec::new(),
            tap,
        }
    }

    /// Agent i's decision timings at index i (empty ones when not timed).
    pub fn timings(&self) -> Vec<AgentTimings> {
        self.agents
            .iter()
            .map(|(_, step)| step.timings().cloned().unwrap_or_default())
            .collect()
    }

    fn run_agent(&mut self, id: u32) -> Result<(), TransportError> {
        let n_agents = self.agents.len();
        let Some((port, step)) = self.agents.get_mut(id as usize) else {
            return Err(TransportError::NoAgent { id, n_agents });
        };
        port.next_into(Duration::ZERO, &mut self.tick, &mut self.inbox)?;
        let (_, peer) = step.answer(port, &self.tick, &self.inbox)?;
        self.tap.inbox(self.tick.observation.tick, id, &self.inbox);
        self.tap.peer_message(&peer);
        step.recycle(peer);
        Ok(())
    }
}

impl WorldPort for InProcess<'_> {
    fn publish(&mut self, ticks: &[AgentTick]) -> Result<(), TransportError> {
        self.world.publish(ticks)?;
        for tk in ticks {
            if let Some(run) = self.to_run.get_mut(tk.observation.agent as usize) {
                *run = true;
            }
        }
        Ok(())
    }

    /// The agents in `expected` that got a tick answer it now, in the order listed, then
    /// their reports are taken.
    fn collect_into(
        &mut self,
        tick: u64,
        expected: &[u32],
        deadline: Duration,
        out: &mut Vec<AgentReport>,
    ) -> Result<(), TransportError> {
        for &id in expected {
            if self.to_run.get_mut(id as usize).is_some_and(std::mem::take) {
                self.run_agent(id)?;
            }
        }
        self.world.collect_into(tick, expected, deadline, out)
    }
}
