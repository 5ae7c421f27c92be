//! `hawk world CONFIG --listen tcp/ADDR:PORT`: the world of a run over zenoh. It prepares
//! the run exactly as `hawk run` does (scenario, flags, threats placed, run folder), then
//! enters the one world entry ([`hawk_runtime::world::world_main`]) over zenoh: it listens,
//! admits the scenario's N agents as they join (`hawk agent --connect`, from any host: each
//! is sent the run), plays the one lockstep loop and writes the run folder here.

use super::play::PlayArgs;
use clap::Args;
use hawk_runtime::error::Failure;
#[cfg(feature = "zenoh")]
use {
    super::run::{prepare, Prepared},
    anyhow::anyhow,
    hawk_bus::run::RunId,
    hawk_bus::zenoh::Endpoint,
    hawk_runtime::error::Classify,
    hawk_runtime::setup::{RunSetup, WorldDuties},
    hawk_runtime::stale::RUN_LABEL,
    hawk_runtime::world::{world_main, WorldPlan},
    hawk_runtime::zenoh::{check_keyed, given_key, ZenohWorldLink},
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
    #[arg(long, value_name = "S", default_value_t = hawk_runtime::setup::TICK_DEADLINE_S)]
    pub deadline: f64,
    /// The run's id, which `hawk agent --run-id` can insist on (default: a new one).
    #[arg(long, value_name = "ID")]
    pub run_id: Option<String>,
    /// The run's key: a file of at least 16 bytes that every agent is given too. Required
    /// when `--listen` is not loopback; without it, the key in HAWK_RUN_KEY if set.
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<std::path::PathBuf>,
}

/// `hawk world` in a build without the zenoh transport: exit 2, saying how to build it in.
#[cfg(not(feature = "zenoh"))]
pub fn host_main(_args: &HostArgs) -> Result<bool, Failure> {
    Err(hawk_runtime::error::without_zenoh("hawk world"))
}

/// Runs `hawk world`; Ok(true) when the mission succeeded.
#[cfg(feature = "zenoh")]
pub fn host_main(args: &HostArgs) -> Result<bool, Failure> {
    let endpoint = Endpoint::parse(&args.listen)
        .map_err(|e| anyhow!("--listen {e}"))
        .bad_input()?;
    let key = given_key(args.key_file.as_deref())?;
    check_keyed(&endpoint, key.as_ref())?;
    let run = match &args.run_id {
        Some(id) => RunId::new(id)
            .map_err(|e| anyhow!("--run-id: {e}"))
            .bad_input()?,
        None => RunId::unique(RUN_LABEL),
    };
    let Prepared {
        spec,
        out,
        realtime_speed,
        rerun,
    } = prepare(&args.play)?;
    let play = &args.play;
    let plan = WorldPlan {
        setup: RunSetup::of(&spec, &run, realtime_speed, play.no_latency).bad_input()?,
        spec,
        duties: WorldDuties {
            out: out.clone(),
            force: play.force,
            plots: !play.no_plots,
            quiet: play.quiet,
            log_deliveries: play.log_deliveries || rerun.is_some(),
            log_anchors: rerun.is_some(),
            ready_timeout: args.ready_timeout,
            deadline: args.deadline,
        },
        parent: None,
    };
    let link = ZenohWorldLink {
        endpoint,
        key,
        announce: true,
    };
    let success = world_main(link, plan)?;
    if let Some(rrd) = rerun {
        let notes = super::view::write_recording(&out, &rrd)?;
        super::view::report(&rrd, &notes, play.quiet);
    }
    Ok(success)
}
