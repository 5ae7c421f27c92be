//! What the world side of a transport between processes makes of each frame an agent sent
//! on its own report channel — the same checks and counters over iceoryx2 and zenoh, which
//! differ only in how the frames arrive.

use crate::codec;
use crate::stats::{count, WorldStats};
use crate::transport::TransportError;
use hawk_model::msg::{AgentFinal, AgentReport, PROTOCOL_VERSION};

/// The world's judge of report frames, and its counters.
pub(crate) struct ReportJudge {
    n_agents: usize,
    /// What the world side saw.
    pub(crate) stats: WorldStats,
    /// Per agent: an end-of-run account that arrived while the world was still collecting the
    /// last tick's reports (an agent sends it right after its stop tick's report, so both can
    /// be queued in one drain), kept for the accounts' collection.
    early_finals: Vec<Option<AgentFinal>>,
    /// The protocol version of a frame refused during the current collect.
    other_version: Option<u32>,
    /// The tick of the latest collect: an agent's report of an earlier one is stale.
    collecting: u64,
}

impl ReportJudge {
    pub(crate) fn new(n_agents: usize) -> ReportJudge {
        ReportJudge {
            n_agents,
            stats: WorldStats::default(),
            early_finals: vec![None; n_agents],
            other_version: None,
            collecting: 0,
        }
    }

    /// A collect of tick `tick`'s reports begins.
    pub(crate) fn start_collect(&mut self, tick: u64) {
        self.other_version = None;
        self.collecting = tick;
    }

    /// Whether `bytes` is a report of a tick before the latest collect's, counted stale if
    /// so: what a transport that queues an agent's frames between collects drops on arrival.
    /// An agent reports its ticks in order, so only a late report or a copy of an old one
    /// (a replay by a session on the zenoh router) is older; kept, a burst of them could push
    /// the agent's report of the tick being collected out of a bounded queue, and the world
    /// would wait its whole deadline for a report it had received. Anything else, a broken
    /// frame too, is left for [`Self::report`] to judge and count.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn outdated(&mut self, bytes: &[u8]) -> bool {
        let old = matches!(codec::peek_report(bytes), Ok((_, t)) if t < self.collecting);
        if old {
            self.stats.stale_reports += 1;
        }
        old
    }

    /// A collect ended with `missing` agents that gave no report: they are counted, and if
    /// frames of another protocol version were refused meanwhile, the missing agents speak
    /// it and will never answer.
    pub(crate) fn end_collect(&mut self, missing: usize) -> Result<(), TransportError> {
        self.stats.missed += missing as u64;
        match self.other_version.take() {
            Some(found) if missing > 0 => Err(TransportError::VersionMismatch {
                found,
                ours: PROTOCOL_VERSION,
            }),
            _ => Ok(()),
        }
    }

    /// Agent `i`'s frame while the world collects tick `tick`: the report of that tick, if it
    /// is one. An older report is counted stale, an account is kept for the end, anything
    /// else is rejected by cause.
    pub(crate) fn report(&mut self, i: usize, tick: u64, bytes: &[u8]) -> Option<AgentReport> {
        match codec::decode::<AgentReport>(bytes, self.n_agents) {
            Err(codec::CodecError::WrongKind {
                found: codec::MessageKind::AgentFinal,
                ..
            }) => {
                if let Some(f) = self.check_final(i, bytes) {
                    self.early_finals[i] = Some(f);
                }
            }
            Err(e) => {
                if let codec::CodecError::Version { found } = e {
                    self.other_version = Some(found);
                }
                count(&mut self.stats.rejected, e.label())
            }
            // The channel is agent i's; a report naming another agent is forged or broken.
            Ok(r) if r.agent as usize != i => count(&mut self.stats.rejected, "impostor"),
            Ok(r) if r.tick == tick => return Some(r),
            Ok(r) if r.tick < tick => self.stats.stale_reports += 1,
            Ok(_) => count(&mut self.stats.rejected, "future_tick"),
        }
        None
    }

    /// The account agent `i` sent while the world still collected reports, if any (taken).
    pub(crate) fn early_final(&mut self, i: usize) -> Option<AgentFinal> {
        self.early_finals[i].take()
    }

    /// Agent `i`'s frame after the ticks: its account, if it is one (a late report is
    /// counted stale, anything else rejected by cause).
    pub(crate) fn account(&mut self, i: usize, bytes: &[u8]) -> Option<AgentFinal> {
        if let Ok((codec::MessageKind::AgentReport, _)) = codec::split_frame(bytes) {
            self.stats.stale_reports += 1;
            return None;
        }
        self.check_final(i, bytes)
    }

    /// Agent `i`'s account in `bytes`, or None (rejected and counted by cause).
    fn check_final(&mut self, i: usize, bytes: &[u8]) -> Option<AgentFinal> {
        match codec::decode::<AgentFinal>(bytes, self.n_agents) {
            Err(e) => count(&mut self.stats.rejected, e.label()),
            Ok(f) if f.agent as usize != i => count(&mut self.stats.rejected, "impostor"),
            Ok(f) => return Some(f),
        }
        None
    }
}
