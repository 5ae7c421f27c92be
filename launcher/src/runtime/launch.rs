//! `hawk run` in multi-process mode: start the world and one process per UAV (this same
//! executable: `hawk ipc-world` / `hawk ipc-agent` over iceoryx2, `hawk world --listen` /
//! `hawk agent --connect` on 127.0.0.1 over zenoh), watch them, and clean the run's shared
//! memory whatever happens.

use super::args::ChildArgs;
use super::stale::{clean_stale_runs, RUN_LABEL};
use crate::engine::RunSpec;
use crate::error::{Classify, Failure};
use crate::output::folder::{partial_name, scenario_toml, FolderOptions};
use crate::process::{describe, Children};
use anyhow::{anyhow, Context};
use hawk_bus::ipc::{self, RunId};
use hawk_bus::zenoh::Endpoint;
use hawk_model::msg::PROTOCOL_VERSION;
use std::ffi::OsString;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The transport between the processes of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    /// iceoryx2 shared memory.
    Iceoryx2,
    /// zenoh over TCP.
    Zenoh,
}

/// How often the launcher looks at its children and at the signal flag.
const WATCH: Duration = Duration::from_millis(10);
/// After the world ended: how long the agents may take to notice and exit.
const AGENTS_EXIT: Duration = Duration::from_secs(10);

/// What a multi-process run needs of `hawk run`'s flags beyond the spec and the folder.
#[derive(Debug, Clone, Copy)]
pub struct LaunchOptions {
    /// The world also writes `deliveries.csv` (`--log-deliveries`, `--rerun`).
    pub log_deliveries: bool,
    /// The world also writes `anchors.csv` (`--rerun`).
    pub log_anchors: bool,
    /// `--realtime --speed X`: the world ticks on the wall clock.
    pub realtime_speed: Option<f64>,
    /// The transport between the processes.
    pub transport: Transport,
    /// `--no-latency`: the world and the agents time nothing per tick.
    pub no_latency: bool,
}

/// Plays `spec` with the world and every UAV in their own processes; Ok(true) on mission
/// success. The world process writes `folder`.
pub fn launch(
    opts: &LaunchOptions,
    spec: &RunSpec,
    folder: &FolderOptions,
) -> Result<bool, Failure> {
    for (id, report) in clean_stale_runs() {
        tracing::info!(run = %id, ?report, "removed a stale run");
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())
            .context("installing signal handlers")
            .runtime()?;
    }
    let run = RunId::unique(RUN_LABEL);
    // The children load exactly the scenario the launcher validated, fault flags and the
    // threats it placed on the nominal paths included.
    let scenario_file = super::stale::scenario_file(&std::env::temp_dir(), run.as_str());
    let written = scenario_toml(&spec.scenario).and_then(|text| {
        std::fs::write(&scenario_file, text)
            .with_context(|| format!("writing {}", scenario_file.display()))
    });
    let result = match written {
        Ok(()) => supervise(opts, spec, folder, &run, &scenario_file, &stop),
        Err(e) => Err(Failure::Runtime(e)),
    };
    let _ = std::fs::remove_file(&scenario_file);
    // Every child has been reaped by now (`Children`'s drop), so no node of the run is alive.
    let cleaned =
        ipc::remove_run(&run).map_err(|e| anyhow!("cleaning the run's shared memory: {e}"));
    match (result, cleaned) {
        (Err(e), _) => Err(e),
        (Ok(_), Err(e)) => Err(Failure::Runtime(e)),
        (Ok(ok), Ok(_)) => Ok(ok),
    }
}

fn supervise(
    opts: &LaunchOptions,
    spec: &RunSpec,
    folder: &FolderOptions,
    run: &RunId,
    scenario_file: &std::path::Path,
    stop: &AtomicBool,
) -> Result<bool, Failure> {
    let n = spec.scenario.n_uavs;
    let startup = (60.0 + 0.5 * n as f64).to_string();
    let mut family = Children::with_capacity(n + 1);
    let mut w: Vec<OsString> = Vec::new();
    match opts.transport {
        Transport::Iceoryx2 => {
            let limits = ipc::TickLimits {
                targets: spec.scenario.n_targets,
                threats: spec.scenario.n_threats,
                max_delay: spec.scenario.faults.max_delay(),
            };
            let samples = usize::try_from(limits.max_delay).unwrap_or(usize::MAX - 3) + 3;
            crate::process::check_capacity(
                n,
                ipc::max_radio_frame(n),
                samples,
                ipc::max_tick_frame(n, &limits),
            )
            .runtime()?;
            let mut child = ChildArgs::for_run(
                scenario_file,
                spec,
                run.as_str(),
                PROTOCOL_VERSION,
                opts.realtime_speed,
            );
            child.no_latency = opts.no_latency;
            let common = child.to_args();
            // Agents first: the world's command line carries their pids for the summary.
            for id in 0..n {
                let mut a: Vec<OsString> =
                    vec!["ipc-agent".into(), "--id".into(), id.to_string().into()];
                a.extend(["--startup-timeout".into(), startup.clone().into()]);
                a.extend(common.iter().cloned());
                family.spawn(&format!("agent {id}"), &a).runtime()?;
            }
            let pids: Vec<String> = family.pids().iter().map(u32::to_string).collect();
            w.extend([
                "ipc-world".into(),
                "--agent-pids".into(),
                pids.join(",").into(),
                "--ready-timeout".into(),
                startup.into(),
            ]);
            w.extend(folder_flags(opts, folder));
            w.extend(common.iter().cloned());
        }
        Transport::Zenoh => {
            let endpoint = free_loopback_endpoint()?;
            let parent = std::process::id().to_string();
            // Agents first, as over iceoryx2 (the world is the last child); they keep
            // trying to reach the world's endpoint until it listens.
            for id in 0..n {
                let a: Vec<OsString> = vec![
                    "agent".into(),
                    "--connect".into(),
                    endpoint.to_string().into(),
                    "--id".into(),
                    id.to_string().into(),
                    "--run-id".into(),
                    run.as_str().into(),
                    "--parent".into(),
                    parent.clone().into(),
                    "--startup-timeout".into(),
                    startup.clone().into(),
                ];
                family.spawn(&format!("agent {id}"), &a).runtime()?;
            }
            w.extend([
                "world".into(),
                "--listen".into(),
                endpoint.to_string().into(),
                "--run-id".into(),
                run.as_str().into(),
                "--parent".into(),
                parent.into(),
                "--ready-timeout".into(),
                startup.into(),
                "--seed".into(),
                spec.seed.to_string().into(),
                "--safety".into(),
                spec.method.name().into(),
                // `{}` of an f64 is its shortest round-trip form: the world parses the same bits.
                "--duration".into(),
                spec.duration.to_string().into(),
            ]);
            if let Some(x) = opts.realtime_speed {
                w.extend(["--realtime".into(), "--speed".into(), x.to_string().into()]);
            }
            if opts.no_latency {
                w.push("--no-latency".into());
            }
            w.extend(folder_flags(opts, folder));
            w.extend(["--".into(), scenario_file.as_os_str().to_owned()]);
        }
    }
    let world = family.spawn("world", &w).runtime()?;
    let world_pid = family.pid(world);

    let outcome = watch(&mut family, world, stop);
    if outcome.is_err() {
        family.stop_all();
        // A world stopped mid-write leaves its temporary folder behind.
        let _ = std::fs::remove_dir_all(partial_name(&folder.out, world_pid));
    }
    outcome
}

/// The world's flags for the run folder and what it writes.
fn folder_flags(opts: &LaunchOptions, folder: &FolderOptions) -> Vec<OsString> {
    let mut w: Vec<OsString> = vec!["--out".into(), folder.out.clone().into_os_string()];
    for (flag, on) in [
        ("--force", folder.force),
        ("--no-plots", !folder.plots),
        ("--quiet", folder.quiet),
        ("--log-deliveries", opts.log_deliveries),
        ("--log-anchors", opts.log_anchors),
    ] {
        if on {
            w.push(flag.into());
        }
    }
    w
}

/// A TCP endpoint on 127.0.0.1 with a port that was free a moment ago (the OS's choice). The
/// world binds it a few ms later; another process taking it in between makes the world fail
/// with "cannot listen on …", not a hang.
fn free_loopback_endpoint() -> Result<Endpoint, Failure> {
    let probe = std::net::TcpListener::bind(("127.0.0.1", 0))
        .context("finding a free port on 127.0.0.1")
        .runtime()?;
    let port = probe
        .local_addr()
        .context("finding a free port on 127.0.0.1")
        .runtime()?
        .port();
    drop(probe);
    Endpoint::parse(&format!("tcp/127.0.0.1:{port}")).map_err(|e| Failure::Runtime(anyhow!(e)))
}

/// Waits for the world to finish and the agents to follow. An agent that ends while the
/// world plays is the world's business — a scheduled kill, or a crash it records as a lost
/// UAV — and is only reported here; the world failing, an agent failing after the world
/// ended, or a signal to the launcher fails the run.
fn watch(family: &mut Children, world: usize, stop: &AtomicBool) -> Result<bool, Failure> {
    let err = |e: std::io::Error| Failure::Runtime(anyhow!("watching the children: {e}"));
    let mut ended_early = vec![false; world];
    let world_status = loop {
        if stop.load(Ordering::SeqCst) {
            return Err(Failure::Runtime(anyhow!(
                "interrupted by a signal; stopped every process of the run"
            )));
        }
        if let Some(s) = family.get_mut(world).poll().map_err(err)? {
            break s;
        }
        for (i, p) in family.iter_mut().take(world).enumerate() {
            if let Some(s) = p.poll().map_err(err)? {
                if !std::mem::replace(&mut ended_early[i], true) && !s.success() {
                    tracing::info!("{} ended during the run ({})", p.name(), describe(s));
                }
            }
        }
        std::thread::sleep(WATCH);
    };
    let verdict = match world_status.code() {
        Some(0) => Ok(true),
        Some(1) => Ok(false),
        Some(2) => Err(Failure::BadInput(anyhow!(
            "the world process rejected its input"
        ))),
        _ => Err(Failure::Runtime(anyhow!(
            "the world process failed ({})",
            describe(world_status)
        ))),
    };
    let until = Instant::now() + AGENTS_EXIT;
    loop {
        if stop.load(Ordering::SeqCst) {
            return Err(Failure::Runtime(anyhow!(
                "interrupted by a signal; stopped every process of the run"
            )));
        }
        let mut running = 0;
        for (i, p) in family.iter_mut().take(world).enumerate() {
            match p.poll().map_err(err)? {
                None => running += 1,
                Some(s) if !s.success() && verdict.is_ok() && !ended_early[i] => {
                    return Err(Failure::Runtime(anyhow!(
                        "{} failed ({})",
                        p.name(),
                        describe(s)
                    )));
                }
                Some(_) => {}
            }
        }
        if running == 0 {
            return verdict;
        }
        if Instant::now() >= until {
            return Err(Failure::Runtime(anyhow!(
                "{running} agent process(es) did not exit after the world ended"
            )));
        }
        std::thread::sleep(WATCH);
    }
}
