//! Spreading one campaign over many machines: `--shard I/K` plays shard I of K, `hawk merge`
//! ([`super::merge`]) puts the shard folders back together into the one-machine outputs.
//!
//! The shard rule, a pure function of the plan (no clock, no machine, no worker count): the
//! runs are grouped by (point, seed), every method of a group in the same shard, and the
//! groups are numbered seed-major, `g = seed position · |points| + point`; shard I of K plays
//! the groups with `g mod K = I − 1`. Why groups rather than single runs:
//! - a seed's nominal-path threats are placed by one pilot flight shared by all its methods
//!   ([`super::plan::Pilots`]); a group never straddles two machines, so no pilot flies twice;
//! - seed-major numbering keeps every run in its shard when `--resume --seeds` adds seeds
//!   (the new seeds get the next group numbers), so a shard can be extended like a campaign.
//!
//! Shards hold at most one group more than each other; with fewer groups than shards the last
//! shards are empty (and still complete: an empty shard merges like any other).

use super::plan::{Job, Plan};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Shard `index` of `count` (1 ≤ index ≤ count), as `--shard I/K` gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Shard {
    /// I: which shard, from 1.
    pub index: u32,
    /// K: how many shards the campaign is split into.
    pub count: u32,
}

/// Why a `--shard` spec is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardSpecError {
    /// Not two whole numbers separated by `/`.
    #[error("--shard {0}: expected I/K, two whole numbers with 1 ≤ I ≤ K (e.g. --shard 2/4)")]
    Form(String),
    /// K = 0.
    #[error("--shard {0}: K must be at least 1")]
    NoShards(String),
    /// I = 0 or I > K.
    #[error("--shard {spec}: I must be between 1 and K = {count}")]
    OutOfRange {
        /// The spec as given.
        spec: String,
        /// Its K.
        count: u32,
    },
}

impl FromStr for Shard {
    type Err = ShardSpecError;

    fn from_str(spec: &str) -> Result<Shard, ShardSpecError> {
        let form = || ShardSpecError::Form(spec.to_string());
        let (i, k) = spec.split_once('/').ok_or_else(form)?;
        let num = |s: &str| {
            let s = s.trim();
            if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
                return Err(form());
            }
            s.parse::<u32>().map_err(|_| form())
        };
        let (index, count) = (num(i)?, num(k)?);
        if count == 0 {
            return Err(ShardSpecError::NoShards(spec.to_string()));
        }
        if index == 0 || index > count {
            return Err(ShardSpecError::OutOfRange {
                spec: spec.to_string(),
                count,
            });
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The group number of `job`: `seed position · |points| + point` (see the module doc).
    pub fn group(plan: &Plan, job: Job) -> usize {
        let seed = plan
            .seeds
            .iter()
            .position(|&s| s == job.seed)
            .unwrap_or(usize::MAX / 2);
        seed.saturating_mul(plan.points.len().max(1))
            .saturating_add(job.point)
    }

    /// Whether `job` of `plan` is played by this shard.
    pub fn contains(&self, plan: &Plan, job: Job) -> bool {
        Shard::group(plan, job) % self.count as usize == (self.index - 1) as usize
    }

    /// This shard's runs, in the plan's canonical order.
    pub fn jobs(&self, plan: &Plan) -> Vec<Job> {
        plan.jobs()
            .into_iter()
            .filter(|&j| self.contains(plan, j))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_or_are_refused() {
        assert_eq!("2/4".parse(), Ok(Shard { index: 2, count: 4 }));
        assert_eq!("1/1".parse(), Ok(Shard { index: 1, count: 1 }));
        for bad in ["a/b", "1", "1/", "/3", "-1/3", "1/3/4", "+1/3", ""] {
            assert!(
                matches!(bad.parse::<Shard>(), Err(ShardSpecError::Form(_))),
                "{bad}"
            );
        }
        assert!(matches!(
            "1/0".parse::<Shard>(),
            Err(ShardSpecError::NoShards(_))
        ));
        for bad in ["0/3", "4/3"] {
            assert!(
                matches!(
                    bad.parse::<Shard>(),
                    Err(ShardSpecError::OutOfRange { count: 3, .. })
                ),
                "{bad}"
            );
        }
        assert_eq!(
            "4/3".parse::<Shard>().unwrap_err().to_string(),
            "--shard 4/3: I must be between 1 and K = 3"
        );
    }
}
