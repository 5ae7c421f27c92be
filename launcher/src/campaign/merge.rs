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

use super::folder::{self, MANIFEST};
use super::manifest::Manifest;
use super::plan::{Job, Kind, Plan};
use super::record::RunRecord;
use super::results::{self, Results, Seeds};
use super::shard::Shard;
use super::{report, write_outputs, Finished, Options};
use anyhow::{anyhow, bail};
use clap::Args;
use hawk_output::json_file;
use hawk_runtime::error::{Classify, Failure};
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

/// One shard folder, read and checked on its own.
struct ShardFolder {
    dir: PathBuf,
    manifest: Manifest,
    results: Results<()>,
    shard: Shard,
    campaign: String,
}

fn read_shard(dir: &Path) -> anyhow::Result<ShardFolder> {
    let d = dir.display();
    let manifest_path = dir.join(MANIFEST);
    if !manifest_path.exists() {
        bail!("{d}: not a shard folder (it has no {MANIFEST})");
    }
    let manifest: Manifest =
        json_file::read(&manifest_path).map_err(|e| anyhow!("{d}: not a shard folder ({e})"))?;
    let Some(shard) = manifest.shard else {
        bail!("{d}: holds a whole campaign, not a shard (it was not run with --shard)");
    };
    let json_path = dir.join(format!("{}.json", manifest.kind));
    if !json_path.exists() {
        bail!(
            "{d}: shard {shard} is not finished (it has no {}; `--resume --shard {shard} --out {d}` finishes it)",
            json_path.display()
        );
    }
    let results = results::read(&json_path, &manifest.kind)?;
    if !results.complete {
        bail!(
            "{d}: shard {shard} is not complete ({} of {} runs finished; `--resume --shard {shard} --out {d}` finishes it)",
            results.runs_finished,
            results.runs_planned
        );
    }
    let Some(campaign) = results
        .shard
        .as_ref()
        .filter(|r| r.shard() == shard)
        .map(|r| r.campaign.clone())
    else {
        bail!(
            "{d}: {} is not the JSON of shard {shard} ({MANIFEST} and it disagree)",
            json_path.display()
        );
    };
    Ok(ShardFolder {
        dir: dir.to_path_buf(),
        manifest,
        results,
        shard,
        campaign,
    })
}

/// The campaign's plan, from a shard's `campaign.json` and JSON.
fn plan_of(s: &ShardFolder) -> anyhow::Result<Plan> {
    let d = s.dir.display();
    let Seeds {
        first: Some(first),
        count,
    } = s.results.seeds
    else {
        bail!("{d}: its JSON does not say the first seed (key `seeds.first` is null)");
    };
    let plan = s
        .manifest
        .plan((0..count).map(|k| first + k).collect())
        .map_err(|e| anyhow!("{d}: {MANIFEST}: {e}"))?;
    if plan.fingerprint() != s.manifest.fingerprint || plan.campaign_fingerprint() != s.campaign {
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
            let what = if s.manifest.fingerprint != first.manifest.fingerprint {
                s.manifest.how_differs(&first.manifest)
            } else {
                let seeds = s.results.seeds;
                format!(
                    "its seeds are {} from {}",
                    seeds.count,
                    seeds.first.map_or("null".to_owned(), |f| f.to_string())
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

    let sum =
        |of: fn(&Results<()>) -> usize| -> usize { shards.iter().map(|s| of(&s.results)).sum() };
    let finished = Finished {
        table: report::table(&plan, &records),
        executed: sum(|r| r.runs_executed),
        resumed: sum(|r| r.runs_resumed),
        planned: plan.jobs().len(),
        interrupted: false,
        records,
        wall_s: shards.iter().map(|s| s.results.wall_s).sum(),
    };
    let opts = Options {
        out: args.out.clone(),
        jobs: shards.iter().map(|s| s.results.jobs).max().unwrap_or(1),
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

#[cfg(test)]
mod tests {
    use super::*;

    const MANIFEST_TEXT: &str = include_str!("../../tests/data/campaign-compare-shard-1-of-2.json");
    const COMPARE_SHARD: &str = include_str!("../../tests/data/compare-shard-1-of-2.json");

    /// A shard folder holding the fixture's `campaign.json` and `compare` as its JSON.
    fn shard_dir(name: &str, compare: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hawk-merge-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(MANIFEST), MANIFEST_TEXT).unwrap();
        std::fs::write(dir.join("compare.json"), compare).unwrap();
        dir
    }

    fn refusal(name: &str, compare: &str) -> (PathBuf, String) {
        let dir = shard_dir(name, compare);
        let e = read_shard(&dir).err().expect("refused").to_string();
        std::fs::remove_dir_all(&dir).ok();
        (dir.join("compare.json"), e)
    }

    #[test]
    fn a_shard_reads_typed_and_rebuilds_its_plan() {
        let dir = shard_dir("good", COMPARE_SHARD);
        let s = read_shard(&dir).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(s.shard, Shard { index: 1, count: 2 });
        assert!(s.results.complete);
        let plan = plan_of(&s).unwrap();
        assert_eq!(plan.seeds, [3, 4, 5, 6]);
        assert_eq!(plan.campaign_fingerprint(), s.campaign);
    }

    #[test]
    fn a_malformed_compare_json_is_refused_naming_the_file_and_the_key() {
        let cases = [
            (
                "\"complete\": true",
                "\"complete\": \"yes\"",
                "key `complete`: invalid type: string \"yes\", expected a boolean",
            ),
            ("  \"jobs\": 2,\n", "", "missing field `jobs`"),
            (
                "\"first\": 3",
                "\"first\": -3",
                "key `seeds.first`: invalid value: integer `-3`",
            ),
            (
                "\"failed_runs\": ",
                "\"failed_runs\": \"none\", \"x\": ",
                "key `table[0].failed_runs`: invalid type: string \"none\"",
            ),
        ];
        for (i, (from, to, want)) in cases.into_iter().enumerate() {
            assert!(COMPARE_SHARD.contains(from), "{from}");
            let bad = COMPARE_SHARD.replacen(from, to, 1);
            let (file, e) = refusal(&format!("bad{i}"), &bad);
            assert!(
                e.starts_with(&format!("{}: ", file.display())) && e.contains(want),
                "{e}\nwanted {want}"
            );
        }
    }
}
