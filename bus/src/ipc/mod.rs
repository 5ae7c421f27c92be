//! The iceoryx2 transport: the world and every agent in their own process, lockstep
//! (ARCHITECTURE.md, "One tick"), over shared memory.
//!
//! Services of a run (all under the run's `global.prefix`, see [`config`]):
//!
//! | service | pattern | publisher / notifier | subscriber / listener |
//! |---|---|---|---|
//! | `hawk/tick/{i}` | pub/sub `[u8]` | world | agent i |
//! | `hawk/report/{i}` | pub/sub `[u8]` | agent i | world |
//! | `hawk/radio/{i}` | pub/sub `[u8]` | agent i | every other agent |
//! | `hawk/wake/agents` | event | world | every agent |
//! | `hawk/wake/world` | event | every agent | world |
//!
//! Why one tick service per agent rather than one shared: an agent must only see its own
//! observation (threats within its own detection range), and a shared service would make every
//! agent receive and decode N ticks a step (N² receives — ARCHITECTURE.md, "iceoryx2 facts", measured the same
//! effect on the reply side). Reports: one service per agent for the same measured reason.
//! Radio: one service per sender, so the service a sample arrives on *is* the sender's
//! identity; each radio service admits a single publisher, and the agent side additionally
//! checks that the sample's publisher (from `sample.header().publisher_id()`) belongs to the
//! node named after that sender, and that the payload's `sender` agrees.
//!
//! Every frame on every service is a [`crate::codec`] frame. All waits are blocking waits on
//! an event listener with a timeout; since events collapse, every wake is followed by
//! draining all the relevant subscribers, and a wake may carry nothing. An agent drains a
//! peer's radio subscriber only on ticks that deliver a message from that peer; the
//! subscriber keeps what a later tick may still deliver (`max_delay + 2` frames).

pub mod agent;
pub mod bare;
pub mod config;
pub mod frames;
pub mod world;

pub use crate::stats::{AgentStats, Rejections, WorldStats};
pub use agent::{agent_port, agent_port_with, IpcAgent};
pub use config::{
    alive_node_names, clean_dead_nodes, dead_node_names, leftover_files, remove_run, run_config,
    run_prefix, CleanupReport,
};
pub use frames::{max_radio_frame, max_tick_frame, TickLimits, MAX_REPORT_FRAME};
pub use world::{world_port, world_port_with, IpcWorld};

use crate::transport::TransportError;
use config::other;
use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::time::Duration;

pub(crate) type Ipc = ipc::Service;
pub(crate) type PubSub = publish_subscribe::PortFactory<Ipc, [u8], ()>;
pub(crate) type EventService = event::PortFactory<Ipc>;

/// Event ids on both wake services.
pub(crate) const EV_DATA: EventId = EventId::new(1);
/// Emitted by iceoryx2 itself when a notifier is dropped (its owner ended cleanly).
pub(crate) const EV_NOTIFIER_GONE: EventId = EventId::new(2);
/// Emitted by iceoryx2 when a dead notifier's node is cleaned up.
pub(crate) const EV_NOTIFIER_DEAD: EventId = EventId::new(3);

/// Tick samples of a world opened without [`TickLimits`] ([`world_port`]): an observation of
/// ~1200 tracks.
pub const MAX_TICK_FRAME: usize = 64 * 1024;

/// The longest one sleep on a wake-up event lasts before the sleeper looks for data again.
///
/// iceoryx2 0.10 can lose a notification: when the wake-up datagram cannot be sent
/// (`sendto` interrupted, say) `Notifier::notify` only logs a warning and returns `Ok`, and
/// the listener's event is left marked pending without a datagram, so it is not woken
/// (`iceoryx2-cal` `event/common.rs`, `iceoryx2` `port/notifier.rs`). A lockstep run would
/// then stand still until the sleeper's whole deadline (30 s) ran out. Sleeping in slices
/// bounds that to this, and a frame found by the re-check rather than by a notification is
/// counted (`lost_wakeups`). The slices cost one extra wake-up per 100 ms of idling, nothing
/// in a busy run.
pub const RECHECK: Duration = Duration::from_millis(100);

/// Scratch size for encoding.
const INITIAL_SLICE: usize = 4096;
/// Samples a subscriber keeps: in lockstep one is in flight; the spare absorbs a late sample
/// from the previous tick (safe overflow drops the oldest beyond that), and a peer's radio
/// frame of tick k+1 that lands before this agent drained the one of tick k.
const BUFFER: usize = 2;

pub(crate) use crate::run::{check_n, radio_buffer, OwnService, RunId};

/// Samples a subscriber holds at once, and a publisher loans at once: every drain loop drops
/// each sample before it receives the next, and [`send_frame`] sends each loan before the
/// next. iceoryx2 sizes a publisher's data segment at
/// `max_subscribers × (buffer + borrowed) + history + loaned` samples; at the defaults (2 and
/// 2) a radio publisher of a run of 64 held 254 samples, now 190.
const HELD: usize = 1;
/// Nodes beyond the owners: a replacement for a killed process (before its stale node is
/// cleaned) and a monitor.
const SPARE_NODES: usize = 2;

pub(crate) fn node_name_world() -> String {
    "hawk-world".to_owned()
}

pub(crate) fn node_name_agent(id: u32) -> String {
    format!("hawk-agent-{id}")
}

/// The agent id of a node named by [`node_name_agent`].
pub(crate) fn agent_of_node_name(name: &str) -> Option<u32> {
    name.strip_prefix("hawk-agent-")?.parse().ok()
}

pub(crate) fn create_node(run: &RunId, name: &str) -> Result<Node<Ipc>, TransportError> {
    let config = run_config(run)?;
    let name = NodeName::new(name).map_err(|e| other("node name", e))?;
    NodeBuilder::new()
        .config(&config)
        .name(&name)
        // The transport's owner decides about signals; iceoryx2 must not swallow SIGINT.
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| other("creating node", e))
}

fn service_name(name: &str) -> Result<ServiceName, TransportError> {
    ServiceName::new(name).map_err(|e| other("service name", e))
}

/// A slice service with `publishers` / `subscribers` ports at most; every process opens it
/// with the same settings, so whichever comes first creates it.
/// A byte-slice service; `buffer`: samples each subscriber keeps ([`BUFFER`] but for the
/// radio, [`radio_buffer`]).
pub(crate) fn slice_service(
    node: &Node<Ipc>,
    name: &str,
    publishers: usize,
    subscribers: usize,
    buffer: usize,
) -> Result<PubSub, TransportError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<[u8]>()
        .max_publishers(publishers)
        .max_subscribers(subscribers)
        .max_nodes(publishers + subscribers + SPARE_NODES)
        .subscriber_max_buffer_size(buffer)
        .subscriber_max_borrowed_samples(HELD)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| other(&format!("opening service {name}"), e))
}

/// Who of a run has all its ports: the world, and how many agents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Connected {
    /// The world's ports are up.
    pub world: bool,
    /// How many agents have all their ports.
    pub agents: usize,
}

/// Who of `run` is fully connected. A wake listener is the last port [`world_port`] and
/// [`agent_port`] create, so the world's listener means the world is ready and each listener
/// on the agents' wake service is one agent ready for tick 0. For monitors and tests that
/// must act only once a run plays (a node being alive says nothing about its ports); it
/// opens a short-lived node of its own, one of the services' spare node slots.
pub fn connected(run: &RunId) -> Result<Connected, TransportError> {
    let node = create_node(run, "hawk-monitor")?;
    let listeners = |name: &str| match node.service_builder(&service_name(name)?).event().open() {
        Ok(service) => Ok(service.dynamic_config().number_of_listeners()),
        Err(iceoryx2::service::builder::event::EventOpenError::DoesNotExist) => Ok(0),
        Err(e) => Err(other(&format!("opening event service {name}"), e)),
    };
    Ok(Connected {
        world: listeners(WAKE_WORLD)? > 0,
        agents: listeners(WAKE_AGENTS)?,
    })
}

pub(crate) fn event_service(
    node: &Node<Ipc>,
    name: &str,
    notifiers: usize,
    listeners: usize,
) -> Result<EventService, TransportError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(notifiers)
        .max_listeners(listeners)
        .max_nodes(notifiers + listeners + SPARE_NODES)
        .event_id_max_value(EV_NOTIFIER_DEAD.as_value())
        .disable_notifier_created_event()
        .notifier_dropped_event(EV_NOTIFIER_GONE)
        .notifier_dead_event(EV_NOTIFIER_DEAD)
        .open_or_create()
        .map_err(|e| other(&format!("opening event service {name}"), e))
}

/// A slice publisher whose samples hold `max_frame` bytes.
///
/// Static allocation on purpose: with a growing strategy (`PowerOfTwo`) iceoryx2 0.10 lost
/// samples here ("Lost chunk ... the receiver has not mapped the reallocated data segment")
/// even for frames below the initial size, and a dropped peer message breaks the radio's
/// delivery contract. So the bound is tight instead: the worst-case encoded size of the
/// service's message ([`frames`]); every subscriber maps the whole segment.
pub(crate) fn publisher(
    service: &PubSub,
    max_frame: usize,
) -> Result<iceoryx2::port::publisher::Publisher<Ipc, [u8], ()>, TransportError> {
    service
        .publisher_builder()
        .initial_max_slice_len(max_frame)
        .allocation_strategy(AllocationStrategy::Static)
        .max_loaned_samples(HELD)
        .create()
        .map_err(|e| other("creating publisher", e))
}

pub(crate) fn subscriber(
    service: &PubSub,
) -> Result<iceoryx2::port::subscriber::Subscriber<Ipc, [u8], ()>, TransportError> {
    // As many as the service allows: the radio's depend on the run's delays.
    service
        .subscriber_builder()
        .buffer_size(service.static_config().subscriber_max_buffer_size())
        .create()
        .map_err(|e| other("creating subscriber", e))
}

/// Copy one encoded frame into a loaned sample and send it.
pub(crate) fn send_frame(
    publisher: &iceoryx2::port::publisher::Publisher<Ipc, [u8], ()>,
    frame: &[u8],
) -> Result<(), TransportError> {
    let max = publisher.initial_max_slice_len();
    if frame.len() > max {
        return Err(TransportError::FrameTooLarge {
            len: frame.len(),
            max,
        });
    }
    let sample = publisher
        .loan_slice_uninit(frame.len())
        .map_err(|e| other("loaning sample", e))?;
    sample
        .write_from_slice(frame)
        .send()
        .map_err(|e| other("sending sample", e))?;
    Ok(())
}

pub(crate) fn tick_service_name(agent: u32) -> String {
    format!("hawk/tick/{agent}")
}
pub(crate) fn report_service_name(agent: u32) -> String {
    format!("hawk/report/{agent}")
}
pub(crate) fn radio_service_name(agent: u32) -> String {
    format!("hawk/radio/{agent}")
}
pub(crate) const WAKE_AGENTS: &str = "hawk/wake/agents";
pub(crate) const WAKE_WORLD: &str = "hawk/wake/world";

pub(crate) use crate::stats::count;
