//! The end-of-run account frame (`AgentFinal`, protocol 3): it round-trips, and values that
//! are not a latency report or not the sender's are rejected by cause.

use hawk_bus::codec::{self, MessageKind};
use hawk_model::msg::{AgentFinal, AgentReport, DecisionLatency, LatencyStats};

const N: usize = 4;

fn h(p50: f64) -> LatencyStats {
    LatencyStats {
        count: 10,
        p50,
        p90: p50 * 2.0,
        p99: p50 * 3.0,
        p999: p50 * 4.0,
        max: p50 * 5.0,
    }
}

fn account() -> AgentFinal {
    AgentFinal {
        agent: 2,
        timings: DecisionLatency {
            allocation: h(1.0),
            selection: h(0.5),
            guidance: h(0.7),
            safety: h(2.0),
            decide: h(5.0),
            decide_cpu: h(4.0),
            observe_to_publish: h(9.0),
        },
        rejected: vec![("impostor".into(), 3), ("old_tick".into(), 1)],
        skipped_ticks: 4,
        missing_peers: 7,
        lost_wakeups: 2,
        peak_rss_kib: Some(12_345),
        cpu: Some(hawk_model::msg::ProcessCpu {
            ns: 9_876_543,
            ticks: 321,
        }),
    }
}

fn label(a: &AgentFinal) -> &'static str {
    // Encoding validates too: build the frame by hand from a valid one's header.
    let valid = codec::encode(&account(), N).unwrap();
    let payload = bincode::serde::encode_to_vec(a, bincode::config::standard()).unwrap();
    let mut bytes = valid[..9].to_vec();
    bytes.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&payload);
    codec::decode::<AgentFinal>(&bytes, N).unwrap_err().label()
}

#[test]
fn an_account_round_trips_with_its_own_kind() {
    let bytes = codec::encode(&account(), N).unwrap();
    assert_eq!(bytes[8], MessageKind::AgentFinal as u8);
    assert_eq!(codec::decode::<AgentFinal>(&bytes, N).unwrap(), account());
    assert_eq!(
        codec::decode::<AgentReport>(&bytes, N).unwrap_err().label(),
        "wrong_kind"
    );
}

#[test]
fn a_bad_account_is_rejected_by_cause() {
    let mut a = account();
    a.agent = N as u32;
    assert_eq!(label(&a), "out_of_range");

    let mut a = account();
    a.timings.decide.p99 = a.timings.decide.max * 2.0;
    assert_eq!(label(&a), "inconsistent");

    let mut a = account();
    a.timings.safety.p50 = f64::NAN;
    assert_eq!(label(&a), "non_finite");

    let mut a = account();
    a.timings.guidance = LatencyStats {
        p50: -1.0,
        ..LatencyStats::default()
    };
    assert_eq!(label(&a), "out_of_range");

    let mut a = account();
    a.timings.decide_cpu.p50 = f64::NAN;
    assert_eq!(label(&a), "non_finite");

    let mut a = account();
    a.timings.decide_cpu.p999 = a.timings.decide_cpu.max + 1.0;
    assert_eq!(label(&a), "inconsistent");

    // CPU time is taken of the very decisions the wall clock timed: same count, or none.
    let mut a = account();
    a.timings.decide_cpu.count = a.timings.decide.count + 1;
    assert_eq!(label(&a), "inconsistent");

    let mut a = account();
    a.rejected = vec![("Not A Label!".into(), 1)];
    assert_eq!(label(&a), "inconsistent");

    let mut a = account();
    a.rejected = (0..100)
        .map(|i| (format!("c{}", "x".repeat(i % 5)), 1))
        .collect();
    assert_eq!(label(&a), "length");
}

#[test]
fn a_bad_account_is_never_encoded() {
    let mut a = account();
    a.timings.observe_to_publish.max = f64::INFINITY;
    assert!(codec::encode(&a, N).is_err());
}

#[test]
fn an_account_without_cpu_time_is_valid() {
    // An OS without a thread CPU-time clock reports none: all zero, count 0.
    let mut a = account();
    a.timings.decide_cpu = LatencyStats::default();
    let bytes = codec::encode(&a, N).unwrap();
    assert_eq!(codec::decode::<AgentFinal>(&bytes, N).unwrap(), a);
}

#[test]
fn a_frame_of_another_protocol_version_is_refused() {
    let mut bytes = codec::encode(&account(), N).unwrap();
    bytes[4..8].copy_from_slice(&(hawk_model::msg::PROTOCOL_VERSION - 1).to_le_bytes());
    assert_eq!(
        codec::decode::<AgentFinal>(&bytes, N).unwrap_err().label(),
        "version"
    );
}
