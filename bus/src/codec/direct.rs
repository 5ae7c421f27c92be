//! Peer messages' and ticks' payloads read straight from bincode 2's standard encoding,
//! without serde: the same bytes, the same values, the same refusals, several times faster.
//! An agent decodes every message a tick delivers — at N = 64 about nine 64-wide CBBA tables a
//! tick, at N = 256 about a hundred 256-wide ones — and its own tick, at N = 64 68 target
//! tracks and up to 64 threat tracks; serde's visitor, one call chain per element, made these
//! decodes the largest cost of an agent's own beside `decide` (measured in BENCHMARKS.md).
//!
//! The encoding (bincode 2, `config::standard()`): fields in declaration order; integers as
//! varints — one byte up to 250, else a tag 251 / 252 / 253 and a little-endian u16 / u32 /
//! u64 (a u32 refuses 253, both refuse 254 and 255) — signed ones zigzag-mapped first; `f64`
//! as 8 little-endian bytes; `[f64; 3]` and a tuple as their elements; a `bool` as one byte,
//! 0 or 1; a `Vec` as its length (a varint usize) then its elements. bincode's size limit
//! counts what each read claims (1 byte for a `bool`, 4 for a 32-bit integer, 8 for a 64-bit
//! one or a length, whatever its varint's size), and so does this reader, so a payload bincode
//! would refuse for its limit is refused here too. `matches_bincode` and
//! `ticks_match_bincode` (codec tests) hold the two decoders to each other on valid and
//! mangled payloads.

use super::{CodecError, MAX_PAYLOAD};
use crate::transport::AgentTick;
use hawk_model::msg::{CbbaTables, PeerMessage, Track};

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    claimed: usize,
}

fn refuse(why: &str) -> CodecError {
    CodecError::Payload(why.to_owned())
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Reader {
            bytes,
            at: 0,
            claimed: 0,
        }
    }

    fn claim(&mut self, n: usize) -> Result<(), CodecError> {
        self.claimed = self.claimed.saturating_add(n);
        if self.claimed > MAX_PAYLOAD {
            return Err(refuse("size limit exceeded"));
        }
        Ok(())
    }

    fn take<const K: usize>(&mut self) -> Result<[u8; K], CodecError> {
        let end = self.at + K;
        let got = self
            .bytes
            .get(self.at..end)
            .ok_or_else(|| refuse("unexpected end"))?;
        self.at = end;
        let mut out = [0u8; K];
        out.copy_from_slice(got);
        Ok(out)
    }

    /// A varint; `wide`: a u64's, which may carry tag 253.
    fn varint(&mut self, wide: bool) -> Result<u64, CodecError> {
        let [tag] = self.take::<1>()?;
        match tag {
            0..=250 => Ok(u64::from(tag)),
            251 => Ok(u64::from(u16::from_le_bytes(self.take()?))),
            252 => Ok(u64::from(u32::from_le_bytes(self.take()?))),
            253 if wide => Ok(u64::from_le_bytes(self.take()?)),
            _ => Err(refuse("invalid varint discriminant")),
        }
    }

    fn u32(&mut self) -> Result<u32, CodecError> {
        self.claim(4)?;
        // A u32 varint never exceeds u32 (tag 253 is refused).
        Ok(self.varint(false)? as u32)
    }

    fn u64(&mut self) -> Result<u64, CodecError> {
        self.claim(8)?;
        self.varint(true)
    }

    fn len(&mut self) -> Result<usize, CodecError> {
        let n = self.u64()?;
        usize::try_from(n).map_err(|_| refuse("length outside usize"))
    }

    fn i32(&mut self) -> Result<i32, CodecError> {
        self.claim(4)?;
        let n = self.varint(false)? as u32;
        // Zigzag: 0, −1, 1, −2, … ↔ 0, 1, 2, 3, …
        Ok(((n >> 1) as i32) ^ -((n & 1) as i32))
    }

    fn f64(&mut self) -> Result<f64, CodecError> {
        self.claim(8)?;
        Ok(f64::from_le_bytes(self.take()?))
    }

    fn f64x3(&mut self) -> Result<[f64; 3], CodecError> {
        Ok([self.f64()?, self.f64()?, self.f64()?])
    }

    /// A `Vec<f64>` into `out` (its buffer reused), in one pass over its bytes.
    fn f64s(&mut self, out: &mut Vec<f64>) -> Result<(), CodecError> {
        let n = self.len()?;
        let bytes = n
            .checked_mul(8)
            .filter(|&b| b <= self.bytes.len() - self.at)
            .ok_or_else(|| refuse("unexpected end"))?;
        self.claim(bytes)?;
        out.clear();
        out.extend(
            self.bytes[self.at..self.at + bytes]
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default())),
        );
        self.at += bytes;
        Ok(())
    }

    /// A `Vec`'s length, refused if its elements, each at least one byte, cannot all be
    /// there: no read claims what the payload cannot hold.
    fn short_len(&mut self) -> Result<usize, CodecError> {
        let n = self.len()?;
        if n > self.bytes.len() - self.at {
            return Err(refuse("unexpected end"));
        }
        Ok(n)
    }

    fn i32s(&mut self, out: &mut Vec<i32>) -> Result<(), CodecError> {
        // `short_len`'s check written out: through it the N = 6 peer frame's decode read 116
        // ns against 105 (criterion, `decode-peer/direct/6`, twice).
        let n = self.len()?;
        if n > self.bytes.len() - self.at {
            return Err(refuse("unexpected end"));
        }
        out.clear();
        for _ in 0..n {
            out.push(self.i32()?);
        }
        Ok(())
    }

    fn bool(&mut self) -> Result<bool, CodecError> {
        self.claim(1)?;
        match self.take::<1>()? {
            [0] => Ok(false),
            [1] => Ok(true),
            _ => Err(refuse("invalid boolean value")),
        }
    }

    /// Each track's six floats in one bounds check and one claim of their 48 bytes (what
    /// bincode's six reads claim together).
    fn tracks(&mut self, out: &mut Vec<Track>) -> Result<(), CodecError> {
        let n = self.short_len()?;
        out.clear();
        for _ in 0..n {
            let id = self.u32()?;
            self.claim(48)?;
            let b: [u8; 48] = self.take()?;
            let f = |i: usize| {
                let mut x = [0u8; 8];
                x.copy_from_slice(&b[8 * i..8 * i + 8]);
                f64::from_le_bytes(x)
            };
            out.push(Track {
                id,
                pos: [f(0), f(1), f(2)],
                vel: [f(3), f(4), f(5)],
            });
        }
        Ok(())
    }

    fn u32s(&mut self, out: &mut Vec<u32>) -> Result<(), CodecError> {
        let n = self.short_len()?;
        out.clear();
        for _ in 0..n {
            out.push(self.u32()?);
        }
        Ok(())
    }

    fn u32_u64s(&mut self, out: &mut Vec<(u32, u64)>) -> Result<(), CodecError> {
        let n = self.short_len()?;
        out.clear();
        for _ in 0..n {
            out.push((self.u32()?, self.u64()?));
        }
        Ok(())
    }
}

/// Decodes a peer message's payload into `place`, reusing its vectors; the number of bytes
/// it used. On an error `place` holds a partial message (the caller discards it).
pub(super) fn peer_into(bytes: &[u8], place: &mut PeerMessage) -> Result<usize, CodecError> {
    let mut r = Reader::new(bytes);
    place.sender = r.u32()?;
    place.tick = r.u64()?;
    place.pos = r.f64x3()?;
    place.vel = r.f64x3()?;
    place.t_go = r.f64()?;
    place.target = r.i32()?;
    place.target_claim = r.f64()?;
    let CbbaTables {
        generation,
        winners,
        bids,
        stamps,
    } = &mut place.cbba;
    *generation = r.u32()?;
    r.i32s(winners)?;
    r.f64s(bids)?;
    r.f64s(stamps)?;
    Ok(r.at)
}

/// Decodes a tick's payload into `place`, reusing its vectors; the number of bytes it used.
/// On an error `place` holds a partial tick (the caller discards it).
pub(super) fn tick_into(bytes: &[u8], place: &mut AgentTick) -> Result<usize, CodecError> {
    let mut r = Reader::new(bytes);
    let o = &mut place.observation;
    o.tick = r.u64()?;
    o.t = r.f64()?;
    o.agent = r.u32()?;
    r.tracks(&mut o.targets)?;
    r.tracks(&mut o.threats)?;
    r.u32s(&mut place.deliver_from)?;
    r.u32_u64s(&mut place.late)?;
    place.stop = r.bool()?;
    Ok(r.at)
}
