//! The flags of a played run that `hawk run` and `hawk world` share ([`PlayArgs`]: the
//! scenario, the seed and method, faults, pacing, the run folder and what is shown of it),
//! and the transports between a run's processes ([`Transport`]).

use crate::input::{realtime_speed, FaultFlags, SpecFlags};
use clap::Args;
use hawk_output::folder::FolderOptions;
use std::path::PathBuf;

pub use hawk_runtime::Transport;

/// The flags of `hawk run` that say what is played and where it is written; `hawk world`
/// takes the same.
#[derive(Debug, Args)]
pub struct PlayArgs {
    /// Scenario file (TOML), e.g. configs/paper-4.1.toml.
    pub config: PathBuf,
    // clap prints this text as --help; rustdoc would read <scenario> as an HTML tag.
    #[allow(rustdoc::invalid_html_tags)]
    /// Run folder to write. Default: runs/<scenario>-seed<N>/ (a numbered suffix is added
    /// rather than overwrite an earlier run). An explicit folder that exists is an error
    /// unless --force is given.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an existing --out folder.
    #[arg(long)]
    pub force: bool,
    /// Seed of the generated initial states (default: the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Safety method, by a name `hawk methods` lists (default: the scenario's `safety`). The
    /// methods differ in the threat layer only: the UAV–UAV avoidance is the same in every
    /// method, `none` included.
    #[arg(long, value_name = "METHOD")]
    pub safety: Option<String>,
    /// Simulated duration limit in seconds (default: the scenario's `duration`).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Also write deliveries.csv: every peer message a receiver was handed (tick, sender,
    /// receiver, tick sent).
    #[arg(long)]
    pub log_deliveries: bool,
    /// After the run, write a Rerun recording of its folder, as `hawk view` does (default
    /// RUN_DIR/run.rrd). Also writes deliveries.csv and anchors.csv (the comm links and the
    /// anchors it shows). Needs Python with rerun-sdk: checked before the run.
    #[arg(long, value_name = "FILE.rrd", num_args = 0..=1)]
    pub rerun: Option<Option<PathBuf>>,
    /// Override any scenario key, e.g. --set params.D_com=2000 --set n_threats=12.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Fault: drop each message on each link with probability P (= --set
    /// faults.drop_probability=P).
    #[arg(long, value_name = "P")]
    pub drop: Option<f64>,
    /// Fault: delay every delivered message by D ticks, or uniformly by MIN..MAX ticks
    /// (= --set faults.delay_ticks=D or [MIN, MAX]).
    #[arg(long, value_name = "D|MIN..MAX")]
    pub delay: Option<String>,
    /// Fault: agent ID stops answering for good at sim time SECONDS (adds a [[faults.kill]];
    /// repeatable).
    #[arg(long, value_name = "ID@SECONDS")]
    pub kill: Vec<String>,
    /// Fault: agent ID is silent from FROM for DURATION seconds, then resumes (adds a
    /// [[faults.stall]]; repeatable).
    #[arg(long, value_name = "ID@FROM+DURATION")]
    pub stall: Vec<String>,
    /// Tick on the wall clock: one tick every dt / SPEED seconds (sleeping in between). An
    /// agent whose report misses the tick is flown on its last command and the miss is
    /// counted. Real-time runs do not replay byte for byte.
    #[arg(long)]
    pub realtime: bool,
    /// With --realtime: simulated seconds per wall second (default 1).
    #[arg(long, value_name = "X", requires = "realtime")]
    pub speed: Option<f64>,
    /// Time nothing per tick: no clock reads and no latency histograms in the world or the
    /// agents, for the pure speed figure. The CSV files are the same; summary.json keeps the
    /// CPU and peak-RSS figures of a multi-process run but no tick or decision percentiles.
    #[arg(long)]
    pub no_latency: bool,
    /// Skip the PNG plots (faster; telemetry and summary are still written).
    #[arg(long)]
    pub no_plots: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

impl PlayArgs {
    /// The fault flags as typed.
    pub fn faults(&self) -> FaultFlags<'_> {
        FaultFlags {
            drop: self.drop,
            delay: self.delay.as_deref(),
            kill: &self.kill,
            stall: &self.stall,
        }
    }

    /// The flags that choose what is played of the scenario.
    pub fn spec_flags(&self) -> SpecFlags<'_> {
        SpecFlags {
            seed: self.seed,
            safety: self.safety.as_deref(),
            duration: self.duration,
        }
    }

    /// `--speed` of a `--realtime` run, checked; `None` for a lockstep run.
    pub fn realtime_speed(&self) -> anyhow::Result<Option<f64>> {
        realtime_speed(self.realtime, self.speed)
    }

    /// Where the run folder goes and what is shown of the run.
    pub fn folder(&self, out: PathBuf) -> FolderOptions {
        FolderOptions {
            out,
            plots: !self.no_plots,
            force: self.force,
            quiet: self.quiet,
        }
    }
}
