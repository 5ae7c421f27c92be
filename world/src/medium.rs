//! The radio medium: which peer messages reach which agent.
//!
//! A message sent by j at tick k−1 reaches i at tick k iff ‖p_i − p_j‖ ≤ D_com at send time
//! (eq. (6)); "send time" is the end of tick k−1, i.e. the positions the agents reported after
//! integrating tick k−1. Only agents still flying send or receive.

use hawk_model::comm::in_range;
use hawk_model::Vec3;
use serde::Serialize;

/// Message counters, per (sender, receiver) pair: `sent = delivered + dropped_range`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct MessageCounts {
    /// Broadcasts, counted once per potential receiver (every other flying agent).
    pub sent: u64,
    pub delivered: u64,
    /// Not delivered: receiver beyond D_com at send time.
    pub dropped_range: u64,
}

#[derive(Debug, Clone)]
pub struct Medium {
    d_com: f64,
    counts: MessageCounts,
}

impl Medium {
    pub fn new(d_com: f64) -> Self {
        Medium {
            d_com,
            counts: MessageCounts::default(),
        }
    }

    pub fn counts(&self) -> MessageCounts {
        self.counts
    }

    /// For every receiver in `receivers`, the senders (ascending) whose message reaches it.
    /// `senders` are the agents that broadcast at the previous tick, with their position at
    /// send time; `positions(i)` gives a receiver's position at send time.
    pub fn deliveries(
        &mut self,
        senders: &[(u32, Vec3)],
        receivers: &[(u32, Vec3)],
    ) -> Vec<Vec<u32>> {
        receivers
            .iter()
            .map(|&(rid, rpos)| {
                let mut from = Vec::new();
                for &(sid, spos) in senders {
                    if sid == rid {
                        continue;
                    }
                    self.counts.sent += 1;
                    if in_range(&spos, &rpos, self.d_com) {
                        self.counts.delivered += 1;
                        from.push(sid);
                    } else {
                        self.counts.dropped_range += 1;
                    }
                }
                from.sort_unstable();
                from
            })
            .collect()
    }
}
