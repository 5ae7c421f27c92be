//! The run folder: what a finished run leaves on disk, written the same way by an in-process
//! `hawk run` and by the world process of a multi-process one.
//!
//! A recording that outgrows [`STREAM_CHUNK_BYTES`] in memory is streamed: from then on its
//! rows go, a chunk of whole ticks at a time, to a writer thread that appends them to
//! `agents.csv`, `world.csv` (and `deliveries.csv`) in the temporary folder as the run goes,
//! so a run's memory is bounded and its size by the disk ([`stream`]). The bytes are those of
//! a recording written at the end; a streamed run's plots are drawn from a thinned copy of
//! its rows (every 2^k-th tick, at most [`stream::PLOT_BYTES`]).
//!
//! The folder is written under a temporary name (`.<name>.partial-<pid>`, [`partial_name`])
//! and renamed when complete, so a folder with the final name is always a finished run. What
//! an interrupted run leaves: nothing when the run is stopped before it writes, when writing
//! fails, or when a multi-process launcher is signalled (it removes its world's folder); a
//! hard kill during the writing itself can leave the hidden temporary folder, whose
//! `summary.json` then says `"interrupted": true` (see `fill_partial`). The next run writing
//! the same folder removes temporary folders whose writer is dead.

use crate::atomic::write_atomic;
use crate::csv::{put_f64, write_agents_csv, write_world_csv};
use crate::diagnose::passes_of;
use crate::plots::{render_all, render_latency, PlotOptions};
use crate::report::print_report;
use crate::summary::Summary;
use anyhow::{anyhow, Context};
use hawk_engine::meter::pid_alive;
use hawk_engine::{MemoryRecorder, Recorder};
use hawk_model::msg::{Telemetry, WorldRow};
use hawk_model::scenario::Scenario;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub mod stream;

/// The temporary name of `out` while process `pid` writes it.
pub fn partial_name(out: &Path, pid: u32) -> PathBuf {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    out.with_file_name(format!(".{name}.partial-{pid}"))
}

/// Bytes of rows a recording keeps in memory before it streams them into the run folder
/// (see the module docs): a chunk of whole ticks is handed to the writer when the rows held
/// reach this size. A recording that never reaches it is written at the end, as a whole.
pub const STREAM_CHUNK_BYTES: usize = 16 << 20;

/// One peer message the radio delivered, as `deliveries.csv` lists it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Delivery {
    /// The tick at which the receiver was handed the message.
    pub tick: u64,
    /// Who sent it.
    pub sender: u32,
    /// Who was handed it.
    pub receiver: u32,
    /// The tick at which it was sent: `tick − 1`, or earlier for a message the delay fault
    /// held back.
    pub sent: u64,
}

/// The rows of a run as the run folder needs them; optionally every radio delivery and
/// every agent's anchor position.
#[derive(Default)]
pub struct FolderRecorder {
    /// The world and agent rows not yet streamed (all of them unless the run streams):
    /// world.csv, agents.csv and the plots.
    pub rows: MemoryRecorder,
    /// Every peer message a receiver was handed, on time and late, not yet streamed, when
    /// asked for.
    pub deliveries: Option<Vec<Delivery>>,
    /// Also write `anchors.csv` (each agent's anchor position per tick, from its rows).
    pub anchors: bool,
    /// Where the rows stream to once they outgrow the chunk (none: kept until the end).
    stream: Option<stream::Stream>,
}

impl FolderRecorder {
    /// A recorder that also logs every delivery when `log_deliveries` (`--log-deliveries`,
    /// deliveries.csv) and writes anchors.csv when `log_anchors` (both: `--rerun`).
    pub fn new(log_deliveries: bool, log_anchors: bool) -> Self {
        FolderRecorder {
            rows: MemoryRecorder::default(),
            deliveries: log_deliveries.then(Vec::new),
            anchors: log_anchors,
            stream: None,
        }
    }

    /// The same recorder streaming into `out`'s temporary folder once its rows reach
    /// [`STREAM_CHUNK_BYTES`]; `n_uavs` and `dt` are the run's (for the passes of the
    /// summary, which a streamed run computes as it goes).
    pub fn streaming_to(self, out: &Path, n_uavs: usize, dt: f64) -> Self {
        self.streaming_in_chunks(out, n_uavs, dt, STREAM_CHUNK_BYTES)
    }

    /// [`FolderRecorder::streaming_to`] with chunks of `chunk_bytes` (tests stream small runs).
    pub fn streaming_in_chunks(
        mut self,
        out: &Path,
        n_uavs: usize,
        dt: f64,
        chunk_bytes: usize,
    ) -> Self {
        self.stream = Some(stream::Stream::new(out, n_uavs, dt, chunk_bytes));
        self
    }

    /// Whether the rows have started streaming into the temporary folder.
    pub fn streamed(&self) -> bool {
        self.stream.as_ref().is_some_and(stream::Stream::is_open)
    }

    /// Bytes of the rows held in memory now.
    fn held_bytes(&self) -> usize {
        self.rows.agents.len() * std::mem::size_of::<Telemetry>()
            + self.rows.world.len() * std::mem::size_of::<WorldRow>()
            + self
                .deliveries
                .as_ref()
                .map_or(0, |d| d.len() * std::mem::size_of::<Delivery>())
    }
}

impl Recorder for FolderRecorder {
    fn world_rows(&mut self, rows: &[WorldRow]) {
        // A new tick starts: the rows held are whole ticks.
        let due = self
            .stream
            .as_ref()
            .is_some_and(|s| self.held_bytes() >= s.chunk_bytes());
        if due {
            if let Some(s) = &mut self.stream {
                s.send(&mut self.rows, self.deliveries.as_mut(), self.anchors);
            }
        }
        self.rows.world_rows(rows);
    }
    fn agent_row(&mut self, row: &Telemetry) {
        self.rows.agent_row(row);
    }
    fn deliveries(&mut self, tick: u64, receiver: u32, from: &[u32]) {
        if let Some(log) = &mut self.deliveries {
            log.extend(from.iter().map(|&sender| Delivery {
                tick,
                sender,
                receiver,
                sent: tick.saturating_sub(1),
            }));
        }
    }
    fn late_deliveries(&mut self, tick: u64, receiver: u32, late: &[(u32, u64)]) {
        if let Some(log) = &mut self.deliveries {
            log.extend(late.iter().map(|&(sender, sent)| Delivery {
                tick,
                sender,
                receiver,
                sent,
            }));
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
    mut rec: FolderRecorder,
    scenario: &Scenario,
) -> anyhow::Result<()> {
    match rec.stream.take().filter(stream::Stream::is_open) {
        None => {
            let passes = passes_of(
                &rec.rows.world,
                &rec.rows.agents,
                summary.uavs.len(),
                scenario.dt,
            );
            let summary = &summary.clone().with_passes(&passes);
            write_run_folder(
                &folder.out,
                summary,
                &rec,
                scenario,
                folder.plots,
                folder.force,
            )?;
        }
        Some(mut s) => {
            s.send(&mut rec.rows, rec.deliveries.as_mut(), rec.anchors);
            let streamed = s.finish()?;
            let summary = &summary.clone().with_passes(&streamed.log.passes());
            let plot = FolderRecorder {
                rows: streamed.plot,
                deliveries: None,
                anchors: false,
                stream: None,
            };
            let tmp = streamed.tmp;
            let written = fill_partial(&tmp, summary, &plot, scenario, folder.plots, false)
                .and_then(|()| commit_partial(&tmp, &folder.out, folder.force));
            if written.is_err() {
                let _ = fs::remove_dir_all(&tmp);
            }
            written?;
        }
    }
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
    let tmp = open_partial(out)?;
    let written = fill_partial(&tmp, summary, rec, scenario, plots, true)
        .and_then(|()| commit_partial(&tmp, out, force));
    if written.is_err() {
        // A failed write leaves nothing: no half folder under either name.
        let _ = fs::remove_dir_all(&tmp);
    }
    written
}

/// Creates this process's temporary folder of `out` (and `out`'s parent), empty, after
/// sweeping the temporary folders of dead writers; returns its path.
fn open_partial(out: &Path) -> anyhow::Result<PathBuf> {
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
    Ok(tmp)
}

/// Gives the complete temporary folder `tmp` its final name `out` (replacing a run folder of
/// that name when `force`).
fn commit_partial(tmp: &Path, out: &Path, force: bool) -> anyhow::Result<()> {
    if out.exists() && force {
        fs::remove_dir_all(out).with_context(|| format!("cannot replace {}", out.display()))?;
    }
    fs::rename(tmp, out)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), out.display()))
}

/// `summary.json` text; `interrupted` marks a folder whose writing has not completed.
fn summary_text(summary: &Summary, interrupted: bool) -> anyhow::Result<String> {
    let file = Summary {
        interrupted,
        ..summary.clone()
    };
    Ok(file.to_text()?)
}

/// Fills the temporary folder. Its `summary.json` says `"interrupted": true` until every
/// other file is written, so a folder left by a kill mid-write (SIGKILL, or SIGINT to an
/// in-process run, which has no handler) is marked as such; the final summary replaces it
/// atomically just before the folder takes its final name. `csv`: write the recordings
/// (false when they were streamed there already; `rec` then holds the plots' rows).
fn fill_partial(
    tmp: &Path,
    summary: &Summary,
    rec: &FolderRecorder,
    scenario: &Scenario,
    plots: bool,
    csv: bool,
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
    if csv {
        write_agents_csv(file("agents.csv")?, &rows.agents).context("writing agents.csv")?;
        write_world_csv(file("world.csv")?, &rows.world).context("writing world.csv")?;
        if let Some(log) = &rec.deliveries {
            write_deliveries_csv(file("deliveries.csv")?, log).context("writing deliveries.csv")?;
        }
        if rec.anchors {
            write_anchors_csv(file("anchors.csv")?, &rows.agents).context("writing anchors.csv")?;
        }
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
    Ok(match hawk_engine::placement::resolved_note(scenario) {
        Some(note) => note + &body,
        None => body,
    })
}

/// The header of `deliveries.csv`.
const DELIVERIES_HEADER: &str = "tick,sender,receiver,sent";
/// The header of `anchors.csv`.
const ANCHORS_HEADER: &str = "tick,id,anchor,ax,ay,az";

/// `deliveries.csv`: one row per peer message the radio delivered, `tick` being the tick at
/// which the receiver was handed the message its sender broadcast at `sent` (`tick − 1`, or
/// earlier when the delay fault held it back). Within a tick: by receiver, its on-time
/// messages before its late ones, in the order the radio listed them.
fn write_deliveries_csv(mut w: impl Write, log: &[Delivery]) -> std::io::Result<()> {
    writeln!(w, "{DELIVERIES_HEADER}")?;
    deliveries_rows(&mut w, log)?;
    w.flush()
}

/// The rows of `deliveries.csv` (no header).
fn deliveries_rows(w: &mut impl Write, log: &[Delivery]) -> std::io::Result<()> {
    for d in log {
        writeln!(w, "{},{},{},{}", d.tick, d.sender, d.receiver, d.sent)?;
    }
    Ok(())
}

/// `anchors.csv`: per agent row of `agents.csv` (same order), the anchor it held and that
/// anchor's position on the task sphere as the agent derived it (`ax`, `ay`, `az`: m, z
/// down; empty when `anchor` is −1). Floats as in `agents.csv` (shortest round trip).
fn write_anchors_csv(mut w: impl Write, rows: &[Telemetry]) -> std::io::Result<()> {
    writeln!(w, "{ANCHORS_HEADER}")?;
    anchors_rows(&mut w, rows)?;
    w.flush()
}

/// The rows of `anchors.csv` (no header).
fn anchors_rows(w: &mut impl Write, rows: &[Telemetry]) -> std::io::Result<()> {
    for r in rows {
        write!(w, "{},{},{}", r.tick, r.id, r.anchor)?;
        if r.anchor >= 0 {
            for x in r.anchor_pos {
                w.write_all(b",")?;
                put_f64(&mut *w, x)?;
            }
            writeln!(w)?;
        } else {
            writeln!(w, ",,,")?;
        }
    }
    Ok(())
}
