//! `campaign.json`: what the folder's campaign is. Written when a campaign starts, read back
//! by `--resume` (is it this campaign, this shard?) and by `hawk merge` (which rebuilds the
//! plan of a shard from it).

use super::plan::{Kind, Plan, Point};
use super::shard::Shard;
use hawk_model::scenario::Scenario;
use serde::{Deserialize, Serialize};

/// `campaign.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// `compare` or `sweep` ([`Kind::stem`]).
    pub kind: String,
    /// The swept key; `null` in a compare.
    pub key: Option<String>,
    /// The swept value of each point, as given (`[null]` in a compare).
    pub values: Vec<Option<String>>,
    /// The scenario file, as given.
    pub config: String,
    /// The scenario's `name`; `null` without points.
    pub scenario: Option<String>,
    /// [`Plan::fingerprint`]: kind, points and methods, the seeds left out.
    pub fingerprint: String,
    /// The methods, in table order.
    pub methods: Vec<String>,
    /// The shard the folder plays; absent for a whole campaign.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// A shard's points with their effective scenarios, so `hawk merge` can rebuild the plan
    /// without the scenario file; absent for a whole campaign.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<StoredPoint>>,
}

/// One point of a shard's `campaign.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredPoint {
    /// The swept value; `null` in a compare.
    pub value: Option<String>,
    /// The scenario the point plays, every override applied.
    pub scenario: Scenario,
}

impl Manifest {
    /// What `campaign.json` says of `plan` (and of its shard).
    pub fn of(plan: &Plan, shard: Option<Shard>) -> Manifest {
        Manifest {
            kind: plan.kind.stem().to_owned(),
            key: match &plan.kind {
                Kind::Sweep { key } => Some(key.clone()),
                Kind::Compare => None,
            },
            values: plan.points.iter().map(|p| p.value.clone()).collect(),
            config: plan.config.clone(),
            scenario: plan.points.first().map(|p| p.scenario.name.clone()),
            fingerprint: plan.fingerprint(),
            methods: plan.methods.iter().map(|m| m.name().to_owned()).collect(),
            shard,
            points: shard.map(|_| {
                plan.points
                    .iter()
                    .map(|p| StoredPoint {
                        value: p.value.clone(),
                        scenario: p.scenario.clone(),
                    })
                    .collect()
            }),
        }
    }

    /// How the campaign of `self` differs from `ours` (their fingerprints differ), in words:
    /// `it holds a sweep`, `its methods are …`, `it sweeps … over …` or `its scenario …`.
    pub fn how_differs(&self, ours: &Manifest) -> String {
        if self.kind != ours.kind {
            format!("it holds a {}", self.kind)
        } else if self.methods != ours.methods {
            format!("its methods are {}", compact(&self.methods))
        } else if self.key != ours.key || self.values != ours.values {
            format!(
                "it sweeps {} over {}",
                compact(&self.key),
                compact(&self.values)
            )
        } else {
            format!("its scenario ({}, after overrides) differs", self.config)
        }
    }

    /// The plan this manifest was written for, with `seeds`: a shard's only (a whole
    /// campaign's manifest holds no scenarios). `Err` says what is missing or wrong.
    pub fn plan(&self, seeds: Vec<u64>) -> Result<Plan, String> {
        let kind = match self.kind.as_str() {
            "compare" => Kind::Compare,
            "sweep" => Kind::Sweep {
                key: self
                    .key
                    .clone()
                    .ok_or("key `key`: a sweep without its key")?,
            },
            k => return Err(format!("key `kind`: unknown campaign kind {k:?}")),
        };
        let points = self.points.as_ref().ok_or("key `points`: missing")?;
        let methods = self
            .methods
            .iter()
            .map(|m| m.parse().map_err(|e| format!("key `methods`: {e}")))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Plan {
            kind,
            config: self.config.clone(),
            points: points
                .iter()
                .map(|p| Point {
                    value: p.value.clone(),
                    scenario: p.scenario.clone(),
                })
                .collect(),
            methods,
            seeds,
        })
    }
}

/// `v` in an error message as the file has it: compact JSON.
fn compact<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hawk_output::json_file;
    use std::path::Path;

    /// `campaign.json` of a compare, and of shard 1/2 of a compare and of a sweep, as hawk
    /// wrote them.
    const FILES: [(&str, &str); 3] = [
        (
            "campaign-compare.json",
            include_str!("../../tests/data/campaign-compare.json"),
        ),
        (
            "campaign-compare-shard-1-of-2.json",
            include_str!("../../tests/data/campaign-compare-shard-1-of-2.json"),
        ),
        (
            "campaign-sweep-shard-1-of-2.json",
            include_str!("../../tests/data/campaign-sweep-shard-1-of-2.json"),
        ),
    ];

    #[test]
    fn campaign_json_reads_back_into_its_bytes_and_its_plan() {
        for (name, text) in FILES {
            let m: Manifest = json_file::from_text(Path::new(name), text).unwrap();
            let written = json_file::to_sorted_text(&m).unwrap();
            assert_eq!(written, text, "{name}");
            assert_eq!(
                json_file::from_text::<Manifest>(Path::new(name), &written).unwrap(),
                m
            );
            match m.shard {
                // The effective scenarios read back exactly: the plan gives the fingerprint
                // the file holds, and the file it would write is this one.
                Some(shard) => {
                    let plan = m.plan(vec![3, 4]).unwrap();
                    assert_eq!(plan.fingerprint(), m.fingerprint, "{name}");
                    assert_eq!(Manifest::of(&plan, Some(shard)), m, "{name}");
                }
                None => assert_eq!(m.plan(vec![3]).unwrap_err(), "key `points`: missing"),
            }
        }
    }

    #[test]
    fn campaigns_that_differ_say_how() {
        let read = |i: usize| -> Manifest {
            json_file::from_text(Path::new(FILES[i].0), FILES[i].1).unwrap()
        };
        let (compare, sweep) = (read(1), read(2));
        assert_eq!(sweep.how_differs(&compare), "it holds a sweep");
        let mut fewer = compare.clone();
        fewer.methods.truncate(1);
        assert_eq!(
            fewer.how_differs(&compare),
            format!("its methods are [\"{}\"]", compare.methods[0])
        );
    }
}
