//! `hawk world CONFIG --listen tcp/ADDR:PORT`: the world of a run over zenoh. It prepares
//! the run exactly as `hawk run` does (scenario, flags, threats placed, run folder), listens,
//! admits the scenario's N agents as they join (`hawk agent --connect`, from any host: each
//! is sent the effective scenario), then plays the one lockstep loop
//! ([`crate::runtime::world::host`]) and writes the run folder here.

use super::play::PlayArgs;
use crate::error::Failure;
use clap::Args;
#[cfg(feature = "zenoh")]
use {
    super::run::{prepare, Prepared},
    crate::error::Classify,
    crate::process::raise_open_files,
    crate::runtime::args::{host_name, seconds},
    crate::runtime::child::tie_to_parent,
    crate::runtime::setup::RunSetup,
    crate::runtime::stale::RUN_LABEL,
    crate::runtime::world::{host, AgentProcesses, Hosting},
    crate::summary::Processes,
    anyhow::{anyhow, Context},
    hawk_bus::ipc::RunId,
    hawk_bus::zenoh::{Endpoint, Setup, ZenohWorld},
    hawk_model::msg::PROTOCOL_VERSION,
    std::time::Instant,
};

/// `hawk world CONFIG --listen tcp/ADDR:PORT`: the world of a run whose agents join it over
/// zenoh, from this host or others.
#[derive(Debug, Args)]
pub struct HostArgs {
    /// What to play and where to write it (as `hawk run`).
    #[command(flatten)]
    pub play: PlayArgs,
    /// Where to listen for the agents. Loopback by default: only agents of this host can
    /// join. Any other address (a LAN address, 0.0.0.0) opens the run to the network and
    /// must be given here explicitly.
    #[arg(long, value_name = "tcp/ADDR:PORT", default_value = hawk_bus::zenoh::DEFAULT_LISTEN)]
    pub listen: String,
    /// How long to wait for the scenario's N agents to join (s).
    #[arg(long, value_name = "S", default_value_t = 300.0)]
    pub ready_timeout: f64,
    /// How long to wait for the agents' reports of one tick (s).
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub deadline: f64,
    /// Also write anchors.csv (`hawk run --rerun` asks for it).
    #[arg(long, hide = true)]
    pub log_anchors: bool,
    /// The run's id (`hawk run` passes its own; default: a new one).
    #[arg(long, hide = true)]
    pub run_id: Option<String>,
    /// The launcher's process id, when started by `hawk run`.
    #[arg(long, hide = true)]
    pub parent: Option<u32>,
}

/// `hawk world` in a build without the zenoh transport: exit 2, saying how to build it in.
#[cfg(not(feature = "zenoh"))]
pub fn host_main(_args: &HostArgs) -> Result<bool, Failure> {
    Err(crate::error::without_zenoh("hawk world"))
}

/// Runs `hawk world`; Ok(true) when the mission succeeded.
#[cfg(feature = "zenoh")]
pub fn host_main(args: &HostArgs) -> Result<bool, Failure> {
    if let Some(parent) = args.parent {
        tie_to_parent(parent)?;
    }
    raise_open_files();
    let endpoint = Endpoint::parse(&args.listen)
        .map_err(|e| anyhow!("--listen {e}"))
        .bad_input()?;
    let run = match &args.run_id {
        Some(id) => RunId::new(id).bad_input()?,
        None => RunId::unique(RUN_LABEL),
    };
    let Prepared {
        spec,
        out,
        realtime_speed,
        rerun,
    } = prepare(&args.play)?;
    let n = spec.scenario.n_uavs;
    let setup = Setup {
        run: run.to_string(),
        protocol: PROTOCOL_VERSION,
        n_agents: n,
        max_delay: spec.scenario.faults.max_delay(),
        payload: RunSetup::of(&spec, realtime_speed, args.play.no_latency)
            .and_then(|s| s.to_json())
            .bad_input()?,
    };
    let started = Instant::now();
    let mut port = ZenohWorld::listen(&endpoint, setup).runtime()?;
    let quiet = args.play.quiet;
    if !quiet {
        eprintln!(
            "hawk world: run {run} listening on {endpoint}{}; waiting for {n} agent(s): \
             hawk agent --connect {endpoint} --id I (I = 0..{})",
            if endpoint.is_loopback() {
                " (loopback: agents of this host only)"
            } else {
                ""
            },
            n - 1
        );
    }
    let waited = port.wait_for_agents(seconds(args.ready_timeout));
    for refusal in port.refusals() {
        tracing::warn!("refused an agent: {refusal}");
    }
    waited
        .context("waiting for every agent to join")
        .runtime()?;
    if !quiet {
        eprintln!("hawk world: all {n} agent(s) joined; playing");
    }
    let me = host_name();
    let joined = port.joined();
    let pids: Vec<u32> = joined
        .iter()
        .map(|j| j.as_ref().map_or(0, |j| j.pid))
        .collect();
    let hosts: Vec<String> = joined
        .iter()
        .map(|j| j.as_ref().map_or_else(String::new, |j| j.host.clone()))
        .collect();
    let remote: Vec<bool> = hosts.iter().map(|h| *h != me).collect();
    let processes = Processes {
        run_id: run.to_string(),
        transport: "zenoh".to_owned(),
        launcher_pid: args.parent.unwrap_or_else(std::process::id),
        world_pid: std::process::id(),
        agent_pids: pids.clone(),
        agent_hosts: hosts,
        startup_s: started.elapsed().as_secs_f64(),
        deaths: Vec::new(),
    };
    let mut procs = AgentProcesses::with_remote(&spec, pids, remote, port.killer());
    let hosting = Hosting {
        spec: &spec,
        folder: args.play.folder(out.clone()),
        log_deliveries: args.play.log_deliveries || rerun.is_some(),
        log_anchors: args.log_anchors || rerun.is_some(),
        deadline: seconds(args.deadline),
        realtime_speed,
        timed: !args.play.no_latency,
        processes,
    };
    let success = host(&mut port, &mut procs, hosting)?;
    drop(port);
    if let Some(rrd) = rerun {
        let notes = super::view::write_recording(&out, &rrd)?;
        super::view::report(&rrd, &notes, quiet);
    }
    Ok(success)
}
