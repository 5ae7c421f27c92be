//! Worst-case encoded sizes of the frames on each service, from the codec's layout.
//!
//! Every publisher's samples are sized once, statically (see `ipc::publisher`), and a
//! subscriber maps its publisher's whole data segment, so a sample size is worth keeping tight;
//! it must also be *enough*: a frame larger than its service's samples is refused by
//! `ipc::send_frame` with an error naming both sizes, never truncated.
//!
//! The codec ([`crate::codec`]) is a 13-byte header plus bincode 2's standard configuration:
//! little endian, variable-length integers (a `u32`, `i32` (zig-zag) or `u64` takes at most
//! 5, 5 and 9 bytes; a length prefix is a varint of the length), `f64` 8 bytes, `bool` 1 byte,
//! fixed arrays with no prefix. Each bound below adds the largest encoding of every field, and
//! a vector's largest length is what [`crate::codec`]'s validation (run on encoding too) lets
//! through for a run of `n` agents, or what the caller declares (tracks, delayed messages).

use crate::codec::{self, HEADER_LEN};

use crate::run::MAX_AGENTS;

const U32: usize = 5;
const I32: usize = 5;
const U64: usize = 9;
const F64: usize = 8;
const BOOL: usize = 1;
const VEC3: usize = 3 * F64;
/// `Track`: id, pos, vel.
const TRACK: usize = U32 + 2 * VEC3;
/// `LatencyStats`: count, then p50, p90, p99, p999, max.
const LATENCY: usize = U64 + 5 * F64;

/// Bytes of bincode's varint encoding of `v` (also the length prefix of a sequence of `v`).
pub const fn varint_len(v: u64) -> usize {
    if v < 251 {
        1
    } else if v <= u16::MAX as u64 {
        3
    } else if v <= u32::MAX as u64 {
        5
    } else {
        9
    }
}

/// An agent id of a run of `n` (`0..n`).
const fn agent(n: usize) -> usize {
    varint_len(n.saturating_sub(1) as u64)
}

/// An optional agent id (`-1` or `0..n`): zig-zag puts `n − 1` at `2(n − 1)`, `-1` at 1.
const fn opt_agent(n: usize) -> usize {
    varint_len((n.saturating_sub(1) as u64).saturating_mul(2))
}

/// A sequence of at most `len` elements of at most `elem` bytes each.
const fn seq(len: usize, elem: usize) -> usize {
    varint_len(len as u64).saturating_add(len.saturating_mul(elem))
}

/// Largest frame on a radio service of a run of `n` agents: a `PeerMessage` whose CBBA tables
/// are full (`winners`, `bids` and `stamps` each `n` long — the codec's cap).
pub const fn max_radio_frame(n: usize) -> usize {
    // sender, tick, pos, vel, t_go, target, target_claim
    let head = agent(n) + U64 + VEC3 + VEC3 + F64 + I32 + F64;
    // generation, winners, bids, stamps
    let cbba = U32 + seq(n, opt_agent(n)) + seq(n, F64) + seq(n, F64);
    HEADER_LEN + head + cbba
}

/// The most an `AgentTick` can carry in one run, beyond what the agent count fixes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickLimits {
    /// Targets an observation can list (the scenario's target count).
    pub targets: usize,
    /// Threats an observation can list (the scenario's threat count).
    pub threats: usize,
    /// The scenario's largest delivery delay, ticks (`faults.delay_ticks`): a tick's `late`
    /// list holds at most one message per (peer, sent tick) over that many sent ticks.
    pub max_delay: u64,
}

/// Largest frame on a tick service of a run of `n` agents within `limits`: every target and
/// threat in view, a message from every peer on time, and `max_delay × (n − 1)` late ones.
pub const fn max_tick_frame(n: usize, limits: &TickLimits) -> usize {
    let peers = n.saturating_sub(1);
    // tick, t and agent of the observation, its targets and threats; the rest of the tick
    let deliver_from = seq(peers, agent(n));
    let late = seq(
        (limits.max_delay as usize).saturating_mul(peers),
        agent(n) + U64,
    );
    // Saturating: absurd limits give a bound no sample can have, which opening refuses.
    (HEADER_LEN + U64 + F64 + agent(n) + BOOL)
        .saturating_add(seq(limits.targets, TRACK))
        .saturating_add(seq(limits.threats, TRACK))
        .saturating_add(deliver_from)
        .saturating_add(late)
}

// Every frame at the largest N fits the codec's payload limit (so the bound, not the codec,
// is what refuses a frame).
const _: () = assert!(max_radio_frame(MAX_AGENTS) < codec::MAX_PAYLOAD);
const _: () = assert!(MAX_REPORT_FRAME < codec::MAX_PAYLOAD);

/// Largest frame on a report service: an `AgentReport` or, once, the agent's `AgentFinal`.
pub const MAX_REPORT_FRAME: usize = {
    let (a, b) = (max_report(), max_final());
    if a > b {
        a
    } else {
        b
    }
};

/// An `AgentReport`: agent, tick, telemetry, next state (at any N up to [`MAX_AGENTS`]).
const fn max_report() -> usize {
    let n = MAX_AGENTS;
    // tick, t, id, 11 vectors, speed chi gamma n_x n_f mu h psi t_go t_go_hat threat_weight,
    // anchor, target, threat, peer, five flags
    let telemetry = U64 + F64 + agent(n) + 11 * VEC3 + 11 * F64 + opt_agent(n) + 3 * I32 + 5 * BOOL;
    let next = VEC3 + 3 * F64;
    HEADER_LEN + agent(n) + U64 + telemetry + next
}

/// An `AgentFinal` with the codec's most rejection causes of the longest label.
const fn max_final() -> usize {
    let cause = seq(codec::MAX_CAUSE_LEN, 1) + U64;
    // agent, seven latency summaries, causes, skipped, missing, lost wake-ups, Option<u64>
    // peak RSS, Option<(u64, u64)> CPU time
    HEADER_LEN
        + agent(MAX_AGENTS)
        + 7 * LATENCY
        + seq(codec::MAX_CAUSES, cause)
        + 3 * U64
        + (1 + U64)
        + (1 + 2 * U64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::AgentTick;
    use hawk_model::msg::{
        AgentFinal, AgentReport, CbbaTables, DecisionLatency, LatencyStats, Observation,
        PeerMessage, StateMsg, Telemetry, Track,
    };

    /// Values whose encodings are as long as the codec allows them to be.
    const BIG: f64 = -1.0e300;

    fn track(id: u32) -> Track {
        Track {
            id,
            pos: [BIG; 3],
            vel: [BIG; 3],
        }
    }

    fn worst_peer(n: usize) -> PeerMessage {
        let top = n as i32 - 1;
        PeerMessage {
            sender: top as u32,
            tick: u64::MAX,
            pos: [BIG; 3],
            vel: [BIG; 3],
            t_go: BIG,
            target: i32::MAX - 1,
            target_claim: BIG,
            cbba: CbbaTables {
                generation: u32::MAX,
                winners: vec![top; n],
                bids: vec![BIG; n],
                stamps: vec![BIG; n],
            },
        }
    }

    fn worst_tick(n: usize, limits: &TickLimits) -> AgentTick {
        let me = n as u32 - 1;
        let peers: Vec<u32> = (0..me).collect();
        let k = u64::MAX;
        let late = peers
            .iter()
            .flat_map(|&s| (0..limits.max_delay).rev().map(move |d| (s, k - 2 - d)))
            .collect();
        AgentTick {
            observation: Observation {
                tick: k,
                t: BIG,
                agent: me,
                targets: (0..limits.targets).map(|_| track(u32::MAX)).collect(),
                threats: (0..limits.threats).map(|_| track(u32::MAX)).collect(),
            },
            deliver_from: peers,
            late,
            stop: true,
        }
    }

    fn worst_report(n: usize) -> AgentReport {
        let agent = n as u32 - 1;
        AgentReport {
            agent,
            tick: u64::MAX,
            telemetry: Telemetry {
                tick: u64::MAX,
                t: BIG,
                id: agent,
                pos: [BIG; 3],
                vel: [BIG; 3],
                speed: BIG,
                chi: BIG,
                gamma: BIG,
                anchor: n as i32 - 1,
                target: i32::MAX - 1,
                target_pos: [BIG; 3],
                target_vel: [BIG; 3],
                anchor_pos: [BIG; 3],
                u_pn: [BIG; 3],
                u_pp: [BIG; 3],
                u_t: [BIG; 3],
                u_nom: [BIG; 3],
                u_safe: [BIG; 3],
                u: [BIG; 3],
                n_x: BIG,
                n_f: BIG,
                mu: BIG,
                h: BIG,
                psi: BIG,
                threat: i32::MAX - 1,
                threat_weight: BIG,
                peer: i32::MAX - 1,
                t_go: BIG,
                t_go_hat: BIG,
                safety_active: true,
                threat_active: true,
                peer_active: true,
                safety_saturated: true,
                cbba_converged: true,
            },
            next: StateMsg {
                pos: [BIG; 3],
                speed: BIG,
                chi: BIG,
                gamma: BIG,
            },
        }
    }

    fn worst_final(n: usize) -> AgentFinal {
        let stats = LatencyStats {
            count: u64::MAX,
            p50: 1.0e300,
            p90: 1.0e300,
            p99: 1.0e300,
            p999: 1.0e300,
            max: 1.0e300,
        };
        AgentFinal {
            agent: n as u32 - 1,
            timings: DecisionLatency {
                allocation: stats,
                selection: stats,
                guidance: stats,
                safety: stats,
                decide: stats,
                decide_cpu: stats,
                observe_to_publish: stats,
            },
            rejected: (0..codec::MAX_CAUSES)
                .map(|i| {
                    let mut label = "a".repeat(codec::MAX_CAUSE_LEN - 1);
                    label.push((b'a' + (i % 26) as u8) as char);
                    (label, u64::MAX)
                })
                .collect(),
            skipped_ticks: u64::MAX,
            missing_peers: u64::MAX,
            lost_wakeups: u64::MAX,
            peak_rss_kib: Some(u64::MAX),
            cpu: Some(hawk_model::msg::ProcessCpu {
                ns: u64::MAX,
                ticks: u64::MAX,
            }),
        }
    }

    fn len<M: codec::Wire>(msg: &M, n: usize) -> usize {
        codec::encode(msg, n)
            .expect("a valid worst case encodes")
            .len()
    }

    #[test]
    fn varint_lengths_match_bincode() {
        let config = bincode::config::standard();
        for v in crate::codec::tests::VARINT_EDGES {
            let bytes = bincode::encode_to_vec(v, config).unwrap();
            assert_eq!(bytes.len(), varint_len(v), "{v}");
        }
    }

    /// The bounds are reached exactly by the worst case (so they are tight), at the largest
    /// supported N and at the sizes hawk runs.
    #[test]
    fn worst_case_frames_fill_their_bounds() {
        for n in [2, 6, 64, 250, 251, MAX_AGENTS] {
            assert_eq!(len(&worst_peer(n), n), max_radio_frame(n), "radio, n = {n}");
            assert!(len(&worst_report(n), n) <= MAX_REPORT_FRAME);
            for limits in [
                TickLimits {
                    targets: n + 4,
                    threats: n,
                    max_delay: 0,
                },
                TickLimits {
                    targets: 300,
                    threats: 0,
                    max_delay: 3,
                },
            ] {
                // The agent's own id is the one missing from its peers': only the width of
                // the largest peer id can fall one varint step short.
                let tick = len(&worst_tick(n, &limits), n);
                let bound = max_tick_frame(n, &limits);
                let peer_ids = n - 1 + (limits.max_delay as usize) * (n - 1);
                assert!(tick <= bound, "tick, n = {n}: {tick} > {bound}");
                assert!(
                    bound - tick <= 2 * peer_ids,
                    "tick, n = {n}: {tick} ≪ {bound}"
                );
            }
        }
        assert_eq!(len(&worst_report(MAX_AGENTS), MAX_AGENTS), max_report());
        assert_eq!(len(&worst_final(MAX_AGENTS), MAX_AGENTS), max_final());
    }
}
