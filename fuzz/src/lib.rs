//! What the `decode` fuzz target does with one input, shared by the libFuzzer target and the
//! stable replay binary.
//!
//! Input layout: byte 0 picks the run size `n_agents` (1..=64); byte 1 bit 0 picks the mode —
//! clear: the rest is a raw frame (header checks under attack); set: byte 2 picks a message
//! kind and the rest is a payload wrapped in a valid header, so the fuzzer reaches the payload
//! decoder and the semantic validation instead of dying on the magic. Every frame goes through
//! [`split_frame`] and `decode::<M>` for every message kind. A frame that decodes must encode
//! again and decode to the same message (no accepted value the encoder would refuse).

use hawk_bus::codec::{decode, encode, split_frame, Wire, HEADER_LEN, MAGIC};
use hawk_model::msg::{AgentReport, AgentTick, Observation, PeerMessage, PROTOCOL_VERSION};
use std::fmt::Debug;

fn round_trip<M: Wire + PartialEq + Debug>(frame: &[u8], n_agents: usize) {
    if let Ok(m) = decode::<M>(frame, n_agents) {
        let again = encode(&m, n_agents).expect("a decoded message encodes");
        assert_eq!(
            decode::<M>(&again, n_agents).expect("re-encoded frame decodes"),
            m
        );
    }
}

/// A valid header for `kind` in front of `payload`.
pub fn framed(kind: u8, payload: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(HEADER_LEN + payload.len());
    f.extend_from_slice(&MAGIC);
    f.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    f.push(kind);
    f.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    f.extend_from_slice(payload);
    f
}

/// One fuzz input; panics only on a decoder bug.
pub fn decode_all(data: &[u8]) {
    let Some((&n, rest)) = data.split_first() else {
        return;
    };
    let n_agents = 1 + n as usize % 64;
    let frame = match rest.split_first() {
        Some((&mode, rest)) if mode & 1 == 1 => match rest.split_first() {
            Some((&kind, payload)) => framed(1 + kind % 4, payload),
            None => return,
        },
        _ => rest.to_vec(),
    };
    let _ = split_frame(&frame);
    round_trip::<Observation>(&frame, n_agents);
    round_trip::<PeerMessage>(&frame, n_agents);
    round_trip::<AgentReport>(&frame, n_agents);
    round_trip::<AgentTick>(&frame, n_agents);
}
