//! `hawk run`: load a scenario, play it, write the run folder.
//!
//! The folder is written under a temporary name (`.<name>.partial-<pid>`) and renamed when
//! complete, so a folder with the final name is always a finished run. What an interrupted
//! run leaves: nothing when the run is stopped before it writes, when writing fails, or when
//! a multi-process launcher is signalled (it removes its world's folder); a hard kill during
//! the writing itself can leave the hidden temporary folder, whose `summary.json` then says
//! `"interrupted": true` (see `fill_partial`). The next run writing the same folder removes
//! temporary folders whose writer is dead.

use crate::cli::RunArgs;
use crate::engine::{run_in_process_timed, MemoryRecorder, Recorder, RunSpec};
use crate::error::{Classify, Failure};
use crate::output::csv::{write_agents_csv, write_world_csv};
use crate::output::plots::{render_all, render_latency, PlotOptions};
use crate::output::table::{outcome_table, UavOutcomeRow};
use crate::pace::Pacer;
use crate::summary::{Realtime, Summary};
use anyhow::{anyhow, bail, Context};
use hawk_model::msg::{Telemetry, WorldRow};
use hawk_model::scenario::{Kill, Scenario, Stall};
use hawk_model::SafetyMethod;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The fault flags as `--set` overrides (`--drop`, `--delay`), in the order they apply: after
/// the explicit `--set`s, so a flag wins over a `--set` of the same key.
pub fn fault_overrides(args: &RunArgs) -> anyhow::Result<Vec<String>> {
    let mut sets = Vec::new();
    if let Some(p) = args.drop {
        sets.push(format!("faults.drop_probability={p}"));
    }
    if let Some(d) = &args.delay {
        let value = match d.split_once("..") {
            Some((a, b)) => format!("[{}, {}]", ticks("--delay", a)?, ticks("--delay", b)?),
            None => ticks("--delay", d)?.to_string(),
        };
        sets.push(format!("faults.delay_ticks={value}"));
    }
    Ok(sets)
}

fn ticks(flag: &str, s: &str) -> anyhow::Result<u64> {
    s.trim()
        .parse()
        .map_err(|_| anyhow!("{flag} {s}: expected a whole number of ticks"))
}

fn seconds(flag: &str, arg: &str, s: &str) -> anyhow::Result<f64> {
    s.trim()
        .parse()
        .map_err(|_| anyhow!("{flag} {arg}: `{s}` is not a number of seconds"))
}

/// `--kill ID@SECONDS`.
pub fn parse_kill(arg: &str) -> anyhow::Result<Kill> {
    let (id, at) = arg
        .split_once('@')
        .ok_or_else(|| anyhow!("--kill {arg}: expected ID@SECONDS, e.g. 2@10"))?;
    Ok(Kill {
        agent: id
            .trim()
            .parse()
            .map_err(|_| anyhow!("--kill {arg}: `{id}` is not an agent id"))?,
        at_s: seconds("--kill", arg, at)?,
    })
}

/// `--stall ID@FROM+DURATION`.
pub fn parse_stall(arg: &str) -> anyhow::Result<Stall> {
    let bad = || anyhow!("--stall {arg}: expected ID@FROM+DURATION, e.g. 2@20+2");
    let (id, span) = arg.split_once('@').ok_or_else(bad)?;
    let (from, dur) = span.split_once('+').ok_or_else(bad)?;
    Ok(Stall {
        agent: id
            .trim()
            .parse()
            .map_err(|_| anyhow!("--stall {arg}: `{id}` is not an agent id"))?,
        from_s: seconds("--stall", arg, from)?,
        duration_s: seconds("--stall", arg, dur)?,
    })
}

/// Reads the scenario of `hawk run` with its `--set`s and fault flags, validated: `--drop`
/// and `--delay` are overrides; each `--kill` / `--stall` is added to the file's lists.
pub fn load_run_scenario(args: &RunArgs) -> anyhow::Result<Scenario> {
    let mut sets = args.set.clone();
    sets.extend(fault_overrides(args)?);
    let kills = args
        .kill
        .iter()
        .map(|k| parse_kill(k))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let stalls = args
        .stall
        .iter()
        .map(|s| parse_stall(s))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut scn = load_scenario(&args.config, &sets)?;
    if !kills.is_empty() || !stalls.is_empty() {
        scn.faults.kill.extend(kills);
        scn.faults.stall.extend(stalls);
        scn.validate()
            .map_err(|e| anyhow!("{e} (set by --kill / --stall)"))?;
    }
    Ok(scn)
}

/// Reads, overrides and validates a scenario file.
pub fn load_scenario(path: &Path, sets: &[String]) -> anyhow::Result<Scenario> {
    let text = fs::read_to_string(path)
        .with_context(|| format!("cannot read scenario file {}", path.display()))?;
    let overrides = sets
        .iter()
        .map(|s| {
            s.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| anyhow!("--set {s}: expected KEY=VALUE"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let origin = path.display().to_string();
    let scn = Scenario::with_overrides(&text, &origin, &overrides)?;
    scn.validate()?;
    Ok(scn)
}

/// Builds the run spec from a scenario and the flags.
pub fn spec_from_args(scn: Scenario, args: &RunArgs) -> anyhow::Result<RunSpec> {
    let method = match &args.safety {
        Some(m) => m
            .parse::<SafetyMethod>()
            .map_err(|e| anyhow!("--safety: {e}"))?,
        None => scn.safety,
    };
    let duration = match args.duration {
        Some(d) if !(d.is_finite() && d > 0.0) => {
            bail!("--duration: must be a positive number of seconds, got {d}")
        }
        Some(d) => {
            scn.check_memory_budget(d, " (set by --duration)")?;
            d
        }
        None => scn.duration,
    };
    Ok(RunSpec {
        seed: args.seed.unwrap_or(scn.seed),
        method,
        duration,
        scenario: scn,
    })
}

fn default_out(spec: &RunSpec) -> PathBuf {
    let base = PathBuf::from("runs").join(format!("{}-seed{}", spec.scenario.name, spec.seed));
    if !base.exists() {
        return base;
    }
    (2..)
        .map(|k| PathBuf::from(format!("{}-{k}", base.display())))
        .find(|p| !p.exists())
        .expect("an unused folder name exists")
}

/// The temporary name of `out` while process `pid` writes it.
pub fn partial_name(out: &Path, pid: u32) -> PathBuf {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    out.with_file_name(format!(".{name}.partial-{pid}"))
}

/// The rows of a run as the run folder needs them; optionally every radio delivery.
#[derive(Default)]
pub struct FolderRecorder {
    pub rows: MemoryRecorder,
    /// (tick, sender, receiver) of every delivered peer message, when asked for.
    pub deliveries: Option<Vec<(u64, u32, u32)>>,
}

impl FolderRecorder {
    pub fn new(log_deliveries: bool) -> Self {
        FolderRecorder {
            rows: MemoryRecorder::default(),
            deliveries: log_deliveries.then(Vec::new),
        }
    }
}

impl Recorder for FolderRecorder {
    fn world_rows(&mut self, rows: &[WorldRow]) {
        self.rows.world_rows(rows);
    }
    fn agent_row(&mut self, row: &Telemetry) {
        self.rows.agent_row(row);
    }
    fn deliveries(&mut self, tick: u64, receiver: u32, from: &[u32]) {
        if let Some(log) = &mut self.deliveries {
            log.extend(from.iter().map(|&s| (tick, s, receiver)));
        }
    }
}

/// Where a finished run goes and what is shown of it.
#[derive(Debug, Clone)]
pub struct FolderOptions {
    pub out: PathBuf,
    pub plots: bool,
    pub force: bool,
    pub quiet: bool,
}

impl FolderOptions {
    pub fn from_args(args: &RunArgs, out: PathBuf) -> Self {
        FolderOptions {
            out,
            plots: !args.no_plots,
            force: args.force,
            quiet: args.quiet,
        }
    }
}

/// Checks the flags, loads the scenario, picks the run folder and places nominal-path threats
/// (flying the seed's pilot, [`crate::pilot`]): everything a run needs before it starts,
/// whichever mode plays it.
pub fn prepare(args: &RunArgs) -> Result<(RunSpec, PathBuf), Failure> {
    let scn = load_run_scenario(args).bad_input()?;
    let mut spec = spec_from_args(scn, args).bad_input()?;
    realtime_speed(args).bad_input()?;
    let out = match &args.out {
        Some(o) if o.exists() && !args.force => {
            return Err(Failure::BadInput(anyhow!(
                "--out {}: folder exists (use --force to replace it)",
                o.display()
            )))
        }
        Some(o) => o.clone(),
        None => default_out(&spec),
    };
    // Once, here: the run (in-process, or every process of a multi-process one, which load
    // the effective scenario written from this) plays the explicit threats it resolved to.
    spec.scenario = crate::pilot::resolve_threats(&spec.scenario, spec.seed).bad_input()?;
    Ok((spec, out))
}

/// `--speed` of a `--realtime` run (1 unless given); `None` for a lockstep run.
pub fn realtime_speed(args: &RunArgs) -> anyhow::Result<Option<f64>> {
    if !args.realtime {
        return Ok(None);
    }
    let speed = args.speed.unwrap_or(1.0);
    if !(speed.is_finite() && speed > 0.0) {
        bail!("--speed: must be a positive number, got {speed}");
    }
    Ok(Some(speed))
}

/// The `realtime` section of a summary.
pub fn realtime_record(pacer: &Pacer, speed: f64, held_commands: u64) -> Realtime {
    Realtime {
        speed,
        tick_period_s: pacer.period().as_secs_f64(),
        late_ticks: pacer.late_ticks,
        held_commands,
    }
}

/// Runs `hawk run`; Ok(true) when the mission succeeded.
pub fn run_command(args: &RunArgs) -> Result<bool, Failure> {
    let (spec, out) = prepare(args)?;
    let folder = FolderOptions::from_args(args, out);
    if !args.in_process {
        return crate::runtime::launch(args, &spec, &folder);
    }
    let speed = realtime_speed(args).bad_input()?;
    let pacer = match speed {
        Some(x) => Some(
            Pacer::new(spec.scenario.dt, x)
                .ok_or_else(|| anyhow!("--speed {x}: no usable tick period"))
                .bad_input()?,
        ),
        None => None,
    };
    let started = Instant::now();
    let mut rec = FolderRecorder::new(args.log_deliveries);
    let (world, timings) = run_in_process_timed(&spec, &mut rec, pacer.clone()).runtime()?;
    let wall = started.elapsed().as_secs_f64();
    let mut summary = Summary::from_world(
        &spec.scenario.name,
        spec.seed,
        "in-process",
        spec.method.name(),
        &world,
        wall,
    );
    summary.latency = Some(timings.section());
    if let (Some(p), Some(x)) = (&pacer, speed) {
        // In one thread nobody misses a deadline; only the world itself can be late.
        let mut p = p.clone();
        p.late_ticks = timings.late_ticks;
        summary.realtime = Some(realtime_record(&p, x, 0));
    }
    finish_run(&folder, &summary, &rec, &spec.scenario).runtime()?;
    Ok(summary.success)
}

/// Writes the run folder and prints the report: the end of a run in either mode.
pub fn finish_run(
    folder: &FolderOptions,
    summary: &Summary,
    rec: &FolderRecorder,
    scenario: &Scenario,
) -> anyhow::Result<()> {
    let passes = crate::diagnose::passes_of(
        &rec.rows.world,
        &rec.rows.agents,
        summary.uavs.len(),
        scenario.dt,
    );
    let summary = &summary.clone().with_passes(&passes);
    write_run_folder(
        &folder.out,
        summary,
        rec,
        scenario,
        folder.plots,
        folder.force,
    )?;
    if !folder.quiet {
        print_report(summary, &folder.out);
    }
    Ok(())
}

fn write_run_folder(
    out: &Path,
    summary: &Summary,
    rec: &FolderRecorder,
    scenario: &Scenario,
    plots: bool,
    force: bool,
) -> anyhow::Result<()> {
    if let Some(parent) = out.parent() {
        if !parent.as_os_str().is_empty() {
            fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
    }
    remove_dead_partials(out);
    let tmp = partial_name(out, std::process::id());
    if tmp.exists() {
        fs::remove_dir_all(&tmp).ok();
    }
    fs::create_dir_all(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let written = fill_partial(&tmp, summary, rec, scenario, plots).and_then(|()| {
        if out.exists() && force {
            fs::remove_dir_all(out).with_context(|| format!("cannot replace {}", out.display()))?;
        }
        fs::rename(&tmp, out)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), out.display()))
    });
    if written.is_err() {
        // A failed write leaves nothing: no half folder under either name.
        let _ = fs::remove_dir_all(&tmp);
    }
    written
}

/// `summary.json` text; `interrupted` marks a folder whose writing has not completed.
fn summary_text(summary: &Summary, interrupted: bool) -> anyhow::Result<String> {
    let mut v = serde_json::to_value(summary)?;
    if let Some(map) = v.as_object_mut() {
        map.insert("interrupted".into(), interrupted.into());
    }
    Ok(serde_json::to_string_pretty(&v)? + "\n")
}

/// Fills the temporary folder. Its `summary.json` says `"interrupted": true` until every
/// other file is written, so a folder left by a kill mid-write (SIGKILL, or SIGINT to an
/// in-process run, which has no handler) is marked as such; the final summary replaces it
/// atomically just before the folder takes its final name.
fn fill_partial(
    tmp: &Path,
    summary: &Summary,
    rec: &FolderRecorder,
    scenario: &Scenario,
    plots: bool,
) -> anyhow::Result<()> {
    fs::write(tmp.join("summary.json"), summary_text(summary, true)?)
        .context("writing summary.json")?;
    let file = |name: &str| -> anyhow::Result<BufWriter<fs::File>> {
        let p = tmp.join(name);
        Ok(BufWriter::new(fs::File::create(&p).with_context(|| {
            format!("cannot create {}", p.display())
        })?))
    };
    let rows = &rec.rows;
    write_agents_csv(file("agents.csv")?, &rows.agents).context("writing agents.csv")?;
    write_world_csv(file("world.csv")?, &rows.world).context("writing world.csv")?;
    if let Some(log) = &rec.deliveries {
        write_deliveries_csv(file("deliveries.csv")?, log).context("writing deliveries.csv")?;
    }
    fs::write(tmp.join("scenario.toml"), scenario_toml(scenario)?)
        .context("writing scenario.toml")?;
    if plots {
        render_all(tmp, &rows.agents, &rows.world, &PlotOptions::default())
            .map_err(|e| anyhow!("plotting: {e}"))?;
        if let Some(lat) = &summary.latency {
            let o = PlotOptions::default();
            render_latency(tmp, lat, (o.width, o.height / 2 + 200))
                .map_err(|e| anyhow!("plotting: {e}"))?;
        }
    }
    let done = tmp.join("summary.json.tmp");
    fs::write(&done, summary_text(summary, false)?).context("writing summary.json")?;
    fs::rename(&done, tmp.join("summary.json")).context("writing summary.json")
}

/// Removes the temporary folders of `out` left by writers that died (their pid is gone), so
/// killed runs do not pile up next to finished ones.
fn remove_dead_partials(out: &Path) {
    let Some(name) = out.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return;
    };
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let prefix = format!(".{name}.partial-");
    let Ok(entries) = fs::read_dir(&parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = file
            .strip_prefix(&prefix)
            .and_then(|p| p.parse::<i32>().ok())
        else {
            continue;
        };
        let gone = matches!(
            nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), None),
            Err(nix::errno::Errno::ESRCH)
        );
        if gone && pid > 0 {
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

/// The effective scenario (file, `--set`s and fault flags applied, nominal-path threats
/// placed, validated) as TOML: what the run played, and what the processes of a multi-process
/// run load. Placed threats come with a comment saying which seed they hold for.
pub fn scenario_toml(scenario: &Scenario) -> anyhow::Result<String> {
    let body = toml::to_string(scenario).context("serialising the effective scenario")?;
    Ok(match crate::pilot::resolved_note(scenario) {
        Some(note) => note + &body,
        None => body,
    })
}

/// `deliveries.csv`: one row per peer message the radio delivered, `tick` being the tick at
/// which the receiver was handed the message its sender broadcast at `tick − 1`.
fn write_deliveries_csv(mut w: impl Write, log: &[(u64, u32, u32)]) -> std::io::Result<()> {
    writeln!(w, "tick,sender,receiver")?;
    for (tick, sender, receiver) in log {
        writeln!(w, "{tick},{sender},{receiver}")?;
    }
    w.flush()
}

fn print_report(s: &Summary, out: &Path) {
    let rows: Vec<UavOutcomeRow> = s
        .uavs
        .iter()
        .map(|u| UavOutcomeRow {
            id: u.id,
            status: u.status.to_string(),
            anchor: u.anchor,
            target: u.target,
            arrival_time_s: u.arrival_time_s,
            min_threat_distance_m: u.min_threat_distance_m.unwrap_or(f64::NAN),
            min_uav_distance_m: u.min_uav_distance_m.unwrap_or(f64::NAN),
        })
        .collect();
    println!("{} seed {} · {} · {}", s.scenario, s.seed, s.method, s.mode);
    print!("{}", outcome_table(&rows, s.arrival_spread_s, s.success));
    if let Some(f) = &s.failure {
        println!("mission failed: {f}");
    }
    let m = &s.messages;
    println!(
        "{} ticks, {:.2} s simulated in {:.2} s wall; messages: {} sent, {} delivered ({} late), {} out of range, {} lost to faults",
        s.ticks, s.end_time_s, s.wall_time_s, m.sent, m.delivered, m.delivered_late, m.dropped_range, m.dropped_fault
    );
    for f in &s.faults {
        let when = |t: Option<f64>| t.map_or_else(|| "never".to_string(), |t| format!("{t:.2} s"));
        println!(
            "fault: {} UAV {} at {:.2} s; detected {}; re-admitted {}",
            f.kind,
            f.agent,
            f.at_s,
            when(f.detected_s),
            when(f.readmitted_s)
        );
    }
    if let Some(lat) = &s.latency {
        println!("decide latency (µs), wall clock and (thread CPU time):");
        println!(
            "  {:>3} {:>9} {:>9}  ({:>9} {:>9})  [{:>11}]  deadline misses",
            "UAV", "p50", "p99", "CPU p50", "CPU p99", "obs→pub p99"
        );
        for a in &lat.agents {
            println!(
                "  {:>3} {:>9.1} {:>9.1}  ({:>9.1} {:>9.1})  [{:>11.1}]  {}",
                a.id,
                a.decide.p50,
                a.decide.p99,
                a.decide_cpu.p50,
                a.decide_cpu.p99,
                a.observe_to_publish.p99,
                a.deadline_misses
            );
        }
        println!(
            "  world tick p50 {:.1} µs, p99 {:.1} µs",
            lat.world_tick.p50, lat.world_tick.p99
        );
    }
    println!("run folder: {}", out.display());
}
