//! Allocation churn of one run: how often the UAVs changed their anchor and their target.
//!
//! The paper calls its allocation online but gives no re-planning rule (docs/errata.md, (21)–(23)), so
//! how often a UAV changes its mind is a property of a method worth tabulating next to its
//! success: a safety layer that makes UAVs dodge can make them re-bid and re-select.
//!
//! Counted from the telemetry rows (`anchor` and `target` per UAV per tick) by
//! [`ChurnRecorder`], which keeps two integers per UAV and nothing else, so a campaign run
//! costs what it cost with `()` as the recorder (one comparison per agent-tick).
//!
//! "None" (−1) is not an assignment: the first anchor a UAV wins and the first target it
//! chooses are not changes, and neither is losing one (reporting −1 for a while). A change is
//! counted when a UAV reports an anchor (target) different from the last one it reported, so
//! 3 → −1 → 3 counts nothing and 3 → −1 → 4 counts one.

use hawk_engine::Recorder;
use hawk_model::msg::{Telemetry, WorldRow};

/// Changes of one run, summed over its UAVs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Churn {
    /// Anchor changes after each UAV's first anchor.
    pub anchor_changes: u64,
    /// Target switches after each UAV's first target.
    pub target_switches: u64,
}

/// The last anchor and target one UAV reported (−1: none yet).
#[derive(Debug, Clone, Copy)]
struct Last {
    anchor: i32,
    target: i32,
}

const NONE: Last = Last {
    anchor: -1,
    target: -1,
};

/// A [`Recorder`] that only counts [`Churn`]: world rows and radio events are ignored.
#[derive(Debug, Clone, Default)]
pub struct ChurnRecorder {
    last: Vec<Last>,
    churn: Churn,
}

impl ChurnRecorder {
    /// Counts one telemetry row (rows of one UAV in tick order; UAVs may interleave).
    pub fn observe(&mut self, id: u32, anchor: i32, target: i32) {
        let i = id as usize;
        if i >= self.last.len() {
            self.last.resize(i + 1, NONE);
        }
        let last = &mut self.last[i];
        if anchor >= 0 {
            if last.anchor >= 0 && anchor != last.anchor {
                self.churn.anchor_changes += 1;
            }
            last.anchor = anchor;
        }
        if target >= 0 {
            if last.target >= 0 && target != last.target {
                self.churn.target_switches += 1;
            }
            last.target = target;
        }
    }

    /// What was counted so far.
    pub fn churn(&self) -> Churn {
        self.churn
    }
}

impl Recorder for ChurnRecorder {
    fn world_rows(&mut self, _rows: &[WorldRow]) {}

    fn agent_row(&mut self, row: &Telemetry) {
        self.observe(row.id, row.anchor, row.target);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(rows: &[(u32, i32, i32)]) -> Churn {
        let mut r = ChurnRecorder::default();
        for &(id, a, t) in rows {
            r.observe(id, a, t);
        }
        r.churn()
    }

    #[test]
    fn the_first_choice_is_not_a_change() {
        assert_eq!(
            count(&[(0, -1, -1), (0, 2, 5), (0, 2, 5)]),
            Churn::default()
        );
    }

    #[test]
    fn changes_are_counted_per_uav_and_summed() {
        // UAV 0: anchor 1 → 2 → 1 (two changes), target 4 → 6 (one); UAV 3: target 0 → 1.
        // Interleaved rows of two UAVs do not count as changes of one.
        let c = count(&[
            (0, 1, 4),
            (3, 1, 0),
            (0, 2, 4),
            (3, 1, 1),
            (0, 1, 6),
            (3, 1, 1),
        ]);
        assert_eq!(
            c,
            Churn {
                anchor_changes: 2,
                target_switches: 2
            }
        );
    }

    #[test]
    fn a_gap_without_assignment_is_not_a_change() {
        let c = count(&[(1, 3, 7), (1, -1, -1), (1, 3, 7), (1, -1, -1), (1, 4, 8)]);
        assert_eq!(
            c,
            Churn {
                anchor_changes: 1,
                target_switches: 1
            }
        );
    }
}
