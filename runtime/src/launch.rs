//! `hawk run` in multi-process mode: write the run file, start the world and one process per
//! UAV (this same executable: `hawk run-world` and `hawk run-agent` over iceoryx2; over zenoh
//! on 127.0.0.1, `hawk run-world --listen` and `hawk agent --connect`), watch them, and clean
//! the run's shared memory whatever happens.

use super::setup::{RunFile, RunSetup, WorldDuties, TICK_DEADLINE_S};
use super::stale::{clean_stale_runs, RUN_LABEL};
use crate::error::{Classify, Failure};
use crate::process::{describe, Children, Placed};
use anyhow::{anyhow, Context};
use hawk_bus::ipc;
use hawk_bus::run::RunId;
use hawk_bus::zenoh::Endpoint;
use hawk_engine::RunSpec;
use hawk_output::folder::{partial_name, FolderOptions};
use std::ffi::OsString;
use std::net::{IpAddr, Ipv4Addr};
use std::path::Path;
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

/// Where a multi-process run's processes go: by default all on this host, a zenoh world on
/// 127.0.0.1.
#[derive(Debug, Clone, Default)]
pub struct Placement {
    /// Over zenoh: the address of this host the world listens on (a free port on it is
    /// taken); None: 127.0.0.1. Off loopback the run is keyed: with the key in
    /// `HAWK_RUN_KEY` if set, else with a fresh one made for the run and handed to every
    /// process in its environment.
    pub listen: Option<IpAddr>,
    /// Agent i's command line starts with `agents_via[i % len]` (e.g. `ip netns exec NS`: the
    /// agent on another host of `tools/netns/hosts`); none: the plain command.
    pub agents_via: Vec<Vec<String>>,
}

impl Placement {
    /// Splits each `--agents-via` command at white space; an empty one is bad input.
    pub fn new(listen: Option<IpAddr>, agents_via: &[String]) -> anyhow::Result<Placement> {
        let agents_via = agents_via
            .iter()
            .map(|cmd| {
                let words: Vec<String> = cmd.split_whitespace().map(str::to_owned).collect();
                anyhow::ensure!(!words.is_empty(), "--agents-via: an empty command");
                Ok(words)
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(Placement { listen, agents_via })
    }

    /// What agent `id` is started after.
    pub fn agent_via(&self, id: usize) -> &[String] {
        match self.agents_via.len() {
            0 => &[],
            k => &self.agents_via[id % k],
        }
    }

    /// Whether the zenoh world listens off loopback, where the run needs a key.
    pub fn keyed(&self) -> bool {
        self.listen.is_some_and(|ip| !ip.is_loopback())
    }

    /// The world's endpoint: a port free a moment ago on the listen address (the OS's choice).
    /// The world binds it a few ms later; another process taking it in between makes the
    /// world fail with "cannot listen on …", not a hang.
    pub fn free_endpoint(&self) -> anyhow::Result<Endpoint> {
        let ip = self.listen.unwrap_or(IpAddr::V4(Ipv4Addr::LOCALHOST));
        let what = || format!("finding a free port on {ip}");
        let port = std::net::TcpListener::bind((ip, 0))
            .with_context(what)?
            .local_addr()
            .with_context(what)?
            .port();
        let at = match ip {
            IpAddr::V4(v4) => format!("tcp/{v4}:{port}"),
            IpAddr::V6(v6) => format!("tcp/[{v6}]:{port}"),
        };
        Endpoint::parse(&at).map_err(|e| anyhow!(e))
    }

    /// The key made for a keyed run whose key is not given in `HAWK_RUN_KEY` (a given one
    /// reaches every process by inheritance); none for any other run.
    #[cfg(feature = "zenoh")]
    pub fn fresh_key(&self) -> anyhow::Result<Option<hawk_bus::zenoh::RunKey>> {
        if !self.keyed() || std::env::var_os(hawk_bus::zenoh::KEY_ENV).is_some() {
            return Ok(None);
        }
        Ok(Some(hawk_bus::zenoh::RunKey::fresh()?))
    }

    /// What every process of the run adds to its environment: [`Self::fresh_key`], if any.
    pub fn key_env(&self) -> anyhow::Result<Vec<(OsString, OsString)>> {
        #[cfg(feature = "zenoh")]
        if let Some(key) = self.fresh_key()? {
            return Ok(vec![key.env_var()]);
        }
        Ok(Vec::new())
    }
}

/// What a multi-process run needs of `hawk run`'s flags beyond the spec and the folder.
#[derive(Debug, Clone)]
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
    /// Where the processes go.
    pub placement: Placement,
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
    // The children play exactly the run the launcher validated, fault flags and the threats
    // it placed on the nominal paths included.
    let path = super::stale::run_file(&std::env::temp_dir(), run.as_str());
    let n = spec.scenario.n_uavs;
    let startup = startup_timeout(n);
    let written =
        RunSetup::of(spec, &run, opts.realtime_speed, opts.no_latency).and_then(|setup| {
            RunFile {
                setup,
                world: WorldDuties {
                    out: folder.out.clone(),
                    force: folder.force,
                    plots: folder.plots,
                    quiet: folder.quiet,
                    log_deliveries: opts.log_deliveries,
                    log_anchors: opts.log_anchors,
                    ready_timeout: startup,
                    deadline: TICK_DEADLINE_S,
                },
                startup_timeout: startup,
            }
            .write(&path)
        });
    let result = match written {
        Ok(()) => supervise(opts, spec, folder, &run, &path, &stop),
        Err(e) => Err(Failure::Runtime(e)),
    };
    let _ = std::fs::remove_file(&path);
    // A fault file nobody took (the run ended another way first) goes with the run file.
    for id in 0..n {
        let _ = std::fs::remove_file(super::stale::fault_file(&path, id as u32));
    }
    // Every child has been reaped by now (`Children`'s drop), so no node of the run is alive.
    let cleaned =
        ipc::remove_run(&run).map_err(|e| anyhow!("cleaning the run's shared memory: {e}"));
    match (result, cleaned) {
        (Err(e), _) => Err(e),
        (Ok(_), Err(e)) => Err(Failure::Runtime(e)),
        (Ok(ok), Ok(_)) => Ok(ok),
    }
}

/// Starts the children — agents first, so that the world's command line can carry their pids
/// — each with the run file and its identity only, and watches them.
fn supervise(
    opts: &LaunchOptions,
    spec: &RunSpec,
    folder: &FolderOptions,
    run: &RunId,
    run_file: &Path,
    stop: &AtomicBool,
) -> Result<bool, Failure> {
    let n = spec.scenario.n_uavs;
    let mut family = Children::with_capacity(n + 1);
    let file: OsString = run_file.as_os_str().to_owned();
    let parent: OsString = std::process::id().to_string().into();
    let role = |role: &str| -> Vec<OsString> {
        vec![
            role.into(),
            "--run".into(),
            file.clone(),
            "--parent".into(),
            parent.clone(),
        ]
    };
    let mut w = role("run-world");
    let mut key_env = Vec::new();
    match opts.transport {
        Transport::Iceoryx2 => {
            let limits = super::ipc::tick_limits(spec);
            let samples = usize::try_from(limits.max_delay).unwrap_or(usize::MAX - 3) + 3;
            crate::process::check_capacity(
                n,
                ipc::max_radio_frame(n),
                samples,
                ipc::max_tick_frame(n, &limits),
            )
            .runtime()?;
            for id in 0..n {
                let mut a = role("run-agent");
                a.extend(["--id".into(), id.to_string().into()]);
                let placed = Placed {
                    via: opts.placement.agent_via(id).to_vec(),
                    env: Vec::new(),
                };
                family
                    .spawn_in(&format!("agent {id}"), &placed, &a)
                    .runtime()?;
            }
            let pids: Vec<String> = family.pids().iter().map(u32::to_string).collect();
            w.extend(["--agent-pids".into(), pids.join(",").into()]);
        }
        Transport::Zenoh => {
            // Local zenoh agents join as an agent on another host would (`hawk agent`): the
            // world's join answer tells them the run. They keep trying to reach the world's
            // endpoint until it listens.
            let endpoint = opts.placement.free_endpoint().runtime()?;
            key_env = opts.placement.key_env().runtime()?;
            let startup = startup_timeout(n).to_string();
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
                    parent.clone(),
                    "--startup-timeout".into(),
                    startup.clone().into(),
                ];
                let placed = Placed {
                    via: opts.placement.agent_via(id).to_vec(),
                    env: key_env.clone(),
                };
                family
                    .spawn_in(&format!("agent {id}"), &placed, &a)
                    .runtime()?;
            }
            w.extend(["--listen".into(), endpoint.to_string().into()]);
        }
    }
    let placed = Placed {
        via: Vec::new(),
        env: key_env,
    };
    let world = family.spawn_in("world", &placed, &w).runtime()?;
    let world_pid = family.pid(world);

    let outcome = watch(&mut family, world, run_file, stop);
    if outcome.is_err() {
        family.stop_all();
        // A world stopped mid-write leaves its temporary folder behind.
        let _ = std::fs::remove_dir_all(partial_name(&folder.out, world_pid));
    }
    outcome
}

/// The failure agent `i` left in its fault file (a decision of its own that failed), taken:
/// the file is removed.
fn taken_fault(run_file: &Path, i: usize) -> Option<Failure> {
    let fault = super::stale::fault_file(run_file, i as u32);
    let reason = std::fs::read_to_string(&fault).ok()?;
    let _ = std::fs::remove_file(&fault);
    Some(Failure::Runtime(anyhow!("{reason}")))
}

/// How long the world waits for its agents and an agent for its world (s): a minute, and
/// more for a big swarm, whose processes take longer to start.
fn startup_timeout(n: usize) -> f64 {
    60.0 + 0.5 * n as f64
}

/// Waits for the world to finish and the agents to follow. An agent that ends while the
/// world plays is the world's business — a scheduled kill, or a crash it records as a lost
/// UAV — and is only reported here; the world failing, an agent failing after the world
/// ended, or a signal to the launcher fails the run.
fn watch(
    family: &mut Children,
    world: usize,
    run_file: &Path,
    stop: &AtomicBool,
) -> Result<bool, Failure> {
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
                    // An agent whose own decision failed fails the run; any other end of an
                    // agent is a lost UAV, as a kill is.
                    if let Some(failure) = taken_fault(run_file, i) {
                        return Err(failure);
                    }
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
                    return Err(taken_fault(run_file, i).unwrap_or_else(|| {
                        Failure::Runtime(anyhow!("{} failed ({})", p.name(), describe(s)))
                    }));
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

#[cfg(test)]
mod tests {
    use super::Placement;

    #[test]
    fn agents_take_the_via_commands_in_turn_and_only_off_loopback_is_keyed() {
        let p =
            Placement::new(None, &["ip netns exec a".into(), " taskset  -c 1 ".into()]).unwrap();
        let via: Vec<&[String]> = (0..3).map(|i| p.agent_via(i)).collect();
        assert_eq!(via[0], ["ip", "netns", "exec", "a"]);
        assert_eq!(via[1], ["taskset", "-c", "1"]);
        assert_eq!(via[2], via[0]);
        assert!(Placement::default().agent_via(5).is_empty());
        assert!(!p.keyed() && !Placement::default().keyed());
        let lo = Placement::new(Some("127.0.0.1".parse().unwrap()), &[]).unwrap();
        let off = Placement::new(Some("192.0.2.1".parse().unwrap()), &[]).unwrap();
        assert!(!lo.keyed() && off.keyed());
        assert!(lo.free_endpoint().unwrap().is_loopback());
        let err = Placement::new(None, &["  ".into()]).unwrap_err();
        assert!(err.to_string().contains("--agents-via"), "{err}");
    }

    #[cfg(feature = "zenoh")]
    #[test]
    fn a_keyed_run_hands_its_processes_a_fresh_key_unless_one_is_given() {
        let off = Placement::new(Some("192.0.2.1".parse().unwrap()), &[]).unwrap();
        let given = std::env::var_os(hawk_bus::zenoh::KEY_ENV).is_some();
        let env = off.key_env().unwrap();
        if given {
            assert!(env.is_empty(), "the given key is inherited");
        } else {
            assert_eq!(env.len(), 1);
            assert_eq!(env[0].0, hawk_bus::zenoh::KEY_ENV);
            assert_eq!(env[0].1.len(), 64);
            assert_ne!(env, off.key_env().unwrap(), "a fresh key per run");
        }
        assert!(Placement::default().key_env().unwrap().is_empty());
    }
}
