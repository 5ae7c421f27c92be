//! The world: ground truth of UAVs (as reported by their agents), threats and targets, stepped
//! in lockstep with the agents (DESIGN.md §4).
//!
//! Within one tick k every vehicle is advanced from the states at t_k: the threats' attack law
//! (8)–(12) sees the UAVs at t_k, the agents decided from their states at t_k. The referee
//! then judges the segment [t_k, t_{k+1}].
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
use crate::referee::{closest_approach_at, Failures, Outcome, UavStatus};
use hawk_model::dynamics;
use hawk_model::frame::arr;
use hawk_model::msg::{AgentReport, AgentTick, ObjectKind, Track, WorldRow};
use hawk_model::scenario::Faults;
use hawk_model::scenario::InitialState;
use hawk_model::target::step_target;
use hawk_model::threat::{step_threat, threat_accel};
use hawk_model::{Params, TargetState, ThreatState, UavState, Vec3};
use serde::Serialize;

/// What the world needs from a scenario.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    pub params: Params,
    pub outcome: Outcome,
    pub dt: f64,
    pub duration: f64,
    /// Injected faults: the link faults act in the medium; the agent faults are executed by
    /// the engine / launcher and only listed here for the summary.
    pub faults: Faults,
    /// Seed of the fault decisions (the run's seed).
    pub seed: u64,
    /// M: consecutive ticks without a report after which an agent is `lost`.
    pub lost_after_missed: u32,
}

/// Default M of [`WorldConfig::lost_after_missed`]: 25 ticks (0.25 s at dt = 0.01). Well
/// inside the peers' T_loss (2 s) and a 2 s stall, long against one late tick of a loaded
/// machine in the multi-process runtime.
pub const LOST_AFTER_MISSED_DEFAULT: u32 = 25;

/// Kind of a world event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WorldEventKind {
    /// The agent missed M reports in a row (or its process died): status `lost`.
    Lost,
    /// A lost agent reported again: status `flying`.
    Readmitted,
}

/// Something the world noticed about an agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorldEvent {
    pub tick: u64,
    /// Time of the event (s): for `lost`, the end of the tick whose deadline completed the
    /// count; for `readmitted`, the start of the tick it reported for.
    pub t: f64,
    pub agent: u32,
    pub kind: WorldEventKind,
}

/// Ground truth and referee bookkeeping of one UAV.
#[derive(Debug, Clone)]
pub struct UavTruth {
    pub id: u32,
    pub state: UavState,
    pub status: UavStatus,
    /// Last anchor / target the agent reported (−1 none).
    pub anchor: i32,
    pub target: i32,
    /// Time of arrival (s), interpolated within the tick.
    pub arrival_time: Option<f64>,
    /// Time the UAV stopped flying (arrived, killed, collided).
    pub end_time: Option<f64>,
    pub killed_by: Option<u32>,
    pub collided_with: Option<u32>,
    pub min_threat_distance: f64,
    pub min_uav_distance: f64,
    /// Consecutive ticks without a report.
    pub missed: u32,
    /// The acceleration command of the last report (zero before the first).
    pub last_u: Vec3,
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
    new_status: Vec<Option<(UavStatus, f64)>>,
}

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

    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulation time of the current tick.
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.cfg.dt
    }

    pub fn is_done(&self) -> bool {
        self.done
    }

    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }

    pub fn uavs(&self) -> &[UavTruth] {
        &self.uavs
    }

    pub fn targets(&self) -> &[TargetState] {
        &self.targets
    }

    pub fn threats(&self) -> &[ThreatState] {
        &self.threats
    }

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

    /// Tick k, step 1 of DESIGN.md §4: what every agent on the air gets — its observation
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

    /// Tick k, step 3: take the agents' reports, step threats and targets, judge the tick.
    pub fn end_tick(&mut self, reports: &[AgentReport]) -> TickResult {
        let p = &self.cfg.params;
        let dt = self.cfg.dt;
        let t0 = self.time();
        let tick = self.tick;
        let m_lost = self.cfg.lost_after_missed.max(1);
        let mut events = Vec::new();
        let mut sc = std::mem::take(&mut self.scratch);
        let Scratch {
            before,
            after,
            senders,
            flying,
            uav_pv,
            live_threats,
            live_idx,
            threats_before,
            targets_before,
            new_status,
            ..
        } = &mut sc;

        // UAV states at t_k and t_{k+1}; missed reports, losses and re-admissions.
        before.clear();
        before.extend(self.uavs.iter().map(|u| u.state));
        after.clone_from(before);
        senders.clear();
        for i in 0..self.uavs.len() {
            if !on_air(self.uavs[i].status) {
                continue;
            }
            let report = reports
                .iter()
                .find(|r| r.agent as usize == i && state_is_finite(&r.next));
            let u = &mut self.uavs[i];
            match report {
                Some(r) => {
                    after[i] = UavState::from(&r.next);
                    u.anchor = r.telemetry.anchor;
                    u.target = r.telemetry.target;
                    u.missed = 0;
                    u.last_u = Vec3::from(r.telemetry.u);
                    senders.push((i as u32, after[i].pos));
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
                }
                None => {
                    let held = if self.hold_missing {
                        u.last_u
                    } else {
                        Vec3::zeros()
                    };
                    after[i] = dynamics::step(&before[i], &held, dt, p);
                    if u.status == UavStatus::Flying {
                        u.missed = u.missed.saturating_add(1);
                        if u.missed >= m_lost {
                            lose(u, &mut self.events, tick, t0 + dt);
                            events.push((i as u32, UavStatus::Lost));
                        }
                    }
                }
            }
        }
        flying.clear();
        flying.extend((0..self.uavs.len()).filter(|&i| self.uavs[i].status == UavStatus::Flying));

        // Threats: attack law from the UAVs at t_k.
        uav_pv.clear();
        uav_pv.extend(
            flying
                .iter()
                .map(|&i| (before[i].pos, before[i].velocity())),
        );
        live_threats.clear();
        live_threats.extend(
            self.threats
                .iter()
                .enumerate()
                .filter(|(j, _)| self.threat_alive[*j])
                .map(|(_, s)| *s),
        );
        live_idx.clear();
        live_idx.extend((0..self.threats.len()).filter(|&j| self.threat_alive[j]));
        threats_before.clone_from(&self.threats);
        for (k, &j) in live_idx.iter().enumerate() {
            let u = threat_accel(k, live_threats, uav_pv, p);
            self.threats[j] = step_threat(&self.threats[j], &u, dt, p);
        }
        targets_before.clone_from(&self.targets);
        for s in &mut self.targets {
            *s = step_target(s, dt);
        }

        // Referee over [t_k, t_{k+1}].
        let oc = self.cfg.outcome;
        new_status.clear();
        new_status.resize(self.uavs.len(), None);
        for &i in flying.iter() {
            let (a0, a1) = (before[i].pos, after[i].pos);
            // Threats.
            let mut nearest: Option<(f64, f64, usize)> = None;
            for &j in live_idx.iter() {
                let (d, s) =
                    closest_approach_at(&a0, &a1, &threats_before[j].pos, &self.threats[j].pos);
                let u = &mut self.uavs[i];
                u.min_threat_distance = u.min_threat_distance.min(d);
                if d <= oc.kill_radius && nearest.is_none_or(|(nd, _, _)| d < nd) {
                    nearest = Some((d, s, j));
                }
            }
            if let Some((_, s, j)) = nearest {
                new_status[i] = Some((UavStatus::Killed, t0 + s * dt));
                self.uavs[i].killed_by = Some(j as u32);
                self.threat_alive[j] = false;
                continue;
            }
            // Other UAVs.
            for &k in flying.iter() {
                if k == i {
                    continue;
                }
                let (d, s) = closest_approach_at(&a0, &a1, &before[k].pos, &after[k].pos);
                let u = &mut self.uavs[i];
                u.min_uav_distance = u.min_uav_distance.min(d);
                if d <= oc.collision_radius && new_status[i].is_none() {
                    new_status[i] = Some((UavStatus::Collided, t0 + s * dt));
                    self.uavs[i].collided_with = Some(k as u32);
                }
            }
            if new_status[i].is_some() {
                continue;
            }
            // Its selected target.
            let tg = self.uavs[i].target;
            if tg >= 0 && (tg as usize) < self.targets.len() {
                let j = tg as usize;
                let (d, s) =
                    closest_approach_at(&a0, &a1, &targets_before[j].pos, &self.targets[j].pos);
                if d <= oc.capture_radius {
                    new_status[i] = Some((UavStatus::Arrived, t0 + s * dt));
                }
            }
        }
        for (i, u) in self.uavs.iter_mut().enumerate() {
            if on_air(u.status) {
                u.state = after[i];
            }
        }
        for &i in flying.iter() {
            if let Some((st, t)) = new_status[i] {
                let u = &mut self.uavs[i];
                u.status = st;
                u.end_time = Some(t);
                if st == UavStatus::Arrived {
                    u.arrival_time = Some(t);
                }
                events.push((i as u32, st));
            }
        }
        senders.retain(|(id, _)| self.uavs[*id as usize].status == UavStatus::Flying);
        std::mem::swap(&mut self.senders, senders);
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

    /// Arrival spread = last arrival − first arrival (s), if any UAV arrived.
    pub fn arrival_spread(&self) -> Option<f64> {
        let times: Vec<f64> = self.uavs.iter().filter_map(|u| u.arrival_time).collect();
        if times.is_empty() {
            return None;
        }
        let lo = times.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(hi - lo)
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

    /// Targets captured by more than one UAV: (target, the UAVs that arrived at it).
    pub fn shared_targets(&self) -> Vec<(i32, Vec<u32>)> {
        let mut by_target: std::collections::BTreeMap<i32, Vec<u32>> = Default::default();
        for u in self.uavs.iter().filter(|u| u.status == UavStatus::Arrived) {
            by_target.entry(u.target).or_default().push(u.id);
        }
        by_target
            .into_iter()
            .filter(|(_, ids)| ids.len() > 1)
            .collect()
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
