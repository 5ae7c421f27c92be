//! The referee: kills, collisions, arrivals.
//!
//! Encounters are judged on the closest approach over the tick, not only at its end: the
//! relative position is taken as linear in time within one tick, so two vehicles closing at
//! 800 m/s (8 m per 10 ms tick) cannot slip through a 10 m radius between samples.

use hawk_model::Vec3;
use serde::Serialize;

/// Status of a UAV (at the end of a run: its outcome).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum UavStatus {
    Flying,
    Arrived,
    Killed,
    Collided,
    /// The world stopped hearing from the agent (no report for
    /// [`crate::world::WorldConfig::lost_after_missed`] ticks in a row). Not final: an agent
    /// that reports again (a stall ends) is flying again.
    Lost,
}

impl UavStatus {
    pub fn name(self) -> &'static str {
        match self {
            UavStatus::Flying => "flying",
            UavStatus::Arrived => "arrived",
            UavStatus::Killed => "killed",
            UavStatus::Collided => "collided",
            UavStatus::Lost => "lost",
        }
    }
}

/// Outcome radii (m) from the scenario's `[outcome]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    pub kill_radius: f64,
    pub capture_radius: f64,
    pub collision_radius: f64,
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
    fn closest_approach_static_and_receding() {
        let z = Vec3::zeros();
        let p = Vec3::new(3.0, 4.0, 0.0);
        assert_eq!(closest_approach(&z, &z, &p, &p), 5.0);
        let q = Vec3::new(6.0, 8.0, 0.0);
        assert_eq!(closest_approach(&z, &z, &p, &q), 5.0);
    }
}
