//! `hawk bench`: for each N, the iceoryx2 floor (the bare transport barrier, [`floor`]), the
//! multi-process runtime and the
//! in-process engine on the same generated scenario, measured side by side in one invocation
//! so that every figure can be a ratio against a baseline of the same moment (BENCHMARKS.md).

pub mod floor;
pub mod measure;
pub mod probe;
pub mod report;

use crate::input::load_scenario;
use anyhow::{anyhow, Context};
use clap::Args;
use hawk_engine::RunSpec;
use hawk_model::SafetyMethod;
use hawk_runtime::error::{Classify, Failure};
use hawk_runtime::launch::Placement;
use hawk_runtime::Transport;
use std::path::{Path, PathBuf};

pub use floor::{floor_agent_main, FloorAgentArgs};

/// The scenario every leg plays: paper §4.1 scaled to N UAVs.
const PAPER_41: &str = include_str!("../../../configs/paper-4.1.toml");

/// Options of `hawk bench`.
#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    /// Fewer, shorter runs (for CI): 0.5 s of sim time, one repeat.
    #[arg(long)]
    pub quick: bool,
    /// Swarm sizes to measure.
    #[arg(long, value_delimiter = ',', default_values_t = vec![6, 16, 32, 64])]
    pub n: Vec<usize>,
    /// Where bench.json, bench.md and the runs' folders go.
    #[arg(long, default_value = "bench")]
    pub out: PathBuf,
    /// Sim time of each run, s (default 3, or 0.5 with --quick).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Repeats of each leg; medians are reported (default 3, or 1 with --quick).
    #[arg(long)]
    pub repeat: Option<usize>,
    /// Run the runtime leg with `hawk run --no-latency`: no clock reads or histograms per
    /// tick, so its tick and decide percentiles read "n/a" (the mean tick, CPU and RSS
    /// figures remain).
    #[arg(long)]
    pub no_latency: bool,
    /// Transports of the floor and runtime legs, each measured for every N in this one
    /// invocation (e.g. `iceoryx2,zenoh`); the in-process leg is played once per N.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = vec![Transport::Iceoryx2])]
    pub transport: Vec<Transport>,
    /// Over zenoh: the address of this host the floor's and the runtime's worlds listen on
    /// (as `hawk run --listen`); off loopback both are keyed. With `--agents-via`, the zenoh
    /// legs across hosts: run `hawk bench` on the world's host.
    #[arg(long, value_name = "IP")]
    pub listen: Option<std::net::IpAddr>,
    /// Starts each floor agent's and runtime agent's command line with CMD (as `hawk run
    /// --agents-via`), e.g. `ip netns exec NS`; given k times, agent i takes the (i mod k)-th.
    #[arg(long, value_name = "CMD")]
    pub agents_via: Vec<String>,
}

/// The scenario overrides for N UAVs: targets and threats scale with N. The threats are
/// centre-line ones: a bench run lasts seconds, far from any encounter, and placing them on
/// the nominal paths would fly a whole mission of N UAVs first, inside the timed runtime leg.
pub fn scaled_sets(n: usize) -> Vec<String> {
    let targets = if n == 6 { 16 } else { n + 4 };
    vec![
        format!("n_uavs={n}"),
        format!("n_targets={targets}"),
        format!("n_threats={n}"),
        "init.threat_region.placement=centre-line".to_string(),
    ]
}

/// `hawk bench`: measures every N of `--n` and writes bench.json, bench.md and the runs'
/// folders into `--out`; `Ok(true)` once done (there is no mission to fail).
pub fn bench_main(args: &BenchArgs) -> Result<bool, Failure> {
    if args.n.is_empty() || args.n.contains(&0) {
        return Err(Failure::BadInput(anyhow!(
            "--n: every swarm size must be at least 1"
        )));
    }
    if args.transport.contains(&Transport::Zenoh) && !cfg!(feature = "zenoh") {
        return Err(hawk_runtime::error::without_zenoh(
            "hawk bench --transport zenoh",
        ));
    }
    if args.listen.is_some() && args.transport != [Transport::Zenoh] {
        return Err(Failure::BadInput(anyhow!(
            "--listen: only zenoh worlds listen (use --transport zenoh alone)"
        )));
    }
    let placement = Placement::new(args.listen, &args.agents_via).bad_input()?;
    let duration = args.duration.unwrap_or(if args.quick { 0.5 } else { 3.0 });
    if !(duration.is_finite() && duration > 0.0) {
        return Err(Failure::BadInput(anyhow!("--duration must be positive")));
    }
    let repeat = args.repeat.unwrap_or(if args.quick { 1 } else { 3 });
    if repeat == 0 {
        return Err(Failure::BadInput(anyhow!("--repeat must be at least 1")));
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))
        .bad_input()?;
    let config = args.out.join("paper-4.1.toml");
    std::fs::write(&config, PAPER_41)
        .with_context(|| format!("writing {}", config.display()))
        .bad_input()?;
    let mut machine = probe::Machine::probe();
    let mut rows = Vec::with_capacity(args.n.len());
    for &n in &args.n {
        eprintln!("hawk bench: N = {n} …");
        let legs = Legs {
            duration,
            repeat,
            no_latency: args.no_latency,
            transports: &args.transport,
            placement: &placement,
            agents_via: &args.agents_via,
        };
        rows.extend(bench_n(&config, &args.out, n, &legs).runtime()?);
    }
    machine.load_end = probe::load_average();
    let bench = report::Bench {
        machine,
        duration_s: duration,
        repeat,
        rows,
        listen: args.listen.map(|ip| ip.to_string()),
        agents_via: args.agents_via.clone(),
    };
    print!("{}", report::table(&bench));
    report::write(&bench, &args.out).runtime()?;
    Ok(true)
}

/// How each N is measured.
struct Legs<'a> {
    duration: f64,
    repeat: usize,
    no_latency: bool,
    transports: &'a [Transport],
    placement: &'a Placement,
    /// `--agents-via` as given, for the runtime leg's `hawk run`.
    agents_via: &'a [String],
}

/// One row per transport for swarm size `n`.
fn bench_n(config: &Path, out: &Path, n: usize, legs: &Legs) -> anyhow::Result<Vec<report::Row>> {
    let Legs {
        duration,
        repeat,
        no_latency,
        transports,
        placement,
        agents_via,
    } = *legs;
    let sets = scaled_sets(n);
    let scenario = load_scenario(config, &sets)?;
    let spec = RunSpec {
        seed: scenario.seed,
        method: SafetyMethod::PROPOSED,
        duration,
        scenario,
    };
    let inproc = measure::in_process(&spec, repeat).context("in-process leg")?;
    let mut rows = Vec::with_capacity(transports.len());
    for &transport in transports {
        let mut floors = Vec::with_capacity(repeat);
        let mut runtimes = Vec::with_capacity(repeat);
        let name = transport_name(transport);
        // Floor and runtime alternate, so each pair shares the machine's load of the moment.
        for r in 0..repeat {
            let floor = match transport {
                Transport::Iceoryx2 => floor::run_floor(n, inproc.ticks, &inproc.frames, placement),
                #[cfg(feature = "zenoh")]
                Transport::Zenoh => {
                    floor::run_floor_zenoh(n, inproc.ticks, &inproc.frames, placement)
                }
                #[cfg(not(feature = "zenoh"))]
                Transport::Zenoh => Err(hawk_runtime::error::without_zenoh("a zenoh floor").into()),
            };
            floors.push(floor.with_context(|| format!("floor leg ({name})"))?);
            let dir = out.join("runs").join(format!("{name}-n{n}-r{r}"));
            let opts = measure::RuntimeLeg {
                no_latency,
                transport,
                listen: placement.listen,
                agents_via,
            };
            runtimes.push(
                measure::runtime(config, &sets, duration, &dir, &opts)
                    .with_context(|| format!("runtime leg ({name})"))?,
            );
        }
        rows.push(report::Row::new(n, name, &inproc, &floors, &runtimes));
    }
    Ok(rows)
}

/// The transport's name in the report.
pub fn transport_name(t: Transport) -> &'static str {
    match t {
        Transport::Iceoryx2 => "iceoryx2",
        Transport::Zenoh => "zenoh",
    }
}
