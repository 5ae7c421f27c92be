//! `hawk run` in multi-process mode: start the world and one process per UAV (this same
//! executable, hidden subcommands), watch them, and clean the run's shared memory whatever
//! happens.

use super::args::ChildArgs;
use super::stale::{clean_stale_runs, RUN_LABEL};
use crate::cli::RunArgs;
use crate::engine::RunSpec;
use crate::error::{Classify, Failure};
use crate::run::{partial_name, realtime_speed, scenario_toml, FolderOptions};
use anyhow::{anyhow, Context};
use hawk_bus::ipc::{self, RunId};
use hawk_model::msg::PROTOCOL_VERSION;
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often the launcher looks at its children and at the signal flag.
const WATCH: Duration = Duration::from_millis(10);
/// After the world ended: how long the agents may take to notice and exit.
const AGENTS_EXIT: Duration = Duration::from_secs(10);
/// After SIGTERM: how long a child may take before SIGKILL.
const TERM_GRACE: Duration = Duration::from_secs(2);

struct Proc {
    name: String,
    child: Child,
    status: Option<ExitStatus>,
}

impl Proc {
    fn poll(&mut self) -> std::io::Result<Option<ExitStatus>> {
        if self.status.is_none() {
            self.status = self.child.try_wait()?;
        }
        Ok(self.status)
    }
}

/// Children of one run, killed and reaped on drop if still running.
struct Family {
    procs: Vec<Proc>,
}

impl Family {
    fn pid(&self, i: usize) -> u32 {
        self.procs[i].child.id()
    }

    /// SIGTERM to every running child, SIGKILL after the grace time, reap all.
    fn stop_all(&mut self) {
        for p in &mut self.procs {
            if p.poll().ok().flatten().is_none() {
                if let Ok(pid) = i32::try_from(p.child.id()) {
                    let _ = kill(Pid::from_raw(pid), Signal::SIGTERM);
                }
            }
        }
        let until = Instant::now() + TERM_GRACE;
        while Instant::now() < until
            && self
                .procs
                .iter_mut()
                .any(|p| p.poll().ok().flatten().is_none())
        {
            std::thread::sleep(WATCH);
        }
        for p in &mut self.procs {
            if p.poll().ok().flatten().is_none() {
                let _ = p.child.kill();
                p.status = p.child.wait().ok();
            }
        }
    }
}

impl Drop for Family {
    fn drop(&mut self) {
        self.stop_all();
    }
}

fn spawn(name: &str, args: &[std::ffi::OsString]) -> anyhow::Result<Proc> {
    let exe = std::env::current_exe().context("finding the hawk executable")?;
    let child = Command::new(exe)
        .args(args)
        .stdin(Stdio::null())
        .spawn()
        .with_context(|| format!("starting the {name} process"))?;
    Ok(Proc {
        name: name.to_owned(),
        child,
        status: None,
    })
}

fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(s)) => format!("signal {s}"),
        _ => "unknown status".to_owned(),
    }
}

/// Plays `spec` with the world and every UAV in their own processes; Ok(true) on mission
/// success. The world process writes `folder`.
pub fn launch(args: &RunArgs, spec: &RunSpec, folder: &FolderOptions) -> Result<bool, Failure> {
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
        Ok(()) => supervise(args, spec, folder, &run, &scenario_file, &stop),
        Err(e) => Err(Failure::Runtime(e)),
    };
    let _ = std::fs::remove_file(&scenario_file);
    // Every child has been reaped by now (Family's drop), so no node of the run is alive.
    let cleaned =
        ipc::remove_run(&run).map_err(|e| anyhow!("cleaning the run's shared memory: {e}"));
    match (result, cleaned) {
        (Err(e), _) => Err(e),
        (Ok(_), Err(e)) => Err(Failure::Runtime(e)),
        (Ok(ok), Ok(_)) => Ok(ok),
    }
}

fn supervise(
    args: &RunArgs,
    spec: &RunSpec,
    folder: &FolderOptions,
    run: &RunId,
    scenario_file: &std::path::Path,
    stop: &AtomicBool,
) -> Result<bool, Failure> {
    let n = spec.scenario.n_uavs;
    let speed = realtime_speed(args).bad_input()?;
    let child = ChildArgs::for_run(scenario_file, spec, run.as_str(), PROTOCOL_VERSION, speed);
    let common = child.to_args();
    let mut family = Family {
        procs: Vec::with_capacity(n + 1),
    };
    // Agents first: the world's command line carries their pids for the summary.
    for id in 0..n {
        let mut a: Vec<std::ffi::OsString> =
            vec!["agent".into(), "--id".into(), id.to_string().into()];
        a.extend(common.iter().cloned());
        family
            .procs
            .push(spawn(&format!("agent {id}"), &a).runtime()?);
    }
    let pids: Vec<String> = (0..n).map(|i| family.pid(i).to_string()).collect();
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
        ("--log-deliveries", args.log_deliveries),
    ] {
        if on {
            w.push(flag.into());
        }
    }
    w.extend(common.iter().cloned());
    family.procs.push(spawn("world", &w).runtime()?);
    let world = n;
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
fn watch(family: &mut Family, world: usize, stop: &AtomicBool) -> Result<bool, Failure> {
    let err = |e: std::io::Error| Failure::Runtime(anyhow!("watching the children: {e}"));
    let mut ended_early = vec![false; world];
    let world_status = loop {
        if stop.load(Ordering::SeqCst) {
            return Err(Failure::Runtime(anyhow!(
                "interrupted by a signal; stopped every process of the run"
            )));
        }
        if let Some(s) = family.procs[world].poll().map_err(err)? {
            break s;
        }
        for (i, p) in family.procs.iter_mut().take(world).enumerate() {
            if let Some(s) = p.poll().map_err(err)? {
                if !std::mem::replace(&mut ended_early[i], true) && !s.success() {
                    tracing::info!("{} ended during the run ({})", p.name, describe(s));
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
        for (i, p) in family.procs.iter_mut().take(world).enumerate() {
            match p.poll().map_err(err)? {
                None => running += 1,
                Some(s) if !s.success() && verdict.is_ok() && !ended_early[i] => {
                    return Err(Failure::Runtime(anyhow!(
                        "{} failed ({})",
                        p.name,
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
