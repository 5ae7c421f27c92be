//! The world: ground truth of UAVs (as reported by their agents), threats and targets, stepped
//! in lockstep with the agents (the tick protocol of ARCHITECTURE.md).
//!
//! Within one tick k every vehicle is advanced from the states at t_k: the threats' attack law
//! (8)–(12) sees the UAVs at t_k, the agents decided from their states at t_k. The referee
//! then judges the segment [t_k, t_{k+1}].
//!
//! [`World::end_tick`] runs the phases of step 3 in order: ingest the reports, fly the
//! silent agents, keep the missed-report count (lost / re-admitted), step the threats, step
//! the targets, judge ([`crate::referee::judge`]).
//!
//! Choices where the paper is silent: a threat that kills a UAV is expended (`alive = false`,
//! no longer observed or stepped) — it is an interceptor; targets are never removed. A flying
//! agent that sent no report for a tick is advanced with a zero command (straight flight), or
//! in a real-time run with its last reported command ([`World::hold_missing_commands`]).
//!
//! Missing agents: after [`WorldConfig::lost_after_missed`] consecutive ticks without a report
//! (M, default [`LOST_AFTER_MISSED_DEFAULT`]) the agent's status becomes `lost`, with the
//! detection time t_{k+1} of the tick whose deadline completed the count. The world stops
//! waiting for it and the run goes on; a lost UAV is no longer refereed nor seen by the
//! threats (nobody can say what its airframe does), but it is carried on a straight line and
//! still receives radio, so that an agent that only stalled finds a state and fresh messages
//! when it reports again — it is then re-admitted (status flying). Both events are recorded
//! ([`World::events`]). The multi-process runtime may detect a dead process sooner (iceoryx2
//! node state) and mark it lost through the same path ([`World::mark_lost`]).

use crate::medium::{Medium, MessageCounts};
use crate::referee::{self, Failures, Outcome, Segment};
use crate::truth::UavStatus;
pub use crate::truth::UavTruth;
use hawk_model::dynamics;
use hawk_model::frame::arr;
use hawk_model::msg::{AgentReport, AgentTick, ObjectKind, Track, WorldRow};
use hawk_model::scenario::Faults;
use hawk_model::scenario::{InitialState, Scenario};
use hawk_model::target::step_target;
use hawk_model::threat::{step_threat, threat_accel};
use hawk_model::{Params, TargetState, ThreatState, UavState, Vec3};
use serde::{Deserialize, Serialize};

/// What the world needs from a scenario.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    /// The model's parameters (Table 1): the threats' law (7)–(12), D_det,uav of the
    /// observations, D_com of the radio (6), and the dynamics (1) of silent agents.
    pub params: Params,
    /// The referee's radii.
    pub outcome: Outcome,
    /// Tick length dt (s).
    pub dt: f64,
    /// Simulated duration (s): the run is over at the first tick with t ≥ duration.
    pub duration: f64,
    /// Injected faults: the link faults act in the medium; the agent faults are executed by
    /// the engine / launcher and only listed here for the summary.
    pub faults: Faults,
    /// Seed of the fault decisions (the run's seed).
    pub seed: u64,
    /// M: consecutive ticks without a report after which an agent is `lost`.
    pub lost_after_missed: u32,
}

impl WorldConfig {
    /// The world of `scenario` played for `duration` seconds with fault seed `seed`, the
    /// referee's radii from its `[outcome]`, and the default M
    /// ([`LOST_AFTER_MISSED_DEFAULT`]): the world every mode of `hawk run` builds.
    pub fn of_scenario(scenario: &Scenario, duration: f64, seed: u64) -> WorldConfig {
        WorldConfig {
            params: scenario.params.clone(),
            outcome: scenario.outcome,
            dt: scenario.dt,
            duration,
            faults: scenario.faults.clone(),
            seed,
            lost_after_missed: LOST_AFTER_MISSED_DEFAULT,
        }
    }
}

/// Default M of [`WorldConfig::lost_after_missed`]: 25 ticks (0.25 s at dt = 0.01). Well
/// inside the peers' T_loss (2 s) and a 2 s stall, long against one late tick of a loaded
/// machine in the multi-process runtime.
pub const LOST_AFTER_MISSED_DEFAULT: u32 = 25;

/// Kind of a world event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WorldEventKind {
    /// The agent missed M reports in a row (or its process died): status `lost`.
    Lost,
    /// A lost agent reported again: status `flying`.
    Readmitted,
}

/// Something the world noticed about an agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorldEvent {
    /// The tick during which the world noticed (its `end_tick`, or the tick of a
    /// [`World::mark_lost`]).
    pub tick: u64,
    /// Time of the event (s): for `lost`, the end of the tick whose deadline completed the
    /// count (the current time for [`World::mark_lost`]); for `readmitted`, the start of the
    /// tick it reported for.
    pub t: f64,
    /// The agent (UAV id).
    pub agent: u32,
    /// What happened.
    pub kind: WorldEventKind,
}

/// What one tick ended with.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickResult {
    /// Agents whose status changed this tick, with the new status.
    pub events: Vec<(u32, UavStatus)>,
    /// The run is over (every UAV stopped flying, or the duration is reached).
    pub done: bool,
}

/// Per-tick working vectors of [`World::begin_tick_into`] and [`World::end_tick`], kept so
/// that a steady run does not allocate every tick. Their contents carry nothing from one
/// tick to the next.
#[derive(Debug, Clone, Default)]
struct Scratch {
    receivers: Vec<(u32, Vec3)>,
    deliveries: Vec<crate::medium::Delivery>,
    before: Vec<UavState>,
    after: Vec<UavState>,
    senders: Vec<(u32, Vec3)>,
    flying: Vec<usize>,
    uav_pv: Vec<(Vec3, Vec3)>,
    live_threats: Vec<ThreatState>,
    live_idx: Vec<usize>,
    threats_before: Vec<ThreatState>,
    targets_before: Vec<TargetState>,
    /// Per UAV: it reported this tick.
    heard: Vec<bool>,
    verdicts: Vec<Option<(UavStatus, f64)>>,
}

/// The ground truth of one run and its referee: UAVs as their agents report them, threats
/// (7)–(12) and targets stepped by the world itself, and the radio medium. Stepped by
/// [`World::begin_tick`] / [`World::end_tick`] pairs, one per tick; pure (no clock, no I/O),
/// so a scenario, a seed and the same reports give the same bits.
#[derive(Debug, Clone)]
pub struct World {
    cfg: WorldConfig,
    tick: u64,
    uavs: Vec<UavTruth>,
    targets: Vec<TargetState>,
    threats: Vec<ThreatState>,
    threat_alive: Vec<bool>,
    medium: Medium,
    /// Agents that broadcast at the previous tick, with their position at send time.
    senders: Vec<(u32, Vec3)>,
    /// Buffers the tick functions refill every tick instead of allocating new ones.
    scratch: Scratch,
    events: Vec<WorldEvent>,
    done: bool,
    /// Fly an agent without a report on its last reported command instead of straight
    /// ([`World::hold_missing_commands`]).
    hold_missing: bool,
}

impl World {
    /// The world at tick 0: every UAV flying from its initial state, every threat alive,
    /// the radio with the configuration's link faults under its seed.
    pub fn new(cfg: WorldConfig, init: &InitialState) -> World {
        let uavs = init
            .uavs
            .iter()
            .enumerate()
            .map(|(i, s)| UavTruth {
                id: i as u32,
                state: *s,
                status: UavStatus::Flying,
                anchor: -1,
                target: -1,
                arrival_time: None,
                end_time: None,
                killed_by: None,
                collided_with: None,
                min_threat_distance: f64::MAX,
                min_uav_distance: f64::MAX,
                missed: 0,
                last_u: Vec3::zeros(),
            })
            .collect();
        World {
            medium: Medium::with_faults(cfg.params.D_com, &cfg.faults, cfg.seed),
            cfg,
            tick: 0,
            uavs,
            targets: init.targets.clone(),
            threats: init.threats.clone(),
            threat_alive: vec![true; init.threats.len()],
            senders: Vec::new(),
            scratch: Scratch::default(),
            events: Vec::new(),
            done: false,
            hold_missing: false,
        }
    }

    /// The current tick k: the one the next [`World::begin_tick`] hands out.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulation time t_k = k·dt of the current tick (s).
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.cfg.dt
    }

    /// The run is over: every UAV stopped flying, or the duration is reached (as the last
    /// [`TickResult::done`] said).
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The configuration the world was made with.
    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }

    /// Every UAV's truth, by id.
    pub fn uavs(&self) -> &[UavTruth] {
        &self.uavs
    }

    /// Every target at t_k, by id.
    pub fn targets(&self) -> &[TargetState] {
        &self.targets
    }

    /// Every threat at t_k, by id, expended ones included (frozen where they struck; see
    /// [`World::world_rows`] for which are alive).
    pub fn threats(&self) -> &[ThreatState] {
        &self.threats
    }

    /// The radio's message counts so far.
    pub fn counts(&self) -> MessageCounts {
        self.medium.counts()
    }

    /// Ids of the agents still flying: the ones the world waits for.
    pub fn flying(&self) -> Vec<u32> {
        self.uavs
            .iter()
            .filter(|u| u.status == UavStatus::Flying)
            .map(|u| u.id)
            .collect()
    }

    /// Ids of the agents on the air — flying or lost — : the ones that get a tick (a lost
    /// agent may only have stalled) and receive radio.
    pub fn on_air(&self) -> Vec<u32> {
        self.uavs
            .iter()
            .filter(|u| on_air(u.status))
            .map(|u| u.id)
            .collect()
    }

    /// Every `lost` / `readmitted` event so far, in order.
    pub fn events(&self) -> &[WorldEvent] {
        &self.events
    }

    /// Real-time runs: an agent whose report missed the tick's deadline is flown with the
    /// command of its last report (a flight controller holds its last set-point) rather than
    /// straight. Off by default — lockstep runs fly a silent agent straight.
    pub fn hold_missing_commands(&mut self, on: bool) {
        self.hold_missing = on;
    }

    /// Declare a flying agent lost now (e.g. its process died, seen by the runtime before M
    /// missed ticks). No effect on an agent that is not flying.
    pub fn mark_lost(&mut self, agent: u32) {
        let t = self.time();
        let tick = self.tick;
        if let Some(u) = self.uavs.get_mut(agent as usize) {
            if u.status == UavStatus::Flying {
                lose(u, &mut self.events, tick, t);
            }
        }
    }

    /// Tick k, step 1 of ARCHITECTURE.md's tick protocol: what every agent on the air gets — its observation
    /// (all targets; only the threats within D_det,uav) and the radio deliveries: messages of
    /// tick k−1 in `deliver_from`, delayed older ones in `late`.
    pub fn begin_tick(&mut self) -> Vec<AgentTick> {
        let mut out = Vec::new();
        self.begin_tick_into(&mut out);
        out
    }

    /// [`World::begin_tick`] into `out`, reusing its ticks' vectors (the in-process engine's
    /// hot path): afterwards `out` holds exactly what `begin_tick` would return.
    pub fn begin_tick_into(&mut self, out: &mut Vec<AgentTick>) {
        let t = self.time();
        let mut receivers = std::mem::take(&mut self.scratch.receivers);
        receivers.clear();
        receivers.extend(
            self.uavs
                .iter()
                .filter(|u| on_air(u.status))
                .map(|u| (u.id, u.state.pos)),
        );
        let mut deliveries = std::mem::take(&mut self.scratch.deliveries);
        self.medium
            .deliveries_into(self.tick, &self.senders, &receivers, &mut deliveries);
        let stop = self.tick_is_last();
        out.truncate(receivers.len());
        for (i, (&(id, pos), delivery)) in receivers.iter().zip(&deliveries).enumerate() {
            if i == out.len() {
                out.push(AgentTick::default());
            }
            let at = &mut out[i];
            let obs = &mut at.observation;
            obs.tick = self.tick;
            obs.t = t;
            obs.agent = id;
            obs.targets.clear();
            obs.targets
                .extend(self.targets.iter().enumerate().map(|(j, s)| Track {
                    id: j as u32,
                    pos: arr(&s.pos),
                    vel: arr(&s.vel),
                }));
            obs.threats.clear();
            obs.threats.extend(
                self.threats
                    .iter()
                    .enumerate()
                    .filter(|(j, th)| {
                        self.threat_alive[*j] && (th.pos - pos).norm() <= self.cfg.params.D_det_uav
                    })
                    .map(|(j, th)| Track {
                        id: j as u32,
                        pos: arr(&th.pos),
                        vel: arr(&th.vel),
                    }),
            );
            at.deliver_from.clone_from(&delivery.from);
            at.late.clone_from(&delivery.late);
            at.stop = stop;
        }
        self.scratch.receivers = receivers;
        self.scratch.deliveries = deliveries;
    }

    fn tick_is_last(&self) -> bool {
        (self.tick + 1) as f64 * self.cfg.dt >= self.cfg.duration - 1e-9
    }

    /// The ground-truth rows of targets and threats at the start of the current tick.
    pub fn world_rows(&self) -> Vec<WorldRow> {
        let mut out = Vec::new();
        self.world_rows_into(&mut out);
        out
    }

    /// [`World::world_rows`] into `out` (cleared first), reusing its allocation.
    pub fn world_rows_into(&self, out: &mut Vec<WorldRow>) {
        let t = self.time();
        let targets = self.targets.iter().enumerate().map(|(j, s)| WorldRow {
            tick: self.tick,
            t,
            kind: ObjectKind::Target,
            id: j as u32,
            pos: arr(&s.pos),
            vel: arr(&s.vel),
            alive: true,
        });
        let threats = self.threats.iter().enumerate().map(|(j, s)| WorldRow {
            tick: self.tick,
            t,
            kind: ObjectKind::Threat,
            id: j as u32,
            pos: arr(&s.pos),
            vel: arr(&s.vel),
            alive: self.threat_alive[j],
        });
        out.clear();
        out.extend(targets.chain(threats));
    }

    /// Tick k, step 3 of ARCHITECTURE.md's tick protocol: take the agents' reports, fly the
    /// silent ones, keep the missed-report count, step threats and targets, and let the
    /// referee judge the segment [t_k, t_{k+1}]. Advances the world to tick k + 1.
    ///
    /// `reports` may come in any order and may lack agents; a report whose state is not
    /// finite counts as missing (a NaN must not reach the referee or the threats).
    pub fn end_tick(&mut self, reports: &[AgentReport]) -> TickResult {
        let mut events = Vec::new();
        // Taken out of `self` so that the phases can borrow the world and the buffers apart.
        let mut sc = std::mem::take(&mut self.scratch);
        self.ingest_reports(reports, &mut sc);
        self.fly_silent(&mut sc);
        self.count_missed(&sc.heard, &mut events);
        sc.flying.clear();
        sc.flying
            .extend((0..self.uavs.len()).filter(|&i| self.uavs[i].status == UavStatus::Flying));
        self.step_threats(&mut sc);
        self.step_targets(&mut sc);
        self.judge(&mut sc, &mut events);
        sc.senders
            .retain(|(id, _)| self.uavs[*id as usize].status == UavStatus::Flying);
        std::mem::swap(&mut self.senders, &mut sc.senders);
        self.scratch = sc;
        self.tick += 1;
        // A lost agent alone keeps nothing going: nobody waits for it.
        let all_stopped = self.uavs.iter().all(|u| u.status != UavStatus::Flying);
        self.done = all_stopped || self.time() >= self.cfg.duration - 1e-9;
        TickResult {
            events,
            done: self.done,
        }
    }

    /// The UAV states at t_k (`before`) and, for every agent on the air that reported, its
    /// own state at t_{k+1} (`after`); which ones were heard, and the senders of this tick's
    /// peer messages. Everything else about the report (anchor, target, command) is kept
    /// in the UAV's truth for the referee and for [`World::hold_missing_commands`].
    fn ingest_reports(&mut self, reports: &[AgentReport], sc: &mut Scratch) {
        sc.before.clear();
        sc.before.extend(self.uavs.iter().map(|u| u.state));
        sc.after.clone_from(&sc.before);
        sc.heard.clear();
        sc.heard.resize(self.uavs.len(), false);
        sc.senders.clear();
        for (i, u) in self.uavs.iter_mut().enumerate() {
            if !on_air(u.status) {
                continue;
            }
            let Some(r) = reports
                .iter()
                .find(|r| r.agent as usize == i && state_is_finite(&r.next))
            else {
                continue;
            };
            sc.heard[i] = true;
            sc.after[i] = UavState::from(&r.next);
            u.anchor = r.telemetry.anchor;
            u.target = r.telemetry.target;
            u.last_u = Vec3::from(r.telemetry.u);
            sc.senders.push((i as u32, sc.after[i].pos));
        }
    }

    /// Advances every agent on the air that sent no report over dt with dynamics (1): on a
    /// zero command (straight flight), or on its last reported one in a real-time run.
    fn fly_silent(&self, sc: &mut Scratch) {
        let (p, dt) = (&self.cfg.params, self.cfg.dt);
        for (i, u) in self.uavs.iter().enumerate() {
            if !on_air(u.status) || sc.heard[i] {
                continue;
            }
            let held = if self.hold_missing {
                u.last_u
            } else {
                Vec3::zeros()
            };
            sc.after[i] = dynamics::step(&sc.before[i], &held, dt, p);
        }
    }

    /// Missed → lost bookkeeping: a report resets the agent's count of missed ticks and
    /// re-admits it if it was lost; a flying agent that stays silent for M =
    /// [`WorldConfig::lost_after_missed`] ticks in a row is lost at the end of this tick.
    /// One pass in id order, so the events come in the same order as the agents.
    fn count_missed(&mut self, heard: &[bool], events: &mut Vec<(u32, UavStatus)>) {
        let (tick, t0, dt) = (self.tick, self.time(), self.cfg.dt);
        let m_lost = self.cfg.lost_after_missed.max(1);
        for (i, u) in self.uavs.iter_mut().enumerate() {
            if !on_air(u.status) {
                continue;
            }
            if heard[i] {
                u.missed = 0;
                if u.status == UavStatus::Lost {
                    u.status = UavStatus::Flying;
                    u.end_time = None;
                    self.events.push(WorldEvent {
                        tick,
                        t: t0,
                        agent: i as u32,
                        kind: WorldEventKind::Readmitted,
                    });
                    events.push((i as u32, UavStatus::Flying));
                }
            } else if u.status == UavStatus::Flying {
                u.missed = u.missed.saturating_add(1);
                if u.missed >= m_lost {
                    lose(u, &mut self.events, tick, t0 + dt);
                    events.push((i as u32, UavStatus::Lost));
                }
            }
        }
    }

    /// Steps every live threat over dt by its attack law (8)–(12), which sees the flying
    /// UAVs at t_k (`sc.before`) and the other live threats; keeps the threats at t_k in
    /// `sc.threats_before` for the referee.
    fn step_threats(&mut self, sc: &mut Scratch) {
        let (p, dt) = (&self.cfg.params, self.cfg.dt);
        sc.uav_pv.clear();
        sc.uav_pv.extend(
            sc.flying
                .iter()
                .map(|&i| (sc.before[i].pos, sc.before[i].velocity())),
        );
        sc.live_threats.clear();
        sc.live_threats.extend(
            self.threats
                .iter()
                .enumerate()
                .filter(|(j, _)| self.threat_alive[*j])
                .map(|(_, s)| *s),
        );
        sc.live_idx.clear();
        sc.live_idx
            .extend((0..self.threats.len()).filter(|&j| self.threat_alive[j]));
        sc.threats_before.clone_from(&self.threats);
        for (k, &j) in sc.live_idx.iter().enumerate() {
            let u = threat_accel(k, &sc.live_threats, &sc.uav_pv, p);
            self.threats[j] = step_threat(&self.threats[j], &u, dt, p);
        }
    }

    /// Moves every target one tick along its straight line; keeps the targets at t_k in
    /// `sc.targets_before` for the referee.
    fn step_targets(&mut self, sc: &mut Scratch) {
        sc.targets_before.clone_from(&self.targets);
        for s in &mut self.targets {
            *s = step_target(s, self.cfg.dt);
        }
    }

    /// The referee over [t_k, t_{k+1}] ([`referee::judge`]), then the UAVs on the air take
    /// their states at t_{k+1} and the verdicts take effect. The states are committed before
    /// the verdicts: a UAV killed, collided or arrived this tick still ends at t_{k+1}.
    fn judge(&mut self, sc: &mut Scratch, events: &mut Vec<(u32, UavStatus)>) {
        let segment = Segment {
            t0: self.time(),
            dt: self.cfg.dt,
            flying: &sc.flying,
            uavs_before: &sc.before,
            uavs_after: &sc.after,
            live_threats: &sc.live_idx,
            threats_before: &sc.threats_before,
            threats_after: &self.threats,
            targets_before: &sc.targets_before,
            targets_after: &self.targets,
        };
        referee::judge(
            &segment,
            &self.cfg.outcome,
            &mut self.uavs,
            &mut self.threat_alive,
            &mut sc.verdicts,
        );
        for (i, u) in self.uavs.iter_mut().enumerate() {
            if on_air(u.status) {
                u.state = sc.after[i];
            }
        }
        referee::apply_verdicts(&sc.flying, &sc.verdicts, &mut self.uavs, events);
    }

    /// Arrival spread = last arrival − first arrival (s), if any UAV arrived
    /// ([`referee::arrival_spread`]).
    pub fn arrival_spread(&self) -> Option<f64> {
        referee::arrival_spread(&self.uavs)
    }

    /// Mission success: every UAV arrived (none killed, collided or lost), each at its own
    /// target — an encirclement needs distinct targets (the paper's Table 2), and two UAVs on
    /// one target meet there at one instant. Defined as "no failure cause", so that
    /// [`World::failures`] names a cause for every failed run and none for a successful one.
    pub fn success(&self) -> bool {
        self.failures().is_empty()
    }

    /// Why the run failed, UAVs per cause (all zero on success); see [`FailureCause`]. Meant
    /// for the end of a run: a UAV still flying counts as missed.
    ///
    /// [`FailureCause`]: crate::referee::FailureCause
    pub fn failures(&self) -> Failures {
        Failures::classify(self.uavs.iter().map(|u| (u.status, u.target)))
    }

    /// Targets captured by more than one UAV: (target, the UAVs that arrived at it)
    /// ([`referee::shared_targets`]).
    pub fn shared_targets(&self) -> Vec<(i32, Vec<u32>)> {
        referee::shared_targets(&self.uavs)
    }
}

fn on_air(s: UavStatus) -> bool {
    matches!(s, UavStatus::Flying | UavStatus::Lost)
}

fn lose(u: &mut UavTruth, log: &mut Vec<WorldEvent>, tick: u64, t: f64) {
    u.status = UavStatus::Lost;
    u.end_time = Some(t);
    log.push(WorldEvent {
        tick,
        t,
        agent: u.id,
        kind: WorldEventKind::Lost,
    });
}

fn state_is_finite(s: &hawk_model::msg::StateMsg) -> bool {
    s.pos.iter().all(|x| x.is_finite())
        && s.speed.is_finite()
        && s.chi.is_finite()
        && s.gamma.is_finite()
}
