//! What the agent side of a transport between processes makes of the frames it hears — a
//! tick addressed to it, a peer message its tick delivers — the same checks and counters
//! over iceoryx2 and zenoh, which differ only in how the frames arrive.

use crate::codec;
use crate::stats::{count, AgentStats};
use crate::transport::AgentTick;
use hawk_model::msg::PeerMessage;

/// Decodes a tick frame into `scratch`; true if it is valid, addressed to agent `id` and
/// newer than `last_tick` (the caller takes it from `scratch`). A frame of another protocol
/// version is noted in `other_version`; every refusal is counted by cause.
pub(crate) fn accept_tick(
    bytes: &[u8],
    n_agents: usize,
    id: u32,
    last_tick: Option<u64>,
    scratch: &mut AgentTick,
    stats: &mut AgentStats,
    other_version: &mut Option<u32>,
) -> bool {
    match codec::decode_into(bytes, n_agents, scratch) {
        Err(e) => {
            if let codec::CodecError::Version { found } = e {
                *other_version = Some(found);
            }
            count(&mut stats.rejected, e.label());
            false
        }
        Ok(()) if scratch.observation.agent != id => {
            count(&mut stats.rejected, "misaddressed");
            false
        }
        Ok(()) if last_tick.is_some_and(|k| scratch.observation.tick <= k) => {
            count(&mut stats.rejected, "old_tick");
            false
        }
        Ok(()) => true,
    }
}

/// Decodes the frame a tick delivers from peer `s`, sent at tick `t`, into a message reused
/// from `spare`, and appends it to `out` if it is that message; otherwise it is rejected by
/// cause, counted missing, and the message goes back to `spare`. The radio delivers a
/// message at most once: the caller has taken the frame.
pub(crate) fn deliver(
    frame: &[u8],
    n_agents: usize,
    (s, t): (u32, u64),
    out: &mut Vec<PeerMessage>,
    spare: &mut Vec<PeerMessage>,
    stats: &mut AgentStats,
) {
    let mut m = spare.pop().unwrap_or_default();
    match codec::decode_into(frame, n_agents, &mut m) {
        Ok(()) if m.sender == s && m.tick == t => return out.push(m),
        Ok(()) => count(&mut stats.rejected, "impostor"),
        Err(e) => count(&mut stats.rejected, e.label()),
    }
    stats.missing_peers += 1;
    spare.push(m);
}
