//! What a campaign runs: scenario points × methods × seeds, in a fixed order.

use anyhow::anyhow;
use hawk_engine::RunSpec;
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use serde::Serialize;
use std::sync::OnceLock;

/// Compare (one scenario) or sweep (one scenario per value of a key).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// `hawk compare`: one scenario.
    Compare,
    /// `hawk sweep`: one scenario per value of `key`.
    Sweep {
        /// The swept scenario key, e.g. `params.D_com`.
        key: String,
    },
}

impl Kind {
    /// File stem of the outputs: `compare` or `sweep`.
    pub fn stem(&self) -> &'static str {
        match self {
            Kind::Compare => "compare",
            Kind::Sweep { .. } => "sweep",
        }
    }

    /// Whether it is a sweep.
    pub fn is_sweep(&self) -> bool {
        matches!(self, Kind::Sweep { .. })
    }
}

/// One scenario of the campaign: the sweep value that made it (`None` in a compare).
#[derive(Debug, Clone)]
pub struct Point {
    /// The swept value as given on the command line; `None` in a compare.
    pub value: Option<String>,
    /// The scenario it plays: the file with every `--set` and the swept value applied.
    pub scenario: Scenario,
}

/// Everything a campaign is defined by.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Compare or sweep.
    pub kind: Kind,
    /// The scenario file, as given.
    pub config: String,
    /// The scenarios, in the order of the swept values (one in a compare).
    pub points: Vec<Point>,
    /// The safety methods (`--methods`), in the order the table lists them.
    pub methods: Vec<SafetyMethod>,
    /// Seeds run for every (point, method): `first_seed, first_seed + 1, …`.
    pub seeds: Vec<u64>,
}

/// One run of the plan, by position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Job {
    /// Index into [`Plan::points`].
    pub point: usize,
    /// Index into [`Plan::methods`].
    pub method: usize,
    /// The seed itself (not an index).
    pub seed: u64,
}

impl Plan {
    /// Every run, in the campaign's canonical order (point, method, seed): the order rows are
    /// aggregated and written in, whatever order they finished in.
    pub fn jobs(&self) -> Vec<Job> {
        let mut jobs =
            Vec::with_capacity(self.points.len() * self.methods.len() * self.seeds.len());
        for point in 0..self.points.len() {
            for method in 0..self.methods.len() {
                for &seed in &self.seeds {
                    jobs.push(Job {
                        point,
                        method,
                        seed,
                    });
                }
            }
        }
        jobs
    }

    /// The run of `job` as the plan states it; nominal-path threats are placed by [`Pilots`].
    pub fn spec(&self, job: Job) -> RunSpec {
        let scenario = self.points[job.point].scenario.clone();
        RunSpec {
            seed: job.seed,
            method: self.methods[job.method],
            duration: scenario.duration,
            scenario,
        }
    }

    /// The job a (value, method, seed) row belongs to, if it is part of this plan.
    pub fn job_of(&self, value: Option<&str>, method: SafetyMethod, seed: u64) -> Option<Job> {
        let point = self
            .points
            .iter()
            .position(|p| p.value.as_deref() == value)?;
        let method = self.methods.iter().position(|&m| m == method)?;
        self.seeds.contains(&seed).then_some(Job {
            point,
            method,
            seed,
        })
    }

    /// A fingerprint of what the runs are: the effective scenarios (after overrides, so
    /// comments or key order in the file do not matter), the swept key and values, and the
    /// methods. Seeds are left out on purpose: `--resume --seeds K'` may extend a campaign.
    ///
    /// FNV-1a (64 bit) over the JSON form: stable across Rust versions, unlike std's hasher.
    pub fn fingerprint(&self) -> String {
        let points: Vec<(&Option<String>, &Scenario)> = self
            .points
            .iter()
            .map(|p| (&p.value, &p.scenario))
            .collect();
        let methods: Vec<&str> = self.methods.iter().map(|m| m.name()).collect();
        let doc = serde_json::json!({
            "kind": self.kind,
            "points": points,
            "methods": methods,
        });
        format!("{:016x}", fnv1a(doc.to_string().as_bytes()))
    }

    /// [`Plan::fingerprint`] with the seeds: what every shard of one campaign has in common
    /// (`hawk merge` refuses shards whose campaign fingerprints differ).
    pub fn campaign_fingerprint(&self) -> String {
        let doc = serde_json::json!({
            "plan": self.fingerprint(),
            "seeds": self.seeds,
        });
        format!("{:016x}", fnv1a(doc.to_string().as_bytes()))
    }
}

/// The scenario each (point, seed) of a plan plays once its nominal-path threats are placed:
/// the pilot of a seed is flown by the first worker that needs it, the others of that seed
/// wait for it and share it, so every method meets the same threats and no pilot flies twice.
/// Points without nominal-path threats fly no pilot and keep nothing here.
pub struct Pilots {
    seeds: Vec<u64>,
    /// Index point · |seeds| + seed's position. The error is kept as text, for every job of
    /// the seed to report.
    resolved: Vec<OnceLock<Result<Scenario, String>>>,
}

impl Pilots {
    /// No pilot flown yet: an empty slot for every (point, seed) of `plan`.
    pub fn new(plan: &Plan) -> Pilots {
        Pilots {
            seeds: plan.seeds.clone(),
            resolved: (0..plan.points.len() * plan.seeds.len())
                .map(|_| OnceLock::new())
                .collect(),
        }
    }

    /// [`Plan::spec`] with the threats of its (point, seed) placed.
    pub fn spec(&self, plan: &Plan, job: Job) -> anyhow::Result<RunSpec> {
        let mut spec = plan.spec(job);
        if !spec.scenario.needs_pilot() {
            return Ok(spec);
        }
        let at = self
            .seeds
            .iter()
            .position(|&s| s == job.seed)
            .map(|k| job.point * self.seeds.len() + k)
            .filter(|&i| i < self.resolved.len())
            .ok_or_else(|| anyhow!("seed {} is not in the campaign's plan", job.seed))?;
        let resolved = self.resolved[at].get_or_init(|| {
            hawk_engine::pilot::resolve_threats(&spec.scenario, job.seed)
                .map_err(|e| format!("{e:#}"))
        });
        spec.scenario = resolved
            .as_ref()
            .map_err(|e| anyhow!("seed {}: {e}", job.seed))?
            .clone();
        Ok(spec)
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
