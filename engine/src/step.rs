//! The one agent step: what an agent does with a tick, whether it runs in its own process
//! (`hawk agent`) or inside the in-process engine.
//!
//! A tick that is not the successor of the last one served means the world played ticks
//! without this agent (a stall, or real-time ticks it fell behind on). The world flew the
//! airframe on meanwhile — straight in lockstep, on its last command in real time — so the
//! agent integrates its own state over the gap the same way, from the same state: its state
//! equals the world's truth again, bit for bit. This is the one re-sync rule of every mode.

use crate::latency::{AgentTimings, Timed};
use hawk_agent::decide::{tick_into, Memory};
use hawk_bus::transport::{AgentPort, AgentTick, TransportError};
use hawk_model::dynamics;
use hawk_model::msg::{AgentReport, PeerMessage};
use hawk_model::Vec3;
use std::time::Instant;

/// One agent's decision state between ticks.
pub struct AgentStep {
    /// The agent's own memory (allocation, guidance and safety state, kinematic state).
    pub mem: Memory,
    /// The last tick served and the command it produced.
    last: Option<(u64, Vec3)>,
    /// The world flies ticks this agent missed on its last command (real time), not straight.
    hold: bool,
    /// Wall-clock and CPU timings of every decision, when timed.
    timings: Option<AgentTimings>,
    /// The report of the last tick served, written over in place by the next.
    report: AgentReport,
}

impl AgentStep {
    /// An agent that has served no tick yet. `hold`: missed ticks are flown on the last
    /// command (real time); `timed`: time every layer and decision.
    pub fn new(mem: Memory, hold: bool, timed: bool) -> AgentStep {
        AgentStep {
            mem,
            last: None,
            hold,
            timings: timed.then(AgentTimings::default),
            report: AgentReport::default(),
        }
    }

    /// Answers `tick` with the delivered `inbox`: catches up over ticks the world played
    /// without it, decides, and sends report and peer message through `port`. Returns them (the
    /// report stays the step's, until the next tick); hand the peer message back with
    /// [`AgentStep::recycle`] once looked at.
    pub fn answer<P: AgentPort + ?Sized>(
        &mut self,
        port: &mut P,
        tick: &AgentTick,
        inbox: &[PeerMessage],
    ) -> Result<(&AgentReport, PeerMessage), TransportError> {
        let observed = self.timings.is_some().then(Instant::now);
        let k = tick.observation.tick;
        let next = self.last.map_or(0, |(prev, _)| prev.saturating_add(1));
        let u = match self.last {
            Some((_, u)) if self.hold => u,
            _ => Vec3::zeros(),
        };
        let mem = &mut self.mem;
        for _ in next..k {
            mem.state = dynamics::step(&mem.state, &u, mem.cfg.dt, &mem.cfg.params);
        }
        let report = &mut self.report;
        let peer = match &mut self.timings {
            Some(clock) => clock.tick_into(&tick.observation, inbox, &mut self.mem, report),
            None => tick_into(&tick.observation, inbox, &mut self.mem, &mut (), report),
        };
        if let Some(fault) = self.mem.threat_layer().take_fault() {
            let cfg = &self.mem.cfg;
            return Err(TransportError::AgentFailed {
                id: cfg.id,
                reason: format!(
                    "safety method {}: UAV {}, tick {k}: {fault}",
                    cfg.method, cfg.id
                ),
            });
        }
        port.send(report, &peer)?;
        if let (Some(clock), Some(at)) = (&mut self.timings, observed) {
            clock.put(Timed::ObserveToPublish, at.elapsed());
        }
        self.last = Some((k, Vec3::from(report.telemetry.u)));
        Ok((report, peer))
    }

    /// Returns a sent peer message's buffers to the agent's memory for the next tick.
    pub fn recycle(&mut self, peer: PeerMessage) {
        self.mem.recycle(peer);
    }

    /// The decisions' timings (None when not timed).
    pub fn timings(&self) -> Option<&AgentTimings> {
        self.timings.as_ref()
    }
}
