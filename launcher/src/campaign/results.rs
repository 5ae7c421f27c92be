//! `compare.json` / `sweep.json`: the campaign's table and how the campaign ran, written at
//! the end of a campaign (and of a merge) and read back by `hawk merge` from each shard.

use super::plan::{Kind, Plan};
use super::report::{MethodStats, PointStats};
use super::shard::Shard;
use super::{Finished, Options};
use hawk_output::json_file::{self, JsonFileError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `compare.json` (`T` = [`CompareTable`]) or `sweep.json` (`T` = [`SweepTable`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results<T> {
    /// `compare` or `sweep`.
    pub kind: String,
    /// The scenario file, as given.
    pub config: String,
    /// The scenario's `name` (empty without points).
    pub scenario: String,
    /// [`Plan::fingerprint`].
    pub fingerprint: String,
    /// The methods, in table order.
    pub methods: Vec<String>,
    /// The seeds every (point, method) ran.
    pub seeds: Seeds,
    /// The command that wrote the file.
    pub command_line: Vec<String>,
    /// Runs in the plan (of the shard, for a shard).
    pub runs_planned: usize,
    /// Runs finished.
    pub runs_finished: usize,
    /// Every planned run finished (not interrupted).
    pub complete: bool,
    /// Runs found finished in the folder.
    pub runs_resumed: usize,
    /// Runs played by the command.
    pub runs_executed: usize,
    /// Worker threads (`--jobs`).
    pub jobs: usize,
    /// Wall time of the command (s), resumed runs not included.
    pub wall_s: f64,
    /// The shard the folder played; absent for a whole campaign.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardRuns>,
    /// The swept key; a sweep's only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub key: Option<String>,
    /// The swept values, in point order; a sweep's only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<Option<String>>>,
    /// The table.
    pub table: T,
}

/// A compare's table: one entry per method (`null` without points).
pub type CompareTable = Option<Vec<MethodStats>>;
/// A sweep's table: one entry per point.
pub type SweepTable = Vec<PointStats>;

/// `seeds`: the first seed and how many.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Seeds {
    /// The first seed; `null` without seeds.
    pub first: Option<u64>,
    /// How many consecutive seeds.
    pub count: u64,
}

/// `shard`: which shard the folder played and its runs.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardRuns {
    /// I.
    pub index: u32,
    /// K.
    pub count: u32,
    /// [`Plan::campaign_fingerprint`]: what every shard of the campaign has in common.
    pub campaign: String,
    /// Runs of the shard.
    pub run_count: usize,
    /// The shard's finished runs, in canonical order.
    pub runs: Vec<ShardRun>,
}

impl ShardRuns {
    /// The shard, without its runs.
    pub fn shard(&self) -> Shard {
        Shard {
            index: self.index,
            count: self.count,
        }
    }
}

/// One finished run of a shard.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardRun {
    /// The method's name.
    pub method: String,
    /// The seed.
    pub seed: u64,
    /// The swept value; absent in a compare.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<String>,
}

impl<T> Results<T> {
    /// The same results without their table (what `hawk merge` needs of a shard's file).
    pub fn without_table(self) -> Results<()> {
        Results {
            kind: self.kind,
            config: self.config,
            scenario: self.scenario,
            fingerprint: self.fingerprint,
            methods: self.methods,
            seeds: self.seeds,
            command_line: self.command_line,
            runs_planned: self.runs_planned,
            runs_finished: self.runs_finished,
            complete: self.complete,
            runs_resumed: self.runs_resumed,
            runs_executed: self.runs_executed,
            jobs: self.jobs,
            wall_s: self.wall_s,
            shard: self.shard,
            key: self.key,
            values: self.values,
            table: (),
        }
    }
}

/// The results of `f`, a finished campaign of `plan` carried out with `opts`, around `table`.
fn of<T>(plan: &Plan, opts: &Options, f: &Finished, table: T) -> Results<T> {
    let (key, values) = match &plan.kind {
        Kind::Compare => (None, None),
        Kind::Sweep { key } => (
            Some(key.clone()),
            Some(plan.points.iter().map(|p| p.value.clone()).collect()),
        ),
    };
    Results {
        kind: plan.kind.stem().to_owned(),
        config: plan.config.clone(),
        scenario: plan
            .points
            .first()
            .map(|p| p.scenario.name.clone())
            .unwrap_or_default(),
        fingerprint: plan.fingerprint(),
        methods: plan.methods.iter().map(|m| m.name().to_owned()).collect(),
        seeds: Seeds {
            first: plan.seeds.first().copied(),
            count: plan.seeds.len() as u64,
        },
        command_line: opts.command_line.clone(),
        runs_planned: f.planned,
        runs_finished: f.records.len(),
        complete: !f.interrupted,
        runs_resumed: f.resumed,
        runs_executed: f.executed,
        jobs: opts.jobs,
        wall_s: f.wall_s,
        shard: opts.shard.map(|s| ShardRuns {
            index: s.index,
            count: s.count,
            campaign: plan.campaign_fingerprint(),
            run_count: f.planned,
            runs: f
                .records
                .iter()
                .map(|r| ShardRun {
                    method: r.method.name().to_owned(),
                    seed: r.seed,
                    value: r.value.clone(),
                })
                .collect(),
        }),
        key,
        values,
        table,
    }
}

/// The text of the results file of `f` ([`json_file::to_sorted_text`]: keys in lexical order).
pub fn text(plan: &Plan, opts: &Options, f: &Finished) -> serde_json::Result<String> {
    match &plan.kind {
        Kind::Compare => {
            let table: CompareTable = f.table.first().map(|p| p.methods.clone());
            json_file::to_sorted_text(&of(plan, opts, f, table))
        }
        Kind::Sweep { .. } => json_file::to_sorted_text(&of(plan, opts, f, f.table.clone())),
    }
}

/// Reads the results file at `path` of a campaign of kind `kind` ([`Kind::stem`]), table and
/// all, and returns it without its table; an error names the file and the key.
pub fn read(path: &Path, kind: &str) -> Result<Results<()>, JsonFileError> {
    Ok(if kind == "sweep" {
        json_file::read::<Results<SweepTable>>(path)?.without_table()
    } else {
        json_file::read::<Results<CompareTable>>(path)?.without_table()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::de::DeserializeOwned;
    use std::fmt::Debug;

    /// The results files of a compare, of shard 1/2 of a compare and of shard 1/2 of a sweep,
    /// as hawk wrote them.
    pub(crate) const COMPARE: &str = include_str!("../../tests/data/compare.json");
    pub(crate) const COMPARE_SHARD: &str =
        include_str!("../../tests/data/compare-shard-1-of-2.json");
    pub(crate) const SWEEP_SHARD: &str = include_str!("../../tests/data/sweep-shard-1-of-2.json");

    /// `text` read as a `T` and written again is `text`, byte for byte; read again, the same `T`.
    fn round_trip<T: Serialize + DeserializeOwned + PartialEq + Debug>(
        name: &str,
        text: &str,
    ) -> T {
        let v: T = json_file::from_text(Path::new(name), text).unwrap();
        let written = json_file::to_sorted_text(&v).unwrap();
        assert_eq!(written, text, "{name}");
        assert_eq!(
            json_file::from_text::<T>(Path::new(name), &written).unwrap(),
            v
        );
        v
    }

    #[test]
    fn compare_and_sweep_json_read_back_into_their_bytes() {
        let c: Results<CompareTable> = round_trip("compare.json", COMPARE);
        assert!(c.complete && c.shard.is_none() && c.key.is_none());
        assert_eq!(c.table.map(|t| t.len()), Some(c.methods.len()));
        let s: Results<CompareTable> = round_trip("compare-shard-1-of-2.json", COMPARE_SHARD);
        let shard = s.shard.expect("a shard section");
        assert_eq!(shard.shard(), Shard { index: 1, count: 2 });
        assert_eq!(shard.runs.len(), shard.run_count);
        let w: Results<SweepTable> = round_trip("sweep-shard-1-of-2.json", SWEEP_SHARD);
        assert_eq!(w.values.map(|v| v.len()), Some(w.table.len()));
        assert!(w.key.is_some());
    }

    #[test]
    fn a_results_file_of_the_wrong_kind_is_refused_naming_the_key() {
        // A sweep's table is a list of points: not a compare's list of methods.
        let e = read_text("sweep.json", SWEEP_SHARD, "compare")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("sweep.json: key `table[0]"), "{e}");
        assert!(read_text("sweep.json", SWEEP_SHARD, "sweep").is_ok());
    }

    fn read_text(name: &str, text: &str, kind: &str) -> Result<Results<()>, JsonFileError> {
        let dir = std::env::temp_dir().join(format!("hawk-results-{}-{kind}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let got = read(&path, kind).map_err(|e| match e {
            JsonFileError::Content { key, message, .. } => JsonFileError::Content {
                path: name.into(),
                key,
                message,
            },
            other => other,
        });
        std::fs::remove_dir_all(&dir).ok();
        got
    }
}
