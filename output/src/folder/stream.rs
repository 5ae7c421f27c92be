//! The streaming half of the run folder: chunks of whole ticks go to a writer thread that
//! appends them to the CSV files of the temporary folder, so that a run's rows never all sit
//! in memory. At most about three chunks exist at a time (one filling, one queued, one being
//! written; emptied ones come back for reuse), plus the plots' thinned rows.

use super::{
    anchors_rows, deliveries_rows, open_partial, Delivery, ANCHORS_HEADER, DELIVERIES_HEADER,
};
use crate::atomic::write_atomic;
use crate::csv::{AgentsCsv, WorldCsv};
use crate::diagnose::MissLog;
use anyhow::{anyhow, Context};
use hawk_engine::MemoryRecorder;
use hawk_model::msg::{Telemetry, WorldRow};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

/// Bytes of rows a streamed run keeps for its plots: every 2^k-th tick, k the smallest that
/// fits.
pub const PLOT_BYTES: usize = 32 << 20;

/// Rows of whole ticks on their way to the files.
#[derive(Default)]
struct Chunk {
    world: Vec<WorldRow>,
    agents: Vec<Telemetry>,
    deliveries: Vec<Delivery>,
}

struct Open {
    tmp: PathBuf,
    tx: SyncSender<Chunk>,
    back: Receiver<Chunk>,
    writer: JoinHandle<anyhow::Result<MissLog>>,
}

/// A recording's stream into `out`'s temporary folder, opened by the first chunk sent.
pub struct Stream {
    out: PathBuf,
    n_uavs: usize,
    dt: f64,
    chunk_bytes: usize,
    open: Option<Open>,
    failed: Option<anyhow::Error>,
    plot: Thinned,
}

/// What a finished stream leaves: the temporary folder with the CSV files complete, the
/// passes' log of every row, and the plots' rows.
pub struct Streamed {
    /// The temporary folder.
    pub tmp: PathBuf,
    /// Every row fed, for the summary's passes.
    pub log: MissLog,
    /// Every 2^k-th tick's rows.
    pub plot: MemoryRecorder,
}

impl Stream {
    /// A stream into `out`'s temporary folder of a run of `n_uavs` UAVs ticking every `dt`,
    /// sent chunks of about `chunk_bytes`.
    pub fn new(out: &Path, n_uavs: usize, dt: f64, chunk_bytes: usize) -> Stream {
        Stream {
            out: out.to_path_buf(),
            n_uavs,
            dt,
            chunk_bytes,
            open: None,
            failed: None,
            plot: Thinned {
                stride: 1,
                rows: MemoryRecorder::default(),
            },
        }
    }

    /// Bytes of rows held before a chunk is sent.
    pub fn chunk_bytes(&self) -> usize {
        self.chunk_bytes
    }

    /// Whether a chunk has been sent (the temporary folder exists).
    pub fn is_open(&self) -> bool {
        self.open.is_some() || self.failed.is_some()
    }

    fn open(&mut self, logging_deliveries: bool, anchors: bool) -> anyhow::Result<Open> {
        let tmp = open_partial(&self.out)?;
        // Until the run's summary replaces it: a folder left by a kill says what it is.
        write_atomic(&tmp.join("summary.json"), "{\"interrupted\": true}\n")
            .context("writing summary.json")?;
        let create = |name: &str| -> anyhow::Result<File> {
            let p = tmp.join(name);
            File::create(&p).with_context(|| format!("cannot create {}", p.display()))
        };
        let agents = AgentsCsv::new(create("agents.csv")?).context("writing agents.csv")?;
        let world = WorldCsv::new(create("world.csv")?).context("writing world.csv")?;
        let deliveries = match logging_deliveries {
            true => {
                let mut w = BufWriter::new(create("deliveries.csv")?);
                writeln!(w, "{DELIVERIES_HEADER}").context("writing deliveries.csv")?;
                Some(w)
            }
            false => None,
        };
        let anchors = match anchors {
            true => {
                let mut w = BufWriter::new(create("anchors.csv")?);
                writeln!(w, "{ANCHORS_HEADER}").context("writing anchors.csv")?;
                Some(w)
            }
            false => None,
        };
        let log = MissLog::new(self.n_uavs, self.dt);
        let (tx, rx) = sync_channel::<Chunk>(1);
        let (back_tx, back) = channel::<Chunk>();
        let writer = std::thread::Builder::new()
            .name("hawk-csv".into())
            .spawn(move || write_chunks(rx, back_tx, agents, world, deliveries, anchors, log))
            .context("starting the CSV writer")?;
        Ok(Open {
            tmp,
            tx,
            back,
            writer,
        })
    }

    /// Sends the rows held (whole ticks) to the files, leaving `rows` and `deliveries` empty
    /// (`anchors`: anchors.csv is written from the agents' rows too). A failure is kept for
    /// [`Stream::finish`]; the rows of a failed stream are dropped.
    pub fn send(
        &mut self,
        rows: &mut MemoryRecorder,
        deliveries: Option<&mut Vec<Delivery>>,
        anchors: bool,
    ) {
        if self.open.is_none() && self.failed.is_none() {
            match self.open(deliveries.is_some(), anchors) {
                Ok(o) => self.open = Some(o),
                Err(e) => self.failed = Some(e),
            }
        }
        let Some(open) = self.open.as_mut().filter(|_| self.failed.is_none()) else {
            rows.world.clear();
            rows.agents.clear();
            if let Some(d) = deliveries {
                d.clear();
            }
            return;
        };
        self.plot.add(&rows.world, &rows.agents);
        let mut c = open.back.try_recv().unwrap_or_default();
        std::mem::swap(&mut c.world, &mut rows.world);
        std::mem::swap(&mut c.agents, &mut rows.agents);
        if let Some(d) = deliveries {
            std::mem::swap(&mut c.deliveries, d);
        }
        if open.tx.send(c).is_err() {
            // The writer stopped on an error; `finish` reports it.
            self.failed = Some(anyhow!("the CSV writer stopped"));
        }
    }

    /// Closes the files (every chunk sent has been written) and hands back the folder.
    pub fn finish(mut self) -> anyhow::Result<Streamed> {
        let Some(open) = self.open.take() else {
            return Err(self
                .failed
                .take()
                .unwrap_or_else(|| anyhow!("nothing was streamed")));
        };
        drop(open.tx);
        let written = open
            .writer
            .join()
            .map_err(|_| anyhow!("the CSV writer panicked"))
            .and_then(|r| r);
        let done = match (written, self.failed.take()) {
            (Err(e), _) | (Ok(_), Some(e)) => Err(e),
            (Ok(log), None) => Ok(log),
        };
        match done {
            Ok(log) => Ok(Streamed {
                tmp: open.tmp,
                log,
                plot: std::mem::take(&mut self.plot.rows),
            }),
            Err(e) => {
                let _ = std::fs::remove_dir_all(&open.tmp);
                Err(e)
            }
        }
    }
}

impl Drop for Stream {
    /// A stream dropped unfinished (the run failed) leaves no folder.
    fn drop(&mut self) {
        if let Some(open) = self.open.take() {
            drop(open.tx);
            let _ = open.writer.join();
            let _ = std::fs::remove_dir_all(&open.tmp);
        }
    }
}

/// The writer thread: appends every chunk received to the files and feeds the passes' log,
/// then returns the emptied chunk; closes the files when the stream ends.
fn write_chunks(
    rx: Receiver<Chunk>,
    back: Sender<Chunk>,
    mut agents: AgentsCsv<File>,
    mut world: WorldCsv<File>,
    mut deliveries: Option<BufWriter<File>>,
    mut anchors: Option<BufWriter<File>>,
    mut log: MissLog,
) -> anyhow::Result<MissLog> {
    for mut c in rx {
        for r in &c.agents {
            agents.row(r).context("writing agents.csv")?;
        }
        for r in &c.world {
            world.row(r).context("writing world.csv")?;
        }
        if let Some(w) = &mut deliveries {
            deliveries_rows(w, &c.deliveries).context("writing deliveries.csv")?;
        }
        if let Some(w) = &mut anchors {
            anchors_rows(w, &c.agents).context("writing anchors.csv")?;
        }
        log.feed(&c.world, &c.agents);
        c.world.clear();
        c.agents.clear();
        c.deliveries.clear();
        let _ = back.send(c);
    }
    agents.finish().context("writing agents.csv")?;
    world.finish().context("writing world.csv")?;
    if let Some(mut w) = deliveries {
        w.flush().context("writing deliveries.csv")?;
    }
    if let Some(mut w) = anchors {
        w.flush().context("writing anchors.csv")?;
    }
    Ok(log)
}

/// The plots' rows of a streamed run: the ticks that are multiples of `stride`, which doubles
/// whenever they outgrow [`PLOT_BYTES`].
struct Thinned {
    stride: u64,
    rows: MemoryRecorder,
}

impl Thinned {
    fn bytes(&self) -> usize {
        self.rows.agents.len() * std::mem::size_of::<Telemetry>()
            + self.rows.world.len() * std::mem::size_of::<WorldRow>()
    }

    fn add(&mut self, world: &[WorldRow], agents: &[Telemetry]) {
        let stride = self.stride;
        let rows = &mut self.rows;
        rows.world
            .extend(world.iter().filter(|r| r.tick % stride == 0).cloned());
        rows.agents
            .extend(agents.iter().filter(|r| r.tick % stride == 0).cloned());
        while self.bytes() > PLOT_BYTES && self.stride < u64::MAX / 2 {
            self.stride *= 2;
            let stride = self.stride;
            self.rows.world.retain(|r| r.tick % stride == 0);
            self.rows.agents.retain(|r| r.tick % stride == 0);
        }
    }
}
