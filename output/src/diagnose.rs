//! Why a UAV missed: the last dodge before it passed its target.
//!
//! A *dodge* is a run of consecutive ticks in which the safety layer changed the command by at
//! least [`DODGE_MIN`] (‖u_safe‖). For each UAV the log keeps, at the tick where the UAV came
//! closest to the target it was flying for, the last dodge that had begun by then: what caused
//! it (the threat or the peer whose constraint acted, from the telemetry's `threat_active` /
//! `peer_active`), that object's range and closing speed and the correction when the dodge
//! began, and the strongest correction of the dodge. A UAV that did not arrive and was not
//! killed or collided is a *miss*; its dodge (or none) is its cause.
//!
//! Streaming and bounded: a few numbers per UAV and the threat states of the latest ticks.
//! Deterministic whatever the order in which a transport hands over the rows of one tick: a
//! peer is judged from its own row of the previous tick, a threat from the world rows of the
//! row's own tick.

use hawk_model::msg::{ObjectKind, Telemetry, WorldRow};
use hawk_model::Vec3;
use serde::{Deserialize, Serialize};

/// ‖u_safe‖ (m/s²) from which a tick counts as dodging: well above round-off and the
/// lightest touch of the peer layer, well below a manoeuvre that moves a 350 m/s UAV off its
/// capture sphere.
pub const DODGE_MIN: f64 = 1.0;

/// What a dodge reacted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DodgeCause {
    /// A threat: the filter's threat constraint acted.
    Threat,
    /// Another UAV: the filter's peer constraint acted.
    Peer,
    /// The filter changed the command without a constraint acting (the APF, or the bound).
    Other,
}

impl DodgeCause {
    /// Its name in the JSON: `threat`, `peer` or `other`.
    pub fn name(self) -> &'static str {
        match self {
            DodgeCause::Threat => "threat",
            DodgeCause::Peer => "peer",
            DodgeCause::Other => "other",
        }
    }
}

/// One dodge, as it began.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dodge {
    /// When it began (s).
    pub t_s: f64,
    /// What it reacted to.
    pub cause: DodgeCause,
    /// The threat's or peer's id (`null` for `other`).
    pub id: Option<u32>,
    /// Its range when the dodge began (m).
    pub range_m: Option<f64>,
    /// Its closing speed then, −d‖p_r‖/dt (m/s; negative: receding).
    pub closing_mps: Option<f64>,
    /// ‖u_safe‖ at the first tick (m/s²).
    pub correction_mps2: f64,
    /// The largest ‖u_safe‖ of the dodge (m/s²).
    pub max_correction_mps2: f64,
    /// How long it lasted (s), up to the closest approach to the target.
    pub duration_s: f64,
    /// The UAV's own t_go when it began (s).
    pub t_go_s: f64,
}

/// A UAV's pass of its target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pass {
    /// The target it was flying for at its closest approach.
    pub target: i32,
    /// That closest approach, from the observed target position at tick starts (m).
    pub closest_m: f64,
    /// When (s).
    pub at_s: f64,
    /// The last dodge begun by then; `null`: none (the guidance alone missed).
    pub dodge: Option<Dodge>,
}

#[derive(Debug, Clone, Copy)]
struct Row {
    tick: u64,
    pos: Vec3,
    vel: Vec3,
}

#[derive(Debug, Clone, Default)]
struct Uav {
    /// Its rows of the latest two ticks, (older, newer).
    rows: [Option<Row>; 2],
    /// The latest dodge (over or not).
    current: Option<Dodge>,
    /// The latest row was part of `current`.
    dodging: bool,
    last_tick: u64,
    best: Option<Pass>,
}

/// The dodge and pass log of one run (feed it every row; [`MissLog::passes`] at the end).
#[derive(Debug, Clone, Default)]
pub struct MissLog {
    dt: f64,
    uavs: Vec<Uav>,
    /// Threat rows of the latest world ticks: (tick, id, pos, vel).
    threats: Vec<(u64, u32, Vec3, Vec3)>,
    threat_tick: Option<u64>,
}

impl MissLog {
    /// An empty log of `n_uavs` UAVs ticking every `dt` (s).
    pub fn new(n_uavs: usize, dt: f64) -> MissLog {
        MissLog {
            dt,
            uavs: vec![Uav::default(); n_uavs],
            threats: Vec::new(),
            threat_tick: None,
        }
    }

    /// Feeds the ground-truth rows of one world tick (the threats are kept).
    pub fn world_rows(&mut self, rows: &[WorldRow]) {
        let Some(tick) = rows.first().map(|r| r.tick) else {
            return;
        };
        // Keep this tick and the one before (an agent row of tick k may come after the world
        // rows of k + 1 in some transport's interleaving).
        if self.threat_tick != Some(tick) {
            self.threats.retain(|(t, ..)| *t + 1 >= tick);
            self.threat_tick = Some(tick);
        }
        self.threats.extend(
            rows.iter()
                .filter(|r| r.kind == ObjectKind::Threat && r.alive)
                .map(|r| (r.tick, r.id, Vec3::from(r.pos), Vec3::from(r.vel))),
        );
    }

    /// The state of `peer` at `tick`, from its row of tick − 1 carried one step.
    fn peer_at(&self, peer: u32, tick: u64) -> Option<(Vec3, Vec3)> {
        let u = self.uavs.get(peer as usize)?;
        u.rows
            .iter()
            .flatten()
            .find(|r| r.tick + 1 == tick)
            .map(|r| (r.pos + r.vel * self.dt, r.vel))
    }

    fn threat_at(&self, id: u32, tick: u64) -> Option<(Vec3, Vec3)> {
        self.threats
            .iter()
            .find(|(t, i, ..)| *t == tick && *i == id)
            .map(|&(_, _, p, v)| (p, v))
    }

    /// Feeds one UAV's telemetry row of a tick.
    pub fn agent_row(&mut self, r: &Telemetry) {
        let i = r.id as usize;
        if i >= self.uavs.len() {
            return;
        }
        let pos = Vec3::from(r.pos);
        let vel = Vec3::from(r.vel);
        let u_safe = Vec3::from(r.u_safe).norm();
        let dodging = u_safe.is_finite() && u_safe >= DODGE_MIN;
        let (cause, id) = if r.threat_active && r.threat >= 0 {
            (DodgeCause::Threat, Some(r.threat as u32))
        } else if r.peer_active && r.peer >= 0 {
            (DodgeCause::Peer, Some(r.peer as u32))
        } else {
            (DodgeCause::Other, None)
        };
        let other = match cause {
            DodgeCause::Threat => id.and_then(|k| self.threat_at(k, r.tick)),
            DodgeCause::Peer => id.and_then(|k| self.peer_at(k, r.tick)),
            DodgeCause::Other => None,
        };
        let dt = self.dt;
        let u = &mut self.uavs[i];
        let continues = u.dodging && r.tick == u.last_tick + 1;
        u.dodging = dodging;
        if dodging {
            match (&mut u.current, continues) {
                (Some(d), true) => {
                    d.max_correction_mps2 = d.max_correction_mps2.max(u_safe);
                    d.duration_s += dt;
                }
                _ => {
                    let (range, closing) = other.map_or((None, None), |(p, v)| {
                        let p_r = p - pos;
                        let range = p_r.norm();
                        let closing = if range > 0.0 {
                            -p_r.dot(&(v - vel)) / range
                        } else {
                            0.0
                        };
                        (Some(range), Some(closing))
                    });
                    u.current = Some(Dodge {
                        t_s: r.t,
                        cause,
                        id,
                        range_m: range,
                        closing_mps: closing,
                        correction_mps2: u_safe,
                        max_correction_mps2: u_safe,
                        duration_s: dt,
                        t_go_s: r.t_go,
                    });
                }
            }
        }
        u.last_tick = r.tick;
        if r.target >= 0 {
            let d = (Vec3::from(r.target_pos) - pos).norm();
            if d.is_finite() && u.best.is_none_or(|b| d < b.closest_m) {
                u.best = Some(Pass {
                    target: r.target,
                    closest_m: d,
                    at_s: r.t,
                    dodge: u.current,
                });
            }
        }
        u.rows = [
            u.rows[1],
            Some(Row {
                tick: r.tick,
                pos,
                vel,
            }),
        ];
    }

    /// Each UAV's closest pass of its target (`None`: it never had one).
    pub fn passes(&self) -> Vec<Option<Pass>> {
        self.uavs.iter().map(|u| u.best).collect()
    }
}

/// The passes of a recorded run: world and agent rows (each in tick order) fed tick by tick.
pub fn passes_of(
    world: &[WorldRow],
    agents: &[Telemetry],
    n_uavs: usize,
    dt: f64,
) -> Vec<Option<Pass>> {
    let mut log = MissLog::new(n_uavs, dt);
    log.feed(world, agents);
    log.passes()
}

impl MissLog {
    /// Feeds world and agent rows (each in tick order) tick by tick, each tick's world rows
    /// before its agent rows. A run fed in pieces of whole ticks, in order, is fed as if
    /// whole: what a streamed recording does ([`crate::folder`]).
    pub fn feed(&mut self, world: &[WorldRow], agents: &[Telemetry]) {
        let log = self;
        let (mut w, mut a) = (0, 0);
        while w < world.len() || a < agents.len() {
            let tick = match (world.get(w), agents.get(a)) {
                (Some(x), Some(y)) => x.tick.min(y.tick),
                (Some(x), None) => x.tick,
                (None, Some(y)) => y.tick,
                (None, None) => break,
            };
            let w_end = w + world[w..].iter().take_while(|r| r.tick == tick).count();
            log.world_rows(&world[w..w_end]);
            w = w_end;
            while a < agents.len() && agents[a].tick == tick {
                log.agent_row(&agents[a]);
                a += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(tick: u64, id: u32, x: f64, u_safe: f64, threat: bool) -> Telemetry {
        Telemetry {
            tick,
            t: tick as f64 * 0.01,
            id,
            pos: [x, 0.0, 0.0],
            vel: [300.0, 0.0, 0.0],
            target: 0,
            target_pos: [1000.0, 30.0, 0.0],
            u_safe: [0.0, u_safe, 0.0],
            threat: if threat { 4 } else { -1 },
            threat_active: threat,
            t_go: 3.0,
            ..Default::default()
        }
    }

    fn threat_row(tick: u64) -> WorldRow {
        WorldRow {
            tick,
            t: tick as f64 * 0.01,
            kind: ObjectKind::Threat,
            id: 4,
            pos: [2000.0, 0.0, 0.0],
            vel: [-200.0, 0.0, 0.0],
            alive: true,
        }
    }

    #[test]
    fn the_dodge_before_the_closest_pass_is_kept() {
        let mut log = MissLog::new(1, 0.01);
        for k in 0..400u64 {
            log.world_rows(&[threat_row(k)]);
            let x = 3.0 * k as f64;
            // Two dodges: ticks 10–19 (weak) and 100–149 (the threat); closest at x = 1000.
            let u = if (10..20).contains(&k) {
                2.0
            } else if (100..150).contains(&k) {
                10.0 + (k - 100) as f64 * 0.1
            } else {
                0.0
            };
            log.agent_row(&row(k, 0, x, u, (100..150).contains(&k)));
        }
        let pass = log.passes()[0].unwrap();
        assert!((pass.closest_m - 30.0).abs() < 3.0, "{pass:?}");
        let d = pass.dodge.unwrap();
        assert_eq!(d.cause, DodgeCause::Threat);
        assert_eq!(d.id, Some(4));
        assert!((d.t_s - 1.0).abs() < 1e-12);
        assert!((d.range_m.unwrap() - 1700.0).abs() < 1e-9);
        assert!((d.closing_mps.unwrap() - 500.0).abs() < 1e-9);
        assert_eq!(d.correction_mps2, 10.0);
        assert!((d.max_correction_mps2 - 14.9).abs() < 1e-9);
        assert!((d.duration_s - 0.5).abs() < 1e-9);
    }

    #[test]
    fn no_dodge_means_none() {
        let mut log = MissLog::new(2, 0.01);
        for k in 0..10u64 {
            log.agent_row(&row(k, 1, 3.0 * k as f64, 0.5, false));
        }
        assert!(log.passes()[0].is_none());
        assert!(log.passes()[1].unwrap().dodge.is_none());
    }
}
