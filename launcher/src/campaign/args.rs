//! The flags of `hawk compare` and `hawk sweep`, and how they become a [`Plan`].

use super::plan::{Kind, Plan, Point};
use crate::input::load_scenario;
use anyhow::{anyhow, bail, Context};
use clap::Args;
use hawk_agent::safety::methods;
use hawk_model::SafetyMethod;
use std::path::PathBuf;

/// The default methods: the paper's, its three baselines (§4.2) and hawk's `vo-cbf-horizon`.
pub const DEFAULT_METHODS: [SafetyMethod; 5] = [
    SafetyMethod::PROPOSED,
    SafetyMethod::NONE,
    SafetyMethod::APF,
    SafetyMethod::DISTANCE_CBF,
    SafetyMethod::VO_CBF_HORIZON,
];

/// Flags shared by `compare` and `sweep`.
#[derive(Debug, Clone, Args)]
pub struct CampaignArgs {
    /// Scenario file (TOML), e.g. configs/paper-4.1.toml.
    pub config: PathBuf,
    /// Seeds per method (and per swept value): the scenario's `seed`, seed+1, …, seed+K−1.
    #[arg(long, value_name = "K", default_value_t = 100)]
    pub seeds: u64,
    /// First seed instead of the scenario's `seed`.
    #[arg(long, value_name = "S")]
    pub first_seed: Option<u64>,
    /// Safety methods, comma-separated, in table order, by the names `hawk methods` lists.
    /// Every method is tested against proposed on the same seeds (McNemar's exact p).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "M,M,…",
        default_value = "proposed,none,apf,distance-cbf,vo-cbf-horizon"
    )]
    pub methods: Vec<String>,
    /// Worker threads, each playing whole runs (default: all cores). The table does not
    /// depend on it.
    #[arg(long, short, value_name = "J")]
    pub jobs: Option<usize>,
    // clap prints this text as --help; rustdoc would read <scenario> as an HTML tag.
    #[allow(rustdoc::invalid_html_tags)]
    /// Campaign folder (default: runs/<scenario>-compare or runs/<scenario>-sweep-<key>,
    /// with a numbered suffix rather than reuse an earlier campaign's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the campaign in --out: runs already in its CSV are not played again. The
    /// folder must hold the same campaign (scenario after overrides, swept values, methods);
    /// --seeds may differ, e.g. to add seeds.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Start over in an --out folder that holds a campaign (its results are replaced).
    #[arg(long)]
    pub force: bool,
    /// Skip the PNG plot.
    #[arg(long)]
    pub no_plots: bool,
    /// Print nothing but errors (no progress bar, no table).
    #[arg(long, short)]
    pub quiet: bool,
    /// Play only shard I of K of the runs (1 ≤ I ≤ K), into its own --out folder; `hawk
    /// merge` puts the K shard folders together. Shard I plays every method of the (value,
    /// seed) pairs numbered g = seed position · values + value position with g mod K = I−1.
    #[arg(long, value_name = "I/K")]
    pub shard: Option<String>,
}

/// `hawk compare`.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// The options every campaign has.
    #[command(flatten)]
    pub campaign: CampaignArgs,
    /// Override a scenario key for every run, e.g. --set params.D_com=4000.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    // clap prints this text as --help; rustdoc would read <SEED> as an HTML tag.
    #[allow(rustdoc::invalid_html_tags)]
    /// Instead of a campaign, draw the paper's Figure 5 for one seed: play SEED with every
    /// method of --methods and write the top views side by side, one panel per method
    /// titled with its outcome (trajectories, threats, targets; arrivals, kills and
    /// collisions marked) to fig5_<SEED>.png in the campaign folder (--out, default
    /// runs/<scenario>-compare, next to that campaign's results). Nothing else in the folder
    /// is touched; an earlier figure of the seed is replaced.
    #[arg(
        long,
        value_name = "SEED",
        conflicts_with_all = ["seeds", "first_seed", "resume", "force", "no_plots", "shard"]
    )]
    pub figure: Option<u64>,
}

/// `hawk sweep`.
#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// The options every campaign has.
    #[command(flatten)]
    pub campaign: CampaignArgs,
    /// The swept key and its values, e.g. --set params.D_com=2000,4000,10000 (commas inside
    /// [..] or quotes do not split). Further --set KEY=VALUE flags with one value fix a key
    /// for every run; exactly one --set may list several values.
    #[arg(long = "set", value_name = "KEY=V1,V2,…", required = true)]
    pub set: Vec<String>,
}

/// Parses `--methods`: known names, none twice, at least one.
pub fn parse_methods(names: &[String]) -> anyhow::Result<Vec<SafetyMethod>> {
    let mut out: Vec<SafetyMethod> = Vec::new();
    for n in names.iter().map(|n| n.trim()).filter(|n| !n.is_empty()) {
        let m = methods::resolve(n).map_err(|e| anyhow!("--methods: {e}"))?;
        if out.contains(&m) {
            bail!("--methods: `{n}` is listed twice");
        }
        out.push(m);
    }
    if out.is_empty() {
        bail!("--methods: no method given");
    }
    Ok(out)
}

/// Splits `V1,V2,…` at the commas outside brackets, braces and quotes.
pub fn split_values(list: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    for c in list.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth <= 0 => {
                out.push(cur.trim().to_string());
                cur.clear();
                continue;
            }
            _ => {}
        }
        cur.push(c);
    }
    out.push(cur.trim().to_string());
    out
}

fn key_value(set: &str) -> anyhow::Result<(String, String)> {
    hawk_model::scenario::split_override(set)
        .ok_or_else(|| anyhow!("--set {set}: expected KEY=VALUE"))
}

/// The swept key, its values and the fixed overrides of a sweep's `--set` flags.
pub fn sweep_sets(sets: &[String]) -> anyhow::Result<(String, Vec<String>, Vec<String>)> {
    let parsed = sets
        .iter()
        .map(|s| key_value(s).map(|(k, v)| (k, split_values(&v))))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let multi: Vec<usize> = (0..parsed.len())
        .filter(|&i| parsed[i].1.len() > 1)
        .collect();
    let swept = match (multi.as_slice(), parsed.len()) {
        ([i], _) => *i,
        ([], 1) => 0,
        ([], _) => {
            bail!("--set: no key lists several values to sweep (e.g. --set params.D_com=2000,4000)")
        }
        (_, _) => bail!(
            "--set: sweep one key at a time; several list values: {}",
            multi
                .iter()
                .map(|&i| parsed[i].0.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let (key, values) = parsed[swept].clone();
    if let Some(v) = values.iter().find(|v| v.is_empty()) {
        bail!("--set {key}: empty value in the list `{v}`");
    }
    for (i, v) in values.iter().enumerate() {
        if values[..i].contains(v) {
            bail!("--set {key}: value `{v}` is listed twice");
        }
    }
    let fixed = sets
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != swept)
        .map(|(_, s)| s.clone())
        .collect();
    Ok((key, values, fixed))
}

fn seeds(args: &CampaignArgs, scenario_seed: u64) -> anyhow::Result<Vec<u64>> {
    if args.seeds == 0 {
        bail!("--seeds: must be at least 1");
    }
    let first = args.first_seed.unwrap_or(scenario_seed);
    first
        .checked_add(args.seeds - 1)
        .with_context(|| format!("--seeds {}: seeds past {} overflow", args.seeds, first))?;
    Ok((0..args.seeds).map(|k| first + k).collect())
}

/// The plan of `hawk compare`. Errors name the file, flag or key at fault.
pub fn compare_plan(args: &CompareArgs) -> anyhow::Result<Plan> {
    let a = &args.campaign;
    let methods = parse_methods(&a.methods)?;
    let scenario = load_scenario(&a.config, &args.set)?;
    let seeds = seeds(a, scenario.seed)?;
    Ok(Plan {
        kind: Kind::Compare,
        config: a.config.display().to_string(),
        points: vec![Point {
            value: None,
            scenario,
        }],
        methods,
        seeds,
    })
}

/// The plan of `hawk sweep`: every value's scenario is loaded (and validated) up front.
pub fn sweep_plan(args: &SweepArgs) -> anyhow::Result<Plan> {
    let a = &args.campaign;
    let methods = parse_methods(&a.methods)?;
    let (key, values, fixed) = sweep_sets(&args.set)?;
    let points = values
        .iter()
        .map(|v| {
            let mut sets = fixed.clone();
            sets.push(format!("{key}={v}"));
            load_scenario(&a.config, &sets).map(|scenario| Point {
                value: Some(v.clone()),
                scenario,
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let seeds = seeds(a, points[0].scenario.seed)?;
    Ok(Plan {
        kind: Kind::Sweep { key },
        config: a.config.display().to_string(),
        points,
        methods,
        seeds,
    })
}
