//! The radio medium: which peer messages reach which agent, and when.
//!
//! A message sent by j at tick k−1 can reach i only if ‖p_i − p_j‖ ≤ D_com at send time
//! (eq. (6)); "send time" is the end of tick k−1, i.e. the positions the agents reported after
//! integrating tick k−1. Range is judged first, then the fault model ([`crate::faults`]): an
//! in-range message may be dropped, or delayed by d ticks, reaching i at tick k + d instead of
//! k (sent at k−1, arriving k−1 + 1 + d). A delayed message reaches its receiver only if the
//! receiver is still on the air at arrival; otherwise it expires. Only agents that reported
//! send; agents flying or lost (the world no longer hears them, but the airframe is there)
//! receive.

use crate::faults::{Fate, FaultModel};
use hawk_model::comm::in_range;
use hawk_model::scenario::Faults;
use hawk_model::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Message counters, per (sender, receiver) pair:
/// `sent = delivered + dropped_range + dropped_fault + expired + in_flight`, and
/// `delivered_late ≤ delivered`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MessageCounts {
    /// Broadcasts, counted once per potential receiver (every other agent on the air).
    pub sent: u64,
    /// Reached the receiver (on time or late).
    pub delivered: u64,
    /// Not delivered: receiver beyond D_com at send time.
    pub dropped_range: u64,
    /// Not delivered: lost by the fault model (i.i.d. or Gilbert–Elliott).
    pub dropped_fault: u64,
    /// Of `delivered`, those that arrived later than the next tick.
    pub delivered_late: u64,
    /// Delayed, and the receiver stopped (arrived, killed, ...) before the message arrived.
    pub expired: u64,
    /// Delayed and still on the way when the counts were taken (the run ended).
    pub in_flight: u64,
}

/// What the radio hands one receiver at one tick.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Delivery {
    /// Senders (ascending) whose message of the previous tick arrives now.
    pub from: Vec<u32>,
    /// Delayed messages arriving now: (sender, tick sent), ascending.
    pub late: Vec<(u32, u64)>,
}

/// The radio of one run: decides, tick by tick, which broadcasts reach which receiver — by
/// range D_com at send time (6), then the fault model — holds the delayed ones until they
/// are due, and counts every message's fate ([`MessageCounts`]).
#[derive(Debug, Clone)]
pub struct Medium {
    d_com: f64,
    counts: MessageCounts,
    faults: FaultModel,
    /// Delayed messages by arrival tick: (receiver, sender, tick sent).
    pending: BTreeMap<u64, Vec<(u32, u32, u64)>>,
}

impl Medium {
    /// A medium with range only (no faults): D_com `d_com` (m), eq. (6).
    pub fn new(d_com: f64) -> Self {
        Self::with_faults(d_com, &Faults::default(), 0)
    }

    /// A medium with range D_com `d_com` (m) and the link faults of `faults`, decided under
    /// `seed`.
    pub fn with_faults(d_com: f64, faults: &Faults, seed: u64) -> Self {
        Medium {
            d_com,
            counts: MessageCounts::default(),
            faults: FaultModel::new(faults, seed),
            pending: BTreeMap::new(),
        }
    }

    /// Every message's fate so far; see [`MessageCounts`] for the identity they satisfy.
    pub fn counts(&self) -> MessageCounts {
        self.counts
    }

    /// Tick `tick`'s deliveries, one per receiver in `receivers` (same order). `senders` are the
    /// agents that broadcast at tick − 1, with their position at send time; `receivers` the
    /// agents on the air, with theirs.
    pub fn deliveries(
        &mut self,
        tick: u64,
        senders: &[(u32, Vec3)],
        receivers: &[(u32, Vec3)],
    ) -> Vec<Delivery> {
        let mut out = Vec::new();
        self.deliveries_into(tick, senders, receivers, &mut out);
        out
    }

    /// [`Medium::deliveries`] into `out`, reusing its vectors (the world's hot path).
    pub fn deliveries_into(
        &mut self,
        tick: u64,
        senders: &[(u32, Vec3)],
        receivers: &[(u32, Vec3)],
        out: &mut Vec<Delivery>,
    ) {
        let sent_at = tick.saturating_sub(1);
        out.truncate(receivers.len());
        out.resize_with(receivers.len(), Delivery::default);
        for (d, &(rid, rpos)) in out.iter_mut().zip(receivers) {
            let from = &mut d.from;
            from.clear();
            d.late.clear();
            for &(sid, spos) in senders {
                if sid == rid {
                    continue;
                }
                self.counts.sent += 1;
                if !in_range(&spos, &rpos, self.d_com) {
                    self.counts.dropped_range += 1;
                    continue;
                }
                match self.faults.fate(sent_at, sid, rid) {
                    Fate::Dropped => self.counts.dropped_fault += 1,
                    Fate::Delivered { delay: 0 } => {
                        self.counts.delivered += 1;
                        from.push(sid);
                    }
                    Fate::Delivered { delay } => {
                        self.counts.in_flight += 1;
                        self.pending
                            .entry(tick.saturating_add(delay))
                            .or_default()
                            .push((rid, sid, sent_at));
                    }
                }
            }
            from.sort_unstable();
        }

        // Delayed messages due now (or, defensively, overdue).
        let later = self.pending.split_off(&(tick.saturating_add(1)));
        let due = std::mem::replace(&mut self.pending, later);
        for (rid, sid, sent) in due.into_values().flatten() {
            self.counts.in_flight -= 1;
            match receivers.iter().position(|&(r, _)| r == rid) {
                Some(i) => {
                    self.counts.delivered += 1;
                    self.counts.delivered_late += 1;
                    out[i].late.push((sid, sent));
                }
                None => self.counts.expired += 1,
            }
        }
        for d in out.iter_mut() {
            d.late.sort_unstable();
        }
    }
}
