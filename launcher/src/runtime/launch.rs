//! `hawk run` in multi-process mode: start the world and one process per UAV (this same
//! executable, hidden subcommands), watch them, and clean the run's shared memory whatever
//! happens.

use super::args::ChildArgs;
use super::stale::{clean_stale_runs, RUN_LABEL};
use crate::engine::RunSpec;
use crate::error::{Classify, Failure};
use crate::output::folder::{partial_name, scenario_toml, FolderOptions};
use crate::process::{describe, Children};
use anyhow::{anyhow, Context};
use hawk_bus::ipc::{self, RunId};
use hawk_model::msg::PROTOCOL_VERSION;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often the launcher looks at its children and at the signal flag.
const WATCH: Duration = Duration::from_millis(10);
/// After the world ended: how long the agents may take to notice and exit.
const AGENTS_EXIT: Duration = Duration::from_secs(10);

/// What a multi-process run needs of `hawk run`'s flags beyond the spec and the folder.
#[derive(Debug, Clone, Copy, Default)]
pub struct LaunchOptions {
    /// The world also writes `deliveries.csv` (`--log-deliveries`).
    pub log_deliveries: bool,
    /// `--realtime --speed X`: the world ticks on the wall clock.
    pub realtime_speed: Option<f64>,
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
    let scenario_file = std::env::temp_dir().join(format!("hawk-{run}.scenario.toml"));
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
    let child = ChildArgs::for_run(
        scenario_file,
        spec,
        run.as_str(),
        PROTOCOL_VERSION,
        opts.realtime_speed,
    );
    let common = child.to_args();
    let mut family = Children::with_capacity(n + 1);
    // Agents first: the world's command line carries their pids for the summary.
    for id in 0..n {
        let mut a: Vec<std::ffi::OsString> =
            vec!["agent".into(), "--id".into(), id.to_string().into()];
        a.extend(common.iter().cloned());
        family.spawn(&format!("agent {id}"), &a).runtime()?;
    }
    let pids: Vec<String> = family.pids().iter().map(u32::to_string).collect();
    let mut w: Vec<std::ffi::OsString> = vec![
        "world".into(),
        "--agent-pids".into(),
        pids.join(",").into(),
        "--out".into(),
        folder.out.clone().into_os_string(),
    ];
    for (flag, on) in [
        ("--force", folder.force),
        ("--no-plots", !folder.plots),
        ("--quiet", folder.quiet),
        ("--log-deliveries", opts.log_deliveries),
    ] {
        if on {
            w.push(flag.into());
        }
    }
    w.extend(common.iter().cloned());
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
