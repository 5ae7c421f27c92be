//! `hawk merge OUT DIR…`: the shard folders of one campaign (`--shard I/K`, see [`super::shard`])
//! put back together into OUT, which then holds exactly what the campaign run on one machine
//! holds: `campaign.json`, `compare.csv`, `compare.json`, `compare.png` (`sweep.*`), rows in
//! the same canonical order, so the CSV and the JSON equal the one-machine campaign's but for
//! how it ran: `wall_s` (per run in the CSV; in the JSON the sum of the shards'), `jobs` (the
//! most any shard used), `command_line` (the merge's) and `runs_resumed` / `runs_executed`
//! (summed over the shards).
//!
//! Refused, with one line naming the folder and the reason (exit 2):
//! - a folder that is not a shard (no `campaign.json`, or one without a shard);
//! - a shard of another campaign: the campaign fingerprint ([`Plan::campaign_fingerprint`]:
//!   kind, swept key and values, methods, the effective scenario of every point, and the
//!   seeds) differs from the first folder's;
//! - shards of different K, a shard given twice, a shard of 1..K missing;
//! - an unfinished shard (its JSON missing or not `complete`, or its CSV short of its runs),
//!   or a CSV holding a run twice or a run of another shard.
//!
//! The plan is rebuilt from the first shard's `campaign.json` (which holds the effective
//! scenarios) and its JSON (the seeds); it must give the fingerprints recorded there.

use super::folder::{self, how_differs, MANIFEST};
use super::plan::{Job, Kind, Plan, Point};
use super::record::RunRecord;
use super::shard::Shard;
use super::{report, write_outputs, Finished, Options};
use crate::error::{Classify, Failure};
use anyhow::{anyhow, bail, Context};
use clap::Args;
use hawk_model::scenario::Scenario;
use serde::Deserialize;
use serde_json::Value;
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

/// `hawk merge`.
#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// Folder to write the merged campaign into (new or empty, unless --force).
    pub out: PathBuf,
    /// The shard folders (the --out of each `--shard I/K`), every shard 1..K once, any order.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Write into an OUT that holds a campaign or other files (its results are replaced).
    #[arg(long)]
    pub force: bool,
    /// Skip the PNG plot.
    #[arg(long)]
    pub no_plots: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// One point of a shard's `campaign.json`.
#[derive(Deserialize)]
struct StoredPoint {
    value: Option<String>,
    scenario: Scenario,
}

/// One shard folder, read and checked on its own.
struct ShardFolder {
    dir: PathBuf,
    manifest: Value,
    json: Value,
    shard: Shard,
    campaign: String,
}

fn read_json(path: &Path) -> anyhow::Result<Value> {
    let text = std::fs::read_to_string(path)?;
    Ok(serde_json::from_str(&text)?)
}

fn read_shard(dir: &Path) -> anyhow::Result<ShardFolder> {
    let d = dir.display();
    let manifest = read_json(&dir.join(MANIFEST))
        .map_err(|e| anyhow!("{d}: not a shard folder (its {MANIFEST}: {e})"))?;
    let shard: Shard = match manifest.get("shard") {
        Some(s) => serde_json::from_value(s.clone())
            .map_err(|e| anyhow!("{d}: {MANIFEST}: unreadable shard: {e}"))?,
        None => bail!("{d}: holds a whole campaign, not a shard (it was not run with --shard)"),
    };
    let stem = manifest["kind"].as_str().unwrap_or("compare");
    let json_path = dir.join(format!("{stem}.json"));
    let json = read_json(&json_path).map_err(|e| {
        anyhow!("{d}: shard {shard} is not finished ({}: {e}; `--resume --shard {shard} --out {d}` finishes it)", json_path.display())
    })?;
    if json["complete"] != Value::Bool(true) {
        bail!(
            "{d}: shard {shard} is not complete ({} of {} runs finished; `--resume --shard {shard} --out {d}` finishes it)",
            json["runs_finished"],
            json["runs_planned"]
        );
    }
    let marked: Option<Shard> = serde_json::from_value(json["shard"].clone()).ok();
    if marked != Some(shard) {
        bail!(
            "{d}: {} is not the JSON of shard {shard} ({MANIFEST} and it disagree)",
            json_path.display()
        );
    }
    let campaign = json["shard"]["campaign"]
        .as_str()
        .ok_or_else(|| anyhow!("{d}: {}: no campaign fingerprint", json_path.display()))?
        .to_string();
    Ok(ShardFolder {
        dir: dir.to_path_buf(),
        manifest,
        json,
        shard,
        campaign,
    })
}

/// The campaign's plan, from a shard's `campaign.json` and JSON.
fn plan_of(s: &ShardFolder) -> anyhow::Result<Plan> {
    let d = s.dir.display();
    let m = &s.manifest;
    let kind = match m["kind"].as_str() {
        Some("compare") => Kind::Compare,
        Some("sweep") => Kind::Sweep {
            key: m["key"]
                .as_str()
                .ok_or_else(|| anyhow!("{d}: {MANIFEST}: a sweep without its key"))?
                .to_string(),
        },
        k => bail!("{d}: {MANIFEST}: unknown campaign kind {k:?}"),
    };
    let points: Vec<StoredPoint> = serde_json::from_value(m["points"].clone())
        .with_context(|| format!("{d}: {MANIFEST}: unreadable points"))?;
    let methods = m["methods"]
        .as_array()
        .ok_or_else(|| anyhow!("{d}: {MANIFEST}: no methods"))?
        .iter()
        .map(|v| {
            v.as_str()
                .unwrap_or_default()
                .parse()
                .map_err(|e| anyhow!("{d}: {MANIFEST}: {e}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let (first, count) = match (
        s.json["seeds"]["first"].as_u64(),
        s.json["seeds"]["count"].as_u64(),
    ) {
        (Some(f), Some(c)) => (f, c),
        _ => bail!("{d}: its JSON does not say the seeds"),
    };
    let plan = Plan {
        kind,
        config: m["config"].as_str().unwrap_or_default().to_string(),
        points: points
            .into_iter()
            .map(|p| Point {
                value: p.value,
                scenario: p.scenario,
            })
            .collect(),
        methods,
        seeds: (0..count).map(|k| first + k).collect(),
    };
    if Some(plan.fingerprint().as_str()) != m["fingerprint"].as_str()
        || plan.campaign_fingerprint() != s.campaign
    {
        bail!("{d}: {MANIFEST} does not give back the campaign's fingerprint (edited by hand?)");
    }
    Ok(plan)
}

/// Checks that `shards` are every shard of one campaign, once each.
fn check_set(shards: &[ShardFolder]) -> anyhow::Result<()> {
    let first = &shards[0];
    let k = first.shard.count;
    let mut seen: BTreeMap<u32, &Path> = BTreeMap::new();
    for s in shards {
        let d = s.dir.display();
        if s.campaign != first.campaign {
            let what = if s.manifest.get("fingerprint") != first.manifest.get("fingerprint") {
                how_differs(&s.manifest, &first.manifest)
            } else {
                format!(
                    "its seeds are {} from {}",
                    s.json["seeds"]["count"], s.json["seeds"]["first"]
                )
            };
            bail!(
                "{d}: a shard of another campaign than {} ({what})",
                first.dir.display()
            );
        }
        if s.shard.count != k {
            bail!(
                "{d}: shard {} of a split into {}, but {} is shard {} of {k}",
                s.shard,
                s.shard.count,
                first.dir.display(),
                first.shard
            );
        }
        if let Some(other) = seen.insert(s.shard.index, &s.dir) {
            bail!(
                "{d}: shard {} is given twice (also {})",
                s.shard,
                other.display()
            );
        }
    }
    let missing: Vec<String> = (1..=k)
        .filter(|i| !seen.contains_key(i))
        .map(|i| format!("{i}/{k}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard{} {} of the campaign in {} missing",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            first.dir.display()
        );
    }
    Ok(())
}

/// A shard's rows: its runs by job, and the rows outside the plan.
type ShardRows = (Vec<(Job, RunRecord)>, Vec<RunRecord>);

/// The rows of shard `s` of `plan`: exactly its runs, each once; rows outside the plan (seeds
/// beyond it) are returned apart, as a resumed one-machine campaign keeps them.
fn rows_of(s: &ShardFolder, plan: &Plan) -> anyhow::Result<ShardRows> {
    let d = s.dir.display();
    let csv = folder::csv_path(&s.dir, plan);
    let rows = folder::read_rows(&csv, plan.kind.is_sweep()).map_err(|e| anyhow!("{d}: {e:#}"))?;
    let mut mine = Vec::new();
    let mut foreign = Vec::new();
    let mut done = HashSet::new();
    for r in rows {
        let Some(job) = plan.job_of(r.value.as_deref(), r.method, r.seed) else {
            foreign.push(r);
            continue;
        };
        let run = format!(
            "{}{} seed {}",
            r.value
                .as_deref()
                .map(|v| format!("{v} "))
                .unwrap_or_default(),
            r.method.name(),
            r.seed
        );
        if !s.shard.contains(plan, job) {
            bail!("{d}: its CSV holds {run}, a run of another shard");
        }
        if !done.insert(job) {
            bail!("{d}: its CSV holds {run} twice");
        }
        mine.push((job, r));
    }
    let planned = s.shard.jobs(plan).len();
    if mine.len() != planned {
        bail!(
            "{d}: shard {} is not complete: its CSV has {} of its {planned} runs",
            s.shard,
            mine.len()
        );
    }
    Ok((mine, foreign))
}

/// `hawk merge`: exit 0 merged, 2 the shards do not make one whole campaign (or OUT is taken),
/// 3 writing OUT failed.
pub fn merge_main(args: &MergeArgs) -> Result<(), Failure> {
    let shards = args
        .dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<anyhow::Result<Vec<_>>>()
        .bad_input()?;
    check_set(&shards).bad_input()?;
    let plan = plan_of(&shards[0]).bad_input()?;
    let mut keyed = Vec::new();
    let mut foreign = Vec::new();
    for s in &shards {
        let (mine, other) = rows_of(s, &plan).bad_input()?;
        keyed.extend(mine);
        foreign.extend(other);
    }
    keyed.sort_by_key(|(j, _)| *j);
    let records: Vec<RunRecord> = keyed.into_iter().map(|(_, r)| r).collect();

    let sum = |key: &str| -> u64 { shards.iter().filter_map(|s| s.json[key].as_u64()).sum() };
    let finished = Finished {
        table: report::table(&plan, &records),
        executed: sum("runs_executed") as usize,
        resumed: sum("runs_resumed") as usize,
        planned: plan.jobs().len(),
        interrupted: false,
        records,
        wall_s: shards
            .iter()
            .filter_map(|s| s.json["wall_s"].as_f64())
            .sum(),
    };
    let opts = Options {
        out: args.out.clone(),
        jobs: shards
            .iter()
            .filter_map(|s| s.json["jobs"].as_u64())
            .max()
            .unwrap_or(1) as usize,
        resume: false,
        force: args.force,
        plots: !args.no_plots,
        progress: false,
        command_line: std::env::args().collect(),
        shard: None,
    };
    folder::prepare(&opts.out, &plan, false, opts.force, None).bad_input()?;
    write_outputs(&plan, &opts, &finished, &foreign).runtime()?;
    if !args.quiet {
        let name = plan
            .points
            .first()
            .map(|p| p.scenario.name.as_str())
            .unwrap_or("");
        println!(
            "{name} · {} · merged from {} shards",
            plan.kind.stem(),
            shards.len()
        );
        let key = match &plan.kind {
            Kind::Sweep { key } => Some(key.as_str()),
            Kind::Compare => None,
        };
        print!("{}", report::render(key, &finished.table));
        println!("{} runs", finished.records.len());
        println!("campaign folder: {}", opts.out.display());
    }
    Ok(())
}
