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

/// (sender, tick) of the messages `tick` delivers — of tick k − 1 from `deliver_from`, and the
/// delayed ones in `late` — sorted by sender, then tick, into `out`; none at tick 0.
pub(crate) fn wanted_into(tick: &AgentTick, out: &mut Vec<(u32, u64)>) {
    out.clear();
    if let Some(sent) = tick.observation.tick.checked_sub(1) {
        out.extend(tick.deliver_from.iter().map(|&s| (s, sent)));
        out.extend_from_slice(&tick.late);
        out.sort_unstable();
    }
}

/// One encoded peer frame, filed by the tick it was sent at.
#[derive(Debug)]
struct Heard {
    tick: u64,
    frame: Vec<u8>,
}

/// The peer frames an agent has heard that a tick may still deliver: per sender, ascending by
/// tick, still encoded. A fast peer may already have sent its message of tick k while this
/// agent still serves tick k (which delivers messages of k − 1), so more than one can wait.
///
/// Kept as bytes and decoded only when a tick delivers them: with limited communication most
/// frames an agent hears are never delivered to it, and decoding (allocating, validating)
/// every one was the largest per-tick cost of an agent at N = 64. The same filing serves the
/// iceoryx2 and the zenoh agent; frame buffers and decoded messages are reused.
#[derive(Debug)]
pub(crate) struct HeardFrames {
    /// Indexed by sender id (the agent's own slot stays empty).
    by_sender: Vec<Vec<Heard>>,
    max_delay: u64,
    /// Frames kept per sender: one more than a radio subscriber of iceoryx2 holds
    /// ([`crate::run::radio_buffer`]), as a frame is filed before the tick that may deliver
    /// it has been read. An honest sender never has more waiting; beyond it the oldest goes.
    keep: usize,
    spare_frames: Vec<Vec<u8>>,
    spare_messages: Vec<PeerMessage>,
}

impl HeardFrames {
    /// Nothing heard yet in a run of `n_agents` whose radio delays by up to `max_delay` ticks.
    pub(crate) fn new(n_agents: usize, max_delay: u64) -> HeardFrames {
        HeardFrames {
            by_sender: (0..n_agents).map(|_| Vec::new()).collect(),
            max_delay,
            keep: crate::run::radio_buffer(max_delay).saturating_add(1),
            spare_frames: Vec::new(),
            spare_messages: Vec::new(),
        }
    }

    /// Files a copy of `bytes`, sender `s`'s frame of `tick` (checked by the caller: an
    /// authentic sender, a header that names it); a sender outside the run is not filed.
    pub(crate) fn file(&mut self, s: u32, tick: u64, bytes: &[u8], stats: &mut AgentStats) {
        let Some(heard) = self.by_sender.get_mut(s as usize) else {
            return;
        };
        let mut frame = self.spare_frames.pop().unwrap_or_default();
        frame.clear();
        frame.extend_from_slice(bytes);
        match heard.binary_search_by_key(&tick, |h| h.tick) {
            // A repeated tick: the newer send wins and the superseded frame is counted (an
            // honest agent sends one frame a tick; the dropped one is never decoded, so its
            // contents are never trusted).
            Ok(at) => {
                let old = std::mem::replace(&mut heard[at].frame, frame);
                self.spare_frames.push(old);
                count(&mut stats.rejected, "duplicate");
            }
            Err(at) => heard.insert(at, Heard { tick, frame }),
        }
        if heard.len() > self.keep {
            let oldest = heard.remove(0);
            self.spare_frames.push(oldest.frame);
        }
    }

    /// Whether a frame of `tick` can still be delivered by tick `k` or a later one (a
    /// frame older than that is dropped unread, not filed).
    pub(crate) fn deliverable(&self, tick: u64, k: u64) -> bool {
        tick.saturating_add(self.max_delay) >= k
    }

    /// The messages of `wanted` ((sender, tick) pairs, sorted), decoded and validated, into
    /// `out` (its old messages are decoded into again), for the tick `k` that delivers them;
    /// each is taken (the radio delivers a message at most once). Frames that no tick from `k`
    /// on can deliver are dropped first. A wanted frame never heard, or one that fails to
    /// decode as that message, is counted missing.
    pub(crate) fn deliver_into(
        &mut self,
        k: u64,
        wanted: &[(u32, u64)],
        out: &mut Vec<PeerMessage>,
        stats: &mut AgentStats,
    ) {
        let n_agents = self.by_sender.len();
        self.spare_messages.append(out);
        let Some(sent) = k.checked_sub(1) else {
            return;
        };
        let oldest = sent.saturating_sub(self.max_delay);
        for heard in &mut self.by_sender {
            let expired = heard.iter().take_while(|h| h.tick < oldest).count();
            self.spare_frames
                .extend(heard.drain(..expired).map(|h| h.frame));
        }
        for &(s, t) in wanted {
            let frame = self.by_sender.get_mut(s as usize).and_then(|heard| {
                let at = heard.binary_search_by_key(&t, |h| h.tick).ok()?;
                Some(heard.remove(at).frame)
            });
            let Some(frame) = frame else {
                stats.missing_peers += 1;
                continue;
            };
            deliver(
                &frame,
                n_agents,
                (s, t),
                out,
                &mut self.spare_messages,
                stats,
            );
            self.spare_frames.push(frame);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hawk_model::msg::CbbaTables;

    const N: usize = 4;

    /// Sender `s`'s frame of `tick`, with `t_go` to tell two frames of one tick apart.
    fn frame(s: u32, tick: u64, t_go: f64) -> Vec<u8> {
        let m = PeerMessage {
            sender: s,
            tick,
            pos: [0.0; 3],
            vel: [0.0; 3],
            t_go,
            target: -1,
            target_claim: 0.0,
            cbba: CbbaTables::default(),
        };
        let mut out = Vec::new();
        codec::encode_into(&m, N, &mut out).unwrap();
        out
    }

    fn got(out: &[PeerMessage]) -> Vec<(u32, u64, f64)> {
        out.iter().map(|m| (m.sender, m.tick, m.t_go)).collect()
    }

    #[test]
    fn delivers_what_a_tick_lists_once_and_counts_the_rest_missing() {
        let (mut h, mut stats, mut out) = (HeardFrames::new(N, 0), AgentStats::default(), vec![]);
        h.file(1, 4, &frame(1, 4, 1.0), &mut stats);
        h.file(2, 4, &frame(2, 4, 2.0), &mut stats);
        h.file(1, 5, &frame(1, 5, 3.0), &mut stats); // a fast peer, one tick ahead
        h.deliver_into(5, &[(1, 4), (2, 4), (3, 4)], &mut out, &mut stats);
        assert_eq!(got(&out), [(1, 4, 1.0), (2, 4, 2.0)]);
        assert_eq!(stats.missing_peers, 1, "peer 3 was never heard");
        // Taken: a second delivery of (1, 4) finds nothing; the early frame is still there.
        h.deliver_into(6, &[(1, 4), (1, 5)], &mut out, &mut stats);
        assert_eq!(got(&out), [(1, 5, 3.0)]);
        assert_eq!(stats.missing_peers, 2);
    }

    #[test]
    fn a_repeated_tick_replaces_and_is_counted() {
        let (mut h, mut stats, mut out) = (HeardFrames::new(N, 0), AgentStats::default(), vec![]);
        h.file(1, 4, &frame(1, 4, 1.0), &mut stats);
        h.file(1, 4, &frame(1, 4, 9.0), &mut stats);
        assert_eq!(stats.rejected.get("duplicate"), Some(&1));
        h.deliver_into(5, &[(1, 4)], &mut out, &mut stats);
        assert_eq!(got(&out), [(1, 4, 9.0)]);
    }

    #[test]
    fn frames_too_old_for_any_tick_expire() {
        // With delays up to 2 ticks, tick 10 may deliver messages sent at 7..=9.
        let (mut h, mut stats, mut out) = (HeardFrames::new(N, 2), AgentStats::default(), vec![]);
        assert!(h.deliverable(7, 9) && !h.deliverable(6, 9));
        for t in 6..=9 {
            h.file(1, t, &frame(1, t, t as f64), &mut stats);
        }
        h.deliver_into(10, &[(1, 9)], &mut out, &mut stats);
        h.deliver_into(10, &[(1, 6), (1, 7)], &mut out, &mut stats);
        assert_eq!(got(&out), [(1, 7, 7.0)], "6 expired, 7 still deliverable");
        assert_eq!(stats.missing_peers, 1);
    }

    #[test]
    fn a_sender_keeps_at_most_one_more_than_a_radio_subscriber() {
        let (mut h, mut stats, mut out) = (HeardFrames::new(N, 0), AgentStats::default(), vec![]);
        let keep = crate::run::radio_buffer(0) + 1;
        for t in 0..(keep as u64 + 2) {
            h.file(2, 100 + t, &frame(2, 100 + t, t as f64), &mut stats);
        }
        let all: Vec<(u32, u64)> = (0..(keep as u64 + 2)).map(|t| (2, 100 + t)).collect();
        h.deliver_into(101, &all, &mut out, &mut stats);
        assert_eq!(out.len(), keep, "the two oldest were dropped");
        assert_eq!(out[0].tick, 102);
        // A sender id out of range is not filed.
        h.file(N as u32, 1, &frame(1, 1, 0.0), &mut stats);
    }
}
