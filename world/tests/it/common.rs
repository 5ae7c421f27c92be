//! Builders shared by the world's integration tests: a world from explicit states, and the
//! reports an agent would send, crafted so that the world sees exactly the segment a test
//! needs.

// Each test binary uses its own subset of the helpers.
#![allow(dead_code)]

use hawk_model::msg::{AgentReport, StateMsg, Telemetry};
use hawk_model::scenario::{Faults, InitialState};
use hawk_model::{dynamics, Params, TargetState, ThreatState, UavState, Vec3};
use hawk_world::referee::Outcome;
use hawk_world::{World, WorldConfig};

/// The paper-4.1 radii (configs/paper-4.1.toml, `[outcome]`).
pub const OUTCOME: Outcome = Outcome {
    kill_radius: 40.0,
    capture_radius: 20.0,
    collision_radius: 10.0,
};

pub const DT: f64 = 0.01;

/// A UAV at `pos` flying level along +x at 300 m/s.
pub fn uav(pos: [f64; 3]) -> UavState {
    UavState {
        pos: Vec3::from(pos),
        speed: 300.0,
        chi: 0.0,
        gamma: 0.0,
    }
}

/// A vehicle at rest (threats and targets): over one tick it moves by at most a few mm.
pub fn still(pos: [f64; 3]) -> (Vec3, Vec3) {
    (Vec3::from(pos), Vec3::zeros())
}

pub fn threat(pos: [f64; 3]) -> ThreatState {
    let (pos, vel) = still(pos);
    ThreatState { pos, vel }
}

pub fn target(pos: [f64; 3]) -> TargetState {
    let (pos, vel) = still(pos);
    TargetState { pos, vel }
}

/// A world with the paper's parameters (Table 1), no faults, M = `lost_after_missed`.
pub fn world(
    uavs: Vec<UavState>,
    targets: Vec<TargetState>,
    threats: Vec<ThreatState>,
    lost_after_missed: u32,
) -> World {
    let cfg = WorldConfig {
        params: Params::default(),
        outcome: OUTCOME,
        dt: DT,
        duration: 60.0,
        faults: Faults::default(),
        seed: 1,
        lost_after_missed,
    };
    World::new(
        cfg,
        &InitialState {
            uavs,
            targets,
            threats,
        },
    )
}

/// The report of agent `id` for the world's current tick, claiming `next` as its state at
/// t_{k+1} and `target` as its selected target (−1 none). The world takes the claim as
/// ground truth, so a test can put the UAV anywhere.
pub fn report(w: &World, id: u32, next: UavState, target: i32) -> AgentReport {
    AgentReport {
        agent: id,
        tick: w.tick(),
        telemetry: Telemetry {
            tick: w.tick(),
            t: w.time(),
            id,
            target,
            anchor: -1,
            ..Telemetry::default()
        },
        next: StateMsg::from(&next),
    }
}

/// The report of agent `id` flying straight on (zero command) from its current truth.
pub fn straight(w: &World, id: u32) -> AgentReport {
    let s = w.uavs()[id as usize].state;
    let next = dynamics::step(&s, &Vec3::zeros(), DT, &Params::default());
    report(w, id, next, -1)
}

/// `s` moved to `pos` (same speed and angles).
pub fn at(s: UavState, pos: [f64; 3]) -> UavState {
    UavState {
        pos: Vec3::from(pos),
        ..s
    }
}
