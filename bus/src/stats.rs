//! What each side of a transport between processes saw: rejected frames by cause, late and
//! missing messages, lost wake-ups — the `bus` section of a run's summary. The same counters
//! for every transport, so runs over iceoryx2 and zenoh report alike.

use std::collections::BTreeMap;

/// Rejected frames by cause ([`crate::codec::CodecError::label`] or a transport-level cause
/// such as `"impostor"`).
pub type Rejections = BTreeMap<&'static str, u64>;

#[cfg_attr(not(any(feature = "iceoryx2", feature = "zenoh")), allow(dead_code))]
pub(crate) fn count(rejections: &mut Rejections, cause: &'static str) {
    *rejections.entry(cause).or_insert(0) += 1;
}

/// What the world side saw, for the run's latency / health report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WorldStats {
    /// Report frames that failed to decode or validate, by cause.
    pub rejected: Rejections,
    /// Valid reports of an older tick than the one collected (a late agent).
    pub stale_reports: u64,
    /// Agents that missed a `collect` deadline (summed over ticks).
    pub missed: u64,
    /// Reports found by the periodic re-check (`ipc::RECHECK`) instead of by an
    /// agent's wake-up: notifications iceoryx2 lost (or, rarely, one still on its way, as for
    /// the agents' `lost_wakeups`). Always 0 over zenoh, whose deliveries are the wake-ups.
    pub lost_wakeups: u64,
}

/// What an agent side saw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AgentStats {
    /// Frames (ticks and peer messages) that failed to decode, validate or authenticate, by
    /// cause.
    pub rejected: Rejections,
    /// Ticks skipped because a newer one was already waiting (the agent fell behind).
    pub skipped_ticks: u64,
    /// Peer messages listed in `deliver_from` or `late` that had not arrived (sender late or
    /// dead).
    pub missing_peers: u64,
    /// Ticks found by the periodic re-check (`ipc::RECHECK`) instead of by the
    /// world's wake-up: notifications iceoryx2 lost (or, rarely, one still on its way: a
    /// frame is published a few µs before its wake-up is sent, and the re-check can fall in
    /// between). Always 0 over zenoh.
    pub lost_wakeups: u64,
}
