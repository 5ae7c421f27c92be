//! The transport interface between the world and the agents (one lockstep tick,
//! ARCHITECTURE.md "One tick").
//!
//! Tick k: the world publishes, per agent, its [`AgentTick`] (observation + which senders'
//! peer messages of tick k−1 the radio delivers to it). Each agent reads its tick, is handed
//! only the delivered peer messages, decides, and sends its [`AgentReport`] to the world and
//! its [`PeerMessage`] to the radio. The world collects the reports and steps.

pub use crate::stats::{AgentStats, WorldStats};
pub use hawk_model::msg::AgentTick;
use hawk_model::msg::{AgentFinal, AgentReport, PeerMessage};
use std::time::Duration;

/// Errors a transport reports.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// Nothing arrived within the wait given.
    #[error("timed out after {0:?} waiting for the world")]
    Timeout(Duration),
    /// The world ended the run (its side of the transport is gone).
    #[error("the world ended the run")]
    Closed,
    /// The other side's frames carry another protocol version: it is another build of hawk,
    /// and nothing it sends can be read. Returned when a wait ends without what was awaited
    /// and frames of another version arrived during it.
    #[error("protocol version mismatch: the other side speaks version {found}, this build {ours}")]
    VersionMismatch {
        /// The version the refused frames carried.
        found: u32,
        /// This build's [`hawk_model::msg::PROTOCOL_VERSION`].
        ours: u32,
    },
    /// The world told this agent to die (a scheduled kill of an agent on another host, which
    /// the world cannot SIGKILL): its process must end at once, without an account.
    #[error("killed by the world (a scheduled kill)")]
    Killed,
    /// The world's side vanished without ending the run (its process or its host is gone).
    #[error("the world is gone: it vanished without ending the run")]
    WorldGone,
    /// This process's own side of the transport shut down under it.
    #[error("this process's transport session closed")]
    SessionClosed,
    /// A run id that cannot name a run (`run::RunId::new`).
    #[error("run id {id:?} must be 1..={max} characters of [A-Za-z0-9_-]")]
    InvalidRunId {
        /// The id refused.
        id: String,
        /// The longest id accepted.
        max: usize,
    },
    /// An agent count the transport cannot carry.
    #[error("n_agents = {n} must be in 1..={max}")]
    AgentCount {
        /// The count refused.
        n: usize,
        /// The most agents a run may have.
        max: usize,
    },
    /// An agent id the run does not have.
    #[error("no agent {id} in a run of {n_agents}")]
    NoAgent {
        /// The id asked for.
        id: u32,
        /// The run's agents.
        n_agents: usize,
    },
    /// An agent tried to send as another ([`crate::run`]: an agent speaks only as itself).
    #[error("agent {id} cannot send as agent {claimed}")]
    NotOwn {
        /// The sending agent.
        id: u32,
        /// The id its message carried.
        claimed: u32,
    },
    /// A frame larger than the channel's samples; refused, never truncated.
    #[error("frame of {len} bytes exceeds the service's {max}-byte samples")]
    FrameTooLarge {
        /// The frame's length.
        len: usize,
        /// The largest frame the channel carries.
        max: usize,
    },
    /// The run could not start: agents died, left, or had not connected in time.
    #[error("{0}")]
    NotStarted(String),
    /// An agent's own decision failed (a user's layer raised, or answered NaN or a wrong
    /// shape): the run fails with the agent's one line, which names the method, the UAV and
    /// the tick.
    #[error("{reason}")]
    AgentFailed {
        /// The agent.
        id: u32,
        /// What failed, in one line.
        reason: String,
    },
    /// A tick published after the world ended the ticks.
    #[error("publish after end_ticks: the run's ticks are over")]
    TicksOver,
    /// The run's resources are still held by live processes.
    #[error("run {run} still has {alive} live node(s)")]
    RunInUse {
        /// The run.
        run: String,
        /// Its live nodes.
        alive: usize,
    },
    /// An endpoint that could not be opened or reached.
    #[error("{0}")]
    Unreachable(String),
    /// The transport's backend (iceoryx2, zenoh) failed at something.
    #[error("{what}: {detail}")]
    Backend {
        /// What was being done.
        what: String,
        /// The backend's error.
        detail: String,
    },
}

/// The world's side of a transport.
pub trait WorldPort {
    /// Publish tick data to every agent listed (and wake them).
    fn publish(&mut self, ticks: &[AgentTick]) -> Result<(), TransportError>;
    /// Append to `out` the reports of tick `tick` from the agents in `expected`, waiting at
    /// most `deadline` (zero: take what is there). Agents that did not answer in time are
    /// simply absent; the appended reports are in no particular order. `out` is the caller's,
    /// reused from tick to tick.
    fn collect_into(
        &mut self,
        tick: u64,
        expected: &[u32],
        deadline: Duration,
        out: &mut Vec<AgentReport>,
    ) -> Result<(), TransportError>;
    /// [`WorldPort::collect_into`] into a new vector, sorted by agent id.
    fn collect(
        &mut self,
        tick: u64,
        expected: &[u32],
        deadline: Duration,
    ) -> Result<Vec<AgentReport>, TransportError> {
        let mut got = Vec::with_capacity(expected.len());
        self.collect_into(tick, expected, deadline, &mut got)?;
        got.sort_by_key(|r| r.agent);
        Ok(got)
    }
    /// The agents whose process the transport knows to have died, ascending. A transport
    /// without processes (in memory) knows of none.
    fn dead_agents(&mut self) -> Result<Vec<u32>, TransportError> {
        Ok(Vec::new())
    }
    /// Release what dead agents left in the transport (their shared memory); true when all
    /// of it was released.
    fn release_dead(&mut self) -> Result<bool, TransportError> {
        Ok(true)
    }
}

/// An agent's side of a transport.
pub trait AgentPort {
    /// Wait for the next tick, into buffers the caller keeps from tick to tick: `tick` and
    /// `inbox` are replaced by the next tick and its delivered peer messages (sorted by
    /// sender id, only those the tick's `deliver_from` and `late` list), reusing their
    /// allocations — serving a tick then allocates nothing.
    fn next_into(
        &mut self,
        timeout: Duration,
        tick: &mut AgentTick,
        inbox: &mut Vec<PeerMessage>,
    ) -> Result<(), TransportError>;
    /// [`AgentPort::next_into`] into new values.
    fn next(&mut self, timeout: Duration) -> Result<(AgentTick, Vec<PeerMessage>), TransportError> {
        let mut tick = AgentTick::default();
        let mut inbox = Vec::new();
        self.next_into(timeout, &mut tick, &mut inbox)?;
        Ok((tick, inbox))
    }
    /// Send the report to the world and the peer message to the radio.
    fn send(&mut self, report: &AgentReport, peer: &PeerMessage) -> Result<(), TransportError>;
    /// Whether the world is still there (asked after a wait for a tick timed out). A
    /// transport that cannot lose its world (in memory) always says yes.
    fn world_alive(&mut self) -> bool {
        true
    }
}

/// The world's side of a transport between processes: besides the ticks, the end of the run
/// and the agents' end-of-run accounts.
pub trait ProcessWorld: WorldPort {
    /// The run's last tick is over: every agent still waiting sees [`TransportError::Closed`]
    /// and sends its account.
    fn end_ticks(&mut self);
    /// After [`ProcessWorld::end_ticks`]: the account of each agent in `expected`, waiting at
    /// most `deadline` in all; sorted by agent, an agent that sent none absent.
    fn collect_finals(
        &mut self,
        expected: &[u32],
        deadline: Duration,
    ) -> Result<Vec<AgentFinal>, TransportError>;
    /// What the world side saw (rejections, stale reports, misses, lost wake-ups).
    fn stats(&self) -> &WorldStats;
}

/// An agent's side of a transport between processes.
pub trait ProcessAgent: AgentPort {
    /// The agent's id.
    fn id(&self) -> u32;
    /// What this side saw (rejections, skipped ticks, missing peers, lost wake-ups).
    fn stats(&self) -> &AgentStats;
    /// Sends the world this agent's end-of-run account (after the last tick).
    fn send_final(&mut self, account: &AgentFinal) -> Result<(), TransportError>;
}
