//! The referee: kills, collisions, arrivals, and the verdict on a run.
//!
//! [`judge`] decides one tick's segment; [`Failures`] classifies a finished run. None of it
//! is in the paper, which reports outcomes without defining them: the radii come from the
//! scenario's `[outcome]` table ([`Outcome`]).
//!
//! Encounters are judged on the closest approach over the tick, not only at its end: the
//! relative position is taken as linear in time within one tick, so two vehicles closing at
//! 800 m/s (8 m per 10 ms tick) cannot slip through a 10 m radius between samples.

pub use crate::truth::UavStatus;
use crate::truth::UavTruth;
/// The referee's radii (m): the scenario's `[outcome]` table itself, each radius compared with
/// the closest approach within a tick ([`closest_approach_at`]).
pub use hawk_model::scenario::Outcome;
use hawk_model::{TargetState, ThreatState, UavState, Vec3};
use serde::Serialize;

/// Why a UAV did not complete the mission, judged at the end of a run. One UAV has at most
/// one cause; a run has every cause one of its UAVs has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FailureCause {
    /// Killed by a threat.
    Killed,
    /// Collided with another UAV.
    Collided,
    /// Alive but never arrived: still flying when the duration ran out, or lost (the world
    /// stopped hearing from its agent). A lost UAV is counted here rather than as a cause of
    /// its own because the mission lacks it exactly as it lacks a UAV that flew past: it was
    /// neither shot down nor in a collision, and its airframe is not refereed any more.
    Missed,
    /// Arrived, but at a target another UAV also arrived at: the encirclement needs
    /// distinct targets (the paper's Table 2). Every UAV of such a target counts, not only
    /// the later ones — the allocation, not the arrival order, is at fault.
    Duplicate,
}

impl FailureCause {
    /// Every cause, in the order the labels list them.
    pub const ALL: [FailureCause; 4] = [
        FailureCause::Killed,
        FailureCause::Collided,
        FailureCause::Missed,
        FailureCause::Duplicate,
    ];

    /// Its lower-case name, as in failure labels ([`Failures::label`]) and on the command
    /// line ([`std::str::FromStr`]).
    pub fn name(self) -> &'static str {
        match self {
            FailureCause::Killed => "killed",
            FailureCause::Collided => "collided",
            FailureCause::Missed => "missed",
            FailureCause::Duplicate => "duplicate",
        }
    }

    /// The cause of a UAV with this final status, before duplicates are known (`None` for an
    /// arrival).
    fn of_status(s: UavStatus) -> Option<FailureCause> {
        match s {
            UavStatus::Arrived => None,
            UavStatus::Killed => Some(FailureCause::Killed),
            UavStatus::Collided => Some(FailureCause::Collided),
            UavStatus::Flying | UavStatus::Lost => Some(FailureCause::Missed),
        }
    }
}

impl std::fmt::Display for FailureCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for FailureCause {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FailureCause::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| format!("unknown failure cause `{s}`"))
    }
}

/// UAVs per failure cause in one run. The run succeeded exactly when every count is zero.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Failures {
    /// UAVs killed by a threat ([`FailureCause::Killed`]).
    pub killed: u32,
    /// UAVs in a UAV–UAV collision ([`FailureCause::Collided`]).
    pub collided: u32,
    /// UAVs that never arrived: still flying or lost ([`FailureCause::Missed`]).
    pub missed: u32,
    /// UAVs that arrived at a target another UAV also arrived at
    /// ([`FailureCause::Duplicate`]).
    pub duplicate: u32,
}

impl Failures {
    /// Classifies the UAVs of a finished run from each one's (final status, selected target).
    pub fn classify(uavs: impl IntoIterator<Item = (UavStatus, i32)>) -> Failures {
        let mut out = Failures::default();
        let mut arrived_at: std::collections::BTreeMap<i32, u32> = Default::default();
        for (status, target) in uavs {
            match FailureCause::of_status(status) {
                Some(c) => *out.count_mut(c) += 1,
                None => *arrived_at.entry(target).or_default() += 1,
            }
        }
        out.duplicate = arrived_at.values().filter(|&&n| n > 1).sum();
        out
    }

    /// UAVs with cause `c`.
    pub fn count(&self, c: FailureCause) -> u32 {
        match c {
            FailureCause::Killed => self.killed,
            FailureCause::Collided => self.collided,
            FailureCause::Missed => self.missed,
            FailureCause::Duplicate => self.duplicate,
        }
    }

    fn count_mut(&mut self, c: FailureCause) -> &mut u32 {
        match c {
            FailureCause::Killed => &mut self.killed,
            FailureCause::Collided => &mut self.collided,
            FailureCause::Missed => &mut self.missed,
            FailureCause::Duplicate => &mut self.duplicate,
        }
    }

    /// The causes present (count > 0), in [`FailureCause::ALL`] order.
    pub fn causes(&self) -> impl Iterator<Item = FailureCause> + '_ {
        FailureCause::ALL.into_iter().filter(|&c| self.count(c) > 0)
    }

    /// No cause at all: the run succeeded.
    pub fn is_empty(&self) -> bool {
        self.causes().next().is_none()
    }

    /// The causes joined by `+` (`killed+missed`); empty for a successful run.
    pub fn label(&self) -> String {
        self.causes()
            .map(FailureCause::name)
            .collect::<Vec<_>>()
            .join("+")
    }
}

/// The segment [t_k, t_{k+1}] of one tick as the referee sees it: every vehicle at both ends.
/// Indices are the world's (UAV ids, threat ids, target ids).
#[derive(Debug, Clone, Copy)]
pub struct Segment<'a> {
    /// t_k (s).
    pub t0: f64,
    /// Tick length dt (s).
    pub dt: f64,
    /// The UAVs to judge: flying at the end of the tick's bookkeeping (a lost UAV is not
    /// refereed: nobody knows what its airframe does).
    pub flying: &'a [usize],
    /// Every UAV's state at t_k.
    pub uavs_before: &'a [UavState],
    /// Every UAV's state at t_{k+1} (reported, or flown by the world).
    pub uavs_after: &'a [UavState],
    /// The threats alive at t_k, ascending.
    pub live_threats: &'a [usize],
    /// Every threat at t_k.
    pub threats_before: &'a [ThreatState],
    /// Every threat at t_{k+1}.
    pub threats_after: &'a [ThreatState],
    /// Every target at t_k.
    pub targets_before: &'a [TargetState],
    /// Every target at t_{k+1}.
    pub targets_after: &'a [TargetState],
}

/// Judges one segment: for each flying UAV `i`, `verdicts[i]` (resized to `uavs.len()`)
/// becomes its new status and the time it took effect, or `None` if it flies on.
///
/// In order of precedence, each on the closest approach within the tick
/// ([`closest_approach_at`]) and timed at that instant:
/// 1. killed: a live threat came within [`Outcome::kill_radius`]; the nearest such threat is
///    the killer and is expended (`threat_alive[j] = false`) — an interceptor. A threat that
///    kills still counts for the other UAVs of this tick: they were judged against the same
///    picture.
/// 2. collided: another flying UAV came within [`Outcome::collision_radius`]. Both sides of
///    the pair are judged with the same (symmetric) distance, so both collide — unless a
///    threat killed one of them in the same tick.
/// 3. arrived: the UAV's reported target came within [`Outcome::capture_radius`].
///
/// Along the way each UAV's closest distances to any threat and to any other UAV are kept
/// ([`UavTruth::min_threat_distance`], [`UavTruth::min_uav_distance`]); a killed UAV's
/// UAV–UAV distance is not updated for the tick it dies in.
pub fn judge(
    seg: &Segment<'_>,
    oc: &Outcome,
    uavs: &mut [UavTruth],
    threat_alive: &mut [bool],
    verdicts: &mut Vec<Option<(UavStatus, f64)>>,
) {
    let (t0, dt) = (seg.t0, seg.dt);
    verdicts.clear();
    verdicts.resize(uavs.len(), None);
    for &i in seg.flying {
        let (a0, a1) = (seg.uavs_before[i].pos, seg.uavs_after[i].pos);
        let mut nearest: Option<(f64, f64, usize)> = None;
        for &j in seg.live_threats {
            let (d, s) = closest_approach_at(
                &a0,
                &a1,
                &seg.threats_before[j].pos,
                &seg.threats_after[j].pos,
            );
            let u = &mut uavs[i];
            u.min_threat_distance = u.min_threat_distance.min(d);
            if d <= oc.kill_radius && nearest.is_none_or(|(nd, _, _)| d < nd) {
                nearest = Some((d, s, j));
            }
        }
        if let Some((_, s, j)) = nearest {
            verdicts[i] = Some((UavStatus::Killed, t0 + s * dt));
            uavs[i].killed_by = Some(j as u32);
            threat_alive[j] = false;
            continue;
        }
        for &k in seg.flying {
            if k == i {
                continue;
            }
            let (d, s) =
                closest_approach_at(&a0, &a1, &seg.uavs_before[k].pos, &seg.uavs_after[k].pos);
            let u = &mut uavs[i];
            u.min_uav_distance = u.min_uav_distance.min(d);
            // The first partner in id order is the one recorded; the distances of the
            // rest still count towards the minimum.
            if d <= oc.collision_radius && verdicts[i].is_none() {
                verdicts[i] = Some((UavStatus::Collided, t0 + s * dt));
                uavs[i].collided_with = Some(k as u32);
            }
        }
        if verdicts[i].is_some() {
            continue;
        }
        let tg = uavs[i].target;
        if tg >= 0 && (tg as usize) < seg.targets_after.len() {
            let j = tg as usize;
            let (d, s) = closest_approach_at(
                &a0,
                &a1,
                &seg.targets_before[j].pos,
                &seg.targets_after[j].pos,
            );
            if d <= oc.capture_radius {
                verdicts[i] = Some((UavStatus::Arrived, t0 + s * dt));
            }
        }
    }
}

/// Puts the verdicts of [`judge`] into effect: status, end time (and arrival time), and one
/// `(agent, new status)` per change appended to `events`, in the order of `flying`.
pub fn apply_verdicts(
    flying: &[usize],
    verdicts: &[Option<(UavStatus, f64)>],
    uavs: &mut [UavTruth],
    events: &mut Vec<(u32, UavStatus)>,
) {
    for &i in flying {
        if let Some((st, t)) = verdicts[i] {
            let u = &mut uavs[i];
            u.status = st;
            u.end_time = Some(t);
            if st == UavStatus::Arrived {
                u.arrival_time = Some(t);
            }
            events.push((i as u32, st));
        }
    }
}

/// Arrival spread = last arrival − first arrival (s) over `uavs`, if any arrived: how well
/// the time-to-go consensus (40)–(46) synchronised the encirclement.
pub fn arrival_spread(uavs: &[UavTruth]) -> Option<f64> {
    let times: Vec<f64> = uavs.iter().filter_map(|u| u.arrival_time).collect();
    if times.is_empty() {
        return None;
    }
    let lo = times.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(hi - lo)
}

/// Targets captured by more than one UAV: (target, the UAVs that arrived at it), ascending.
pub fn shared_targets(uavs: &[UavTruth]) -> Vec<(i32, Vec<u32>)> {
    let mut by_target: std::collections::BTreeMap<i32, Vec<u32>> = Default::default();
    for u in uavs.iter().filter(|u| u.status == UavStatus::Arrived) {
        by_target.entry(u.target).or_default().push(u.id);
    }
    by_target
        .into_iter()
        .filter(|(_, ids)| ids.len() > 1)
        .collect()
}

/// Minimum distance between two points moving linearly from (a0 → a1) and (b0 → b1) over one
/// tick. Finite for any finite input.
pub fn closest_approach(a0: &Vec3, a1: &Vec3, b0: &Vec3, b1: &Vec3) -> f64 {
    closest_approach_at(a0, a1, b0, b1).0
}

/// [`closest_approach`] and the fraction s ∈ [0, 1] of the tick at which it happens.
pub fn closest_approach_at(a0: &Vec3, a1: &Vec3, b0: &Vec3, b1: &Vec3) -> (f64, f64) {
    let r0 = b0 - a0;
    let dr = (b1 - a1) - r0;
    let dd = dr.norm_squared();
    let s = if dd > 0.0 {
        (-r0.dot(&dr) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((r0 + dr * s).norm(), s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_approach_catches_a_pass_between_samples() {
        // Head-on at 800 m/s relative: 8 m per tick; they pass within 1 m mid-tick.
        let a0 = Vec3::new(0.0, 0.0, 0.0);
        let a1 = Vec3::new(4.0, 0.0, 0.0);
        let b0 = Vec3::new(4.0, 1.0, 0.0);
        let b1 = Vec3::new(0.0, 1.0, 0.0);
        let d = closest_approach(&a0, &a1, &b0, &b1);
        assert!((d - 1.0).abs() < 1e-12, "{d}");
        // Endpoint distances are both > 4 m.
        assert!((b0 - a0).norm() > 4.0 && (b1 - a1).norm() > 4.0);
    }

    #[test]
    fn every_status_has_its_cause() {
        use UavStatus::*;
        let f = Failures::classify([
            (Killed, 0),
            (Collided, 1),
            (Collided, 2),
            (Flying, 3),
            (Lost, -1),
            (Arrived, 5),
        ]);
        let want = Failures {
            killed: 1,
            collided: 2,
            missed: 2,
            duplicate: 0,
        };
        assert_eq!(f, want);
        assert_eq!(f.label(), "killed+collided+missed");
    }

    #[test]
    fn every_uav_on_a_shared_target_is_a_duplicate() {
        use UavStatus::*;
        // Three on target 4, two on 7, one alone on 9; a killed UAV whose last choice was 9
        // does not make the arrival on 9 a duplicate.
        let f = Failures::classify([
            (Arrived, 4),
            (Arrived, 7),
            (Arrived, 4),
            (Arrived, 9),
            (Arrived, 7),
            (Arrived, 4),
            (Killed, 9),
        ]);
        assert_eq!((f.duplicate, f.killed, f.missed), (5, 1, 0));
        assert_eq!(f.label(), "killed+duplicate");
    }

    #[test]
    fn a_clean_run_has_no_cause_and_an_empty_label() {
        let f = Failures::classify([(UavStatus::Arrived, 0), (UavStatus::Arrived, 1)]);
        assert!(f.is_empty());
        assert_eq!(f.label(), "");
        assert!(!Failures::classify([(UavStatus::Flying, 0)]).is_empty());
        for c in FailureCause::ALL {
            assert_eq!(c.name().parse::<FailureCause>(), Ok(c));
        }
        assert!("late".parse::<FailureCause>().is_err());
    }

    #[test]
    fn closest_approach_static_and_receding() {
        let z = Vec3::zeros();
        let p = Vec3::new(3.0, 4.0, 0.0);
        assert_eq!(closest_approach(&z, &z, &p, &p), 5.0);
        let q = Vec3::new(6.0, 8.0, 0.0);
        assert_eq!(closest_approach(&z, &z, &p, &q), 5.0);
    }
}
