//! `agents.csv` and `world.csv`: one row per agent (or object) per tick.
//!
//! Every float is written in its shortest representation that parses back to the same bits,
//! so a recording can be re-analysed without loss. The writers stream: a run of any length
//! needs one row in memory at a time.

use std::io::{self, BufWriter, Write};

use hawk_model::msg::{ObjectKind, Telemetry, WorldRow};

/// Columns of `agents.csv`, in order. Booleans are written as 0/1, ids of "none" as −1.
pub const AGENT_COLUMNS: [&str; 53] = [
    "t",
    "tick",
    "id",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "V",
    "chi",
    "gamma",
    "anchor",
    "target",
    "tx",
    "ty",
    "tz",
    "tvx",
    "tvy",
    "tvz",
    "u_pn_x",
    "u_pn_y",
    "u_pn_z",
    "u_pp_x",
    "u_pp_y",
    "u_pp_z",
    "u_t_x",
    "u_t_y",
    "u_t_z",
    "u_nom_x",
    "u_nom_y",
    "u_nom_z",
    "u_safe_x",
    "u_safe_y",
    "u_safe_z",
    "u_x",
    "u_y",
    "u_z",
    "n_x",
    "n_f",
    "mu",
    "h",
    "psi",
    "threat",
    "threat_weight",
    "peer",
    "t_go",
    "t_go_hat",
    "safety_active",
    "threat_active",
    "peer_active",
    "safety_saturated",
    "cbba_converged",
];

/// Columns of `world.csv`, in order. `kind` is `target` or `threat`, `alive` is 0/1.
pub const WORLD_COLUMNS: [&str; 11] = [
    "t", "tick", "kind", "id", "x", "y", "z", "vx", "vy", "vz", "alive",
];

/// Writes `x` so that `s.parse::<f64>()` gives back the same bits.
///
/// `Display` and `LowerExp` both print the shortest round-trip digits; `Display` alone would
/// spell 1e-300 with 300 zeros, so magnitudes far from 1 switch to the exponent form.
///
///
/// The bytes are those of [`put_f64_std`] (`same_bytes_as_std_formatting` holds it to that),
/// mostly written with `ryu`, several times cheaper than `core::fmt` (which was a fifth of an
/// in-process run's instructions). Both print the shortest round-trip digits, and ryu's plain
/// notation covers exactly 1e-5 ≤ |x| < 1e16, as here. They part in two places: ryu writes an
/// integral value with a trailing ".0", and when x lies exactly halfway between the two
/// closest shortest spellings ryu rounds the last digit to even where `core::fmt` rounds it
/// up (0x43179085685d83c9: "…562.2" against "…562.3"). Such a tie needs x's exact decimal
/// value to end within 18 significant digits, so those values ([`short_exact`]), with the
/// integral ones among them, and the non-finite ones go to the standard library.
pub(crate) fn put_f64<W: Write>(w: &mut W, x: f64) -> io::Result<()> {
    if !x.is_finite() || short_exact(x) {
        return put_f64_std(w, x);
    }
    let mut buf = ryu::Buffer::new();
    w.write_all(buf.format_finite(x).as_bytes())
}

/// Whether the exact value of `x` (finite) has at most 18 significant decimal digits, or is an
/// integer: x = m·2^e with m odd is, for e < 0, the integer m·5^−e times 10^e.
fn short_exact(x: f64) -> bool {
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1 << 52) - 1);
    let (m, e) = if biased == 0 {
        (frac, -1074)
    } else {
        (frac | 1 << 52, biased - 1075)
    };
    if m == 0 {
        return true;
    }
    let tz = m.trailing_zeros();
    let (m, e) = (m >> tz, e + tz as i32);
    if e >= 0 {
        return true;
    }
    // 5^26 > 10^18: past that, the digits of m·5^−e alone are more than 18.
    let k = e.unsigned_abs();
    k <= 26 && u128::from(m) * 5u128.pow(k) < 10u128.pow(18)
}

/// [`put_f64`] with the standard library's formatting: `Display` and `LowerExp` both print the
/// shortest round-trip digits; `Display` alone would spell 1e-300 with 300 zeros, so magnitudes
/// far from 1 switch to the exponent form.
fn put_f64_std<W: Write>(w: &mut W, x: f64) -> io::Result<()> {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
        write!(w, "{x}")
    } else {
        write!(w, "{x:e}")
    }
}

/// Writes each value preceded by a comma.
fn put_f64s<W: Write>(w: &mut W, xs: &[f64]) -> io::Result<()> {
    for x in xs {
        w.write_all(b",")?;
        put_f64(w, *x)?;
    }
    Ok(())
}

fn put_header<W: Write>(w: &mut W, cols: &[&str]) -> io::Result<()> {
    w.write_all(cols.join(",").as_bytes())?;
    w.write_all(b"\n")
}

fn bit(b: bool) -> &'static str {
    if b {
        "1"
    } else {
        "0"
    }
}

/// Streaming writer of `agents.csv`: the header on creation, then one [`Telemetry`] per
/// [`AgentsCsv::row`]. Buffered internally; call [`AgentsCsv::finish`] to flush and see errors.
pub struct AgentsCsv<W: Write> {
    w: BufWriter<W>,
}

impl<W: Write> AgentsCsv<W> {
    /// Starts the file: writes the header line.
    pub fn new(w: W) -> io::Result<Self> {
        let mut w = BufWriter::new(w);
        put_header(&mut w, &AGENT_COLUMNS)?;
        Ok(AgentsCsv { w })
    }

    /// Appends one row.
    pub fn row(&mut self, r: &Telemetry) -> io::Result<()> {
        let w = &mut self.w;
        put_f64(w, r.t)?;
        write!(w, ",{},{}", r.tick, r.id)?;
        put_f64s(w, &r.pos)?;
        put_f64s(w, &r.vel)?;
        put_f64s(w, &[r.speed, r.chi, r.gamma])?;
        write!(w, ",{},{}", r.anchor, r.target)?;
        put_f64s(w, &r.target_pos)?;
        put_f64s(w, &r.target_vel)?;
        for v in [&r.u_pn, &r.u_pp, &r.u_t, &r.u_nom, &r.u_safe, &r.u] {
            put_f64s(w, v)?;
        }
        put_f64s(w, &[r.n_x, r.n_f, r.mu, r.h, r.psi])?;
        write!(w, ",{}", r.threat)?;
        put_f64s(w, &[r.threat_weight])?;
        write!(w, ",{}", r.peer)?;
        put_f64s(w, &[r.t_go, r.t_go_hat])?;
        writeln!(
            w,
            ",{},{},{},{},{}",
            bit(r.safety_active),
            bit(r.threat_active),
            bit(r.peer_active),
            bit(r.safety_saturated),
            bit(r.cbba_converged)
        )
    }

    /// Flushes the buffer and hands back the underlying writer.
    pub fn finish(self) -> io::Result<W> {
        self.w.into_inner().map_err(|e| e.into_error())
    }
}

/// Streaming writer of `world.csv`, like [`AgentsCsv`].
pub struct WorldCsv<W: Write> {
    w: BufWriter<W>,
}

impl<W: Write> WorldCsv<W> {
    /// Starts the file: writes the header line.
    pub fn new(w: W) -> io::Result<Self> {
        let mut w = BufWriter::new(w);
        put_header(&mut w, &WORLD_COLUMNS)?;
        Ok(WorldCsv { w })
    }

    /// Appends one row.
    pub fn row(&mut self, r: &WorldRow) -> io::Result<()> {
        let w = &mut self.w;
        put_f64(w, r.t)?;
        let kind = match r.kind {
            ObjectKind::Target => "target",
            ObjectKind::Threat => "threat",
        };
        write!(w, ",{},{kind},{}", r.tick, r.id)?;
        put_f64s(w, &r.pos)?;
        put_f64s(w, &r.vel)?;
        writeln!(w, ",{}", bit(r.alive))
    }

    /// Flushes the buffer and hands back the underlying writer.
    pub fn finish(self) -> io::Result<W> {
        self.w.into_inner().map_err(|e| e.into_error())
    }
}

/// Writes a whole `agents.csv` (header and `rows`, in the given order).
pub fn write_agents_csv<W: Write>(w: W, rows: &[Telemetry]) -> io::Result<()> {
    let mut out = AgentsCsv::new(w)?;
    for r in rows {
        out.row(r)?;
    }
    out.finish().map(drop)
}

/// Writes a whole `world.csv` (header and `rows`, in the given order).
pub fn write_world_csv<W: Write>(w: W, rows: &[WorldRow]) -> io::Result<()> {
    let mut out = WorldCsv::new(w)?;
    for r in rows {
        out.row(r)?;
    }
    out.finish().map(drop)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(x: f64) -> f64 {
        let mut s = Vec::new();
        put_f64(&mut s, x).unwrap();
        String::from_utf8(s).unwrap().parse().unwrap()
    }

    fn both(x: f64) -> (String, String) {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        put_f64(&mut a, x).unwrap();
        put_f64_std(&mut b, x).unwrap();
        (String::from_utf8(a).unwrap(), String::from_utf8(b).unwrap())
    }

    /// The recordings' bytes must not change with the formatter: ryu's spelling against the
    /// standard library's, on every kind of value a run writes and on random bit patterns.
    #[test]
    fn same_bytes_as_std_formatting() {
        let mut xs = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            100.0,
            1e15,
            1e16,
            9999999999999998.0,
            1e-5,
            -1e-5,
            9.999999999999999e-6,
            1e-4,
            0.1,
            1.0 / 3.0,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            123456789012345680.0,
            1234567890123456.7,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            // A tie: ryu alone spells it "1658206780088562.2".
            f64::from_bits(0x4317_9085_685d_83c9),
        ];
        // Around every power of two and of ten in range, values with short exact expansions
        // (k/2^j, the ties' home), and random and typical magnitudes.
        for e in -1074..=1023 {
            // Below 2^-1023 powi is 1/2^|e| = 1/inf = 0, which has no predecessor.
            let p = 2f64.powi(e);
            xs.extend([
                p,
                f64::from_bits(p.to_bits() + 1),
                f64::from_bits(p.to_bits().saturating_sub(1)),
            ]);
        }
        for j in 0..40 {
            for k in 1..2000u64 {
                let v = (k * 0x9e37_79b9 % (1 << 50)) as f64 / 2f64.powi(j);
                xs.extend([v, v * 1e3, v / 1e3, f64::from_bits(v.to_bits() + 1)]);
            }
        }
        for e in -320..=308 {
            let p: f64 = format!("1e{e}").parse().unwrap();
            xs.extend([
                p,
                -p,
                f64::from_bits(p.to_bits() + 1),
                f64::from_bits(p.to_bits() - 1),
            ]);
        }
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..300_000 {
            let r = next();
            xs.push(f64::from_bits(r));
            // Values of the size a run records: positions, speeds, times, small errors.
            let m = (r >> 11) as f64 / (1u64 << 53) as f64;
            let scale = [1e-9, 1e-3, 1.0, 17.0, 300.0, 5e4, 1e7][(r % 7) as usize];
            xs.push(m * scale);
            xs.push(-(m * scale).round());
        }
        for x in xs {
            let (fast, std) = both(x);
            assert_eq!(fast, std, "{:#x}", x.to_bits());
        }
    }

    #[test]
    fn floats_round_trip_bit_exact() {
        let xs = [
            0.0,
            -0.0,
            0.1,
            1.0 / 3.0,
            -2.5e-7,
            1e-300,
            f64::MIN_POSITIVE,
            5e-324,
            1e16,
            -1.2345678901234567e22,
            f64::MAX,
            f64::MIN,
            12345.678,
        ];
        for x in xs {
            assert_eq!(roundtrip(x).to_bits(), x.to_bits(), "{x:e}");
        }
    }

    #[test]
    fn tiny_values_stay_short() {
        let mut s = Vec::new();
        put_f64(&mut s, 1e-300).unwrap();
        assert!(s.len() < 10, "{}", String::from_utf8_lossy(&s));
    }
}
