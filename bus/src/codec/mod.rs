//! The wire codec of the messages the processes exchange.
//!
//! A frame is a fixed 13-byte header followed by a bincode 2 payload (serde, standard config,
//! size-limited):
//!
//! | bytes | field |
//! |---|---|
//! | 0..4 | magic `b"HAWK"` |
//! | 4..8 | protocol version, u32 little endian ([`PROTOCOL_VERSION`]) |
//! | 8 | message kind ([`MessageKind`]) |
//! | 9..13 | payload length, u32 little endian |
//!
//! Bytes arriving over shared memory come from another process and are treated as hostile:
//! decoding checks the header, the exact frame length and the payload bound before it lets
//! bincode allocate anything, and then checks that the value makes sense for a run of
//! `n_agents` UAVs (finite floats, ids in range, consistent vector lengths). Every failure is a
//! distinct [`CodecError`] variant so a caller can count rejections by cause
//! ([`CodecError::label`]). Encoding validates too, so a process never puts a NaN on the wire.

use crate::transport::AgentTick;
use hawk_model::msg::{
    AgentFinal, AgentReport, CbbaTables, LatencyStats, Observation, PeerMessage, StateMsg,
    Telemetry, Track, PROTOCOL_VERSION,
};
use serde::{Deserialize, Serialize};

mod direct;

/// First four bytes of every frame.
pub const MAGIC: [u8; 4] = *b"HAWK";
/// Header length in bytes.
pub const HEADER_LEN: usize = 13;
/// Largest payload accepted (and produced). Generous: a CBBA table at N = 1000 is ~24 kB.
pub const MAX_PAYLOAD: usize = 1 << 20;

/// bincode's own limit, so a hostile length prefix inside the payload (a `Vec` claiming 2^60
/// elements) fails instead of allocating.
fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_PAYLOAD>()
}

/// What a frame carries (byte 8 of the header).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum MessageKind {
    /// An observation alone (tests and tools; the runtime sends it inside a tick).
    Observation = 1,
    /// A UAV's broadcast to its peers: CBBA tables, t_go, own state.
    PeerMessage = 2,
    /// A UAV's answer to a tick: its new state and telemetry.
    AgentReport = 3,
    /// The world's tick for one agent: observation and the radio's delivery list.
    AgentTick = 4,
    /// An agent's end-of-run account.
    AgentFinal = 5,
}

impl MessageKind {
    fn from_byte(b: u8) -> Option<Self> {
        match b {
            1 => Some(Self::Observation),
            2 => Some(Self::PeerMessage),
            3 => Some(Self::AgentReport),
            4 => Some(Self::AgentTick),
            5 => Some(Self::AgentFinal),
            _ => None,
        }
    }
}

/// Why bytes were rejected (or a message could not be encoded). Each variant's message names
/// its fields; [`CodecError::label`] is its counter name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
// The fields are the numbers the messages print; a doc line on each would repeat them.
#[allow(missing_docs)]
pub enum CodecError {
    #[error("frame of {got} bytes is shorter than the {HEADER_LEN}-byte header")]
    ShortHeader { got: usize },
    #[error("bad magic {found:?}")]
    BadMagic { found: [u8; 4] },
    #[error("protocol version {found}, this build speaks {PROTOCOL_VERSION}")]
    Version { found: u32 },
    #[error("unknown message kind {0}")]
    UnknownKind(u8),
    #[error("expected a {expected:?} frame, got {found:?}")]
    WrongKind {
        expected: MessageKind,
        found: MessageKind,
    },
    #[error("payload length {len} exceeds the limit {MAX_PAYLOAD}")]
    Oversized { len: usize },
    #[error("frame truncated: header announces {announced} payload bytes, {got} present")]
    Truncated { announced: usize, got: usize },
    #[error("{extra} bytes after the announced payload")]
    TrailingFrame { extra: usize },
    #[error("payload does not decode: {0}")]
    Payload(String),
    #[error("payload decoded with {extra} bytes unused")]
    TrailingPayload { extra: usize },
    #[error("cannot encode: {0}")]
    Encode(String),
    #[error("{field} is not finite")]
    NonFinite { field: &'static str },
    #[error("{field} = {value} out of range (allowed {min}..{max})")]
    OutOfRange {
        field: &'static str,
        value: i64,
        min: i64,
        max: i64,
    },
    #[error("{field} has length {found}, expected {expected}")]
    Length {
        field: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("{field} disagrees with {other}")]
    Inconsistent {
        field: &'static str,
        other: &'static str,
    },
    #[error("deliver_from is not strictly ascending or lists the receiver itself")]
    DeliverFrom,
    #[error("late is not strictly ascending by (sender, tick), lists the receiver itself, or a message not older than the previous tick")]
    Late,
}

impl CodecError {
    /// A stable short name per variant, for rejection counters.
    pub fn label(&self) -> &'static str {
        match self {
            Self::ShortHeader { .. } => "short_header",
            Self::BadMagic { .. } => "bad_magic",
            Self::Version { .. } => "version",
            Self::UnknownKind(_) => "unknown_kind",
            Self::WrongKind { .. } => "wrong_kind",
            Self::Oversized { .. } => "oversized",
            Self::Truncated { .. } => "truncated",
            Self::TrailingFrame { .. } => "trailing_frame",
            Self::Payload(_) => "payload",
            Self::TrailingPayload { .. } => "trailing_payload",
            Self::Encode(_) => "encode",
            Self::NonFinite { .. } => "non_finite",
            Self::OutOfRange { .. } => "out_of_range",
            Self::Length { .. } => "length",
            Self::Inconsistent { .. } => "inconsistent",
            Self::DeliverFrom => "deliver_from",
            Self::Late => "late",
        }
    }
}

/// A message that has a frame on the wire.
///
/// `n_agents` is the run's UAV count: ids (agents, anchors = one per UAV, CBBA winners) must be
/// below it.
pub trait Wire: Sized {
    /// The kind byte of this message's frames.
    const KIND: MessageKind;
    /// Semantic sanity of a value for a run of `n_agents` UAVs.
    fn validate(&self, n_agents: usize) -> Result<(), CodecError>;
    /// Append the payload to `out`.
    #[doc(hidden)]
    fn encode_payload_into(&self, out: &mut Vec<u8>) -> Result<(), CodecError>;
    #[doc(hidden)]
    fn decode_payload(bytes: &[u8]) -> Result<Self, CodecError>;
    /// [`Wire::decode_payload`] into `place`, reusing the allocations of its vectors. On an
    /// error `place` holds some valid but meaningless value.
    #[doc(hidden)]
    fn decode_payload_into(bytes: &[u8], place: &mut Self) -> Result<(), CodecError> {
        *place = Self::decode_payload(bytes)?;
        Ok(())
    }
}

/// Validate `msg` and append its frame to `out`. The payload is encoded in place behind the
/// header (no intermediate buffer: with `out` reused, a hot path allocates nothing); on an
/// error `out` is left as it was.
pub fn encode_into<M: Wire>(msg: &M, n_agents: usize, out: &mut Vec<u8>) -> Result<(), CodecError> {
    msg.validate(n_agents)?;
    let start = out.len();
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    out.push(M::KIND as u8);
    out.extend_from_slice(&[0; 4]);
    if let Err(e) = msg.encode_payload_into(out) {
        out.truncate(start);
        return Err(e);
    }
    let len = out.len() - start - HEADER_LEN;
    if len > MAX_PAYLOAD {
        out.truncate(start);
        return Err(CodecError::Oversized { len });
    }
    // Fits: len <= MAX_PAYLOAD < u32::MAX.
    out[start + 9..start + HEADER_LEN].copy_from_slice(&(len as u32).to_le_bytes());
    Ok(())
}

/// Validate `msg` and return its frame.
pub fn encode<M: Wire>(msg: &M, n_agents: usize) -> Result<Vec<u8>, CodecError> {
    let mut out = Vec::new();
    encode_into(msg, n_agents, &mut out)?;
    Ok(out)
}

/// Check a frame's header and length; returns its kind and payload.
pub fn split_frame(bytes: &[u8]) -> Result<(MessageKind, &[u8]), CodecError> {
    if bytes.len() < HEADER_LEN {
        return Err(CodecError::ShortHeader { got: bytes.len() });
    }
    let (header, payload) = bytes.split_at(HEADER_LEN);
    let magic: [u8; 4] = [header[0], header[1], header[2], header[3]];
    if magic != MAGIC {
        return Err(CodecError::BadMagic { found: magic });
    }
    let version = u32::from_le_bytes([header[4], header[5], header[6], header[7]]);
    if version != PROTOCOL_VERSION {
        return Err(CodecError::Version { found: version });
    }
    let kind = MessageKind::from_byte(header[8]).ok_or(CodecError::UnknownKind(header[8]))?;
    let len = u32::from_le_bytes([header[9], header[10], header[11], header[12]]) as usize;
    if len > MAX_PAYLOAD {
        return Err(CodecError::Oversized { len });
    }
    match payload.len().cmp(&len) {
        std::cmp::Ordering::Less => Err(CodecError::Truncated {
            announced: len,
            got: payload.len(),
        }),
        std::cmp::Ordering::Greater => Err(CodecError::TrailingFrame {
            extra: payload.len() - len,
        }),
        std::cmp::Ordering::Equal => Ok((kind, payload)),
    }
}

/// The payload of a frame of `kind` ([`split_frame`]'s checks, then the kind's).
fn payload_of(bytes: &[u8], kind: MessageKind) -> Result<&[u8], CodecError> {
    let (found, payload) = split_frame(bytes)?;
    if found != kind {
        return Err(CodecError::WrongKind {
            expected: kind,
            found,
        });
    }
    Ok(payload)
}

/// Decode and validate one frame of type `M`.
pub fn decode<M: Wire>(bytes: &[u8], n_agents: usize) -> Result<M, CodecError> {
    let payload = payload_of(bytes, M::KIND)?;
    let msg = M::decode_payload(payload)?;
    msg.validate(n_agents)?;
    Ok(msg)
}

/// [`decode`] into `place`, reusing the allocations of its vectors: the same checks, the
/// same errors. On an error `place` holds some valid but meaningless value — never use it.
pub fn decode_into<M: Wire>(
    bytes: &[u8],
    n_agents: usize,
    place: &mut M,
) -> Result<(), CodecError> {
    let payload = payload_of(bytes, M::KIND)?;
    M::decode_payload_into(payload, place)?;
    place.validate(n_agents)
}

/// The sender and tick of a peer-message frame, read from the header and the first two
/// payload fields only (bincode encodes fields in order), so a receiver can file a frame by
/// tick and decode — allocate, validate — only the frames the radio actually delivers.
/// The full frame is still checked by [`decode`] before anything uses it.
pub fn peek_peer(bytes: &[u8]) -> Result<(u32, u64), CodecError> {
    peek_sender_tick(bytes, MessageKind::PeerMessage)
}

/// The agent and tick of a report frame, read as [`peek_peer`] reads a peer message's: what
/// the world needs to drop a report older than the tick it collects without decoding it.
pub fn peek_report(bytes: &[u8]) -> Result<(u32, u64), CodecError> {
    peek_sender_tick(bytes, MessageKind::AgentReport)
}

fn peek_sender_tick(bytes: &[u8], kind: MessageKind) -> Result<(u32, u64), CodecError> {
    let payload = payload_of(bytes, kind)?;
    let ((sender, tick), _) = bincode::serde::decode_from_slice::<(u32, u64), _>(payload, config())
        .map_err(|e| CodecError::Payload(e.to_string()))?;
    Ok((sender, tick))
}

fn encode_serde_into<T: Serialize>(value: &T, out: &mut Vec<u8>) -> Result<(), CodecError> {
    bincode::serde::encode_into_std_write(value, out, config())
        .map(|_| ())
        .map_err(|e| CodecError::Encode(e.to_string()))
}

fn decode_serde<T: for<'de> Deserialize<'de>>(bytes: &[u8]) -> Result<T, CodecError> {
    let (value, used) = bincode::serde::decode_from_slice::<T, _>(bytes, config())
        .map_err(|e| CodecError::Payload(e.to_string()))?;
    all_used(bytes, used)?;
    Ok(value)
}

/// Deserializes into an existing value (serde's `deserialize_in_place`, which the derives
/// generate with serde_derive's `deserialize_in_place` feature): a `Vec` keeps its buffer
/// and is refilled, so decoding a frame of no more elements than the last allocates nothing.
struct InPlace<'a, T>(&'a mut T);

impl<'de, T: Deserialize<'de>> serde::de::DeserializeSeed<'de> for InPlace<'_, T> {
    type Value = ();

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        T::deserialize_in_place(d, self.0)
    }
}

/// A payload's decode used every byte of it: what is left over is refused, not ignored.
fn all_used(bytes: &[u8], used: usize) -> Result<(), CodecError> {
    match bytes.len() - used {
        0 => Ok(()),
        extra => Err(CodecError::TrailingPayload { extra }),
    }
}

fn decode_serde_into<T: for<'de> Deserialize<'de>>(
    bytes: &[u8],
    place: &mut T,
) -> Result<(), CodecError> {
    let ((), used) = bincode::serde::seed_decode_from_slice(InPlace(place), bytes, config())
        .map_err(|e| CodecError::Payload(e.to_string()))?;
    all_used(bytes, used)
}

fn finite(field: &'static str, x: f64) -> Result<(), CodecError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(CodecError::NonFinite { field })
    }
}

fn finite3(field: &'static str, v: &[f64; 3]) -> Result<(), CodecError> {
    v.iter().try_for_each(|&x| finite(field, x))
}

/// `value` in `min..max` (max exclusive).
fn in_range(field: &'static str, value: i64, min: i64, max: i64) -> Result<(), CodecError> {
    if (min..max).contains(&value) {
        Ok(())
    } else {
        Err(CodecError::OutOfRange {
            field,
            value,
            min,
            max,
        })
    }
}

fn agent_id(field: &'static str, id: u32, n_agents: usize) -> Result<(), CodecError> {
    in_range(field, i64::from(id), 0, n_agents as i64)
}

/// An optional id: −1 (none) or `0..max`.
fn opt_id(field: &'static str, id: i32, max: usize) -> Result<(), CodecError> {
    in_range(field, i64::from(id), -1, max as i64)
}

fn track(field: &'static str, t: &Track) -> Result<(), CodecError> {
    finite3(field, &t.pos)?;
    finite3(field, &t.vel)
}

fn state(s: &StateMsg) -> Result<(), CodecError> {
    finite3("next.pos", &s.pos)?;
    finite("next.speed", s.speed)?;
    finite("next.chi", s.chi)?;
    finite("next.gamma", s.gamma)
}

/// CBBA tables: one winner and one bid per task, one stamp per agent. The paper puts one
/// anchor (task) per UAV, so both lengths are `n_agents`; an agent that has not built its
/// tables yet sends them empty, which is accepted.
fn cbba(c: &CbbaTables, n_agents: usize) -> Result<(), CodecError> {
    if c.winners.len() != c.bids.len() {
        return Err(CodecError::Length {
            field: "cbba.bids",
            expected: c.winners.len(),
            found: c.bids.len(),
        });
    }
    // One anchor per agent still alive: a re-plan over survivors has fewer anchors than agents.
    if c.winners.len() > n_agents {
        return Err(CodecError::Length {
            field: "cbba.winners",
            expected: n_agents,
            found: c.winners.len(),
        });
    }
    if !c.stamps.is_empty() && c.stamps.len() != n_agents {
        return Err(CodecError::Length {
            field: "cbba.stamps",
            expected: n_agents,
            found: c.stamps.len(),
        });
    }
    // Checked whole first, without an exit per element (so it compiles to vector code: these
    // are the longest vectors an agent validates, N wide, every delivered message), and only
    // on a failure again element by element for the first offender's error.
    let n = n_agents as i64;
    if !all_of(&c.winners, |&w| (-1..n).contains(&i64::from(w))) {
        c.winners
            .iter()
            .try_for_each(|&w| opt_id("cbba.winners", w, n_agents))?;
    }
    if !all_of(&c.bids, |b| b.is_finite()) {
        c.bids.iter().try_for_each(|&b| finite("cbba.bids", b))?;
    }
    if !all_of(&c.stamps, |s| s.is_finite()) {
        c.stamps
            .iter()
            .try_for_each(|&s| finite("cbba.stamps", s))?;
    }
    Ok(())
}

/// Whether `ok` holds for every element, looking at all of them.
fn all_of<T>(xs: &[T], ok: impl Fn(&T) -> bool) -> bool {
    xs.iter().fold(true, |all, x| all & ok(x))
}

fn telemetry(t: &Telemetry, n_agents: usize) -> Result<(), CodecError> {
    finite("telemetry.t", t.t)?;
    for (field, v) in [
        ("telemetry.pos", &t.pos),
        ("telemetry.vel", &t.vel),
        ("telemetry.target_pos", &t.target_pos),
        ("telemetry.target_vel", &t.target_vel),
        ("telemetry.anchor_pos", &t.anchor_pos),
        ("telemetry.u_pn", &t.u_pn),
        ("telemetry.u_pp", &t.u_pp),
        ("telemetry.u_t", &t.u_t),
        ("telemetry.u_nom", &t.u_nom),
        ("telemetry.u_safe", &t.u_safe),
        ("telemetry.u", &t.u),
    ] {
        finite3(field, v)?;
    }
    for (field, x) in [
        ("telemetry.speed", t.speed),
        ("telemetry.chi", t.chi),
        ("telemetry.gamma", t.gamma),
        ("telemetry.n_x", t.n_x),
        ("telemetry.n_f", t.n_f),
        ("telemetry.mu", t.mu),
        ("telemetry.h", t.h),
        ("telemetry.psi", t.psi),
        ("telemetry.t_go", t.t_go),
        ("telemetry.t_go_hat", t.t_go_hat),
    ] {
        finite(field, x)?;
    }
    opt_id("telemetry.anchor", t.anchor, n_agents)?;
    // Target and threat ids are bounded by the scenario, which the codec does not know.
    opt_id("telemetry.target", t.target, i32::MAX as usize)?;
    opt_id("telemetry.threat", t.threat, i32::MAX as usize)
}

impl Wire for Observation {
    const KIND: MessageKind = MessageKind::Observation;

    fn validate(&self, n_agents: usize) -> Result<(), CodecError> {
        finite("observation.t", self.t)?;
        agent_id("observation.agent", self.agent, n_agents)?;
        self.targets
            .iter()
            .try_for_each(|t| track("observation.targets", t))?;
        self.threats
            .iter()
            .try_for_each(|t| track("observation.threats", t))
    }

    fn encode_payload_into(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        encode_serde_into(self, out)
    }

    fn decode_payload(bytes: &[u8]) -> Result<Self, CodecError> {
        decode_serde(bytes)
    }

    fn decode_payload_into(bytes: &[u8], place: &mut Self) -> Result<(), CodecError> {
        decode_serde_into(bytes, place)
    }
}

impl Wire for PeerMessage {
    const KIND: MessageKind = MessageKind::PeerMessage;

    fn validate(&self, n_agents: usize) -> Result<(), CodecError> {
        agent_id("peer.sender", self.sender, n_agents)?;
        finite3("peer.pos", &self.pos)?;
        finite3("peer.vel", &self.vel)?;
        finite("peer.t_go", self.t_go)?;
        opt_id("peer.target", self.target, i32::MAX as usize)?;
        finite("peer.target_claim", self.target_claim)?;
        cbba(&self.cbba, n_agents)
    }

    fn encode_payload_into(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        encode_serde_into(self, out)
    }

    fn decode_payload(bytes: &[u8]) -> Result<Self, CodecError> {
        let mut m = PeerMessage::default();
        Self::decode_payload_into(bytes, &mut m)?;
        Ok(m)
    }

    /// Without serde: [`direct`] reads bincode's encoding directly (the same values and
    /// refusals as [`decode_serde_into`]).
    fn decode_payload_into(bytes: &[u8], place: &mut Self) -> Result<(), CodecError> {
        let used = direct::peer_into(bytes, place)?;
        all_used(bytes, used)
    }
}

impl Wire for AgentReport {
    const KIND: MessageKind = MessageKind::AgentReport;

    fn validate(&self, n_agents: usize) -> Result<(), CodecError> {
        agent_id("report.agent", self.agent, n_agents)?;
        if self.telemetry.id != self.agent {
            return Err(CodecError::Inconsistent {
                field: "telemetry.id",
                other: "report.agent",
            });
        }
        if self.telemetry.tick != self.tick {
            return Err(CodecError::Inconsistent {
                field: "telemetry.tick",
                other: "report.tick",
            });
        }
        telemetry(&self.telemetry, n_agents)?;
        state(&self.next)
    }

    fn encode_payload_into(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        encode_serde_into(self, out)
    }

    fn decode_payload(bytes: &[u8]) -> Result<Self, CodecError> {
        decode_serde(bytes)
    }

    fn decode_payload_into(bytes: &[u8], place: &mut Self) -> Result<(), CodecError> {
        decode_serde_into(bytes, place)
    }
}

/// `AgentTick` is the transport's own type (no serde derive), so it travels as this mirror.
#[derive(Serialize)]
struct TickRef<'a> {
    observation: &'a Observation,
    deliver_from: &'a [u32],
    late: &'a [(u32, u64)],
    stop: bool,
}

impl Wire for AgentTick {
    const KIND: MessageKind = MessageKind::AgentTick;

    fn validate(&self, n_agents: usize) -> Result<(), CodecError> {
        self.observation.validate(n_agents)?;
        let me = self.observation.agent;
        if self.deliver_from.contains(&me) || self.deliver_from.windows(2).any(|w| w[0] >= w[1]) {
            return Err(CodecError::DeliverFrom);
        }
        self.deliver_from
            .iter()
            .try_for_each(|&s| agent_id("tick.deliver_from", s, n_agents))?;
        // A late message was sent before tick k−1 (k−1 is `deliver_from`'s), at most once per
        // (sender, tick).
        let k = self.observation.tick;
        if self
            .late
            .iter()
            .any(|&(s, t)| s == me || t.saturating_add(1) >= k)
            || self.late.windows(2).any(|w| w[0] >= w[1])
        {
            return Err(CodecError::Late);
        }
        self.late
            .iter()
            .try_for_each(|&(s, _)| agent_id("tick.late", s, n_agents))
    }

    fn encode_payload_into(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        encode_serde_into(
            &TickRef {
                observation: &self.observation,
                deliver_from: &self.deliver_from,
                late: &self.late,
                stop: self.stop,
            },
            out,
        )
    }

    fn decode_payload(bytes: &[u8]) -> Result<Self, CodecError> {
        let mut t = AgentTick::default();
        Self::decode_payload_into(bytes, &mut t)?;
        Ok(t)
    }

    /// Without serde, into the tick's own vectors: [`direct`] reads bincode's encoding
    /// directly (the same values and refusals as [`decode_serde_into`]).
    fn decode_payload_into(bytes: &[u8], place: &mut Self) -> Result<(), CodecError> {
        let used = direct::tick_into(bytes, place)?;
        all_used(bytes, used)
    }
}

/// Longest rejection-cause label and most causes an [`AgentFinal`] may carry.
pub(crate) const MAX_CAUSE_LEN: usize = 32;
pub(crate) const MAX_CAUSES: usize = 64;

fn latency_stats(field: &'static str, h: &LatencyStats) -> Result<(), CodecError> {
    for x in [h.p50, h.p90, h.p99, h.p999, h.max] {
        finite(field, x)?;
        if x < 0.0 {
            return Err(CodecError::OutOfRange {
                field,
                value: x as i64,
                min: 0,
                max: i64::MAX,
            });
        }
    }
    // Percentiles of one distribution are ordered; anything else is not a histogram.
    if !(h.p50 <= h.p90 && h.p90 <= h.p99 && h.p99 <= h.p999 && h.p999 <= h.max) {
        return Err(CodecError::Inconsistent {
            field,
            other: "its own percentiles",
        });
    }
    Ok(())
}

impl Wire for AgentFinal {
    const KIND: MessageKind = MessageKind::AgentFinal;

    fn validate(&self, n_agents: usize) -> Result<(), CodecError> {
        agent_id("final.agent", self.agent, n_agents)?;
        for (field, h) in [
            ("final.allocation", &self.timings.allocation),
            ("final.selection", &self.timings.selection),
            ("final.guidance", &self.timings.guidance),
            ("final.safety", &self.timings.safety),
            ("final.decide", &self.timings.decide),
            ("final.decide_cpu", &self.timings.decide_cpu),
            ("final.observe_to_publish", &self.timings.observe_to_publish),
        ] {
            latency_stats(field, h)?;
        }
        // The CPU-time clock times the very decisions the wall clock times, or none at all
        // (no such clock): any other count is not this agent's account.
        let t = &self.timings;
        if t.decide_cpu.count != 0 && t.decide_cpu.count != t.decide.count {
            return Err(CodecError::Inconsistent {
                field: "final.decide_cpu",
                other: "final.decide",
            });
        }
        if self.rejected.len() > MAX_CAUSES {
            return Err(CodecError::Length {
                field: "final.rejected",
                expected: MAX_CAUSES,
                found: self.rejected.len(),
            });
        }
        let label_ok = |s: &str| {
            !s.is_empty()
                && s.len() <= MAX_CAUSE_LEN
                && s.bytes().all(|b| b.is_ascii_lowercase() || b == b'_')
        };
        if !self.rejected.iter().all(|(c, _)| label_ok(c)) {
            return Err(CodecError::Inconsistent {
                field: "final.rejected",
                other: "the cause labels",
            });
        }
        Ok(())
    }

    fn encode_payload_into(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        encode_serde_into(self, out)
    }

    fn decode_payload(bytes: &[u8]) -> Result<Self, CodecError> {
        decode_serde(bytes)
    }

    fn decode_payload_into(bytes: &[u8], place: &mut Self) -> Result<(), CodecError> {
        decode_serde_into(bytes, place)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Any f64 bit pattern (NaN, infinities, −0 included: the decoders only move bits).
    fn bits() -> impl Strategy<Value = f64> {
        prop_oneof![any::<u64>().prop_map(f64::from_bits), -1e6..1e6f64]
    }

    /// Peer messages of any shape, valid or not: the decoders run before validation.
    fn any_peer() -> impl Strategy<Value = PeerMessage> {
        let ints = (any::<u32>(), any::<u64>(), any::<i32>(), any::<u32>());
        let small = (0u32..300, 0u64..70_000, -300i32..300, 0u32..300);
        (
            prop_oneof![ints, small],
            proptest::array::uniform3(bits()),
            proptest::array::uniform3(bits()),
            bits(),
            bits(),
            proptest::collection::vec(prop_oneof![any::<i32>(), -1i32..300], 0..80),
            proptest::collection::vec(bits(), 0..80),
            proptest::collection::vec(bits(), 0..80),
        )
            .prop_map(
                |((sender, tick, target, generation), pos, vel, t_go, claim, w, b, st)| {
                    PeerMessage {
                        sender,
                        tick,
                        pos,
                        vel,
                        t_go,
                        target,
                        target_claim: claim,
                        cbba: CbbaTables {
                            generation,
                            winners: w,
                            bids: b,
                            stamps: st,
                        },
                    }
                },
            )
    }

    /// A payload mangled as a hostile or broken sender could: cut, a byte changed, inserted
    /// or removed, junk appended.
    fn mangle(mut bytes: Vec<u8>, how: u8, at: usize, v: u8) -> Vec<u8> {
        let i = if bytes.is_empty() {
            0
        } else {
            at % bytes.len()
        };
        match how % 6 {
            0 => {}
            1 => bytes.truncate(i),
            2 if !bytes.is_empty() => bytes[i] = v,
            3 => bytes.insert(i, v),
            4 if !bytes.is_empty() => {
                bytes.remove(i);
            }
            5 => bytes.extend([v; 3]),
            _ => {}
        }
        bytes
    }

    /// The direct reader's answer `a` (the value it left in `fast`) is serde's `b`: the same
    /// value, compared by its encoding (NaN payloads and −0 included), or a refusal with the
    /// same label.
    fn agree<M: std::fmt::Debug>(
        a: &Result<(), CodecError>,
        fast: &M,
        b: &Result<M, CodecError>,
        bytes: fn(&M) -> Vec<u8>,
    ) -> Result<(), TestCaseError> {
        match (a, b) {
            (Ok(()), Ok(serde)) => prop_assert_eq!(bytes(fast), bytes(serde)),
            (Err(x), Err(y)) => prop_assert_eq!(x.label(), y.label()),
            _ => prop_assert!(false, "direct {a:?}, serde {b:?}"),
        }
        Ok(())
    }

    fn peer_bytes(m: &PeerMessage) -> Vec<u8> {
        let mut out = Vec::new();
        encode_serde_into(m, &mut out).unwrap();
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2048))]
        /// The direct reader decodes what serde's in-place decode does, bit for bit, and
        /// refuses what it refuses, with the same label — into a message that held another.
        #[test]
        fn matches_bincode(
            m in any_peer(),
            before in any_peer(),
            how in any::<u8>(),
            at in any::<usize>(),
            v in any::<u8>(),
        ) {
            let bytes = mangle(peer_bytes(&m), how, at, v);
            let (mut fast, mut serde) = (before.clone(), before);
            let a = PeerMessage::decode_payload_into(&bytes, &mut fast);
            let b = decode_serde_into(&bytes, &mut serde).map(|()| serde);
            agree(&a, &fast, &b, peer_bytes)?;
            if how % 6 == 0 {
                prop_assert!(a.is_ok());
            }
        }
    }

    /// bincode's limit counts what reads claim, not the bytes they took: 300 000 one-byte
    /// winners are 0.3 MB but claim 1.2 MB, over the limit, and both decoders refuse them.
    /// Just under the limit both accept.
    #[test]
    fn the_size_limit_is_bincodes() {
        for (winners, bids, ok) in [
            (300_000, 0, false),
            (0, 140_000, false),
            (200_000, 30_000, true),
        ] {
            let m = PeerMessage {
                cbba: CbbaTables {
                    winners: vec![0; winners],
                    bids: vec![1.0; bids],
                    ..CbbaTables::default()
                },
                ..PeerMessage::default()
            };
            let bytes = peer_bytes(&m);
            let (mut a, mut b) = (PeerMessage::default(), PeerMessage::default());
            let fast = PeerMessage::decode_payload_into(&bytes, &mut a);
            let serde = decode_serde_into(&bytes, &mut b);
            assert_eq!(fast.is_ok(), ok, "{winners} winners, {bids} bids: {fast:?}");
            assert_eq!(
                serde.is_ok(),
                ok,
                "{winners} winners, {bids} bids: {serde:?}"
            );
        }
    }

    fn any_track() -> impl Strategy<Value = Track> {
        (
            prop_oneof![any::<u32>(), 0u32..300],
            proptest::array::uniform3(bits()),
            proptest::array::uniform3(bits()),
        )
            .prop_map(|(id, pos, vel)| Track { id, pos, vel })
    }

    /// Ticks of any shape, valid or not: the decoders run before validation.
    fn any_tick() -> impl Strategy<Value = AgentTick> {
        let ids = || prop_oneof![any::<u32>(), 0u32..300];
        (
            (
                prop_oneof![any::<u64>(), 0u64..70_000],
                bits(),
                ids(),
                any::<bool>(),
            ),
            proptest::collection::vec(any_track(), 0..12),
            proptest::collection::vec(any_track(), 0..12),
            proptest::collection::vec(ids(), 0..12),
            proptest::collection::vec((ids(), prop_oneof![any::<u64>(), 0u64..300]), 0..6),
        )
            .prop_map(
                |((tick, t, agent, stop), targets, threats, deliver_from, late)| AgentTick {
                    observation: Observation {
                        tick,
                        t,
                        agent,
                        targets,
                        threats,
                    },
                    deliver_from,
                    late,
                    stop,
                },
            )
    }

    fn tick_bytes(t: &AgentTick) -> Vec<u8> {
        let mut out = Vec::new();
        t.encode_payload_into(&mut out).unwrap();
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2048))]
        /// The direct reader decodes a tick as serde does, bit for bit, and refuses what serde
        /// refuses, with the same label — into a tick that held another.
        #[test]
        fn ticks_match_bincode(
            t in any_tick(),
            before in any_tick(),
            how in any::<u8>(),
            at in any::<usize>(),
            v in any::<u8>(),
        ) {
            let bytes = mangle(tick_bytes(&t), how, at, v);
            let mut fast = before;
            let a = AgentTick::decode_payload_into(&bytes, &mut fast);
            let b = decode_serde::<AgentTick>(&bytes);
            agree(&a, &fast, &b, tick_bytes)?;
            if how % 6 == 0 {
                prop_assert!(a.is_ok());
            }
        }
    }

    /// A tick's reads claim what bincode's do: 21 000 tracks claim 1 092 000 bytes (a 4-byte id
    /// and six 8-byte floats each), over the 1 048 576 of the limit, in 1 029 000 bytes; 20 000
    /// claim 1 040 000, under it.
    #[test]
    fn a_ticks_size_limit_is_bincodes() {
        for (tracks, ok) in [(21_000, false), (20_000, true)] {
            let mut t = AgentTick::default();
            let track = Track {
                id: 0,
                pos: [0.0; 3],
                vel: [0.0; 3],
            };
            t.observation.targets = vec![track; tracks];
            let bytes = tick_bytes(&t);
            let mut fast = AgentTick::default();
            let a = AgentTick::decode_payload_into(&bytes, &mut fast);
            let b = decode_serde::<AgentTick>(&bytes);
            assert_eq!(a.is_ok(), ok, "{tracks} tracks: {a:?}");
            assert_eq!(b.is_ok(), ok, "{tracks} tracks: {b:?}");
        }
    }

    /// Integers at the edges of bincode's varint widths (1, 3, 5 and 9 bytes).
    pub(crate) const VARINT_EDGES: [u64; 9] = [
        0,
        250,
        251,
        65_535,
        65_536,
        u32::MAX as u64,
        u32::MAX as u64 + 1,
        1 << 40,
        u64::MAX,
    ];

    /// Every varint width of every integer field, and the tags a field's width refuses.
    #[test]
    fn varint_widths_match_bincode() {
        for x in VARINT_EDGES {
            let target = -(x.min(i32::MAX as u64) as i32);
            let m = PeerMessage {
                tick: x,
                sender: x.min(u32::MAX as u64) as u32,
                target,
                cbba: CbbaTables {
                    winners: vec![target, 0, -1],
                    ..CbbaTables::default()
                },
                ..PeerMessage::default()
            };
            let bytes = peer_bytes(&m);
            let mut got = PeerMessage::default();
            PeerMessage::decode_payload_into(&bytes, &mut got).unwrap();
            assert_eq!(peer_bytes(&got), bytes);
        }
        // The sender (a u32) with tag 253, 254, 255: refused by both.
        for tag in [253u8, 254, 255] {
            let mut bytes = peer_bytes(&PeerMessage::default());
            bytes[0] = tag;
            bytes.splice(1..1, [0u8; 8]);
            let (mut a, mut b) = (PeerMessage::default(), PeerMessage::default());
            assert!(PeerMessage::decode_payload_into(&bytes, &mut a).is_err());
            assert!(decode_serde_into(&bytes, &mut b).is_err());
        }
    }

    fn obs(agent: u32) -> Observation {
        Observation {
            tick: 3,
            t: 0.3,
            agent,
            targets: vec![Track {
                id: 7,
                pos: [1.0, 2.0, -3.0],
                vel: [10.0, 0.0, 0.0],
            }],
            threats: vec![],
        }
    }

    #[test]
    fn header_layout_is_fixed() {
        let bytes = encode(&obs(1), 4).unwrap();
        assert_eq!(&bytes[..4], b"HAWK");
        assert_eq!(&bytes[4..8], &PROTOCOL_VERSION.to_le_bytes());
        assert_eq!(bytes[8], MessageKind::Observation as u8);
        let len = u32::from_le_bytes([bytes[9], bytes[10], bytes[11], bytes[12]]) as usize;
        assert_eq!(len, bytes.len() - HEADER_LEN);
    }

    #[test]
    fn encode_refuses_nan_and_bad_ids() {
        let mut o = obs(1);
        o.t = f64::NAN;
        assert_eq!(encode(&o, 4).unwrap_err().label(), "non_finite");
        assert_eq!(encode(&obs(4), 4).unwrap_err().label(), "out_of_range");
    }

    #[test]
    fn wrong_kind_is_reported() {
        let bytes = encode(&obs(1), 4).unwrap();
        let err = decode::<PeerMessage>(&bytes, 4).unwrap_err();
        assert_eq!(
            err,
            CodecError::WrongKind {
                expected: MessageKind::PeerMessage,
                found: MessageKind::Observation
            }
        );
    }

    #[test]
    fn deliver_from_must_be_ascending_without_self() {
        let mut tick = AgentTick {
            observation: obs(1),
            deliver_from: vec![0, 2, 3],
            late: vec![],
            stop: false,
        };
        assert!(encode(&tick, 4).is_ok());
        tick.deliver_from = vec![2, 0];
        assert_eq!(encode(&tick, 4).unwrap_err(), CodecError::DeliverFrom);
        tick.deliver_from = vec![0, 1];
        assert_eq!(encode(&tick, 4).unwrap_err(), CodecError::DeliverFrom);
        tick.deliver_from = vec![0, 0];
        assert_eq!(encode(&tick, 4).unwrap_err(), CodecError::DeliverFrom);
    }

    #[test]
    fn late_must_be_older_ascending_and_not_self() {
        let mut tick = AgentTick {
            observation: obs(1), // tick 3
            deliver_from: vec![],
            late: vec![(0, 0), (0, 1), (2, 1)],
            stop: false,
        };
        let bytes = encode(&tick, 4).unwrap();
        assert_eq!(decode::<AgentTick>(&bytes, 4).unwrap(), tick);
        for bad in [
            vec![(0, 1), (0, 0)], // not ascending
            vec![(0, 1), (0, 1)], // repeated
            vec![(1, 0)],         // the receiver itself
            vec![(0, 2)],         // sent at k−1: that is deliver_from's
            vec![(0, 3)],         // sent now
        ] {
            tick.late = bad;
            assert_eq!(encode(&tick, 4).unwrap_err(), CodecError::Late);
        }
        tick.late = vec![(4, 0)];
        assert_eq!(encode(&tick, 4).unwrap_err().label(), "out_of_range");
    }
}
