//! An agent's side of the iceoryx2 transport.

use super::config::other;
use super::*;
use crate::codec;
use crate::inbox::{accept_tick, wanted_into, HeardFrames};
use crate::transport::{AgentPort, AgentTick, TransportError};
use hawk_model::msg::{AgentFinal, AgentReport, PeerMessage};
use iceoryx2::config::Config;
use iceoryx2::identifiers::{UniqueNodeId, UniquePublisherId};
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use std::collections::HashMap;
use std::time::{Duration, Instant};

pub(super) struct Peer {
    pub(super) id: u32,
    service: PubSub,
    pub(super) subscriber: Subscriber<Ipc, [u8], ()>,
    /// The publisher on this service already proven to belong to node `hawk-agent-{id}`.
    trusted: Option<UniquePublisherId>,
    /// Tick of the last frame dropped unread (no tick could deliver it), to count a repeat.
    dropped: Option<u64>,
}

/// Agent `id`'s ports.
pub struct IpcAgent {
    pub(super) node: Node<Ipc>,
    pub(super) config: Config,
    id: u32,
    pub(super) n_agents: usize,
    pub(super) tick: Subscriber<Ipc, [u8], ()>,
    pub(super) report: Publisher<Ipc, [u8], ()>,
    pub(super) radio: Publisher<Ipc, [u8], ()>,
    pub(super) peers: Vec<Peer>,
    pub(super) wake_world: Notifier<Ipc>,
    pub(super) wake_me: Listener<Ipc>,
    last_tick: Option<u64>,
    world_gone: bool,
    frame: Vec<u8>,
    stats: AgentStats,
    /// Names of the live nodes of the run, by id, as last listed (see [`publisher_is`]).
    node_names: HashMap<UniqueNodeId, String>,
    /// Authentic frames heard from the peers, still encoded, until a tick delivers them. Only
    /// peers a tick delivers from are drained (see [`IpcAgent::drain_radio`]).
    heard: HeardFrames,
    /// What ticks are decoded into before they are checked (then swapped with the caller's).
    tick_scratch: AgentTick,
    /// (sender, tick) of the messages a tick delivers.
    wanted: Vec<(u32, u64)>,
    /// Wake-ups still to be withheld (see [`IpcAgent::lose_wakeups`]).
    pub(super) withheld: u32,
    /// The protocol version of a tick frame refused during the current wait.
    other_version: Option<u32>,
}

/// Open (or create) agent `id`'s ports in run `run` of `n_agents` UAVs, without message
/// delays ([`agent_port_with`]).
pub fn agent_port(run: &RunId, id: u32, n_agents: usize) -> Result<IpcAgent, TransportError> {
    agent_port_with(run, id, n_agents, 0)
}

/// [`agent_port`] for a run whose radio delays messages by up to `max_delay` ticks: heard
/// messages are kept that long, and the radio services keep each sender's last
/// `max_delay + 2` (the world's [`super::world_port_with`] must be given the same bound).
pub fn agent_port_with(
    run: &RunId,
    id: u32,
    n_agents: usize,
    max_delay: u64,
) -> Result<IpcAgent, TransportError> {
    check_n(n_agents)?;
    crate::run::check_id(id, n_agents)?;
    let node = create_node(run, &node_name_agent(id))?;
    let config = run_config(run)?;
    let n_peers = (n_agents - 1).max(1);
    let tick_service = slice_service(&node, &tick_service_name(id), 1, 1, BUFFER)?;
    let report_service = slice_service(&node, &report_service_name(id), 1, 1, BUFFER)?;
    let radio = radio_buffer(max_delay);
    let radio_service = slice_service(&node, &radio_service_name(id), 1, n_peers, radio)?;
    let mut peers = Vec::with_capacity(n_agents - 1);
    for j in (0..n_agents as u32).filter(|&j| j != id) {
        let service = slice_service(&node, &radio_service_name(j), 1, n_peers, radio)?;
        let subscriber = subscriber(&service)?;
        peers.push(Peer {
            id: j,
            service,
            subscriber,
            trusted: None,
            dropped: None,
        });
    }
    let wake_agents = event_service(&node, WAKE_AGENTS, 1, n_agents)?;
    let wake_world = event_service(&node, WAKE_WORLD, n_agents, 1)?;
    Ok(IpcAgent {
        id,
        n_agents,
        tick: subscriber(&tick_service)?,
        report: publisher(&report_service, MAX_REPORT_FRAME)?,
        radio: publisher(&radio_service, max_radio_frame(n_agents))?,
        peers,
        wake_world: wake_world
            .notifier_builder()
            .default_event_id(EV_DATA)
            .create()
            .map_err(|e| other("creating notifier", e))?,
        wake_me: wake_agents
            .listener_builder()
            .create()
            .map_err(|e| other("creating listener", e))?,
        last_tick: None,
        world_gone: false,
        frame: Vec::with_capacity(INITIAL_SLICE),
        stats: AgentStats::default(),
        node_names: HashMap::new(),
        heard: HeardFrames::new(n_agents, max_delay),
        tick_scratch: AgentTick::default(),
        wanted: Vec::new(),
        withheld: 0,
        other_version: None,
        node,
        config,
    })
}

/// The names of the run's live nodes, by id.
fn live_node_names(config: &Config) -> HashMap<UniqueNodeId, String> {
    let mut names = HashMap::new();
    let _ = Node::<Ipc>::list(config, |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(details) = view.details() {
                names.insert(*view.id(), details.name().as_str().to_owned());
            }
        }
        CallbackProgression::Continue
    });
    names
}

/// Does publisher `publisher` of `service` belong to the live node named `expected`?
///
/// Node names come from `names`, refreshed from the node registry only when the publisher's
/// node is not in it: every listing reads and parses every node's details file, so asking
/// the registry once per peer (`Node::state_of` lists all nodes too) cost O(N²) parses per
/// agent — at N = 64 the first tick took ~10 s.
fn publisher_is(
    config: &Config,
    names: &mut HashMap<UniqueNodeId, String>,
    service: &PubSub,
    publisher: UniquePublisherId,
    expected: &str,
) -> bool {
    let mut node_id = None;
    service.dynamic_config().list_publishers(|details| {
        if details.publisher_id == publisher {
            node_id = Some(details.node_id);
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    });
    let Some(node_id) = node_id else {
        return false;
    };
    if !names.contains_key(&node_id) {
        *names = live_node_names(config);
    }
    names.get(&node_id).is_some_and(|name| name == expected)
}

impl IpcAgent {
    /// This agent's id (its UAV's index).
    pub fn id(&self) -> u32 {
        self.id
    }

    /// What this side saw so far (rejections, skipped ticks, missing peers, lost wake-ups).
    pub fn stats(&self) -> &AgentStats {
        &self.stats
    }

    /// The iceoryx2 node (for node-state queries by the caller).
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }

    /// Send the world this agent's end-of-run account, on the report service (after the
    /// last tick: the world collects it with [`super::IpcWorld::collect_finals`]).
    pub fn send_final(&mut self, account: &AgentFinal) -> Result<(), TransportError> {
        crate::run::own_account(self.id, account)?;
        self.encode_and_send(OwnService::Report, account, "encoding final account")?;
        self.wake_world()
    }

    /// One wait for the world's wake-up, after the caller found no tick, of at most
    /// [`RECHECK`]: Ok(true) if a notification (or a signal) ended it, Ok(false) if the slice
    /// ran out; Err(Closed) once the world has left, Err(Timeout) when `timeout`
    /// since `start` has passed. A final tick may have been published just before the world
    /// left, so leaving is only recorded here and acted on at the next call, after the caller
    /// drained again.
    fn wait_for_world(
        &mut self,
        start: Instant,
        timeout: Duration,
    ) -> Result<bool, TransportError> {
        if self.world_gone {
            return Err(TransportError::Closed);
        }
        let left = timeout.saturating_sub(start.elapsed());
        if left.is_zero() {
            return Err(TransportError::Timeout(timeout));
        }
        let (mut gone, mut woken) = (false, false);
        let waited = self.wake_me.timed_wait(
            |ev| {
                woken = true;
                gone |= ev.id == EV_NOTIFIER_GONE || ev.id == EV_NOTIFIER_DEAD;
            },
            left.min(RECHECK),
        );
        match waited {
            Ok(_) => {}
            // A signal (SIGCONT after a stop, a profiler's) ends the wait early; the caller
            // simply looks again, and the wait counts as woken: nothing was lost.
            Err(ListenerWaitError::InterruptSignal) => woken = true,
            Err(e) => return Err(other("waiting for a tick", e)),
        }
        self.world_gone |= gone;
        Ok(woken)
    }

    /// Call `drain` until it finds a tick, sleeping on the world's wake-up between looks; a
    /// tick that only the re-check found counts as a lost wake-up.
    pub(super) fn await_tick(
        &mut self,
        timeout: Duration,
        mut drain: impl FnMut(&mut Self) -> Result<bool, TransportError>,
    ) -> Result<(), TransportError> {
        let start = Instant::now();
        let mut woken = true;
        while !drain(self)? {
            woken = self.wait_for_world(start, timeout)?;
        }
        if !woken {
            self.stats.lost_wakeups += 1;
        }
        Ok(())
    }

    /// Encodes `msg` into the reused frame buffer and publishes it on `to`.
    fn encode_and_send<M: codec::Wire>(
        &mut self,
        to: OwnService,
        msg: &M,
        what: &str,
    ) -> Result<(), TransportError> {
        self.frame.clear();
        codec::encode_into(msg, self.n_agents, &mut self.frame).map_err(|e| other(what, e))?;
        let service = match to {
            OwnService::Radio => &self.radio,
            OwnService::Report => &self.report,
        };
        send_frame(service, &self.frame)
    }

    pub(super) fn wake_world(&mut self) -> Result<(), TransportError> {
        if self.withheld > 0 {
            self.withheld -= 1;
            return Ok(());
        }
        self.wake_world
            .notify()
            .map(|_| ())
            .map_err(|e| other("waking the world", e))
    }

    /// Decodes the newest valid tick waiting into `newest`; false (and `newest` untouched)
    /// if there is none. Older ones are counted as skipped.
    fn drain_ticks(&mut self, newest: &mut AgentTick) -> Result<bool, TransportError> {
        let mut found = false;
        while let Some(sample) = self
            .tick
            .receive()
            .map_err(|e| other("receiving tick", e))?
        {
            if accept_tick(
                sample.payload(),
                self.n_agents,
                self.id,
                self.last_tick,
                &mut self.tick_scratch,
                &mut self.stats,
                &mut self.other_version,
            ) {
                if found {
                    self.stats.skipped_ticks += 1;
                }
                std::mem::swap(newest, &mut self.tick_scratch);
                found = true;
            }
        }
        Ok(found)
    }

    /// Take the pending frames of every peer tick `k` delivers from (`self.wanted`); file
    /// each authentic one that this tick delivers or a later tick still may (sent at
    /// k − max_delay or after) by tick, undecoded, and drop the rest without a copy.
    ///
    /// The other peers' subscribers are not touched: with limited communication most of the
    /// N − 1 peers are out of range on most ticks (8.9 of 63 delivered per agent-tick at
    /// N = 64), and one `receive` per peer and tick was a fifth of an agent's CPU there. What
    /// they send waits in their subscriber, which keeps the sender's last `max_delay + 2`
    /// frames ([`super::radio_buffer`]) — every frame a later tick can still deliver, as a
    /// sender sends one a tick and is at most one tick ahead. Older ones are overwritten
    /// unread, so a malformed frame from a peer is rejected and counted when it is read, and
    /// never read when the radio delivers nothing from that peer while it is kept.
    fn drain_radio(&mut self, k: u64) -> Result<(), TransportError> {
        for peer in &mut self.peers {
            if self
                .wanted
                .binary_search_by_key(&peer.id, |&(sender, _)| sender)
                .is_err()
            {
                continue;
            }
            while let Some(sample) = peer
                .subscriber
                .receive()
                .map_err(|e| other("receiving peer message", e))?
            {
                let publisher = sample.header().publisher_id();
                if peer.trusted != Some(publisher) {
                    if publisher_is(
                        &self.config,
                        &mut self.node_names,
                        &peer.service,
                        publisher,
                        &node_name_agent(peer.id),
                    ) {
                        peer.trusted = Some(publisher);
                    } else {
                        count(&mut self.stats.rejected, "impostor");
                        continue;
                    }
                }
                let bytes = sample.payload();
                let tick = match codec::peek_peer(bytes) {
                    Err(e) => {
                        count(&mut self.stats.rejected, e.label());
                        continue;
                    }
                    Ok((sender, _)) if sender != peer.id => {
                        count(&mut self.stats.rejected, "impostor");
                        continue;
                    }
                    Ok((_, tick)) => tick,
                };
                let deliverable = self.heard.deliverable(tick, k)
                    || self.wanted.binary_search(&(peer.id, tick)).is_ok();
                if !deliverable {
                    // A second frame of the same tick is counted as a kept one would be.
                    if peer.dropped.replace(tick) == Some(tick) {
                        count(&mut self.stats.rejected, "duplicate");
                    }
                    continue;
                }
                self.heard.file(peer.id, tick, bytes, &mut self.stats);
            }
        }
        Ok(())
    }
}

impl AgentPort for IpcAgent {
    fn next_into(
        &mut self,
        timeout: Duration,
        tick: &mut AgentTick,
        inbox: &mut Vec<PeerMessage>,
    ) -> Result<(), TransportError> {
        self.other_version = None;
        match self.await_tick(timeout, |me| me.drain_ticks(tick)) {
            Err(TransportError::Timeout(_)) if self.other_version.is_some() => {
                return Err(TransportError::VersionMismatch {
                    found: self.other_version.unwrap_or_default(),
                    ours: hawk_model::msg::PROTOCOL_VERSION,
                })
            }
            other => other?,
        }
        let k = tick.observation.tick;
        self.last_tick = Some(k);
        // (sender, tick) of what this tick delivers, sorted: the radio drain keeps those.
        wanted_into(tick, &mut self.wanted);
        self.drain_radio(k)?;
        self.heard
            .deliver_into(k, &self.wanted, inbox, &mut self.stats);
        Ok(())
    }

    fn send(&mut self, report: &AgentReport, peer: &PeerMessage) -> Result<(), TransportError> {
        crate::run::own_messages(self.id, report, peer)?;
        // The peer message goes first: once the world holds every report of tick k, every
        // peer message of tick k is already in its receivers' queues, so tick k+1's
        // deliveries never race the radio.
        self.encode_and_send(OwnService::Radio, peer, "encoding peer message")?;
        self.encode_and_send(OwnService::Report, report, "encoding report")?;
        self.wake_world()
    }

    /// The world's node is alive in the run's iceoryx2 registry.
    fn world_alive(&mut self) -> bool {
        super::config::node_names(&self.config, true)
            .is_ok_and(|names| names.iter().any(|n| *n == node_name_world()))
    }
}

impl crate::transport::ProcessAgent for IpcAgent {
    fn id(&self) -> u32 {
        IpcAgent::id(self)
    }
    fn stats(&self) -> &AgentStats {
        IpcAgent::stats(self)
    }
    fn send_final(&mut self, account: &AgentFinal) -> Result<(), TransportError> {
        IpcAgent::send_final(self, account)
    }
}
