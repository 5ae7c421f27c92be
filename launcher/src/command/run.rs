//! `hawk run`: its flags ([`RunArgs`]) and what it does with them ([`execute`]): check the
//! input, place nominal-path threats, play the scenario in this process or in one process per
//! UAV ([`hawk_runtime::launch()`]), and write the run folder ([`hawk_output::folder`]).

use super::play::{PlayArgs, Transport};
use crate::input::{load_run_scenario, spec_from_args};
use anyhow::anyhow;
use clap::Args;
use hawk_engine::pace::Pacer;
use hawk_engine::{run_in_process_with, InProcessOptions, RunSpec};
use hawk_output::folder::{finish_run, FolderOptions, FolderRecorder};
use hawk_output::summary::{LatencySection, Realtime, Summary};
use hawk_runtime::error::{Classify, Failure};
use hawk_runtime::launch::{launch, LaunchOptions, Placement};
use std::path::PathBuf;
use std::time::Instant;

/// The flags of `hawk run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// What to play and where to write it.
    #[command(flatten)]
    pub play: PlayArgs,
    /// Run the world and all agents in this one process. Default: the world and every UAV
    /// each in its own process.
    #[arg(long, conflicts_with = "transport")]
    pub in_process: bool,
    /// How the processes talk: iceoryx2 shared memory (one host), or zenoh over TCP on
    /// 127.0.0.1 (the transport of `hawk world --listen` / `hawk agent --connect` across
    /// hosts). The same bytes out either way.
    #[arg(long, value_enum, default_value_t = Transport::Iceoryx2)]
    pub transport: Transport,
    /// Over zenoh: the address of this host the world listens on, a free port on it
    /// (default 127.0.0.1). Off loopback the run is keyed, with the key in HAWK_RUN_KEY if
    /// set, else with a fresh one handed to every process.
    #[arg(long, value_name = "IP", conflicts_with = "in_process")]
    pub listen: Option<std::net::IpAddr>,
    /// Starts each agent's command line with CMD, e.g. `ip netns exec NS` (an agent on
    /// another host of tools/netns/hosts) or `taskset -c 1`; given k times, agent i takes the
    /// (i mod k)-th. CMD must run the rest of its line in place (exec): the agent stays this
    /// launcher's child.
    #[arg(long, value_name = "CMD", conflicts_with = "in_process")]
    pub agents_via: Vec<String>,
}

impl RunArgs {
    /// Where `--listen` and `--agents-via` put the processes; `--listen` needs zenoh.
    pub fn placement(&self) -> Result<Placement, Failure> {
        if self.listen.is_some() && self.transport != Transport::Zenoh {
            return Err(Failure::BadInput(anyhow!(
                "--listen: only a zenoh world listens (add --transport zenoh)"
            )));
        }
        Placement::new(self.listen, &self.agents_via).bad_input()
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
    /// The Rerun recording to write after the run (`--rerun`).
    pub rerun: Option<PathBuf>,
}

/// Checks the flags, loads the scenario, picks the run folder and places nominal-path threats
/// (flying the seed's pilot, [`hawk_engine::pilot`]): everything a run needs before it starts,
/// whichever mode plays it.
pub fn prepare(args: &PlayArgs) -> Result<Prepared, Failure> {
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
    let rerun = match &args.rerun {
        Some(file) => {
            let rrd = crate::command::view::rrd_path(&out, file.as_deref());
            crate::command::view::check_rrd_name(&rrd)?;
            // Before the run, not after it: a missing rerun-sdk costs no run.
            crate::command::view::probe()?;
            Some(rrd)
        }
        None => None,
    };
    // Once, here: the run (in-process, or every process of a multi-process one, which load
    // the effective scenario written from this) plays the explicit threats it resolved to.
    spec.scenario = hawk_engine::pilot::resolve_threats(&spec.scenario, spec.seed).bad_input()?;
    Ok(Prepared {
        spec,
        out,
        realtime_speed,
        rerun,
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

/// Runs `hawk run`; Ok(true) when the mission succeeded. With `--rerun`, the recording is
/// written from the finished folder, by the code of `hawk view`.
pub fn execute(run: &RunArgs) -> Result<bool, Failure> {
    if run.transport == Transport::Zenoh && !cfg!(feature = "zenoh") {
        return Err(hawk_runtime::error::without_zenoh(
            "hawk run --transport zenoh",
        ));
    }
    let placement = run.placement()?;
    let args = &run.play;
    let prepared = prepare(args)?;
    let rerun = prepared.rerun.clone();
    let folder = args.folder(prepared.out.clone());
    let success = run_prepared(run, prepared, &folder, placement)?;
    if let Some(rrd) = rerun {
        let notes = crate::command::view::write_recording(&folder.out, &rrd)?;
        crate::command::view::report(&rrd, &notes, args.quiet);
    }
    Ok(success)
}

/// Plays the prepared run in the mode the flags ask for and writes its folder.
fn run_prepared(
    run: &RunArgs,
    prepared: Prepared,
    folder: &FolderOptions,
    placement: Placement,
) -> Result<bool, Failure> {
    let args = &run.play;
    let Prepared {
        spec,
        realtime_speed: speed,
        rerun,
        ..
    } = prepared;
    let (log_deliveries, log_anchors) = (args.log_deliveries || rerun.is_some(), rerun.is_some());
    if !run.in_process {
        let launch_opts = LaunchOptions {
            log_deliveries,
            log_anchors,
            realtime_speed: speed,
            transport: run.transport,
            no_latency: args.no_latency,
            placement,
        };
        return launch(&launch_opts, &spec, folder);
    }
    let pacer = Pacer::for_speed(spec.scenario.dt, speed, "--speed").bad_input()?;
    let started = Instant::now();
    let mut rec = FolderRecorder::new(log_deliveries, log_anchors).streaming_to(
        &folder.out,
        spec.scenario.n_uavs,
        spec.scenario.dt,
    );
    let timed = !args.no_latency;
    let opts = InProcessOptions {
        pacer: pacer.clone(),
        timed,
        tap: None,
    };
    let (world, timings) = run_in_process_with(&spec, &mut rec, opts).runtime()?;
    let wall = started.elapsed().as_secs_f64();
    let mut summary = Summary::from_world(
        &spec.scenario.name,
        spec.seed,
        "in-process",
        spec.method.name(),
        &world,
        wall,
    );
    let mut latency = LatencySection::of_engine(&timings);
    latency.timed = timed;
    // One process holds the world, every agent and the recording.
    latency.world_peak_rss_kib = hawk_engine::meter::peak_rss_kib();
    summary.latency = Some(latency);
    if let (Some(p), Some(x)) = (&pacer, speed) {
        // In one thread nobody misses a deadline; only the world itself can be late.
        let mut p = p.clone();
        p.late_ticks = timings.late_ticks;
        summary.realtime = Some(Realtime::from_pacer(&p, x, 0));
    }
    finish_run(folder, &summary, rec, &spec.played_scenario()).runtime()?;
    Ok(summary.success)
}
