//! The one lockstep loop, generic over the transport: every mode of `hawk run` plays a
//! scenario through [`play`], with the world here and the agents behind a [`WorldPort`] —
//! in this thread ([`super::in_process`]), in their own processes over iceoryx2, or any other
//! transport.
//!
//! One tick k (ARCHITECTURE.md, "One tick"): record the world's rows; build every agent's
//! tick; drop those of agents that are silent by the fault plan or dead; publish; record the
//! deliveries; collect the reports under the deadline policy ([`Collector`]); record the
//! agents' rows; step the world. What only a process runtime has — kill injection, CPU
//! accounts, the death records — are the hooks of a [`Supervisor`].

use super::recorder::Recorder;
use super::RunSpec;
use crate::latency::{new_histogram, record};
use crate::pace::Pacer;
use anyhow::Result;
use hawk_bus::transport::{AgentTick, WorldPort};
use hawk_model::msg::AgentReport;
use hawk_world::World;
use hdrhistogram::Histogram;
use std::time::{Duration, Instant};

/// How long the loop waits each tick for an agent that once let a whole deadline pass: long
/// enough for an idle agent to answer, short enough that a hung one barely slows the run.
const HUNG_WAIT: Duration = Duration::from_millis(2);
/// How often, at most, the loop looks for agents the supervisor killed and the transport
/// has not reported dead yet (listing iceoryx2's registry parses every node's file).
const KILL_CHECK: Duration = Duration::from_millis(10);

/// What a process runtime does around the loop. The in-process engine has nothing to
/// supervise and uses `()`.
pub trait Supervisor {
    /// Tick `k` at sim time `t` is about to be built: inject the faults due now (SIGKILL).
    fn before_tick(&mut self, _k: u64, _t: f64) {}
    /// Whether the supervisor has made agent `id` die (and the loop should look for its
    /// death in the transport until it sees it).
    fn doomed(&self, _id: u32) -> bool {
        false
    }
    /// The ticks of tick `k` are about to be published.
    fn publishing(&mut self, _k: u64, _ticks: &[AgentTick]) {}
    /// The transport reported agent `id` dead while the loop played tick `k`; `released`:
    /// its resources were freed.
    fn died(&mut self, _id: u32, _k: u64, _released: bool) {}
    /// The loop is over after `ticks` ticks.
    fn finished(&mut self, _ticks: u64) {}
}

/// No process to supervise.
impl Supervisor for () {}

/// How the loop keeps time.
#[derive(Debug, Clone, Default)]
pub struct Pace {
    /// Lockstep: how long to wait for the reports of one tick (zero: take what is there —
    /// the in-process engine, where every report is in before the world collects).
    pub deadline: Duration,
    /// Real time: tick on the wall clock; the deadline of a tick is then its successor's due
    /// time, and a missing command is held.
    pub pacer: Option<Pacer>,
    /// Time every tick's critical path.
    pub timed: bool,
}

/// What the loop measured and decided, besides the final world.
#[derive(Debug, Clone)]
pub struct Played {
    /// The world after its last tick.
    pub world: World,
    /// Each tick's critical path (empty unless timed).
    pub world_tick: Histogram<u64>,
    /// Per agent: reports that missed their tick's deadline.
    pub misses: Vec<u64>,
    /// Per agent: seen dead by the transport.
    pub dead: Vec<bool>,
    /// The pacer after the run (real time only), with its late ticks.
    pub pacer: Option<Pacer>,
}

/// The deadline policy: how long to wait for the reports of a tick and for whom. It records
/// the agents the transport reports dead, and stops waiting for an agent that let a whole
/// deadline pass until it answers in time again. The waiting itself is the transport's
/// (which also stops waiting for agents it sees die).
pub struct Collector {
    deadline: Duration,
    /// Per agent: seen dead by the transport.
    pub dead: Vec<bool>,
    /// Per agent: reports that missed their tick's deadline (alive agents only).
    pub misses: Vec<u64>,
    /// Agents alive but silent past a whole deadline: still ticked, no longer waited for
    /// (their report is taken if it is there) until they answer in time again.
    unresponsive: Vec<bool>,
    /// The agents whose report is still awaited, reused from tick to tick.
    pending: Vec<u32>,
    /// Last look for killed agents not yet seen dead.
    last_kill_check: Option<Instant>,
}

impl Collector {
    /// The policy for `n` agents, waiting `deadline` per tick in lockstep.
    pub fn new(n: usize, deadline: Duration) -> Collector {
        Collector {
            deadline,
            dead: vec![false; n],
            misses: vec![0; n],
            unresponsive: vec![false; n],
            pending: Vec::with_capacity(n),
            last_kill_check: None,
        }
    }

    /// Asks the transport which of `candidates` are dead; marks them, releases what they
    /// left and tells the supervisor. Returns whether any was found.
    fn find_dead<P: WorldPort + ?Sized, S: Supervisor + ?Sized>(
        &mut self,
        port: &mut P,
        sup: &mut S,
        k: u64,
        candidates: &[u32],
    ) -> bool {
        let Ok(dead) = port.dead_agents() else {
            return false;
        };
        let newly: Vec<u32> = candidates
            .iter()
            .copied()
            .filter(|&id| !self.dead[id as usize] && dead.binary_search(&id).is_ok())
            .collect();
        if newly.is_empty() {
            return false;
        }
        // One release frees every dead node's resources: once for all found this look.
        let released = port.release_dead().unwrap_or(false);
        for &id in &newly {
            self.dead[id as usize] = true;
            sup.died(id, k, released);
        }
        true
    }

    /// A killed process dies at once: look for it (at most every [`KILL_CHECK`]) before
    /// the transport forgets it.
    fn look_for_killed<P: WorldPort + ?Sized, S: Supervisor + ?Sized>(
        &mut self,
        port: &mut P,
        sup: &mut S,
        k: u64,
    ) {
        let due = self
            .last_kill_check
            .is_none_or(|at| at.elapsed() >= KILL_CHECK);
        if !due {
            return;
        }
        // Empty (and not allocated) unless a kill is pending.
        let unseen: Vec<u32> = (0..self.dead.len() as u32)
            .filter(|&i| sup.doomed(i) && !self.dead[i as usize])
            .collect();
        if !unseen.is_empty() {
            self.last_kill_check = Some(Instant::now());
            self.find_dead(port, sup, k, &unseen);
        }
    }

    /// The reports of tick `k` from `expected`, into `got` (replaced; sorted by agent). One
    /// wait of the transport, until all are in, the missing ones are dead, or the deadline
    /// (lockstep: `deadline`; real time: the next tick's due time) passes; then a short one
    /// for the agents no longer waited for. An agent still missing is looked up among the
    /// dead; if alive, it missed the tick.
    pub fn collect<P: WorldPort + ?Sized, S: Supervisor + ?Sized>(
        &mut self,
        port: &mut P,
        sup: &mut S,
        k: u64,
        expected: &[u32],
        pacer: Option<&Pacer>,
        got: &mut Vec<AgentReport>,
    ) -> Result<()> {
        got.clear();
        let deadline = pacer.map_or(self.deadline, |p| p.deadline_of(k));
        // A zero deadline (in-process) reads no clock.
        let until = (!deadline.is_zero()).then(|| Instant::now() + deadline);
        let mut pending = std::mem::take(&mut self.pending);
        pending.clear();
        pending.extend(
            expected
                .iter()
                .filter(|&&id| !self.unresponsive[id as usize]),
        );
        let hung = expected.len() > pending.len();
        port.collect_into(k, &pending, deadline, got)?;
        if got.len() < pending.len() {
            pending.retain(|id| !got.iter().any(|r| r.agent == *id));
            if self.find_dead(port, sup, k, &pending) {
                pending.retain(|&id| !self.dead[id as usize]);
            }
        } else {
            pending.clear();
        }
        if hung {
            let hung: Vec<u32> = expected
                .iter()
                .copied()
                .filter(|&id| self.unresponsive[id as usize])
                .collect();
            // A short wait lets one that woke up again catch up with the lockstep.
            let left = until.map_or(Duration::ZERO, |u| {
                u.saturating_duration_since(Instant::now())
            });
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
        self.miss(k, &pending, deadline, pacer.is_some());
        self.pending = pending;
        got.sort_by_key(|r| r.agent);
        Ok(())
    }

    fn miss(&mut self, k: u64, missing: &[u32], deadline: Duration, realtime: bool) {
        for &id in missing {
            self.misses[id as usize] += 1;
            // In real time a miss is one late tick; in lockstep a whole deadline of silence.
            if !realtime {
                self.unresponsive[id as usize] = true;
            }
        }
        if !missing.is_empty() && !realtime {
            tracing::warn!("tick {k}: no report from agent(s) {missing:?} within {deadline:?}");
        }
    }
}

/// Plays `spec` to its end with the agents behind `port`. Every buffer of the hot path
/// (ticks, reports, rows) lives across ticks, so a steady run allocates nothing per tick
/// beyond what the port does. A scenario whose threats are still to be placed on the nominal
/// paths is an error: resolve it first ([`crate::pilot::resolve_threats`]).
pub fn play<P: WorldPort + ?Sized, S: Supervisor + ?Sized>(
    spec: &RunSpec,
    port: &mut P,
    sup: &mut S,
    rec: &mut dyn Recorder,
    pace: Pace,
) -> Result<Played> {
    crate::placement::ensure_resolved(&spec.scenario)?;
    let Pace {
        deadline,
        mut pacer,
        timed,
    } = pace;
    let faults = &spec.scenario.faults;
    let init = spec.scenario.initial_state(spec.seed);
    let n = init.uavs.len();
    let mut world = World::new(spec.world_config(), &init);
    if pacer.is_some() {
        world.hold_missing_commands(true);
    }
    let mut collector = Collector::new(n, deadline);
    let mut world_tick = new_histogram();
    let mut rows = Vec::new();
    let mut ticks: Vec<AgentTick> = Vec::new();
    let mut expected: Vec<u32> = Vec::with_capacity(n);
    let mut reports: Vec<AgentReport> = Vec::with_capacity(n);
    while !world.is_done() {
        world.world_rows_into(&mut rows);
        rec.world_rows(&rows);
        if let Some(p) = &mut pacer {
            p.wait_for(world.tick());
        }
        let tick_start = timed.then(Instant::now);
        let k = world.tick();
        let t = world.time();
        sup.before_tick(k, t);
        world.begin_tick_into(&mut ticks);
        ticks.retain(|tk| {
            let id = tk.observation.agent;
            !faults.silent(id, t) && !collector.dead[id as usize]
        });
        sup.publishing(k, &ticks);
        port.publish(&ticks)?;
        expected.clear();
        expected.extend(ticks.iter().map(|tk| tk.observation.agent));
        for tk in &ticks {
            rec.deliveries(k, tk.observation.agent, &tk.deliver_from);
            rec.late_deliveries(k, tk.observation.agent, &tk.late);
        }
        collector.look_for_killed(port, sup, k);
        collector.collect(port, sup, k, &expected, pacer.as_ref(), &mut reports)?;
        for r in &reports {
            rec.agent_row(&r.telemetry);
        }
        world.end_tick(&reports);
        if let Some(start) = tick_start {
            record(&mut world_tick, start.elapsed());
        }
    }
    sup.finished(world.tick());
    if let Some(p) = &mut pacer {
        p.wait_for(world.tick());
    }
    Ok(Played {
        world,
        world_tick,
        misses: collector.misses,
        dead: collector.dead,
        pacer,
    })
}
