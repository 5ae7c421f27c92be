//! The world: ground truth of UAVs (as reported by their agents), threats and targets, stepped
//! in lockstep with the agents (DESIGN.md §4).
//!
//! Within one tick k every vehicle is advanced from the states at t_k: the threats' attack law
//! (8)–(12) sees the UAVs at t_k, the agents decided from their states at t_k. The referee
//! then judges the segment [t_k, t_{k+1}].
//!
//! Choices where the paper is silent: a threat that kills a UAV is expended (`alive = false`,
//! no longer observed or stepped) — it is an interceptor; targets are never removed. A flying
//! agent that sent no report for a tick is advanced with a zero command (straight flight).

use crate::medium::{Medium, MessageCounts};
use crate::referee::{closest_approach_at, Outcome, UavStatus};
use hawk_model::dynamics;
use hawk_model::frame::arr;
use hawk_model::msg::{AgentReport, AgentTick, ObjectKind, Observation, Track, WorldRow};
use hawk_model::scenario::InitialState;
use hawk_model::target::step_target;
use hawk_model::threat::{step_threat, threat_accel};
use hawk_model::{Params, TargetState, ThreatState, UavState, Vec3};

/// What the world needs from a scenario.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    pub params: Params,
    pub outcome: Outcome,
    pub dt: f64,
    pub duration: f64,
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
}

/// What one tick ended with.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickResult {
    /// Agents whose status changed this tick, with the new status.
    pub events: Vec<(u32, UavStatus)>,
    /// The run is over (every UAV stopped flying, or the duration is reached).
    pub done: bool,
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
    done: bool,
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
            })
            .collect();
        World {
            medium: Medium::new(cfg.params.D_com),
            cfg,
            tick: 0,
            uavs,
            targets: init.targets.clone(),
            threats: init.threats.clone(),
            threat_alive: vec![true; init.threats.len()],
            senders: Vec::new(),
            done: false,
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

    /// Ids of the agents still flying (the ones ticked).
    pub fn flying(&self) -> Vec<u32> {
        self.uavs
            .iter()
            .filter(|u| u.status == UavStatus::Flying)
            .map(|u| u.id)
            .collect()
    }

    /// Tick k, step 1 of DESIGN.md §4: what every flying agent gets — its observation (all
    /// targets; only the threats within D_det,uav) and the radio deliveries of tick k−1.
    pub fn begin_tick(&mut self) -> Vec<AgentTick> {
        let t = self.time();
        let receivers: Vec<(u32, Vec3)> = self
            .uavs
            .iter()
            .filter(|u| u.status == UavStatus::Flying)
            .map(|u| (u.id, u.state.pos))
            .collect();
        let deliveries = self.medium.deliveries(&self.senders, &receivers);
        let targets: Vec<Track> = self
            .targets
            .iter()
            .enumerate()
            .map(|(j, s)| Track {
                id: j as u32,
                pos: arr(&s.pos),
                vel: arr(&s.vel),
            })
            .collect();
        let stop = self.tick_is_last();
        receivers
            .iter()
            .zip(deliveries)
            .map(|(&(id, pos), deliver_from)| {
                let threats = self
                    .threats
                    .iter()
                    .enumerate()
                    .filter(|(j, th)| {
                        self.threat_alive[*j] && (th.pos - pos).norm() <= self.cfg.params.D_det_uav
                    })
                    .map(|(j, th)| Track {
                        id: j as u32,
                        pos: arr(&th.pos),
                        vel: arr(&th.vel),
                    })
                    .collect();
                AgentTick {
                    observation: Observation {
                        tick: self.tick,
                        t,
                        agent: id,
                        targets: targets.clone(),
                        threats,
                    },
                    deliver_from,
                    stop,
                }
            })
            .collect()
    }

    /// Whether the tick about to run is the last one the duration allows.
    fn tick_is_last(&self) -> bool {
        (self.tick + 1) as f64 * self.cfg.dt >= self.cfg.duration - 1e-9
    }

    /// The ground-truth rows of targets and threats at the start of the current tick.
    pub fn world_rows(&self) -> Vec<WorldRow> {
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
        targets.chain(threats).collect()
    }

    /// Tick k, step 3: take the agents' reports, step threats and targets, judge the tick.
    pub fn end_tick(&mut self, reports: &[AgentReport]) -> TickResult {
        let p = &self.cfg.params;
        let dt = self.cfg.dt;
        let t0 = self.time();
        let flying: Vec<usize> = (0..self.uavs.len())
            .filter(|&i| self.uavs[i].status == UavStatus::Flying)
            .collect();

        // UAV states at t_k and t_{k+1}.
        let before: Vec<UavState> = self.uavs.iter().map(|u| u.state).collect();
        let mut after = before.clone();
        let mut senders = Vec::with_capacity(flying.len());
        for &i in &flying {
            let report = reports.iter().find(|r| r.agent as usize == i);
            match report {
                Some(r) if state_is_finite(&r.next) => {
                    after[i] = UavState::from(&r.next);
                    self.uavs[i].anchor = r.telemetry.anchor;
                    self.uavs[i].target = r.telemetry.target;
                    senders.push((i as u32, after[i].pos));
                }
                _ => after[i] = dynamics::step(&before[i], &Vec3::zeros(), dt, p),
            }
        }

        // Threats: attack law from the UAVs at t_k.
        let uav_pv: Vec<(Vec3, Vec3)> = flying
            .iter()
            .map(|&i| (before[i].pos, before[i].velocity()))
            .collect();
        let live_threats: Vec<ThreatState> = self
            .threats
            .iter()
            .enumerate()
            .filter(|(j, _)| self.threat_alive[*j])
            .map(|(_, s)| *s)
            .collect();
        let live_idx: Vec<usize> = (0..self.threats.len())
            .filter(|&j| self.threat_alive[j])
            .collect();
        let threats_before = self.threats.clone();
        for (k, &j) in live_idx.iter().enumerate() {
            let u = threat_accel(k, &live_threats, &uav_pv, p);
            self.threats[j] = step_threat(&self.threats[j], &u, dt, p);
        }
        let targets_before = self.targets.clone();
        for s in &mut self.targets {
            *s = step_target(s, dt);
        }

        // Referee over [t_k, t_{k+1}].
        let oc = self.cfg.outcome;
        let mut events = Vec::new();
        let mut new_status: Vec<Option<(UavStatus, f64)>> = vec![None; self.uavs.len()];
        for &i in &flying {
            let (a0, a1) = (before[i].pos, after[i].pos);
            // Threats.
            let mut nearest: Option<(f64, f64, usize)> = None;
            for &j in &live_idx {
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
            for &k in &flying {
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
        for &i in &flying {
            self.uavs[i].state = after[i];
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
        self.senders = senders
            .into_iter()
            .filter(|(id, _)| self.uavs[*id as usize].status == UavStatus::Flying)
            .collect();
        self.tick += 1;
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

    /// Mission success: every UAV arrived, none killed or collided.
    pub fn success(&self) -> bool {
        self.uavs.iter().all(|u| u.status == UavStatus::Arrived)
    }
}

fn state_is_finite(s: &hawk_model::msg::StateMsg) -> bool {
    s.pos.iter().all(|x| x.is_finite())
        && s.speed.is_finite()
        && s.chi.is_finite()
        && s.gamma.is_finite()
}
