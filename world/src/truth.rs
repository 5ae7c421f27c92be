//! What the world knows of one UAV: its ground truth ([`UavTruth`]) and where it stands
//! ([`UavStatus`]). The world keeps one per UAV; the referee judges and updates them.

use hawk_model::{UavState, Vec3};
use serde::Serialize;

/// Status of a UAV (at the end of a run: its outcome).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum UavStatus {
    /// In flight, refereed every tick (the initial status).
    Flying,
    /// Came within [`crate::Outcome::capture_radius`] of its selected target. Final.
    Arrived,
    /// Came within [`crate::Outcome::kill_radius`] of a live threat. Final.
    Killed,
    /// Came within [`crate::Outcome::collision_radius`] of another flying UAV. Final.
    Collided,
    /// The world stopped hearing from the agent (no report for
    /// [`crate::WorldConfig::lost_after_missed`] ticks in a row). Not final: an agent
    /// that reports again (a stall ends) is flying again.
    Lost,
}

impl UavStatus {
    /// Its lower-case name, as in `summary.json` and the CSV files.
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

/// Ground truth and referee bookkeeping of one UAV.
#[derive(Debug, Clone)]
pub struct UavTruth {
    /// The UAV's id (its index in the scenario; its agent's id).
    pub id: u32,
    /// State (1) at the start of the current tick: the agent's last report, or where the
    /// world flew it when it was silent. Frozen once the UAV stops (arrived, killed,
    /// collided).
    pub state: UavState,
    /// Where it stands; see [`UavStatus`].
    pub status: UavStatus,
    /// Last anchor the agent reported (−1 none): its CBBA allocation (21)–(23).
    pub anchor: i32,
    /// Last target the agent reported (−1 none): its selection (24)–(31), the only target
    /// it can arrive at.
    pub target: i32,
    /// Time of arrival (s), interpolated within the tick.
    pub arrival_time: Option<f64>,
    /// Time the UAV stopped flying (s): arrived, killed or collided (interpolated within the
    /// tick), or lost (detection time; cleared again on re-admission).
    pub end_time: Option<f64>,
    /// The threat that killed it.
    pub killed_by: Option<u32>,
    /// The UAV it collided with (the lowest id, if several in one tick).
    pub collided_with: Option<u32>,
    /// Closest approach to any live threat over the ticks it was refereed (m; `f64::MAX`
    /// before any).
    pub min_threat_distance: f64,
    /// Closest approach to any other flying UAV over the ticks it was refereed (m;
    /// `f64::MAX` before any).
    pub min_uav_distance: f64,
    /// Consecutive ticks without a report.
    pub missed: u32,
    /// The acceleration command of the last report (zero before the first).
    pub last_u: Vec3,
}
