//! One finished run of a campaign, and its line in `compare.csv` / `sweep.csv`.
//!
//! Floats are written in Rust's shortest round-trip form, so a row read back (by `--resume`)
//! is bit-identical to the one computed: a resumed campaign aggregates exactly like a fresh one.

use hawk_model::SafetyMethod;
use hawk_world::referee::UavStatus;
use hawk_world::World;
use std::fmt::Write as _;

/// The outcome of one (value, method, seed) run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// The swept value as given on the command line; `None` in a compare.
    pub value: Option<String>,
    pub method: SafetyMethod,
    pub seed: u64,
    pub success: bool,
    pub n_arrived: u32,
    pub n_killed: u32,
    pub n_collided: u32,
    pub n_flying: u32,
    /// Last − first arrival time (s); `None` when no UAV arrived.
    pub arrival_spread_s: Option<f64>,
    /// Closest any UAV came to any threat (m); `None` without threats.
    pub min_threat_distance_m: Option<f64>,
    pub end_time_s: f64,
    /// Wall-clock time of the run (s): informative only, never aggregated.
    pub wall_s: f64,
}

impl RunRecord {
    /// The record of a finished run.
    pub fn from_world(
        value: Option<String>,
        method: SafetyMethod,
        seed: u64,
        world: &World,
        wall_s: f64,
    ) -> RunRecord {
        let count = |s: UavStatus| world.uavs().iter().filter(|u| u.status == s).count() as u32;
        let min_threat = world
            .uavs()
            .iter()
            .map(|u| u.min_threat_distance)
            .fold(f64::INFINITY, f64::min);
        RunRecord {
            value,
            method,
            seed,
            success: world.success(),
            n_arrived: count(UavStatus::Arrived),
            n_killed: count(UavStatus::Killed),
            n_collided: count(UavStatus::Collided),
            n_flying: count(UavStatus::Flying),
            arrival_spread_s: world.arrival_spread(),
            // The world keeps f64::MAX until a threat is seen: no threats, no distance.
            min_threat_distance_m: (min_threat < f64::MAX).then_some(min_threat),
            end_time_s: world.time(),
            wall_s,
        }
    }

    pub fn n_uavs(&self) -> u32 {
        self.n_arrived + self.n_killed + self.n_collided + self.n_flying
    }

    /// UAVs neither killed nor collided.
    pub fn n_survived(&self) -> u32 {
        self.n_arrived + self.n_flying
    }
}

const COLUMNS: [&str; 11] = [
    "method",
    "seed",
    "success",
    "n_arrived",
    "n_killed",
    "n_collided",
    "n_flying",
    "arrival_spread_s",
    "min_threat_distance_m",
    "end_time_s",
    "wall_s",
];

/// The header line (without newline); a sweep's rows start with a `value` column.
pub fn header(sweep: bool) -> String {
    let mut cols: Vec<&str> = Vec::with_capacity(COLUMNS.len() + 1);
    if sweep {
        cols.push("value");
    }
    cols.extend(COLUMNS);
    cols.join(",")
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// RFC 4180 quoting, needed only for swept values such as `[1, 2]`.
fn quote(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

/// The record's CSV line (without newline), matching [`header`].
pub fn to_line(r: &RunRecord, sweep: bool) -> String {
    let mut s = String::new();
    if sweep {
        let _ = write!(s, "{},", quote(r.value.as_deref().unwrap_or("")));
    }
    let _ = write!(
        s,
        "{},{},{},{},{},{},{},{},{},{},{}",
        r.method.name(),
        r.seed,
        r.success,
        r.n_arrived,
        r.n_killed,
        r.n_collided,
        r.n_flying,
        opt(r.arrival_spread_s),
        opt(r.min_threat_distance_m),
        r.end_time_s,
        r.wall_s
    );
    s
}

/// Splits one CSV line into fields (quoted fields may hold commas and doubled quotes).
fn split(line: &str) -> Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                cur.push('"');
            }
            (true, '"') => quoted = false,
            (false, '"') if cur.is_empty() => quoted = true,
            (false, ',') => fields.push(std::mem::take(&mut cur)),
            (_, c) => cur.push(c),
        }
    }
    if quoted {
        return Err("unterminated quoted field".into());
    }
    fields.push(cur);
    Ok(fields)
}

/// Parses a line written by [`to_line`].
pub fn from_line(line: &str, sweep: bool) -> Result<RunRecord, String> {
    let f = split(line)?;
    let want = COLUMNS.len() + usize::from(sweep);
    if f.len() != want {
        return Err(format!("expected {want} fields, found {}", f.len()));
    }
    let (value, f) = if sweep {
        (Some(f[0].clone()), &f[1..])
    } else {
        (None, &f[..])
    };
    let num = |i: usize| -> Result<f64, String> {
        f[i].parse::<f64>()
            .map_err(|_| format!("{}: not a number: `{}`", COLUMNS[i], f[i]))
    };
    let opt_num = |i: usize| -> Result<Option<f64>, String> {
        if f[i].is_empty() {
            Ok(None)
        } else {
            num(i).map(Some)
        }
    };
    let count = |i: usize| -> Result<u32, String> {
        f[i].parse::<u32>()
            .map_err(|_| format!("{}: not a count: `{}`", COLUMNS[i], f[i]))
    };
    Ok(RunRecord {
        value,
        method: f[0].parse::<SafetyMethod>()?,
        seed: f[1]
            .parse::<u64>()
            .map_err(|_| format!("seed: not a seed: `{}`", f[1]))?,
        success: f[2]
            .parse::<bool>()
            .map_err(|_| format!("success: not true/false: `{}`", f[2]))?,
        n_arrived: count(3)?,
        n_killed: count(4)?,
        n_collided: count(5)?,
        n_flying: count(6)?,
        arrival_spread_s: opt_num(7)?,
        min_threat_distance_m: opt_num(8)?,
        end_time_s: num(9)?,
        wall_s: num(10)?,
    })
}
