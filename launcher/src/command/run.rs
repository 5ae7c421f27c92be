//! `hawk run`: its flags ([`RunArgs`]) and what it does with them ([`execute`]): check the
//! input, place nominal-path threats, play the scenario in this process or in one process per
//! UAV ([`crate::runtime::launch()`]), and write the run folder ([`crate::output::folder`]).

use crate::engine::{run_in_process_timed, RunSpec};
use crate::error::{Classify, Failure};
use crate::input::{load_run_scenario, realtime_speed, spec_from_args, FaultFlags, SpecFlags};
use crate::output::folder::{finish_run, FolderOptions, FolderRecorder};
use crate::pace::Pacer;
use crate::runtime::LaunchOptions;
use crate::summary::{Realtime, Summary};
use anyhow::anyhow;
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

/// The flags of `hawk run`.
#[derive(Debug, Args)]
pub struct RunArgs {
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
    /// Safety layer: proposed | none | apf | distance-cbf | vo-cbf-nothreat | vo-cbf-horizon
    /// (default: the scenario's `safety`). They differ in the threat layer only: the UAV–UAV
    /// avoidance is the same in every method, `none` included.
    #[arg(long, value_name = "METHOD")]
    pub safety: Option<String>,
    /// Simulated duration limit in seconds (default: the scenario's `duration`).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Run the world and all agents in this one process. Default: the world and every UAV
    /// each in its own process, talking over shared memory.
    #[arg(long)]
    pub in_process: bool,
    /// Also write deliveries.csv: every peer message the radio delivered (tick, sender,
    /// receiver).
    #[arg(long)]
    pub log_deliveries: bool,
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
    /// Skip the PNG plots (faster; telemetry and summary are still written).
    #[arg(long)]
    pub no_plots: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

impl RunArgs {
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

/// A run checked and ready to play.
pub struct Prepared {
    /// What is played, nominal-path threats placed.
    pub spec: RunSpec,
    /// The run folder to write.
    pub out: PathBuf,
    /// `--speed` of a `--realtime` run.
    pub realtime_speed: Option<f64>,
}

/// Checks the flags, loads the scenario, picks the run folder and places nominal-path threats
/// (flying the seed's pilot, [`crate::pilot`]): everything a run needs before it starts,
/// whichever mode plays it.
pub fn prepare(args: &RunArgs) -> Result<Prepared, Failure> {
    let scn = load_run_scenario(&args.config, &args.set, &args.faults()).bad_input()?;
    let mut spec = spec_from_args(scn, &args.spec_flags()).bad_input()?;
    let realtime_speed = args.realtime_speed().bad_input()?;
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
    Ok(Prepared {
        spec,
        out,
        realtime_speed,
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

/// Runs `hawk run`; Ok(true) when the mission succeeded.
pub fn execute(args: &RunArgs) -> Result<bool, Failure> {
    let Prepared {
        spec,
        out,
        realtime_speed: speed,
    } = prepare(args)?;
    let folder = args.folder(out);
    if !args.in_process {
        let launch = LaunchOptions {
            log_deliveries: args.log_deliveries,
            realtime_speed: speed,
        };
        return crate::runtime::launch(&launch, &spec, &folder);
    }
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
        summary.realtime = Some(Realtime::from_pacer(&p, x, 0));
    }
    finish_run(&folder, &summary, &rec, &spec.scenario).runtime()?;
    Ok(summary.success)
}
