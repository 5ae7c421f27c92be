//! Message builders shared by the bus's live-transport tests.

use hawk_model::msg::{
    AgentFinal, AgentReport, DecisionLatency, LatencyStats, PeerMessage, StateMsg, Telemetry,
};

/// The report agent `agent` sends at `tick` in these tests (a recognisable, valid report).
pub fn report(tick: u64, agent: u32) -> AgentReport {
    AgentReport {
        agent,
        tick,
        telemetry: Telemetry {
            tick,
            id: agent,
            t: tick as f64 * 0.1,
            anchor: -1,
            target: -1,
            threat: -1,
            ..Default::default()
        },
        next: StateMsg {
            pos: [f64::from(agent) + tick as f64, 0.0, -50.0],
            speed: 20.0,
            chi: 0.0,
            gamma: 0.0,
        },
    }
}

/// The peer message `sender` broadcasts at `tick` in these tests.
pub fn peer_message(tick: u64, sender: u32) -> PeerMessage {
    PeerMessage {
        sender,
        tick,
        pos: [f64::from(sender), tick as f64, -50.0],
        vel: [20.0, 0.0, 0.0],
        t_go: 30.0,
        target: -1,
        target_claim: 0.0,
        cbba: Default::default(),
    }
}

/// Agent `agent`'s end-of-run account in these tests.
pub fn account(agent: u32) -> AgentFinal {
    let h = LatencyStats {
        count: 1,
        p50: 3.0,
        p90: 3.0,
        p99: 3.0,
        p999: 3.0,
        max: 3.0,
    };
    AgentFinal {
        agent,
        timings: DecisionLatency {
            allocation: h,
            selection: h,
            guidance: h,
            safety: h,
            decide: h,
            decide_cpu: h,
            observe_to_publish: h,
        },
        rejected: vec![],
        skipped_ticks: 0,
        missing_peers: 0,
        lost_wakeups: 0,
        peak_rss_kib: Some(1000 + u64::from(agent)),
        cpu: None,
    }
}
