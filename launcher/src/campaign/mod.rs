//! `hawk compare` and `hawk sweep`: many in-process runs, in parallel, aggregated into a table
//! with confidence intervals, a CSV of every run, a JSON of the table and a plot.
//!
//! Decisions:
//! - Seeds: the scenario's `seed` (or `--first-seed`), seed+1, …, seed+K−1, the same for every
//!   method and swept value, so methods are compared on identical initial states.
//! - Reproducibility: each run is a pure function of (scenario, method, seed); results are put
//!   in (value, method, seed) order before aggregating and the CSV is rewritten in that order
//!   at the end, so the table and CSV (wall times aside) do not depend on `--jobs`.
//! - Ctrl-C: no new run is started, the running ones finish (a run is well under a second),
//!   then the table of what finished is written and the command exits 130. A second Ctrl-C
//!   exits at once; the CSV, appended and flushed per run, still holds every finished run,
//!   and `--resume` continues from it.
//! - Exit codes: 0 the campaign ran to the end (whatever the success rates), 2 bad input,
//!   3 a run failed, 130 interrupted.
//! - Statistics: see [`report`]; why runs failed: [`record`] (per run) and [`report`] (per
//!   method); allocation churn: [`churn`].
//! - Many machines: `--shard I/K` plays one shard of the runs into its own folder and
//!   `hawk merge` puts the shards together ([`shard`] has the rule, [`merge`] the checks).
//! - The folder's files: [`manifest`] (`campaign.json`), [`results`] (`compare.json`,
//!   `sweep.json`), [`folder`] (the CSV, paths, `--resume`).
//! - `hawk compare --figure SEED` draws the paper's Figure 5 for one seed instead of running a
//!   campaign ([`figure`]).

pub mod args;
pub mod churn;
pub mod figure;
pub mod folder;
pub mod manifest;
pub mod merge;
pub mod plan;
pub mod plot;
pub mod progress;
pub mod record;
pub mod report;
pub mod results;
pub mod runner;
pub mod shard;
pub mod stats;

pub use args::{CampaignArgs, CompareArgs, SweepArgs};

use hawk_output::atomic::write_atomic;
use hawk_runtime::error::{Classify, Failure};
use plan::{Job, Kind, Plan};
use record::RunRecord;
use report::PointStats;
use shard::Shard;
use signal_hook::consts::SIGINT;
use signal_hook::iterator::Signals;
use std::collections::HashSet;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;
use std::time::Instant;

/// The results, as `--help` of `compare` and `sweep` explains them.
pub const RESULTS_HELP: &str = "\
Why runs fail (per UAV; a run can have several causes):
  killed     killed by a threat
  collided   collided with another UAV
  missed     alive but never arrived: still flying at the end, or lost (its agent went silent)
  duplicate  arrived at a target another UAV also arrived at (every UAV of that target counts)

CSV columns (one row per run): method, seed, success, failure (the causes present, joined by
+, e.g. killed+missed; empty on success), n_arrived, n_killed, n_collided, n_missed,
n_duplicate (UAVs per cause), n_flying, n_lost (final statuses; n_missed = n_flying +
n_lost), anchor_changes, target_switches (changes after each UAV's first anchor / target,
summed over the UAVs), arrival_spread_s, min_threat_distance_m, end_time_s, wall_s. A sweep's
rows start with the swept value.

The table and the JSON give per method the failed runs, for each cause the runs with at least
one such UAV and the UAVs over all runs, and the mean churn per run. When `proposed` is among
the methods, every other method is paired with it seed by seed: the seeds only it succeeded on
(+), those only `proposed` succeeded on (−), and McNemar's exact two-sided p-value (JSON:
`paired`). compare_table.csv (sweep_table.csv) holds the table, one row per method (and value).
--resume refuses a CSV of the format before failure causes (start over with --force).";

/// How a campaign is carried out (none of it changes the results).
#[derive(Debug, Clone)]
pub struct Options {
    /// The campaign folder: `--out`, or the default under runs/.
    pub out: PathBuf,
    /// Runs played at once (`--jobs`).
    pub jobs: usize,
    /// `--resume`: keep the folder's finished runs, play the rest.
    pub resume: bool,
    /// `--force`: start over in a folder that holds a campaign.
    pub force: bool,
    /// Draw compare.png / sweep.png (not `--no-plots`).
    pub plots: bool,
    /// Show the progress bar (not `--quiet`, and stderr is a terminal).
    pub progress: bool,
    /// Recorded in the JSON.
    pub command_line: Vec<String>,
    /// Play only this shard of the runs (`--shard I/K`); `None` plays them all.
    pub shard: Option<Shard>,
}

/// What a campaign ended with.
#[derive(Debug, Clone)]
pub struct Finished {
    /// The table, point by point.
    pub table: Vec<PointStats>,
    /// The plan's finished runs, in canonical order.
    pub records: Vec<RunRecord>,
    /// Runs played by this call (not counting resumed ones).
    pub executed: usize,
    /// Runs found finished in the folder.
    pub resumed: usize,
    /// Runs in the plan.
    pub planned: usize,
    /// Stopped before every run had finished.
    pub interrupted: bool,
    /// Wall time of this call (s), resumed runs not included.
    pub wall_s: f64,
}

fn key_of(plan: &Plan, r: &RunRecord) -> Option<Job> {
    plan.job_of(r.value.as_deref(), r.method, r.seed)
}

/// Runs the plan into `opts.out`: resumes, plays what is missing on `opts.jobs` threads
/// (stopping early once `stop` is set), writes `<kind>.csv`, `<kind>.json` and `<kind>.png`.
pub fn run_campaign(plan: &Plan, opts: &Options, stop: &AtomicBool) -> Result<Finished, Failure> {
    let started = Instant::now();
    let dir = &opts.out;
    let old = folder::prepare(dir, plan, opts.resume, opts.force, opts.shard).bad_input()?;

    let all = match opts.shard {
        Some(s) => s.jobs(plan),
        None => plan.jobs(),
    };
    let mine: HashSet<Job> = all.iter().copied().collect();
    let mut done: HashSet<Job> = HashSet::new();
    let mut records: Vec<RunRecord> = Vec::new();
    // Rows of the folder outside this plan (e.g. seeds beyond a smaller --seeds) are kept in
    // the CSV, but not aggregated.
    let mut foreign: Vec<RunRecord> = Vec::new();
    for r in old {
        match key_of(plan, &r) {
            Some(j) if !mine.contains(&j) => foreign.push(r),
            Some(j) if done.insert(j) => records.push(r),
            Some(_) => {}
            None => foreign.push(r),
        }
    }
    let resumed = records.len();
    let todo: Vec<Job> = all.iter().copied().filter(|j| !done.contains(j)).collect();
    if !todo.is_empty() {
        // The JSON of an earlier, complete campaign (resumed with more seeds) would say
        // "complete" until the end rewrites it; a kill in between must not leave it behind.
        let _ = std::fs::remove_file(folder::json_path(dir, plan));
    }

    let mut bar = progress::Progress::new(all.len() as u64, &plan.methods, opts.progress);
    for r in &records {
        bar.record(r, false);
    }
    let mut out = folder::Appender::open(dir, plan).runtime()?;
    let pool = runner::execute(plan, &todo, opts.jobs, stop, |r| {
        out.push(&r)?;
        bar.record(&r, true);
        records.push(r);
        Ok(())
    });
    bar.finish();
    let executed = records.len() - resumed;

    records.sort_by_key(|r| key_of(plan, r));
    let table = report::table(plan, &records);
    let wall_s = started.elapsed().as_secs_f64();
    let finished = Finished {
        table,
        executed,
        resumed,
        planned: all.len(),
        interrupted: records.len() < all.len(),
        records,
        wall_s,
    };
    // Whatever happened to the pool, the finished runs are written.
    let written = write_outputs(plan, opts, &finished, &foreign);
    pool.runtime()?;
    written.runtime()?;
    Ok(finished)
}

fn write_outputs(
    plan: &Plan,
    opts: &Options,
    f: &Finished,
    foreign: &[RunRecord],
) -> anyhow::Result<()> {
    let sweep = plan.kind.is_sweep();
    let dir = &opts.out;
    let mut rows = f.records.clone();
    rows.extend_from_slice(foreign);
    write_atomic(&folder::csv_path(dir, plan), folder::csv_text(&rows, sweep))?;
    write_atomic(
        &folder::table_csv_path(dir, plan),
        report::table_csv(&f.table, sweep),
    )?;

    let scenario = plan
        .points
        .first()
        .map(|p| p.scenario.name.clone())
        .unwrap_or_default();
    write_atomic(
        &folder::json_path(dir, plan),
        &results::text(plan, opts, f)?,
    )?;

    if opts.plots {
        let title = format!(
            "{scenario}: {} seeds per {}{}",
            plan.seeds.len(),
            if plan.kind.is_sweep() {
                "method and value"
            } else {
                "method"
            },
            if f.interrupted { " (interrupted)" } else { "" }
        );
        let png = folder::png_path(dir, plan);
        match &plan.kind {
            Kind::Compare => plot::compare_png(&png, &title, &f.table[0].methods)?,
            Kind::Sweep { key } => plot::sweep_png(&png, &title, key, &f.table)?,
        }
    }
    Ok(())
}

/// Set by Ctrl-C; the campaign commands pass it as `stop`.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn install_interrupt_handler() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The messages and the exit happen on a thread of their own, not in the signal
        // handler, where neither is allowed.
        let installed = Signals::new([SIGINT]).map(|mut signals| {
            std::thread::spawn(move || {
                for _ in signals.forever() {
                    if INTERRUPTED.swap(true, Ordering::SeqCst) {
                        eprintln!("hawk: interrupted again: abandoning the running runs (the CSV has every finished one)");
                        std::process::exit(130);
                    }
                    eprintln!("hawk: interrupted: finishing the running runs, then writing what finished (Ctrl-C again to abandon them)");
                }
            })
        });
        if let Err(e) = installed {
            eprintln!("hawk: warning: cannot catch Ctrl-C ({e}); an interrupted campaign keeps only its CSV");
        }
    });
}

fn options(a: &CampaignArgs, plan: &Plan) -> anyhow::Result<Options> {
    let jobs = match a.jobs {
        Some(0) => anyhow::bail!("--jobs: must be at least 1"),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let shard = a.shard.as_deref().map(str::parse::<Shard>).transpose()?;
    if shard.is_some() && a.out.is_none() {
        anyhow::bail!("--shard: give each shard its own folder with --out (e.g. --out shards/1)");
    }
    Ok(Options {
        out: a
            .out
            .clone()
            .unwrap_or_else(|| folder::default_dir(plan, a.resume)),
        jobs,
        resume: a.resume,
        force: a.force,
        plots: !a.no_plots,
        progress: !a.quiet && std::io::stderr().is_terminal(),
        command_line: std::env::args().collect(),
        shard,
    })
}

fn main_of(plan: anyhow::Result<Plan>, a: &CampaignArgs) -> Result<u8, Failure> {
    let plan = plan.bad_input()?;
    let opts = options(a, &plan).bad_input()?;
    INTERRUPTED.store(false, Ordering::SeqCst);
    install_interrupt_handler();
    match run_campaign(&plan, &opts, &INTERRUPTED) {
        Ok(f) => {
            if !a.quiet {
                print_result(&plan, &opts, &f);
            }
            if f.interrupted {
                eprintln!(
                    "hawk: interrupted: {} of {} runs finished; `--resume --out {}` continues",
                    f.records.len(),
                    f.planned,
                    opts.out.display()
                );
                Ok(130)
            } else {
                Ok(0)
            }
        }
        Err(failure) => Err(failure),
    }
}

fn print_result(plan: &Plan, opts: &Options, f: &Finished) {
    let name = plan
        .points
        .first()
        .map(|p| p.scenario.name.as_str())
        .unwrap_or("");
    let seeds = match (plan.seeds.first(), plan.seeds.last()) {
        (Some(a), Some(b)) => format!("seeds {a}..={b}"),
        _ => "no seeds".into(),
    };
    println!("{name} · {} · {seeds}", plan.kind.stem());
    let key = match &plan.kind {
        Kind::Sweep { key } => Some(key.as_str()),
        Kind::Compare => None,
    };
    print!("{}", report::render(key, &f.table));
    println!(
        "{} runs ({} played now on {} threads, {} resumed) in {:.1} s wall",
        f.records.len(),
        f.executed,
        opts.jobs,
        f.resumed,
        f.wall_s
    );
    println!("campaign folder: {}", opts.out.display());
}

/// `hawk compare`: exit 0, or 130 when interrupted (`--resume` continues).
pub fn compare_main(args: &CompareArgs) -> Result<u8, Failure> {
    match args.figure {
        Some(seed) => figure_main(args, seed),
        None => main_of(args::compare_plan(args), &args.campaign),
    }
}

/// `hawk compare --figure SEED`: exit 0 the figure is written, 2 bad input, 3 a run or the
/// drawing failed.
fn figure_main(args: &CompareArgs, seed: u64) -> Result<u8, Failure> {
    let a = &args.campaign;
    let plan = args::compare_plan(args).bad_input()?;
    let opts = options(a, &plan).bad_input()?;
    // The folder of this scenario's campaign, not a fresh numbered one: the figure goes
    // next to the results it illustrates.
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| folder::default_dir(&plan, true));
    match figure::figure(&plan, seed, &out, opts.jobs) {
        Ok(f) => {
            if !a.quiet {
                let name = &plan.points[0].scenario.name;
                println!("{name} · figure 5 · seed {seed}");
                for (m, w) in &f.runs {
                    println!("{:<16} {}", m.name(), figure::outcome(w));
                }
                println!("figure: {}", f.path.display());
            }
            Ok(0)
        }
        Err(failure) => Err(failure),
    }
}

/// `hawk sweep`: exit 0, or 130 when interrupted.
pub fn sweep_main(args: &SweepArgs) -> Result<u8, Failure> {
    main_of(args::sweep_plan(args), &args.campaign)
}
