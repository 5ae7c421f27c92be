//! One finished run of a campaign, and its line in `compare.csv` / `sweep.csv`.
//!
//! Floats are written in Rust's shortest round-trip form, so a row read back (by `--resume`)
//! is bit-identical to the one computed: a resumed campaign aggregates exactly like a fresh one.
//!
//! Each row says why its run failed, twice: UAVs per cause (`n_killed`, `n_collided`,
//! `n_missed`, `n_duplicate`; [`FailureCause`](hawk_world::FailureCause)) and the `failure` column naming the causes
//! present (`killed+missed`, empty on success). The final statuses partition the UAVs
//! (`n_arrived + n_killed + n_collided + n_flying + n_lost`); `n_missed = n_flying + n_lost`.
//! A row read back must agree with itself on all of this, so a hand-edited or garbled row is
//! refused rather than aggregated.
//!
//! Rows of the earlier format (11 columns, before the causes and the churn) are refused by
//! `--resume` with a message saying so ([`is_legacy_header`]): their lost UAVs, duplicates
//! and churn were never recorded, and guessing them would break the promise that a resumed
//! campaign gives the table of a fresh one.

use super::churn::Churn;
use hawk_model::SafetyMethod;
use hawk_world::referee::{Failures, UavStatus};
use hawk_world::World;
use std::fmt::Write as _;

/// The outcome of one (value, method, seed) run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// The swept value as given on the command line; `None` in a compare.
    pub value: Option<String>,
    /// The safety method it played.
    pub method: SafetyMethod,
    /// Its seed.
    pub seed: u64,
    /// Whether the mission succeeded (`success` of summary.json).
    pub success: bool,
    /// UAVs arrived at the end.
    pub n_arrived: u32,
    /// UAVs killed by a threat ([`FailureCause::Killed`](hawk_world::FailureCause::Killed)).
    pub n_killed: u32,
    /// UAVs that collided with another UAV
    /// ([`FailureCause::Collided`](hawk_world::FailureCause::Collided)).
    pub n_collided: u32,
    /// Alive and not arrived at the end: `n_flying + n_lost` ([`FailureCause::Missed`](hawk_world::FailureCause::Missed)).
    pub n_missed: u32,
    /// Arrived at a target another UAV also arrived at ([`FailureCause::Duplicate`](hawk_world::FailureCause::Duplicate)).
    pub n_duplicate: u32,
    /// Still flying when the duration ran out.
    pub n_flying: u32,
    /// Lost at the end: the world stopped hearing from the agent (an injected kill or a
    /// stall that outlasted the run).
    pub n_lost: u32,
    /// Anchor changes after each UAV's first anchor, summed over the UAVs ([`Churn`]).
    pub anchor_changes: u64,
    /// Target switches after each UAV's first target, summed over the UAVs.
    pub target_switches: u64,
    /// Last − first arrival time (s); `None` when no UAV arrived.
    pub arrival_spread_s: Option<f64>,
    /// Closest any UAV came to any threat (m); `None` without threats.
    pub min_threat_distance_m: Option<f64>,
    /// Sim time when the run ended (s).
    pub end_time_s: f64,
    /// Wall-clock time of the run (s): informative only, never aggregated.
    pub wall_s: f64,
}

impl RunRecord {
    /// The record of a finished run, with the allocation churn counted while it played.
    pub fn from_world(
        value: Option<String>,
        method: SafetyMethod,
        seed: u64,
        world: &World,
        churn: Churn,
        wall_s: f64,
    ) -> RunRecord {
        let failures = world.failures();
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
            success: failures.is_empty(),
            n_arrived: count(UavStatus::Arrived),
            n_killed: failures.killed,
            n_collided: failures.collided,
            n_missed: failures.missed,
            n_duplicate: failures.duplicate,
            n_flying: count(UavStatus::Flying),
            n_lost: count(UavStatus::Lost),
            anchor_changes: churn.anchor_changes,
            target_switches: churn.target_switches,
            arrival_spread_s: world.arrival_spread(),
            // The world keeps f64::MAX until a threat is seen: no threats, no distance.
            min_threat_distance_m: (min_threat < f64::MAX).then_some(min_threat),
            end_time_s: world.time(),
            wall_s,
        }
    }

    /// Every UAV of the run, whatever its final status.
    pub fn n_uavs(&self) -> u32 {
        self.n_arrived + self.n_killed + self.n_collided + self.n_flying + self.n_lost
    }

    /// UAVs neither killed nor collided (arrived, flying or lost).
    pub fn n_survived(&self) -> u32 {
        self.n_uavs() - self.n_killed - self.n_collided
    }

    /// UAVs per failure cause.
    pub fn failures(&self) -> Failures {
        Failures {
            killed: self.n_killed,
            collided: self.n_collided,
            missed: self.n_missed,
            duplicate: self.n_duplicate,
        }
    }

    /// The `failure` column: the causes present, `+`-joined; empty on success.
    pub fn failure(&self) -> String {
        self.failures().label()
    }

    /// The row agrees with itself: statuses and causes, `success` and `failure`.
    fn check(&self, failure: &str) -> Result<(), String> {
        if self.n_missed != self.n_flying + self.n_lost {
            return Err(format!(
                "n_missed {} is not n_flying + n_lost ({} + {})",
                self.n_missed, self.n_flying, self.n_lost
            ));
        }
        if self.n_duplicate > self.n_arrived {
            return Err(format!(
                "n_duplicate {} exceeds n_arrived {}",
                self.n_duplicate, self.n_arrived
            ));
        }
        let label = self.failure();
        if failure != label {
            return Err(format!(
                "failure `{failure}` disagrees with the counts (they say `{label}`)"
            ));
        }
        if self.success != label.is_empty() {
            return Err(format!(
                "success {} disagrees with failure `{label}`",
                self.success
            ));
        }
        Ok(())
    }
}

const COLUMNS: [&str; 17] = [
    "method",
    "seed",
    "success",
    "failure",
    "n_arrived",
    "n_killed",
    "n_collided",
    "n_missed",
    "n_duplicate",
    "n_flying",
    "n_lost",
    "anchor_changes",
    "target_switches",
    "arrival_spread_s",
    "min_threat_distance_m",
    "end_time_s",
    "wall_s",
];

/// The columns of the format before failure causes and churn.
const LEGACY_COLUMNS: [&str; 11] = [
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

/// `line` is the header of the earlier format (no failure causes, no churn), which
/// `--resume` refuses (see the module docs).
pub fn is_legacy_header(line: &str, sweep: bool) -> bool {
    let cols = line.split(',');
    if sweep {
        let mut cols = cols;
        cols.next() == Some("value") && cols.eq(LEGACY_COLUMNS)
    } else {
        cols.eq(LEGACY_COLUMNS)
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// RFC 4180 quoting, needed only for swept values such as `[1, 2]`.
pub(super) fn quote(field: &str) -> String {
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
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        r.method.name(),
        r.seed,
        r.success,
        r.failure(),
        r.n_arrived,
        r.n_killed,
        r.n_collided,
        r.n_missed,
        r.n_duplicate,
        r.n_flying,
        r.n_lost,
        r.anchor_changes,
        r.target_switches,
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

/// Parses a line written by [`to_line`]; a row that disagrees with itself (see the module
/// docs) is an error.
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
    let total = |i: usize| -> Result<u64, String> {
        f[i].parse::<u64>()
            .map_err(|_| format!("{}: not a count: `{}`", COLUMNS[i], f[i]))
    };
    let r = RunRecord {
        value,
        method: f[0].parse::<SafetyMethod>().map_err(|e| e.to_string())?,
        seed: f[1]
            .parse::<u64>()
            .map_err(|_| format!("seed: not a seed: `{}`", f[1]))?,
        success: f[2]
            .parse::<bool>()
            .map_err(|_| format!("success: not true/false: `{}`", f[2]))?,
        n_arrived: count(4)?,
        n_killed: count(5)?,
        n_collided: count(6)?,
        n_missed: count(7)?,
        n_duplicate: count(8)?,
        n_flying: count(9)?,
        n_lost: count(10)?,
        anchor_changes: total(11)?,
        target_switches: total(12)?,
        arrival_spread_s: opt_num(13)?,
        min_threat_distance_m: opt_num(14)?,
        end_time_s: num(15)?,
        wall_s: num(16)?,
    };
    r.check(&f[3])?;
    Ok(r)
}
