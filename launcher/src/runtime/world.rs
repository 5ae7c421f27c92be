//! `hawk world`: the world process. It owns the ground truth and plays exactly the
//! in-process engine's tick (begin_tick → publish → collect → end_tick), only with the
//! agents in other processes behind [`hawk_bus::ipc`]; then it collects the agents'
//! accounts (latency, transport counters) and writes the run folder the same way the
//! in-process run does.
//!
//! Agent faults, executed here so that the run replays like the in-process engine's:
//! - kill: from the kill tick on the agent gets no tick and is not waited for; its process
//!   gets SIGKILL. The world sees the process dead in the iceoryx2 node registry, records
//!   that ([`ProcessDeath`]) and removes the dead node's resources; the UAV's status follows
//!   the missed-ticks rule of [`hawk_world::World`], as in-process, whatever the timing.
//! - stall: during the stall the agent gets no tick and is not waited for, then it resumes.
//!   Its process is not SIGSTOPped: a stopped process can be stopped inside an iceoryx2
//!   call (holding a shared-memory lock, or no longer draining its event listener), which
//!   would stall the other processes too — under load a stall run hung that way.
//! - crash (unscheduled): a flying agent whose report is missing while its node is dead is
//!   dropped from the wait like a killed one and recorded, and the run goes on.

use super::args::{seconds, WorldArgs};
use super::child::start_child;
use crate::engine::{Recorder, RunSpec};
use crate::latency::{new_histogram, peak_rss_kib, record, stats, CpuMeter, CpuUse};
use crate::pace::Pacer;
use crate::run::{finish_run, realtime_record, FolderOptions, FolderRecorder, RunError};
use crate::summary::{
    AgentBus, AgentLatency, BusSection, CpuSection, LatencySection, ProcessDeath, Processes,
    Summary, WorldBus,
};
use anyhow::{anyhow, Context};
use hawk_bus::ipc::{self, IpcWorld, RunId};
use hawk_bus::transport::{AgentTick, WorldPort};
use hawk_model::msg::{AgentFinal, AgentReport};
use hawk_world::World;
use hdrhistogram::Histogram;
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use std::time::{Duration, Instant};

/// While reports are missing, how often the world looks for dead agent processes.
const DEATH_CHECK: Duration = Duration::from_millis(100);
/// How long the world waits each tick for an agent that once let a whole deadline pass: long
/// enough for an idle agent to answer, short enough that a hung one barely slows the run.
const HUNG_WAIT: Duration = Duration::from_millis(2);
/// How long the agents may take to send their accounts after the last tick.
const FINALS_DEADLINE: Duration = Duration::from_secs(5);

/// Runs the world process; Ok(true) when the mission succeeded.
pub fn world_main(args: &WorldArgs) -> Result<bool, RunError> {
    start_child(&args.child)?;
    let spec = args.child.spec().map_err(RunError::BadInput)?;
    let run = RunId::new(&args.child.run_id).map_err(|e| RunError::BadInput(e.into()))?;
    let n = spec.scenario.n_uavs;
    if args.agent_pids.len() != n {
        return Err(RunError::BadInput(anyhow!(
            "{} agent pids for {n} UAVs",
            args.agent_pids.len()
        )));
    }
    let pacer = match args.child.realtime_speed {
        Some(x) => Some(
            Pacer::new(spec.scenario.dt, x)
                .ok_or_else(|| RunError::BadInput(anyhow!("--realtime-speed {x}: no period")))?,
        ),
        None => None,
    };
    let runtime = |e: anyhow::Error| RunError::Runtime(e);
    let started = Instant::now();
    let limits = ipc::TickLimits {
        targets: spec.scenario.n_targets,
        threats: spec.scenario.n_threats,
        max_delay: spec.scenario.faults.max_delay(),
    };
    let mut port = ipc::world_port_with(&run, n, &limits)
        .context("opening the world's ports")
        .map_err(runtime)?;
    port.wait_for_agents(seconds(args.ready_timeout))
        .context("waiting for every agent to connect")
        .map_err(runtime)?;
    let startup = started.elapsed().as_secs_f64();
    let mut rec = FolderRecorder::new(args.log_deliveries);
    let looped = Instant::now();
    let mut play = Play::new(&spec, &run, &args.agent_pids, seconds(args.deadline), pacer);
    let world = play.run(&mut port, &mut rec).map_err(runtime)?;
    let wall = looped.elapsed().as_secs_f64();
    // The end of the ticks tells every agent still waiting (landed or lost UAVs) that the run
    // is over; their accounts come back on the report services.
    port.end_ticks();
    let alive: Vec<u32> = (0..n as u32)
        .filter(|&i| !play.dead[i as usize] && !play.kill_sent[i as usize])
        .collect();
    let finals = port
        .collect_finals(&alive, FINALS_DEADLINE)
        .context("collecting the agents' accounts")
        .map_err(runtime)?;
    let world_stats = port.stats().clone();
    drop(port);
    let mut summary = Summary::from_world(
        &spec.scenario.name,
        spec.seed,
        "multi-process",
        spec.method.name(),
        &world,
        wall,
    );
    summary.latency = Some(LatencySection {
        unit: "us",
        world_tick: stats(&play.world_tick),
        agents: finals.iter().map(|f| agent_latency(f, &play)).collect(),
        world_peak_rss_kib: peak_rss_kib(),
        cpu: play
            .cpu
            .and_then(|(used, ticks)| CpuSection::new(&used, ticks)),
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
    if let (Some(p), Some(x)) = (&play.pacer, args.child.realtime_speed) {
        summary.realtime = Some(realtime_record(p, x, play.misses.iter().sum()));
    }
    summary.processes = Some(Processes {
        run_id: run.to_string(),
        launcher_pid: args.child.parent,
        world_pid: std::process::id(),
        agent_pids: args.agent_pids.clone(),
        startup_s: startup,
        deaths: play.deaths.clone(),
    });
    let folder = FolderOptions {
        out: args.out.clone(),
        plots: !args.no_plots,
        force: args.force,
        quiet: args.quiet,
    };
    finish_run(&folder, &summary, &rec, &spec.scenario).map_err(runtime)?;
    Ok(summary.success)
}

fn owned<'a>(it: impl Iterator<Item = (&'a str, u64)>) -> std::collections::BTreeMap<String, u64> {
    it.map(|(k, v)| (k.to_owned(), v)).collect()
}

fn agent_latency(f: &AgentFinal, play: &Play) -> AgentLatency {
    AgentLatency {
        id: f.agent,
        allocation: f.allocation,
        selection: f.selection,
        guidance: f.guidance,
        safety: f.safety,
        decide: f.decide,
        decide_cpu: f.decide_cpu,
        observe_to_publish: f.observe_to_publish,
        deadline_misses: play.misses.get(f.agent as usize).copied().unwrap_or(0),
        peak_rss_kib: f.peak_rss_kib,
    }
}

/// One run of the world loop and what it keeps about the agents' processes.
pub struct Play<'a> {
    spec: &'a RunSpec,
    run: &'a RunId,
    pids: &'a [u32],
    /// Lockstep: how long to wait for the reports of one tick.
    deadline: Duration,
    pacer: Option<Pacer>,
    started: Instant,
    /// The world's critical path of each tick.
    pub world_tick: Histogram<u64>,
    /// Per agent: reports that missed the tick's deadline (alive agents only).
    pub misses: Vec<u64>,
    /// Agent processes seen dead, in order.
    pub deaths: Vec<ProcessDeath>,
    dead: Vec<bool>,
    kill_sent: Vec<bool>,
    /// Agents alive but silent past a whole deadline: still ticked, no longer waited for
    /// (their report is taken if it is there) until they answer in time again.
    unresponsive: Vec<bool>,
    /// Last registry lookup for killed processes not yet seen dead.
    last_kill_check: Option<Instant>,
    /// The agents whose report is still awaited, reused from tick to tick.
    pending: Vec<u32>,
    /// CPU time of the world and the agents over the ticks played, and how many.
    pub cpu: Option<(CpuUse, u64)>,
}

impl<'a> Play<'a> {
    pub fn new(
        spec: &'a RunSpec,
        run: &'a RunId,
        pids: &'a [u32],
        deadline: Duration,
        pacer: Option<Pacer>,
    ) -> Play<'a> {
        let n = pids.len();
        Play {
            spec,
            run,
            pids,
            deadline,
            pacer,
            started: Instant::now(),
            world_tick: new_histogram(),
            misses: vec![0; n],
            deaths: Vec::new(),
            dead: vec![false; n],
            kill_sent: vec![false; n],
            unresponsive: vec![false; n],
            last_kill_check: None,
            pending: Vec::with_capacity(n),
            cpu: None,
        }
    }

    fn signal(&self, agent: usize, sig: Signal) {
        if let Some(pid) = self.pids.get(agent).and_then(|&p| i32::try_from(p).ok()) {
            let _ = kill(Pid::from_raw(pid), sig);
        }
    }

    /// The kills due at sim time `t`: SIGKILL, once.
    fn inject(&mut self, t: f64) {
        let faults = &self.spec.scenario.faults;
        for i in 0..self.pids.len() {
            if faults.killed(i as u32, t) && !std::mem::replace(&mut self.kill_sent[i], true) {
                self.signal(i, Signal::SIGKILL);
            }
        }
    }

    /// Looks up the run's dead nodes; records and cleans every agent among `candidates`
    /// found dead. Returns whether any was.
    fn find_dead(&mut self, tick: u64, candidates: &[u32]) -> bool {
        let Ok(names) = ipc::dead_node_names(self.run) else {
            return false;
        };
        let mut found = false;
        for &id in candidates {
            let i = id as usize;
            if self.dead[i] || !names.iter().any(|n| *n == format!("hawk-agent-{id}")) {
                continue;
            }
            self.dead[i] = true;
            found = true;
            let cleaned = ipc::clean_dead_nodes(self.run).is_ok_and(|r| r.dead_failed == 0);
            self.deaths.push(ProcessDeath {
                agent: id,
                pid: self.pids[i],
                scheduled: self.kill_sent[i],
                detected_tick: tick,
                detected_wall_s: self.started.elapsed().as_secs_f64(),
                cleaned,
            });
        }
        found
    }

    /// The reports of tick `k` from `expected`, into `got` (replaced; sorted by agent): until
    /// all are in or the deadline (lockstep: `--deadline`; real time: the next tick's due
    /// time) passes. While some are missing the world checks for dead processes every
    /// [`DEATH_CHECK`] and stops waiting for those.
    fn collect(
        &mut self,
        port: &mut IpcWorld,
        k: u64,
        expected: &[u32],
        got: &mut Vec<AgentReport>,
    ) -> anyhow::Result<()> {
        let deadline = match &self.pacer {
            Some(p) => p.deadline_of(k),
            None => self.deadline,
        };
        let until = Instant::now() + deadline;
        got.clear();
        let mut pending = std::mem::take(&mut self.pending);
        pending.clear();
        pending.extend(
            expected
                .iter()
                .filter(|&&id| !self.unresponsive[id as usize]),
        );
        let hung = expected.len() > pending.len();
        loop {
            let left = until.saturating_duration_since(Instant::now());
            let before = got.len();
            port.collect_into(k, &pending, left.min(DEATH_CHECK), got)?;
            let got_now = &got[before..];
            pending.retain(|id| !got_now.iter().any(|r| r.agent == *id));
            if pending.is_empty() {
                break;
            }
            let rejected = &port.stats().rejected;
            if rejected.contains_key("version") {
                return Err(anyhow!(
                    "tick {k}: protocol version mismatch: agent reports were rejected ({rejected:?})"
                ));
            }
            if self.find_dead(k, &pending.clone()) {
                pending.retain(|&id| !self.dead[id as usize]);
            }
            if pending.is_empty() || Instant::now() >= until {
                break;
            }
        }
        if hung {
            let hung: Vec<u32> = expected
                .iter()
                .copied()
                .filter(|&id| self.unresponsive[id as usize])
                .collect();
            // A short wait lets one that woke up again catch up with the lockstep.
            let left = until.saturating_duration_since(Instant::now());
            let before = got.len();
            port.collect_into(k, &hung, left.min(HUNG_WAIT), got)?;
            let late = &got[before..];
            for &id in &hung {
                if late.iter().any(|r| r.agent == id) {
                    self.unresponsive[id as usize] = false;
                } else {
                    self.misses[id as usize] += 1;
                }
            }
        }
        for &id in &pending {
            self.misses[id as usize] += 1;
            // In real time a miss is one late tick; in lockstep a whole deadline of silence.
            if self.pacer.is_none() {
                self.unresponsive[id as usize] = true;
            }
        }
        if !pending.is_empty() && self.pacer.is_none() {
            tracing::warn!("tick {k}: no report from agent(s) {pending:?} within {deadline:?}");
        }
        self.pending = pending;
        got.sort_by_key(|r| r.agent);
        Ok(())
    }

    /// The in-process engine's loop with the agents on the other side of `port`: the same
    /// world calls in the same order, the same rows recorded in the same order (deliveries
    /// per receiver ascending, then the reports sorted by agent), so the recordings are
    /// identical.
    pub fn run(&mut self, port: &mut IpcWorld, rec: &mut dyn Recorder) -> anyhow::Result<World> {
        let spec = self.spec;
        let faults = &spec.scenario.faults;
        let init = spec.scenario.initial_state(spec.seed);
        let mut world = World::new(spec.world_config(), &init);
        if self.pacer.is_some() {
            world.hold_missing_commands(true);
        }
        // Reused from tick to tick: with the transport's buffers, a lockstep tick allocates
        // nothing once the first ticks have sized them.
        let mut rows = Vec::new();
        let mut ticks: Vec<AgentTick> = Vec::new();
        let mut expected: Vec<u32> = Vec::new();
        let mut reports: Vec<AgentReport> = Vec::new();
        let meter = CpuMeter::start(self.pids);
        while !world.is_done() {
            world.world_rows_into(&mut rows);
            rec.world_rows(&rows);
            if let Some(p) = &mut self.pacer {
                p.wait_for(world.tick());
            }
            let tick_start = Instant::now();
            let t = world.time();
            self.inject(t);
            let k = world.tick();
            world.begin_tick_into(&mut ticks);
            ticks.retain(|tk| {
                let id = tk.observation.agent;
                !faults.silent(id, t) && !self.dead[id as usize]
            });
            // An agent told to stop exits right after its report, and its CPU account goes
            // with it: read the accounts before the last tick.
            if self.cpu.is_none() && ticks.iter().any(|tk| tk.stop) {
                self.cpu = meter.finish().map(|used| (used, k));
            }
            port.publish(&ticks)?;
            expected.clear();
            expected.extend(ticks.iter().map(|tk| tk.observation.agent));
            for tk in &ticks {
                rec.deliveries(k, tk.observation.agent, &tk.deliver_from);
            }
            // A killed process dies at once; see it in the registry before it is forgotten.
            // Listing the registry parses every node's file: at most every 10 ms.
            let due = self
                .last_kill_check
                .is_none_or(|at| at.elapsed() >= Duration::from_millis(10));
            if due {
                // Empty (and not allocated) unless a kill is pending.
                let unseen: Vec<u32> = (0..self.pids.len() as u32)
                    .filter(|&i| self.kill_sent[i as usize] && !self.dead[i as usize])
                    .collect();
                if !unseen.is_empty() {
                    self.last_kill_check = Some(Instant::now());
                    self.find_dead(k, &unseen);
                }
            }
            self.collect(port, k, &expected, &mut reports)?;
            for r in &reports {
                rec.agent_row(&r.telemetry);
            }
            world.end_tick(&reports);
            record(&mut self.world_tick, tick_start.elapsed());
        }
        if self.cpu.is_none() {
            self.cpu = meter.finish().map(|used| (used, world.tick()));
        }
        if let Some(p) = &mut self.pacer {
            p.wait_for(world.tick());
        }
        Ok(world)
    }
}
