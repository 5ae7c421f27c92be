//! Codec properties: valid messages round-trip exactly; hostile bytes are rejected, never
//! panic, never allocate unboundedly.

use hawk_bus::codec::{self, CodecError, MessageKind, HEADER_LEN, MAX_PAYLOAD};
use hawk_bus::transport::AgentTick;
use hawk_model::msg::{
    AgentReport, CbbaTables, Observation, PeerMessage, StateMsg, Telemetry, Track,
};
use proptest::prelude::*;

const N: usize = 6;

fn f() -> impl Strategy<Value = f64> {
    -1e6..1e6f64
}

fn v3() -> impl Strategy<Value = [f64; 3]> {
    [f(), f(), f()]
}

fn track() -> impl Strategy<Value = Track> {
    (0..100u32, v3(), v3()).prop_map(|(id, pos, vel)| Track { id, pos, vel })
}

fn observation() -> impl Strategy<Value = Observation> {
    (
        0..1_000_000u64,
        0..N as u32,
        prop::collection::vec(track(), 0..20),
        prop::collection::vec(track(), 0..20),
    )
        .prop_map(|(tick, agent, targets, threats)| Observation {
            tick,
            t: tick as f64 * 0.05,
            agent,
            targets,
            threats,
        })
}

fn cbba() -> impl Strategy<Value = CbbaTables> {
    prop_oneof![
        Just(CbbaTables::default()),
        (
            any::<u32>(),
            prop::collection::vec(-1..N as i32, N),
            prop::collection::vec(f(), N),
            prop::collection::vec(f(), N),
        )
            .prop_map(|(generation, winners, bids, stamps)| CbbaTables {
                generation,
                winners,
                bids,
                stamps,
            }),
    ]
}

fn peer() -> impl Strategy<Value = PeerMessage> {
    (
        0..N as u32,
        any::<u64>(),
        v3(),
        v3(),
        f(),
        -1..16i32,
        f(),
        cbba(),
    )
        .prop_map(
            |(sender, tick, pos, vel, t_go, target, target_claim, cbba)| PeerMessage {
                sender,
                tick,
                pos,
                vel,
                t_go,
                target,
                target_claim,
                cbba,
            },
        )
}

fn report() -> impl Strategy<Value = AgentReport> {
    (
        0..N as u32,
        any::<u64>(),
        v3(),
        v3(),
        f(),
        -1..N as i32,
        any::<bool>(),
    )
        .prop_map(|(agent, tick, pos, u, x, anchor, flag)| AgentReport {
            agent,
            tick,
            telemetry: Telemetry {
                tick,
                t: x,
                id: agent,
                pos,
                u,
                speed: x,
                anchor,
                target: -1,
                threat: anchor,
                safety_active: flag,
                ..Default::default()
            },
            next: StateMsg {
                pos,
                speed: x,
                chi: 0.5,
                gamma: -0.1,
            },
        })
}

fn tick() -> impl Strategy<Value = AgentTick> {
    (
        observation(),
        prop::collection::btree_set(0..N as u32, 0..N),
        any::<bool>(),
    )
        .prop_map(|(observation, set, stop)| {
            let me = observation.agent;
            AgentTick {
                observation,
                deliver_from: set.into_iter().filter(|&s| s != me).collect(),
                late: vec![],
                stop,
            }
        })
}

/// Decoding arbitrary bytes as every kind must return, not panic.
fn decode_all(bytes: &[u8]) {
    let _ = codec::decode::<Observation>(bytes, N);
    let _ = codec::decode::<PeerMessage>(bytes, N);
    let _ = codec::decode::<AgentReport>(bytes, N);
    let _ = codec::decode::<AgentTick>(bytes, N);
}

/// `decode_into` must give exactly `decode`'s answer, whatever `place` held before (here a
/// valid message of the same kind with other contents: nothing of it may leak through).
fn into_agrees<M: codec::Wire + Clone + PartialEq + std::fmt::Debug>(bytes: &[u8], before: &M) {
    let mut place = before.clone();
    let into = codec::decode_into(bytes, N, &mut place);
    match (codec::decode::<M>(bytes, N), into) {
        (Ok(m), Ok(())) => assert_eq!(place, m),
        (Err(a), Err(b)) => assert_eq!(a, b),
        (a, b) => panic!("decode gave {a:?}, decode_into gave {b:?}"),
    }
}

fn header(kind: u8, len: u32) -> Vec<u8> {
    let mut h = b"HAWK".to_vec();
    h.extend_from_slice(&hawk_model::msg::PROTOCOL_VERSION.to_le_bytes());
    h.push(kind);
    h.extend_from_slice(&len.to_le_bytes());
    h
}

proptest! {
    #[test]
    fn observations_round_trip(m in observation()) {
        let bytes = codec::encode(&m, N).unwrap();
        prop_assert_eq!(codec::decode::<Observation>(&bytes, N).unwrap(), m);
    }

    #[test]
    fn peer_messages_round_trip(m in peer()) {
        let bytes = codec::encode(&m, N).unwrap();
        prop_assert_eq!(codec::decode::<PeerMessage>(&bytes, N).unwrap(), m);
    }

    #[test]
    fn reports_round_trip(m in report()) {
        let bytes = codec::encode(&m, N).unwrap();
        prop_assert_eq!(codec::decode::<AgentReport>(&bytes, N).unwrap(), m);
    }

    #[test]
    fn ticks_round_trip(m in tick()) {
        let bytes = codec::encode(&m, N).unwrap();
        prop_assert_eq!(codec::decode::<AgentTick>(&bytes, N).unwrap(), m);
    }

    #[test]
    fn decoding_into_a_used_value_gives_the_message(
        a in peer(), b in peer(), ta in tick(), tb in tick(), oa in observation(), ob in observation(),
        ra in report(), rb in report(),
    ) {
        for (bytes, before) in [(codec::encode(&a, N).unwrap(), &b), (codec::encode(&b, N).unwrap(), &a)] {
            let mut place = before.clone();
            codec::decode_into(&bytes, N, &mut place).unwrap();
            prop_assert_eq!(&place, &codec::decode::<PeerMessage>(&bytes, N).unwrap());
        }
        let mut place = tb.clone();
        codec::decode_into(&codec::encode(&ta, N).unwrap(), N, &mut place).unwrap();
        prop_assert_eq!(place, ta);
        let mut place = ob.clone();
        codec::decode_into(&codec::encode(&oa, N).unwrap(), N, &mut place).unwrap();
        prop_assert_eq!(place, oa);
        let mut place = rb.clone();
        codec::decode_into(&codec::encode(&ra, N).unwrap(), N, &mut place).unwrap();
        prop_assert_eq!(place, ra);
    }

    #[test]
    fn decode_into_rejects_exactly_what_decode_rejects(
        kind in 0u8..6,
        payload in prop::collection::vec(any::<u8>(), 0..512),
        p in peer(), t in tick(), r in report(),
    ) {
        let mut bytes = header(kind, payload.len() as u32);
        bytes.extend_from_slice(&payload);
        into_agrees(&bytes, &p);
        into_agrees(&bytes, &t);
        into_agrees(&bytes, &r);
    }

    #[test]
    fn decode_into_agrees_on_flipped_bits(
        m in peer(), t in tick(), pos in any::<prop::sample::Index>(), bit in 0..8u8, before in peer(),
    ) {
        let mut bytes = codec::encode(&m, N).unwrap();
        let at = pos.index(bytes.len());
        bytes[at] ^= 1 << bit;
        into_agrees(&bytes, &before);
        let mut bytes = codec::encode(&t, N).unwrap();
        let at = HEADER_LEN + pos.index(bytes.len() - HEADER_LEN);
        bytes[at] ^= 1 << bit;
        into_agrees(&bytes, &AgentTick::default());
    }

    #[test]
    fn frames_encoded_into_one_buffer_follow_each_other(a in peer(), r in report()) {
        let mut out = b"prefix".to_vec();
        codec::encode_into(&a, N, &mut out).unwrap();
        let mid = out.len();
        codec::encode_into(&r, N, &mut out).unwrap();
        prop_assert_eq!(&out[..6], b"prefix");
        let (fa, fr) = (codec::encode(&a, N).unwrap(), codec::encode(&r, N).unwrap());
        prop_assert_eq!(&out[6..mid], fa.as_slice());
        prop_assert_eq!(&out[mid..], fr.as_slice());
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        decode_all(&bytes);
    }

    #[test]
    fn random_payload_behind_a_valid_header_never_panics(
        kind in 0u8..6,
        payload in prop::collection::vec(any::<u8>(), 0..512),
    ) {
        let mut bytes = header(kind, payload.len() as u32);
        bytes.extend_from_slice(&payload);
        decode_all(&bytes);
    }

    #[test]
    fn every_truncation_is_rejected(m in peer(), cut in any::<prop::sample::Index>()) {
        let bytes = codec::encode(&m, N).unwrap();
        let at = cut.index(bytes.len());
        let err = codec::decode::<PeerMessage>(&bytes[..at], N).unwrap_err();
        let expected = if at < HEADER_LEN { "short_header" } else { "truncated" };
        prop_assert_eq!(err.label(), expected);
    }

    #[test]
    fn trailing_bytes_are_rejected(m in observation(), extra in prop::collection::vec(any::<u8>(), 1..16)) {
        let mut bytes = codec::encode(&m, N).unwrap();
        bytes.extend_from_slice(&extra);
        prop_assert_eq!(
            codec::decode::<Observation>(&bytes, N).unwrap_err(),
            CodecError::TrailingFrame { extra: extra.len() }
        );
    }

    #[test]
    fn flipped_header_bits_are_rejected(m in report(), bit in 0..(9 * 8usize)) {
        // Bytes 0..9 are magic, version and kind: any single flip there must be caught.
        let mut bytes = codec::encode(&m, N).unwrap();
        bytes[bit / 8] ^= 1 << (bit % 8);
        let err = codec::decode::<AgentReport>(&bytes, N).unwrap_err();
        let label = err.label();
        prop_assert!(
            matches!(label, "bad_magic" | "version" | "unknown_kind" | "wrong_kind"),
            "flip of bit {} gave {:?}", bit, err
        );
    }

    #[test]
    fn flipped_payload_bits_never_panic(m in tick(), pos in any::<prop::sample::Index>(), bit in 0..8u8) {
        let mut bytes = codec::encode(&m, N).unwrap();
        let at = HEADER_LEN + pos.index(bytes.len() - HEADER_LEN);
        bytes[at] ^= 1 << bit;
        // Either rejected or a (different but) valid message: never a panic, never a NaN.
        if let Ok(t) = codec::decode::<AgentTick>(&bytes, N) {
            prop_assert!(t.observation.t.is_finite());
            prop_assert!((t.observation.agent as usize) < N);
        }
    }
}

/// The point of `decode_into`: a frame no longer than the last one decoded reuses the value's
/// buffers instead of allocating new ones.
#[test]
fn decode_into_reuses_the_buffers() {
    let n = 6;
    let msg = |tick: u64| PeerMessage {
        sender: 2,
        tick,
        cbba: CbbaTables {
            generation: 1,
            winners: vec![0, 1, -1, 3, 4, 5],
            bids: vec![1.0; 6],
            stamps: vec![0.5; 6],
        },
        ..PeerMessage::default()
    };
    let mut place = codec::decode::<PeerMessage>(&codec::encode(&msg(1), n).unwrap(), n).unwrap();
    let ptrs = |m: &PeerMessage| {
        (
            m.cbba.winners.as_ptr(),
            m.cbba.bids.as_ptr(),
            m.cbba.stamps.as_ptr(),
        )
    };
    let before = ptrs(&place);
    codec::decode_into(&codec::encode(&msg(2), n).unwrap(), n, &mut place).unwrap();
    assert_eq!(place, msg(2));
    assert_eq!(ptrs(&place), before);

    let tick = AgentTick {
        observation: Observation {
            tick: 9,
            agent: 1,
            targets: vec![
                Track {
                    id: 3,
                    pos: [1.0; 3],
                    vel: [0.0; 3]
                };
                4
            ],
            ..Observation::default()
        },
        deliver_from: vec![0, 2, 5],
        late: vec![(3, 2)],
        stop: false,
    };
    let bytes = codec::encode(&tick, n).unwrap();
    let mut place = codec::decode::<AgentTick>(&bytes, n).unwrap();
    let before = (
        place.observation.targets.as_ptr(),
        place.deliver_from.as_ptr(),
        place.late.as_ptr(),
    );
    codec::decode_into(&bytes, n, &mut place).unwrap();
    assert_eq!(place, tick);
    assert_eq!(
        (
            place.observation.targets.as_ptr(),
            place.deliver_from.as_ptr(),
            place.late.as_ptr()
        ),
        before
    );
}

#[test]
fn huge_announced_length_is_rejected_before_reading() {
    let bytes = header(MessageKind::Observation as u8, u32::MAX);
    assert_eq!(
        codec::decode::<Observation>(&bytes, N).unwrap_err(),
        CodecError::Oversized {
            len: u32::MAX as usize
        }
    );
    let bytes = header(MessageKind::Observation as u8, MAX_PAYLOAD as u32 + 1);
    assert_eq!(
        codec::decode::<Observation>(&bytes, N).unwrap_err().label(),
        "oversized"
    );
}

#[test]
fn huge_inner_vector_length_does_not_allocate() {
    // A payload claiming a Vec of 2^62 tracks: bincode's size limit stops it.
    let mut payload = Vec::new();
    payload.push(5u8); // tick (varint)
    payload.extend_from_slice(&0.25f64.to_le_bytes()); // t
    payload.push(1u8); // agent
    payload.push(0xfd); // varint marker for u64
    payload.extend_from_slice(&(1u64 << 62).to_le_bytes());
    let mut bytes = header(MessageKind::Observation as u8, payload.len() as u32);
    bytes.extend_from_slice(&payload);
    assert!(codec::decode::<Observation>(&bytes, N).is_err());
}

#[test]
fn semantic_checks_reject_valid_bincode_with_bad_values() {
    let good = PeerMessage {
        sender: 2,
        tick: 1,
        pos: [0.0; 3],
        vel: [0.0; 3],
        t_go: 1.0,
        target: -1,
        target_claim: 0.0,
        cbba: CbbaTables {
            generation: 0,
            winners: vec![-1; N],
            bids: vec![0.0; N],
            stamps: vec![0.0; N],
        },
    };
    assert!(codec::encode(&good, N).is_ok());
    // Bypass encode's own validation by encoding for a larger run, then decode for N.
    let mut wide = good.clone();
    wide.sender = N as u32;
    wide.cbba.winners = vec![-1; N + 1];
    wide.cbba.bids = vec![0.0; N + 1];
    wide.cbba.stamps = vec![0.0; N + 1];
    let bytes = codec::encode(&wide, N + 1).unwrap();
    assert_eq!(
        codec::decode::<PeerMessage>(&bytes, N).unwrap_err().label(),
        "out_of_range"
    );
    let mut short = good.clone();
    short.cbba.bids.pop();
    assert_eq!(codec::encode(&short, N).unwrap_err().label(), "length");
    let mut nan = good;
    nan.t_go = f64::INFINITY;
    assert_eq!(codec::encode(&nan, N).unwrap_err().label(), "non_finite");
}
