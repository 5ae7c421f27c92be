//! The run folder: what a finished run leaves on disk, written the same way by an in-process
//! `hawk run` and by the world process of a multi-process one.
//!
//! The folder is written under a temporary name (`.<name>.partial-<pid>`, [`partial_name`])
//! and renamed when complete, so a folder with the final name is always a finished run. What
//! an interrupted run leaves: nothing when the run is stopped before it writes, when writing
//! fails, or when a multi-process launcher is signalled (it removes its world's folder); a
//! hard kill during the writing itself can leave the hidden temporary folder, whose
//! `summary.json` then says `"interrupted": true` (see `fill_partial`). The next run writing
//! the same folder removes temporary folders whose writer is dead.

use crate::engine::{MemoryRecorder, Recorder};
use crate::output::atomic::write_atomic;
use crate::output::csv::{write_agents_csv, write_world_csv};
use crate::output::plots::{render_all, render_latency, PlotOptions};
use crate::output::report::print_report;
use crate::process::pid_alive;
use crate::summary::Summary;
use anyhow::{anyhow, Context};
use hawk_model::msg::{Telemetry, WorldRow};
use hawk_model::scenario::Scenario;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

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
    /// The world and agent rows: world.csv, agents.csv and the plots.
    pub rows: MemoryRecorder,
    /// (tick, sender, receiver) of every delivered peer message, when asked for.
    pub deliveries: Option<Vec<(u64, u32, u32)>>,
}

impl FolderRecorder {
    /// A recorder that also logs every delivery when `log_deliveries` (`--log-deliveries`,
    /// deliveries.csv).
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
    /// The run folder, by its final name (it is written under a hidden temporary one and
    /// renamed).
    pub out: PathBuf,
    /// Draw the PNG plots (not `--no-plots`).
    pub plots: bool,
    /// Replace an existing folder of that name (`--force`).
    pub force: bool,
    /// Print nothing but errors (`--quiet`).
    pub quiet: bool,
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
    // Atomic too: a kill while it is being written must not leave a truncated summary.
    write_atomic(&tmp.join("summary.json"), summary_text(summary, true)?)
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
    write_atomic(&tmp.join("summary.json"), summary_text(summary, false)?)
        .context("writing summary.json")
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
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid > 0 && !pid_alive(pid) {
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

/// The effective scenario (file, `--set`s and fault flags applied, nominal-path threats
/// placed, validated) as TOML: what the run played, and what the processes of a multi-process
/// run load. Placed threats come with a comment saying which seed they hold for.
pub fn scenario_toml(scenario: &Scenario) -> anyhow::Result<String> {
    let body = toml::to_string(scenario).context("serialising the effective scenario")?;
    Ok(match crate::placement::resolved_note(scenario) {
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
