//! The world's side of the iceoryx2 transport.

use super::config::other;
use super::*;
use crate::codec;
use crate::reports::ReportJudge;
use crate::transport::{AgentTick, WorldPort};
use hawk_model::msg::{AgentFinal, AgentReport};
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use std::time::{Duration, Instant};

/// The world's ports: one tick publisher and one report subscriber per agent, the agents'
/// wake notifier and the world's wake listener.
pub struct IpcWorld {
    pub(super) node: Node<Ipc>,
    pub(super) n_agents: usize,
    pub(super) tick_services: Vec<PubSub>,
    pub(super) report_services: Vec<PubSub>,
    pub(super) radio_services: Vec<PubSub>,
    pub(super) wake_agents_service: EventService,
    pub(super) ticks: Vec<Publisher<Ipc, [u8], ()>>,
    pub(super) reports: Vec<Subscriber<Ipc, [u8], ()>>,
    /// `None` once [`IpcWorld::end_ticks`] dropped it: the agents see the run's end.
    pub(super) wake_agents: Option<Notifier<Ipc>>,
    pub(super) wake_me: Listener<Ipc>,
    pub(super) ready: bool,
    pub(super) ready_timeout: Duration,
    pub(super) frame: Vec<u8>,
    /// The agents `gather` still waits for.
    pub(super) pending: crate::pending::Pending,
    /// Wake-ups of the agents still to be withheld (see [`IpcWorld::lose_wakeups`]).
    pub(super) withheld: u32,
    /// What the report frames are judged by, and the world side's counters.
    judge: ReportJudge,
}

/// Open (or create) every service of the run and the world's ports.
///
/// The agents may start before or after; the first [`WorldPort::publish`] waits (up to
/// [`IpcWorld::set_ready_timeout`], 10 s by default) until every agent's ports are connected, so
/// no agent misses tick 0 and no peer message of tick 0 is lost.
///
/// Tick samples hold [`MAX_TICK_FRAME`] bytes; [`world_port_with`] sizes them to a scenario.
pub fn world_port(run: &RunId, n_agents: usize) -> Result<IpcWorld, TransportError> {
    open_world(run, n_agents, MAX_TICK_FRAME, 0)
}

/// [`world_port`] with tick samples of exactly the largest tick a run within `limits` can
/// send ([`max_tick_frame`]; a larger tick is refused by [`WorldPort::publish`]), and radio
/// services that keep each sender's last `limits.max_delay + 2` messages (the agents'
/// [`super::agent_port_with`] must be given the same bound).
pub fn world_port_with(
    run: &RunId,
    n_agents: usize,
    limits: &TickLimits,
) -> Result<IpcWorld, TransportError> {
    check_n(n_agents)?;
    open_world(
        run,
        n_agents,
        max_tick_frame(n_agents, limits),
        limits.max_delay,
    )
}

fn open_world(
    run: &RunId,
    n_agents: usize,
    tick_frame: usize,
    max_delay: u64,
) -> Result<IpcWorld, TransportError> {
    check_n(n_agents)?;
    let node = create_node(run, &node_name_world())?;
    let peers = (n_agents - 1).max(1);
    let mut tick_services = Vec::with_capacity(n_agents);
    let mut report_services = Vec::with_capacity(n_agents);
    let mut radio_services = Vec::with_capacity(n_agents);
    let mut ticks = Vec::with_capacity(n_agents);
    let mut reports = Vec::with_capacity(n_agents);
    for i in 0..n_agents as u32 {
        let tick = slice_service(&node, &tick_service_name(i), 1, 1, BUFFER)?;
        let report = slice_service(&node, &report_service_name(i), 1, 1, BUFFER)?;
        // The world opens the radio services only to watch who is connected.
        let radio = slice_service(
            &node,
            &radio_service_name(i),
            1,
            peers,
            radio_buffer(max_delay),
        )?;
        ticks.push(publisher(&tick, tick_frame)?);
        reports.push(subscriber(&report)?);
        tick_services.push(tick);
        report_services.push(report);
        radio_services.push(radio);
    }
    let wake_agents_service = event_service(&node, WAKE_AGENTS, 1, n_agents)?;
    let wake_world_service = event_service(&node, WAKE_WORLD, n_agents, 1)?;
    let wake_agents = wake_agents_service
        .notifier_builder()
        .default_event_id(EV_DATA)
        .create()
        .map_err(|e| other("creating notifier", e))?;
    let wake_me = wake_world_service
        .listener_builder()
        .create()
        .map_err(|e| other("creating listener", e))?;
    Ok(IpcWorld {
        node,
        n_agents,
        tick_services,
        report_services,
        radio_services,
        wake_agents_service,
        ticks,
        reports,
        wake_agents: Some(wake_agents),
        wake_me,
        ready: false,
        ready_timeout: Duration::from_secs(10),
        frame: Vec::with_capacity(INITIAL_SLICE),
        pending: crate::pending::Pending::with_capacity(n_agents),
        withheld: 0,
        judge: ReportJudge::new(n_agents),
    })
}

impl IpcWorld {
    /// The run's number of agents.
    pub fn n_agents(&self) -> usize {
        self.n_agents
    }

    /// What the world side saw so far (rejections, stale reports, misses, lost wake-ups).
    pub fn stats(&self) -> &WorldStats {
        &self.judge.stats
    }

    /// The iceoryx2 node (for node-state queries by the caller).
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }

    /// How long the first publish waits for every agent to connect (10 s by default).
    pub fn set_ready_timeout(&mut self, timeout: Duration) {
        self.ready_timeout = timeout;
    }

    /// Every agent has its tick subscriber, report publisher, radio publisher, a subscriber
    /// on every peer's radio service, and its wake listener.
    pub fn agents_connected(&self) -> bool {
        let peers = self.n_agents - 1;
        (0..self.n_agents).all(|i| {
            self.tick_services[i]
                .dynamic_config()
                .number_of_subscribers()
                >= 1
                && self.report_services[i]
                    .dynamic_config()
                    .number_of_publishers()
                    >= 1
                && self.radio_services[i]
                    .dynamic_config()
                    .number_of_publishers()
                    >= 1
                && self.radio_services[i]
                    .dynamic_config()
                    .number_of_subscribers()
                    >= peers
        }) && self
            .wake_agents_service
            .dynamic_config()
            .number_of_listeners()
            >= self.n_agents
    }

    /// The agents that do not have their own ports yet (tick subscriber, report and radio
    /// publishers), for diagnostics.
    fn unconnected_agents(&self) -> Vec<u32> {
        (0..self.n_agents)
            .filter(|&i| {
                self.tick_services[i]
                    .dynamic_config()
                    .number_of_subscribers()
                    == 0
                    || self.report_services[i]
                        .dynamic_config()
                        .number_of_publishers()
                        == 0
                    || self.radio_services[i]
                        .dynamic_config()
                        .number_of_publishers()
                        == 0
            })
            .map(|i| i as u32)
            .collect()
    }

    /// Block until [`Self::agents_connected`], polling the service registry every 1 ms (this
    /// runs once per run, before tick 0; there is no event for "a port appeared"). Fails at
    /// once, naming it, when an agent's process dies meanwhile (looked for every 50 ms): a
    /// run cannot start without it, and waiting out `timeout` would only hide why. On timeout
    /// the error names the agents still missing their ports.
    pub fn wait_for_agents(&mut self, timeout: Duration) -> Result<(), TransportError> {
        let start = Instant::now();
        let mut looked = start;
        while !self.agents_connected() {
            if looked.elapsed() >= Duration::from_millis(50) {
                looked = Instant::now();
                let dead = self.dead_agents().unwrap_or_default();
                if !dead.is_empty() {
                    return Err(TransportError::NotStarted(format!(
                        "agent process(es) {dead:?} died before the run started"
                    )));
                }
            }
            if start.elapsed() >= timeout {
                let missing = self.unconnected_agents();
                return Err(TransportError::NotStarted(if missing.is_empty() {
                    format!(
                        "after {timeout:?} every agent had its ports but not all had subscribed \
                         to their peers and the wake-up"
                    )
                } else {
                    format!("after {timeout:?} agents {missing:?} had not connected")
                }));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        // Connect to every agent's report publisher now. A subscriber connects to a publisher
        // only when it next looks (iceoryx2 0.10), and one that has left by then is never
        // connected: an agent that answers tick 0 and exits before the world first drains
        // its reports (a one-tick run, a crash right after answering) would lose its report
        // and its final account.
        for (i, reports) in self.reports.iter().enumerate() {
            reports
                .update_connections()
                .map_err(|e| other(&format!("connecting to agent {i}'s reports"), e))?;
        }
        self.ready = true;
        Ok(())
    }

    /// The run's last tick is over: drop the agents' wake notifier, which every agent sees
    /// as [`TransportError::Closed`], while the report subscribers stay open for the agents'
    /// [`AgentFinal`]s ([`Self::collect_finals`]).
    pub fn end_ticks(&mut self) {
        self.wake_agents = None;
    }

    /// After [`Self::end_ticks`]: the end-of-run account of each agent in `expected`, waiting
    /// at most `deadline` in all. Late reports still queued are counted stale; any other
    /// frame is rejected by cause. Sorted by agent; an agent that sent none is absent.
    pub fn collect_finals(
        &mut self,
        expected: &[u32],
        deadline: Duration,
    ) -> Result<Vec<AgentFinal>, TransportError> {
        let mut got = Vec::with_capacity(expected.len());
        self.gather(
            expected,
            deadline,
            false,
            "waiting for final accounts",
            &mut got,
            |w, i| w.drain_final(i),
        )?;
        got.sort_by_key(|f: &AgentFinal| f.agent);
        Ok(got)
    }

    /// Drains the agents in `expected` (deduplicated, in range) with `drain` until each gave
    /// one item (appended to `got`) or `deadline` passed, sleeping on the world's wake-up
    /// event in between (wakes collapse: after any wake every pending agent is drained
    /// again). With `deaths`, every [`RECHECK`] of waiting it also looks for dead agents in
    /// the node registry and stops waiting for them: a dead process never answers. Returns
    /// how many agents gave none.
    pub(super) fn gather<T>(
        &mut self,
        expected: &[u32],
        deadline: Duration,
        deaths: bool,
        waiting_for: &str,
        got: &mut Vec<T>,
        mut drain: impl FnMut(&mut Self, usize) -> Result<Option<T>, TransportError>,
    ) -> Result<usize, TransportError> {
        let start = Instant::now();
        // The buffer is the world's, reused from tick to tick.
        let mut pending = std::mem::take(&mut self.pending);
        pending.expect(expected, self.n_agents);
        let mut woken = true;
        let mut looked = start;
        let mut dead_dropped = 0;
        let result = loop {
            match pending.drain_into(got, |i| drain(self, i)) {
                Ok(taken) if taken > 0 && !woken => self.judge.stats.lost_wakeups += 1,
                Ok(_) => {}
                Err(e) => break Err(e),
            }
            let left = deadline.saturating_sub(start.elapsed());
            if pending.is_empty() || left.is_zero() {
                break Ok(pending.len() + dead_dropped);
            }
            if deaths && looked.elapsed() >= RECHECK {
                looked = Instant::now();
                let dead = WorldPort::dead_agents(self).unwrap_or_default();
                dead_dropped += pending.drop_gone(|id| dead.binary_search(&id).is_ok());
                if pending.is_empty() {
                    break Ok(dead_dropped);
                }
            }
            woken = false;
            match self.wake_me.timed_wait(|_| woken = true, left.min(RECHECK)) {
                Ok(_) => {}
                // Interrupted by a signal: look again (and do not call it a lost wake-up).
                Err(ListenerWaitError::InterruptSignal) => woken = true,
                Err(e) => break Err(other(waiting_for, e)),
            }
        };
        self.pending = pending;
        result
    }

    fn drain_final(&mut self, i: usize) -> Result<Option<AgentFinal>, TransportError> {
        let mut found = self.judge.early_final(i);
        while let Some(sample) = self.reports[i]
            .receive()
            .map_err(|e| other("receiving final account", e))?
        {
            if let Some(f) = self.judge.account(i, sample.payload()) {
                found = Some(f);
            }
        }
        Ok(found)
    }

    /// Take every pending report of agent `i`; keep the one of `tick`.
    fn drain(&mut self, i: usize, tick: u64) -> Result<Option<AgentReport>, TransportError> {
        let mut found = None;
        while let Some(sample) = self.reports[i]
            .receive()
            .map_err(|e| other("receiving report", e))?
        {
            if let Some(r) = self.judge.report(i, tick, sample.payload()) {
                found = Some(r);
            }
        }
        Ok(found)
    }
}

impl WorldPort for IpcWorld {
    fn publish(&mut self, ticks: &[AgentTick]) -> Result<(), TransportError> {
        if !self.ready {
            self.wait_for_agents(self.ready_timeout)?;
        }
        for tick in ticks {
            let i = tick.observation.agent as usize;
            crate::run::check_id(i as u32, self.n_agents)?;
            self.frame.clear();
            codec::encode_into(tick, self.n_agents, &mut self.frame)
                .map_err(|e| other("encoding tick", e))?;
            send_frame(&self.ticks[i], &self.frame)?;
        }
        let Some(wake) = &self.wake_agents else {
            return Err(TransportError::TicksOver);
        };
        if self.withheld > 0 {
            self.withheld -= 1;
            return Ok(());
        }
        wake.notify().map_err(|e| other("waking agents", e))?;
        Ok(())
    }

    /// Waits on the world's wake-up event until every expected report is in, or the agents
    /// still missing are dead (looked for every [`RECHECK`] of waiting), or `deadline`
    /// passed (see `gather`). An agent still missing at the end whose frames were refused
    /// for their protocol version during the wait makes this a
    /// [`TransportError::VersionMismatch`]: it speaks another protocol and will never answer.
    fn collect_into(
        &mut self,
        tick: u64,
        expected: &[u32],
        deadline: Duration,
        out: &mut Vec<AgentReport>,
    ) -> Result<(), TransportError> {
        self.judge.start_collect(tick);
        let missing = self.gather(
            expected,
            deadline,
            true,
            "waiting for reports",
            out,
            |w, i| w.drain(i, tick),
        )?;
        self.judge.end_collect(missing)
    }

    /// The agents of this run whose process died with its node registered (iceoryx2's node
    /// registry: a node whose owner is gone is dead).
    fn dead_agents(&mut self) -> Result<Vec<u32>, TransportError> {
        let mut dead: Vec<u32> = super::config::node_names(self.node.config(), false)?
            .iter()
            .filter_map(|name| agent_of_node_name(name))
            .collect();
        dead.sort_unstable();
        Ok(dead)
    }

    /// Removes the stale resources of the run's dead nodes, so a dead agent's shared memory
    /// does not outlive it (and a replacement could reuse its services).
    fn release_dead(&mut self) -> Result<bool, TransportError> {
        super::config::clean_dead_nodes_of(self.node.config()).map(|r| r.dead_failed == 0)
    }
}

impl crate::transport::ProcessWorld for IpcWorld {
    fn end_ticks(&mut self) {
        IpcWorld::end_ticks(self)
    }
    fn collect_finals(
        &mut self,
        expected: &[u32],
        deadline: Duration,
    ) -> Result<Vec<AgentFinal>, TransportError> {
        IpcWorld::collect_finals(self, expected, deadline)
    }
    fn stats(&self) -> &WorldStats {
        IpcWorld::stats(self)
    }
}
