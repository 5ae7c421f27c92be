//! `summary.json`: the outcome of one run.

use hawk_world::{MessageCounts, World};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct UavSummary {
    pub id: u32,
    pub status: &'static str,
    pub anchor: i32,
    pub target: i32,
    pub arrival_time_s: Option<f64>,
    /// Closest approach to any threat over the run; `null` when the run has no threats.
    pub min_threat_distance_m: Option<f64>,
    /// Closest approach to any other UAV; `null` for a single UAV.
    pub min_uav_distance_m: Option<f64>,
    pub killed_by_threat: Option<u32>,
    pub collided_with: Option<u32>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub seed: u64,
    pub mode: &'static str,
    pub method: String,
    pub success: bool,
    /// Why the mission failed, in words; `null` on success.
    pub failure: Option<String>,
    pub end_time_s: f64,
    pub ticks: u64,
    pub arrival_spread_s: Option<f64>,
    pub uavs: Vec<UavSummary>,
    pub messages: MessageCounts,
    pub wall_time_s: f64,
    /// The processes of a multi-process run; absent for an in-process run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub processes: Option<Processes>,
}

/// Who took part in a multi-process run.
#[derive(Debug, Clone, Serialize)]
pub struct Processes {
    /// The iceoryx2 namespace of the run.
    pub run_id: String,
    pub launcher_pid: u32,
    pub world_pid: u32,
    /// Process id of agent i at index i.
    pub agent_pids: Vec<u32>,
    /// From the world's start until every agent was connected (s).
    pub startup_s: f64,
}

fn finite_min(d: f64) -> Option<f64> {
    (d < f64::MAX).then_some(d)
}

impl Summary {
    pub fn from_world(
        scenario: &str,
        seed: u64,
        mode: &'static str,
        method: &str,
        world: &World,
        wall_time_s: f64,
    ) -> Summary {
        let uavs: Vec<UavSummary> = world
            .uavs()
            .iter()
            .map(|u| UavSummary {
                id: u.id,
                status: u.status.name(),
                anchor: u.anchor,
                target: u.target,
                arrival_time_s: u.arrival_time,
                min_threat_distance_m: finite_min(u.min_threat_distance),
                min_uav_distance_m: finite_min(u.min_uav_distance),
                killed_by_threat: u.killed_by,
                collided_with: u.collided_with,
            })
            .collect();
        let success = world.success();
        let failure = (!success).then(|| failure_reason(&uavs));
        Summary {
            scenario: scenario.to_string(),
            seed,
            mode,
            method: method.to_string(),
            success,
            failure,
            end_time_s: world.time(),
            ticks: world.tick(),
            arrival_spread_s: world.arrival_spread(),
            uavs,
            messages: world.counts(),
            wall_time_s,
            processes: None,
        }
    }
}

fn failure_reason(uavs: &[UavSummary]) -> String {
    let list = |status: &str| -> Vec<String> {
        uavs.iter()
            .filter(|u| u.status == status)
            .map(|u| u.id.to_string())
            .collect()
    };
    let mut parts = Vec::new();
    for (status, what) in [
        ("killed", "killed by a threat"),
        ("collided", "collided with another UAV"),
        ("flying", "still flying when the duration ran out"),
    ] {
        let ids = list(status);
        if !ids.is_empty() {
            parts.push(format!("UAV {} {what}", ids.join(", ")));
        }
    }
    parts.join("; ")
}
