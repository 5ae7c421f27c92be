//! Hostile bytes into a live lockstep run over iceoryx2 (the world and every agent a thread
//! with its own node, as separate processes would be): one agent (`HOSTILE`) is compromised
//! and, besides its own correct frames, publishes malformed, oversized, mislabelled and
//! forged frames on its own report and radio services; rogue ports try to join the run. Each
//! bad frame is rejected and counted under its cause (the world's [`WorldStats`], every
//! receiver's [`AgentStats`]), and every tick's reports and deliveries are exactly those of a
//! clean run.
//!
//! Why the schedule below: every subscriber keeps 2 samples (safe overflow). One junk report
//! per tick before the real one always fits (the world drains everything before it publishes
//! the next tick), so every junk report is counted. On the radio a peer drains at its own
//! pace within the tick, so around a junk peer frame at tick k the hostile agent pauses before
//! sending at k (its peers take its message of k−1 first) and at k+1 (they take the junk and
//! its message of k) — otherwise the junk could push one of its own messages out of a queue.
//! A receiver drains a peer's radio only on ticks that deliver from it, so it reads (and
//! counts) the junk of tick k exactly when tick k+1 delivers from the hostile agent; else the
//! hostile agent's message of k+1 pushes the junk out unread, and it can do no harm.

use crate::common;

use common::{peer_message, report};

use hawk_bus::codec::{self, CodecError, HEADER_LEN, MAGIC};
use hawk_bus::ipc::{self, AgentStats, MAX_REPORT_FRAME};
use hawk_bus::run::{OwnService, RunId};
use hawk_bus::transport::{AgentPort, AgentTick, WorldPort};
use hawk_model::msg::{AgentReport, Observation, PeerMessage, Track};
use std::collections::BTreeMap;
use std::time::Duration;

const N: usize = 4;
const HOSTILE: u32 = 2;
const TICKS: u64 = 40;
const WAIT: Duration = Duration::from_secs(20);
const PAUSE: Duration = Duration::from_millis(300);

fn deliver_from(tick: u64, receiver: u32) -> Vec<u32> {
    (0..N as u32)
        .filter(|&s| {
            s != receiver && tick > 0 && !(tick + u64::from(s + receiver)).is_multiple_of(3)
        })
        .collect()
}

fn observation(tick: u64, agent: u32) -> Observation {
    Observation {
        tick,
        t: tick as f64 * 0.1,
        agent,
        targets: vec![Track {
            id: 0,
            pos: [tick as f64, 1.0, -100.0],
            vel: [10.0, 0.0, 0.0],
        }],
        threats: vec![],
    }
}

/// A header (magic, `version`, `kind`, `len`) in front of `payload`.
fn header(version: u32, kind: u8, len: u32, payload: &[u8]) -> Vec<u8> {
    let mut f = MAGIC.to_vec();
    f.extend_from_slice(&version.to_le_bytes());
    f.push(kind);
    f.extend_from_slice(&len.to_le_bytes());
    f.extend_from_slice(payload);
    f
}

/// `frame` with the first occurrence of the f64 `marker` replaced by NaN: a value the
/// encoder refuses to write, forged after encoding.
fn with_nan(mut frame: Vec<u8>, marker: f64) -> Vec<u8> {
    let m = marker.to_le_bytes();
    let at = frame
        .windows(8)
        .position(|w| w == m)
        .expect("marker in frame");
    frame[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    frame
}

/// The junk report of tick `k` (one per tick while the list lasts) and the cause the world
/// must count it under; `None` for a stale report (counted as `stale_reports`).
fn junk_report(k: u64) -> Option<(Vec<u8>, Option<&'static str>)> {
    let good = codec::encode(&report(k, HOSTILE), N).unwrap();
    let version = hawk_model::msg::PROTOCOL_VERSION;
    let j = match k {
        0 => (vec![0xde; 64], Some("bad_magic")),
        1 => (b"HAW".to_vec(), Some("short_header")),
        2 => (header(version + 7, 3, 0, &[]), Some("version")),
        3 => (header(version, 99, 0, &[]), Some("unknown_kind")),
        // A header announcing more than any frame may carry (1 MiB), on 4 bytes.
        4 => (
            header(version, 3, codec::MAX_PAYLOAD as u32 + 1, &[0; 4]),
            Some("oversized"),
        ),
        5 => (good[..good.len() - 1].to_vec(), Some("truncated")),
        6 => ([good.clone(), vec![0]].concat(), Some("trailing_frame")),
        7 => (
            codec::encode(&peer_message(k, HOSTILE), N).unwrap(),
            Some("wrong_kind"),
        ),
        8 => (header(version, 3, 6, &[0xff; 6]), Some("payload")),
        // "From" another agent: a well-formed report naming agent 0, on the hostile one's
        // own service.
        9 => (codec::encode(&report(k, 0), N).unwrap(), Some("impostor")),
        10 => {
            let mut r = report(k, HOSTILE);
            r.telemetry.t = 4242.4242;
            let f = codec::encode(&r, N).unwrap();
            (with_nan(f, 4242.4242), Some("non_finite"))
        }
        11 => (
            codec::encode(&report(k + 5, HOSTILE), N).unwrap(),
            Some("future_tick"),
        ),
        12 => (codec::encode(&report(k - 1, HOSTILE), N).unwrap(), None),
        // A report whose `agent` is not an agent of the run at all.
        13 => {
            let mut r = report(k, HOSTILE);
            r.agent = 7;
            r.telemetry.id = 7;
            let mut payload = codec::encode(&r, 8).unwrap();
            payload.drain(..HEADER_LEN);
            (header(version, 3, payload.len() as u32, &payload), None)
        }
        _ => return None,
    };
    Some(j)
}

/// The junk peer frame of tick `k` (even ticks only) and the cause every receiver counts.
fn junk_peer(k: u64) -> Option<(Vec<u8>, &'static str)> {
    let j = match k {
        // A well-formed peer message claiming to come from agent 0.
        0 => (codec::encode(&peer_message(k, 0), N).unwrap(), "impostor"),
        2 => (vec![0x55; 100], "bad_magic"),
        // (A report would not fit: radio samples hold exactly the largest peer message.)
        4 => (
            codec::encode(&observation(k, HOSTILE), N).unwrap(),
            "wrong_kind",
        ),
        // A NaN inside a frame with a valid header, sent before the agent's real message of
        // the same tick: receivers file frames by tick undecoded (only delivered frames are
        // decoded), the real one supersedes it, and the superseded one counts as a duplicate.
        6 => {
            let mut m = peer_message(k, HOSTILE);
            m.t_go = 777.125;
            (
                with_nan(codec::encode(&m, N).unwrap(), 777.125),
                "duplicate",
            )
        }
        _ => return None,
    };
    Some(j)
}

fn count(map: &mut BTreeMap<String, u64>, label: &str) {
    *map.entry(label.to_string()).or_default() += 1;
}

/// A well-behaved agent: checks that every tick and inbox is exactly the clean run's.
fn honest(run: RunId, id: u32) -> AgentStats {
    let mut port = ipc::agent_port(&run, id, N).expect("agent port");
    loop {
        let (tick, inbox) = port.next(WAIT).expect("tick");
        let k = tick.observation.tick;
        assert_eq!(tick.observation, observation(k, id));
        let expected: Vec<PeerMessage> = deliver_from(k, id)
            .iter()
            .map(|&s| peer_message(k - 1, s))
            .collect();
        assert_eq!(inbox, expected, "agent {id} tick {k}: {:?}", port.stats());
        port.send(&report(k, id), &peer_message(k, id))
            .expect("send");
        if tick.stop {
            return port.stats().clone();
        }
    }
}

/// The compromised agent: its own traffic is correct, plus the junk of the schedule.
fn hostile(run: RunId) -> AgentStats {
    let id = HOSTILE;
    let mut port = ipc::agent_port(&run, id, N).expect("agent port");
    loop {
        let (tick, inbox) = port.next(WAIT).expect("tick");
        let k = tick.observation.tick;
        let expected: Vec<PeerMessage> = deliver_from(k, id)
            .iter()
            .map(|&s| peer_message(k - 1, s))
            .collect();
        assert_eq!(inbox, expected, "hostile agent tick {k}");
        if junk_peer(k).is_some() || (k > 0 && junk_peer(k - 1).is_some()) {
            std::thread::sleep(PAUSE);
        }
        if let Some((frame, _)) = junk_peer(k) {
            port.send_raw(OwnService::Radio, &frame).expect("raw radio");
        }
        if let Some((frame, _)) = junk_report(k) {
            port.send_raw(OwnService::Report, &frame)
                .expect("raw report");
        }
        // Bigger than the service's samples: refused before it reaches shared memory.
        assert!(port
            .send_raw(OwnService::Report, &vec![0; MAX_REPORT_FRAME + 1])
            .is_err());
        assert!(port
            .send_raw(OwnService::Radio, &vec![0; ipc::max_radio_frame(N) + 1])
            .is_err());
        port.send(&report(k, id), &peer_message(k, id))
            .expect("send");
        if tick.stop {
            return port.stats().clone();
        }
    }
}

#[test]
fn hostile_frames_are_rejected_counted_and_change_nothing() {
    let run = RunId::unique("hostile");
    let mut world = ipc::world_port(&run, N).expect("world port");
    let agents: Vec<_> = (0..N as u32)
        .map(|id| {
            let run = run.clone();
            std::thread::spawn(move || {
                if id == HOSTILE {
                    hostile(run)
                } else {
                    honest(run, id)
                }
            })
        })
        .collect();
    let all: Vec<u32> = (0..N as u32).collect();
    for k in 0..TICKS {
        let ticks: Vec<AgentTick> = all
            .iter()
            .map(|&i| AgentTick {
                observation: observation(k, i),
                deliver_from: deliver_from(k, i),
                late: vec![],
                stop: k + 1 == TICKS,
            })
            .collect();
        world.publish(&ticks).expect("publish");
        if k == 3 {
            // Rogue ports mid-run: a second agent HOSTILE and a second world cannot join.
            assert!(ipc::agent_port(&run, HOSTILE, N).is_err());
            assert!(ipc::agent_port(&run, 0, N).is_err());
            assert!(ipc::world_port(&run, N).is_err());
        }
        let reports = world.collect(k, &all, WAIT).expect("collect");
        let expected: Vec<AgentReport> = all.iter().map(|&i| report(k, i)).collect();
        assert_eq!(reports, expected, "tick {k}: {:?}", world.stats());
    }
    let stats: Vec<AgentStats> = agents
        .into_iter()
        .map(|a| a.join().expect("agent thread"))
        .collect();

    // The world counted every junk report under its cause.
    let mut want: BTreeMap<String, u64> = BTreeMap::new();
    let mut stale = 0;
    for k in 0..TICKS {
        match junk_report(k) {
            Some((_, Some(label))) => count(&mut want, label),
            Some((frame, None)) => match codec::decode::<AgentReport>(&frame, N) {
                Ok(_) => stale += 1,
                Err(e) => count(&mut want, CodecError::label(&e)),
            },
            None => {}
        }
    }
    let got: BTreeMap<String, u64> = world
        .stats()
        .rejected
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    assert_eq!(got, want);
    assert!(want.len() >= 12, "{want:?}");
    assert_eq!(world.stats().stale_reports, stale);
    assert_eq!(world.stats().missed, 0);

    // Every other agent counted each junk peer frame it read once (those of the ticks before
    // one that delivers from the hostile agent); the hostile one saw nothing bad.
    let peer_want = |id: u32| {
        let mut want: BTreeMap<String, u64> = BTreeMap::new();
        for k in 0..TICKS {
            if let Some((_, label)) = junk_peer(k) {
                if deliver_from(k + 1, id).contains(&HOSTILE) {
                    count(&mut want, label);
                }
            }
        }
        want
    };
    let read_somewhere: std::collections::BTreeSet<String> = (0..N as u32)
        .filter(|&id| id != HOSTILE)
        .flat_map(|id| peer_want(id).into_keys())
        .collect();
    assert_eq!(
        read_somewhere.len(),
        4,
        "every kind of junk is read by some agent"
    );
    for (id, s) in stats.iter().enumerate() {
        let got: BTreeMap<String, u64> = s
            .rejected
            .iter()
            .map(|(k, v)| (k.to_string(), *v))
            .collect();
        if id as u32 == HOSTILE {
            assert!(got.is_empty(), "{got:?}");
        } else {
            assert_eq!(got, peer_want(id as u32), "agent {id}");
        }
        assert_eq!((s.missing_peers, s.skipped_ticks), (0, 0), "agent {id}");
    }
    drop(world);
    let report = ipc::remove_run(&run).expect("remove run");
    assert_eq!(report.alive, 0);
    assert!(ipc::leftover_files(&run).unwrap().is_empty());
}
