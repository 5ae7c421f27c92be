//! The world process. It owns the ground truth and plays the one lockstep loop
//! ([`hawk_engine::play`]) with the agents in other processes behind a transport (a
//! [`WorldLink`]: iceoryx2 in [`super::ipc`], zenoh in `super::zenoh`), supervised by
//! [`AgentProcesses`]; then it collects the agents' accounts (latency, transport counters)
//! and writes the run folder the same way the in-process run does ([`host`]).
//!
//! Agent faults, executed here so that the run replays like the in-process engine's:
//! - kill: from the kill tick on the agent gets no tick and is not waited for; its process
//!   gets SIGKILL. The transport reports the process dead (iceoryx2's node registry), the
//!   world records that ([`ProcessDeath`]) and the dead node's resources are released; the UAV's status follows
//!   the missed-ticks rule of [`hawk_world::World`], as in-process, whatever the timing.
//! - stall: during the stall the agent gets no tick and is not waited for, then it resumes.
//!   Its process is not SIGSTOPped: a stopped process can be stopped inside an iceoryx2
//!   call (holding a shared-memory lock, or no longer draining its event listener), which
//!   would stall the other processes too — under load a stall run hung that way.
//! - crash (unscheduled): a flying agent whose report is missing while its node is dead is
//!   dropped from the wait like a killed one and recorded, and the run goes on.

use super::setup::{seconds, RunSetup, WorldDuties};
use crate::error::{Classify, Failure};
use crate::process::raise_open_files;
use anyhow::Context;
use hawk_bus::run::RunId;
use hawk_bus::transport::{AgentTick, ProcessWorld};
#[cfg(feature = "zenoh")]
use hawk_bus::zenoh::Killer;
use hawk_engine::latency::stats;
use hawk_engine::meter::{peak_rss_kib, CpuMeter, CpuUse};
use hawk_engine::pace::Pacer;
use hawk_engine::{play, Pace, Played, RunSpec, Supervisor};
use hawk_model::msg::AgentFinal;
use hawk_output::folder::{finish_run, FolderOptions, FolderRecorder};
use hawk_output::summary::{
    AgentBus, AgentLatency, BusSection, CpuSection, LatencySection, ProcessDeath, Processes,
    Realtime, Summary, WorldBus,
};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use std::time::{Duration, Instant};
/// How long the agents may take to send their accounts after the last tick.
const FINALS_DEADLINE: Duration = Duration::from_secs(5);

/// A run's world, whatever carries its frames: what it plays and what it writes.
pub struct WorldPlan {
    /// The run, as its agents are told it.
    pub setup: RunSetup,
    /// The run spec built from it.
    pub spec: RunSpec,
    /// The run folder and the waits.
    pub duties: WorldDuties,
    /// The launcher's pid, when a launcher started this world.
    pub parent: Option<u32>,
}

/// The agents a world's transport found at the start: agent i's pid and host at index i.
pub struct Roster {
    /// Process ids (0 where the transport cannot know one).
    pub pids: Vec<u32>,
    /// Host names (empty: every agent runs on the world's host).
    pub hosts: Vec<String>,
    /// Count every thread of each agent process (a transport with threads of its own).
    pub threads: bool,
    /// Agents on other hosts, and how to kill them (a SIGKILL cannot reach them).
    #[cfg(feature = "zenoh")]
    pub remote: Option<(Vec<bool>, Killer)>,
}

/// The transport between a world process and its agents, as the one world entry
/// ([`world_main`]) uses it: open the world's side and wait until every agent is there.
pub trait WorldLink {
    /// The world's side of the transport.
    type Port: ProcessWorld;
    /// The transport's name in `summary.json`.
    const NAME: &'static str;
    /// Opens the world's side of run `run` and waits (at most `plan.duties.ready_timeout`)
    /// for every agent.
    fn open(self, plan: &WorldPlan, run: &RunId) -> Result<(Self::Port, Roster), Failure>;
}

/// The world process, over any transport: opens the link, waits for the agents, plays the
/// run ([`host`]) and writes its folder; Ok(true) when the mission succeeded.
pub fn world_main<L: WorldLink>(link: L, plan: WorldPlan) -> Result<bool, Failure> {
    raise_open_files();
    let run = plan.setup.run().bad_input()?;
    let started = Instant::now();
    let (mut port, roster) = link.open(&plan, &run)?;
    let processes = Processes {
        run_id: run.to_string(),
        transport: L::NAME.to_owned(),
        launcher_pid: plan.parent.unwrap_or_else(std::process::id),
        world_pid: std::process::id(),
        agent_pids: roster.pids.clone(),
        agent_hosts: roster.hosts.clone(),
        startup_s: started.elapsed().as_secs_f64(),
        deaths: Vec::new(),
    };
    let mut procs = AgentProcesses::of(&plan.spec, roster);
    let hosting = Hosting {
        spec: &plan.spec,
        folder: plan.duties.folder(),
        log_deliveries: plan.duties.log_deliveries,
        log_anchors: plan.duties.log_anchors,
        deadline: seconds(plan.duties.deadline),
        realtime_speed: plan.setup.realtime_speed,
        timed: !plan.setup.no_latency,
        processes,
    };
    host(&mut port, &mut procs, hosting)
}

/// What the world process plays and writes, whatever the transport.
pub struct Hosting<'a> {
    /// The run.
    pub spec: &'a RunSpec,
    /// The run folder.
    pub folder: FolderOptions,
    /// Also write deliveries.csv.
    pub log_deliveries: bool,
    /// Also write anchors.csv.
    pub log_anchors: bool,
    /// How long to wait for the agents' reports of one tick.
    pub deadline: Duration,
    /// `--realtime --speed X`.
    pub realtime_speed: Option<f64>,
    /// Time every tick and decision (not `--no-latency`).
    pub timed: bool,
    /// The processes of the run (deaths are filled in here).
    pub processes: Processes,
}

/// The world's part of a multi-process run over any transport between processes: plays the
/// one lockstep loop with the agents behind `port`, supervised by `procs`, ends the ticks,
/// collects the agents' accounts and writes the run folder; Ok(true) on mission success.
pub fn host<W: ProcessWorld>(
    port: &mut W,
    procs: &mut AgentProcesses,
    hosting: Hosting,
) -> Result<bool, Failure> {
    let Hosting {
        spec,
        folder,
        log_deliveries,
        log_anchors,
        deadline,
        realtime_speed,
        timed,
        mut processes,
    } = hosting;
    let n = spec.scenario.n_uavs;
    let pacer = Pacer::for_speed(spec.scenario.dt, realtime_speed, "--speed").bad_input()?;
    let mut rec = FolderRecorder::new(log_deliveries, log_anchors).streaming_to(
        &folder.out,
        n,
        spec.scenario.dt,
    );
    let looped = Instant::now();
    let pace = Pace {
        deadline,
        pacer,
        timed,
    };
    let played = play(spec, port, procs, &mut rec, pace).runtime()?;
    let world = &played.world;
    let wall = looped.elapsed().as_secs_f64();
    // The end of the ticks tells every agent still waiting (landed or lost UAVs) that the run
    // is over; their accounts come back on the report services.
    port.end_ticks();
    let alive: Vec<u32> = (0..n as u32)
        .filter(|&i| !played.dead[i as usize] && !procs.killed(i))
        .collect();
    let finals = port
        .collect_finals(&alive, FINALS_DEADLINE)
        .context("collecting the agents' accounts")
        .runtime()?;
    let world_stats = port.stats().clone();
    let mut summary = Summary::from_world(
        &spec.scenario.name,
        spec.seed,
        "multi-process",
        spec.method.name(),
        world,
        wall,
    );
    summary.latency = Some(LatencySection {
        unit: "us".to_owned(),
        timed,
        world_tick: stats(&played.world_tick),
        agents: finals
            .iter()
            .map(|f| agent_latency(f, &played, &processes.agent_hosts))
            .collect(),
        world_peak_rss_kib: peak_rss_kib(),
        cpu: procs.cpu.as_ref().and_then(|(used, ticks)| {
            let mut section = CpuSection::new(used, *ticks)?;
            // The world reads the processes of its own host; the others' own accounts
            // stand in for theirs.
            let remote: Vec<_> = finals
                .iter()
                .filter(|f| procs.remote(f.agent))
                .filter_map(|f| f.cpu)
                .collect();
            section.add_remote(remote.iter().map(|c| c.ns).sum(), remote.len(), *ticks);
            Some(section)
        }),
    });
    summary.bus = Some(BusSection {
        world: WorldBus {
            rejected: owned(world_stats.rejected.iter().map(|(k, v)| (*k, *v))),
            stale_reports: world_stats.stale_reports,
            missed: world_stats.missed,
            lost_wakeups: world_stats.lost_wakeups,
        },
        agents: finals
            .iter()
            .map(|f| AgentBus {
                id: f.agent,
                rejected: owned(f.rejected.iter().map(|(k, v)| (k.as_str(), *v))),
                skipped_ticks: f.skipped_ticks,
                missing_peers: f.missing_peers,
                lost_wakeups: f.lost_wakeups,
            })
            .collect(),
    });
    if let (Some(p), Some(x)) = (&played.pacer, realtime_speed) {
        summary.realtime = Some(Realtime::from_pacer(p, x, played.misses.iter().sum()));
    }
    processes.deaths = procs.deaths.clone();
    summary.processes = Some(processes);
    finish_run(&folder, &summary, rec, &spec.played_scenario()).runtime()?;
    Ok(summary.success)
}

fn owned<'a>(it: impl Iterator<Item = (&'a str, u64)>) -> std::collections::BTreeMap<String, u64> {
    it.map(|(k, v)| (k.to_owned(), v)).collect()
}

fn agent_latency(f: &AgentFinal, played: &Played, hosts: &[String]) -> AgentLatency {
    AgentLatency {
        id: f.agent,
        timings: f.timings,
        deadline_misses: played.misses.get(f.agent as usize).copied().unwrap_or(0),
        peak_rss_kib: f.peak_rss_kib,
        host: hosts.get(f.agent as usize).cloned(),
        cpu_per_tick_us: f
            .cpu
            .filter(|c| c.ticks > 0)
            .map(|c| c.ns as f64 / 1e3 / c.ticks as f64),
    }
}

/// The world process's supervisor of the agent processes: it injects the scheduled kills
/// (SIGKILL to an agent of this host; a kill order over the transport to a remote one),
/// records every death the transport reports, and reads the local processes' CPU accounts
/// over the ticks played.
pub struct AgentProcesses<'a> {
    spec: &'a RunSpec,
    pids: Vec<u32>,
    /// Per agent: its process runs on another host (its pid means nothing here).
    #[cfg(feature = "zenoh")]
    remote: Vec<bool>,
    /// Tells remote agents to die.
    #[cfg(feature = "zenoh")]
    killer: Option<Killer>,
    started: Instant,
    kill_sent: Vec<bool>,
    /// Agent processes seen dead, in order.
    pub deaths: Vec<ProcessDeath>,
    meter: CpuMeter,
    /// CPU time of the world and the (local) agents over the ticks played, and how many.
    pub cpu: Option<(CpuUse, u64)>,
}

impl<'a> AgentProcesses<'a> {
    /// Supervises the agents of `spec` that `roster` lists; the local ones' CPU is metered.
    pub fn of(spec: &'a RunSpec, roster: Roster) -> AgentProcesses<'a> {
        let n = roster.pids.len();
        #[cfg(feature = "zenoh")]
        let (remote, killer) = match roster.remote {
            Some((remote, killer)) => (remote, Some(killer)),
            None => (vec![false; n], None),
        };
        #[cfg(feature = "zenoh")]
        let local: Vec<u32> = roster
            .pids
            .iter()
            .zip(&remote)
            .filter(|(_, r)| !**r)
            .map(|(p, _)| *p)
            .collect();
        #[cfg(not(feature = "zenoh"))]
        let local = roster.pids.clone();
        AgentProcesses {
            spec,
            meter: if roster.threads {
                CpuMeter::start_all_threads(&local)
            } else {
                CpuMeter::start(&local)
            },
            pids: roster.pids,
            #[cfg(feature = "zenoh")]
            remote,
            #[cfg(feature = "zenoh")]
            killer,
            started: Instant::now(),
            kill_sent: vec![false; n],
            deaths: Vec::new(),
            cpu: None,
        }
    }

    /// Whether agent `id`'s process was sent its scheduled SIGKILL.
    pub fn killed(&self, id: u32) -> bool {
        self.kill_sent.get(id as usize).copied().unwrap_or(false)
    }

    /// Whether agent `id` runs on another host (its process cannot be read from here).
    pub fn remote(&self, id: u32) -> bool {
        #[cfg(feature = "zenoh")]
        return self.remote.get(id as usize).copied().unwrap_or(false);
        #[cfg(not(feature = "zenoh"))]
        {
            let _ = id;
            false
        }
    }
}

impl Supervisor for AgentProcesses<'_> {
    /// The kills due at sim time `t`: SIGKILL, once.
    fn before_tick(&mut self, _k: u64, t: f64) {
        let faults = &self.spec.scenario.faults;
        for i in 0..self.pids.len() {
            if faults.killed(i as u32, t) && !std::mem::replace(&mut self.kill_sent[i], true) {
                #[cfg(feature = "zenoh")]
                if let (Some(killer), true) = (&self.killer, self.remote[i]) {
                    let _ = killer.kill(i as u32);
                    continue;
                }
                if let Ok(pid) = i32::try_from(self.pids[i]) {
                    let _ = kill(Pid::from_raw(pid), Signal::SIGKILL);
                }
            }
        }
    }

    fn doomed(&self, id: u32) -> bool {
        self.killed(id)
    }

    /// An agent told to stop exits right after its report, and its CPU account goes with
    /// it: read the accounts before the last tick.
    fn publishing(&mut self, k: u64, ticks: &[AgentTick]) {
        if self.cpu.is_none() && ticks.iter().any(|tk| tk.stop) {
            self.cpu = self.meter.finish().map(|used| (used, k));
        }
    }

    fn died(&mut self, id: u32, k: u64, released: bool) {
        self.deaths.push(ProcessDeath {
            agent: id,
            pid: self.pids[id as usize],
            scheduled: self.killed(id),
            detected_tick: k,
            detected_wall_s: self.started.elapsed().as_secs_f64(),
            cleaned: released,
        });
    }

    fn finished(&mut self, ticks: u64) {
        if self.cpu.is_none() {
            self.cpu = self.meter.finish().map(|used| (used, ticks));
        }
    }
}
