//! The transport interface between the world and the agents (DESIGN.md §4, one lockstep tick).
//!
//! Tick k: the world publishes, per agent, its [`AgentTick`] (observation + which senders'
//! peer messages of tick k−1 the radio delivers to it). Each agent reads its tick, is handed
//! only the delivered peer messages, decides, and sends its [`AgentReport`] to the world and
//! its [`PeerMessage`] to the radio. The world collects the reports and steps.

pub use hawk_model::msg::AgentTick;
use hawk_model::msg::{AgentReport, PeerMessage};
use std::time::Duration;

/// Errors a transport reports.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("timed out after {0:?} waiting for the world")]
    Timeout(Duration),
    #[error("the world ended the run")]
    Closed,
    #[error("transport failure: {0}")]
    Other(String),
}

/// The world's side of a transport.
pub trait WorldPort {
    /// Publish tick data to every agent listed (and wake them).
    fn publish(&mut self, ticks: &[AgentTick]) -> Result<(), TransportError>;
    /// Collect the reports of tick `tick` from the agents in `expected`, waiting at most
    /// `deadline`. Agents that did not answer in time are simply absent from the result;
    /// reports are returned sorted by agent id.
    fn collect(
        &mut self,
        tick: u64,
        expected: &[u32],
        deadline: Duration,
    ) -> Result<Vec<AgentReport>, TransportError>;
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
}
