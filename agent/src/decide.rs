//! One UAV, one tick: the three layers composed (paper Fig. 2).
//!
//! [`decide`] is a pure function of the observation, the delivered peer messages and the
//! agent's [`Memory`]; [`tick`] adds the integration of the UAV's own dynamics over dt, which
//! the agent owns (ARCHITECTURE.md, one tick's protocol).
//!
//! [`decide_timed`] is the layers in order, one function each: `allocate` and `select`
//! (upper layer), `guide` (middle), `protect` (lower), then `report` (telemetry and the peer
//! message); [`decide`] is the same path with no stopwatch. [`decide_into`] and [`tick_into`]
//! write the telemetry row into the caller's, which a loop over ticks keeps: the row is the
//! largest part of a decision, and moving it between the layers and the caller cost more than
//! some of the layers.

use crate::allocation::replan::{AllocationStep, Allocator};
use crate::allocation::selection::{select_target_with, Claim, SelectionInput, SelectionScratch};
use crate::guidance::pursuit::pursuit;
use crate::guidance::timesync::{self, nominal, sync_step, TimeSync};
use crate::safety::{filter_with, threat_layer, PeerTrack, SafetyInput, SafetyOutput, ThreatLayer};
use hawk_model::dynamics;
use hawk_model::frame::{arr, v3};
use hawk_model::msg::{
    AgentReport, CbbaTables, Observation, PeerMessage, StateMsg, Telemetry, Track,
};
use hawk_model::{Attitude, Loads, Params, SafetyMethod, UavState, Vec3};

/// Static configuration of one agent.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    /// This agent's (and its UAV's) id, in 0..n_agents.
    pub id: u32,
    /// N_uav: how many agents the swarm started with (the CBBA tables' width).
    pub n_agents: usize,
    /// Tick length dt (s): the integration step of (1) and of the time-sync filter (44).
    pub dt: f64,
    /// The model's parameters (Table 1 and hawk's extensions).
    pub params: Params,
    /// Which lower layer runs: the paper's VO-CBF or a baseline.
    pub method: SafetyMethod,
}

/// What an agent carries from one tick to the next.
#[derive(Debug, Clone)]
pub struct Memory {
    /// The agent's static configuration.
    pub cfg: AgentConfig,
    /// Own state at the start of the next tick (the agent integrates its own dynamics).
    pub state: UavState,
    allocator: Allocator,
    sync: TimeSync,
    target: Option<u32>,
    /// (anchor index, anchor count) of the previous tick.
    anchor: Option<(usize, usize)>,
    /// Own t_go of the previous tick (s); +∞ before the first.
    last_t_go: f64,
    /// With `Params::freeze_selection`: the target chosen at the first locally converged
    /// allocation, kept from then on.
    frozen: Option<u32>,
    /// Each peer's latest heard (tick sent, position, velocity), for [`PEER_HOLD_S`].
    heard: Vec<Option<(u64, Vec3, Vec3)>>,
    /// The threat layer of `cfg.method`, looked up in the registry once.
    layer: Resolved,
    scratch: Scratch,
}

/// A threat layer from the method registry.
#[derive(Clone, Copy)]
struct Resolved(&'static dyn ThreatLayer);

impl std::fmt::Debug for Resolved {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ThreatLayer")
    }
}

/// Working vectors of one decision, kept between ticks so that deciding allocates nothing
/// once they have grown; their contents carry nothing from one tick to the next.
#[derive(Debug, Clone, Default)]
struct Scratch {
    target_pos: Vec<Vec3>,
    /// The inbox's (sender, CBBA tables) borrows of a tick; stored empty between ticks, as
    /// words of the same layout (see [`recycle`]), since the borrows cannot outlive the tick.
    tables: Vec<(u32, usize)>,
    claims: Vec<Claim>,
    neighbours: Vec<f64>,
    peers: Vec<PeerTrack>,
    selection: SelectionScratch,
    /// The CBBA vectors of a peer message already sent ([`Memory::recycle`]): the next
    /// message's tables are written into them.
    spare: CbbaTables,
}

/// An empty vector with `v`'s allocation, for another element type. With the same size and
/// alignment the standard library collects in place (checked by the test below); otherwise
/// this is simply a new empty vector — correct either way.
fn recycle<T, U>(mut v: Vec<T>) -> Vec<U> {
    v.clear();
    v.into_iter().filter_map(|_| None).collect()
}

/// How long (s) the safety layer keeps avoiding a peer whose messages stopped arriving: its
/// last heard state, carried at constant velocity. A dropped message must not take a peer out
/// of the UAV–UAV constraint (under 20 % loss two UAVs in the synchronised final approach
/// collided for want of it: RESULTS.md); beyond 1 s the straight-line guess of a manoeuvring
/// peer is worth less than nothing.
pub const PEER_HOLD_S: f64 = 1.0;

/// Final-approach commitment (s of t_go): closer than this, the UAV keeps its target whatever
/// the allocation or the selection would say now. At 400 m/s and 30 m/s² a fixed-wing UAV
/// turns on a ~5 km radius: a target switch in the last seconds is a miss, never a gain.
pub const COMMIT_T_GO_S: f64 = 10.0;

impl Memory {
    /// The memory before the first tick: the UAV at `initial`, nothing heard, no anchor, no
    /// target. The method's threat layer is looked up here (`none`'s for a name the registry
    /// does not know: every input path refuses such a name first).
    pub fn new(cfg: AgentConfig, initial: UavState) -> Memory {
        Memory {
            layer: Resolved(threat_layer(cfg.method)),
            heard: vec![None; cfg.n_agents],
            allocator: Allocator::new(cfg.id, cfg.n_agents),
            cfg,
            state: initial,
            sync: TimeSync::new(),
            target: None,
            anchor: None,
            last_t_go: f64::INFINITY,
            frozen: None,
            scratch: Scratch::default(),
        }
    }

    /// Hands back a peer message this agent sent (once the transport has copied it): the next
    /// decision writes its CBBA tables into the message's vectors instead of new ones. Purely
    /// an allocation saving; never calling it changes nothing else.
    pub fn recycle(&mut self, sent: PeerMessage) {
        self.scratch.spare = sent.cbba;
    }

    /// The threat layer this agent flies.
    pub fn threat_layer(&self) -> &'static dyn ThreatLayer {
        self.layer.0
    }
}

/// The decision of one tick: the command, every intermediate, and the peer message to send.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// The final acceleration command (after the safety filter and ‖u‖ ≤ a_max).
    pub u: Vec3,
    /// Every intermediate of the tick: one row of `agents.csv`.
    pub telemetry: Telemetry,
    /// What the peers get over the radio: own state, t_go (40), target claim, CBBA tables.
    pub message: PeerMessage,
}

/// The stages of one decision, in order, as a [`Stopwatch`] sees them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Layer {
    /// Upper layer, CBBA anchor allocation (21)–(23).
    Allocation,
    /// Upper layer, hawk target selection (24)–(31).
    Selection,
    /// Middle layer, pursuit and time synchronisation (32)–(46).
    Guidance,
    /// Lower layer, the safety filter (47)–(58), and the loads (4)–(5).
    Safety,
}

/// Told when each stage of [`decide_timed`] finishes. The library never reads a clock; a
/// process shell that wants per-layer latency passes one that does.
pub trait Stopwatch {
    /// Stage `finished` is done (the next one starts now).
    fn lap(&mut self, finished: Layer);
}

/// No timing.
impl Stopwatch for () {
    fn lap(&mut self, _finished: Layer) {}
}

/// Runs the three layers for one tick.
pub fn decide(obs: &Observation, inbox: &[PeerMessage], mem: &mut Memory) -> Decision {
    decide_timed(obs, inbox, mem, &mut ())
}

/// [`decide`], telling `sw` as each stage finishes: the layers of paper Fig. 2 top-down, then
/// the telemetry and the peer message.
pub fn decide_timed<S: Stopwatch + ?Sized>(
    obs: &Observation,
    inbox: &[PeerMessage],
    mem: &mut Memory,
    sw: &mut S,
) -> Decision {
    let mut telemetry = Telemetry::default();
    let message = decide_into(obs, inbox, mem, sw, &mut telemetry);
    Decision {
        u: Vec3::from(telemetry.u),
        telemetry,
        message,
    }
}

/// [`decide_timed`], writing the telemetry row into `telemetry` (every field of it) and
/// returning the peer message; the command is the row's `u`.
pub fn decide_into<S: Stopwatch + ?Sized>(
    obs: &Observation,
    inbox: &[PeerMessage],
    mem: &mut Memory,
    sw: &mut S,
    telemetry: &mut Telemetry,
) -> PeerMessage {
    decide_with(obs, inbox, mem, sw, telemetry).0
}

/// [`decide_into`], also returning the attitude of the own state the decision started from.
fn decide_with<S: Stopwatch + ?Sized>(
    obs: &Observation,
    inbox: &[PeerMessage],
    mem: &mut Memory,
    sw: &mut S,
    telemetry: &mut Telemetry,
) -> (PeerMessage, Attitude) {
    let own = Own::of(&mem.state);
    let alloc = allocate(obs, inbox, &own, mem);
    sw.lap(Layer::Allocation);
    let selection = select(obs, inbox, &own, &alloc, mem);
    let track = selection.and_then(|id| obs.targets.iter().find(|t| t.id == id));
    sw.lap(Layer::Selection);
    let nominal = guide(track, inbox, &own, mem);
    sw.lap(Layer::Guidance);
    let safe = protect(obs, inbox, &own, &nominal, mem);
    sw.lap(Layer::Safety);
    let message = report(
        obs, inbox, &own, &alloc, selection, track, &nominal, &safe, mem, telemetry,
    );
    (message, own.att)
}

/// The own state at the start of the tick, as every layer reads it.
struct Own {
    state: UavState,
    /// The sines and cosines of the state's angles: the velocity, the loads (4)–(5) and the
    /// integration of (1) all start from them.
    att: Attitude,
    pos: Vec3,
    vel: Vec3,
}

impl Own {
    fn of(state: &UavState) -> Own {
        let att = state.attitude();
        Own {
            state: *state,
            att,
            pos: state.pos,
            vel: state.velocity_at(&att),
        }
    }
}

/// What the middle layer commands: the pursuit and time-sync terms and their sum u_nom
/// (46); all zero, and no time-sync step, when no target is selected.
struct Nominal {
    sync: Option<timesync::Sync>,
    u_pn: Vec3,
    u_pp: Vec3,
    u_t: Vec3,
    u_nom: Vec3,
}

/// What the lower layer makes of u_nom: the filter's output and the loads (4)–(5) of the
/// final command.
struct Safe {
    out: SafetyOutput,
    loads: Loads,
}

/// Upper layer, anchors: one tick of the CBBA anchor allocation (21)–(23) on the tables
/// heard ([`Allocator::step`]).
fn allocate(
    obs: &Observation,
    inbox: &[PeerMessage],
    own: &Own,
    mem: &mut Memory,
) -> AllocationStep {
    let sc = &mut mem.scratch;
    sc.target_pos.clear();
    sc.target_pos.extend(obs.targets.iter().map(|t| v3(t.pos)));
    let mut tables: Vec<(u32, &CbbaTables)> = recycle(std::mem::take(&mut sc.tables));
    tables.extend(inbox.iter().map(|m| (m.sender, &m.cbba)));
    let alloc = mem
        .allocator
        .step(obs.t, &own.pos, &sc.target_pos, &tables, &mem.cfg.params);
    sc.tables = recycle(tables);
    alloc
}

/// Upper layer, target: the hawk choice (24)–(31) near the own anchor, against the peers'
/// claims — or the committed target (final approach, or a frozen selection), which
/// overrides it.
fn select(
    obs: &Observation,
    inbox: &[PeerMessage],
    own: &Own,
    alloc: &AllocationStep,
    mem: &mut Memory,
) -> Option<u32> {
    let sc = &mut mem.scratch;
    let p = &mem.cfg.params;
    // A new anchor (e.g. a re-plan over survivors) is a new situation: the selection's
    // hysteresis, which compares targets from the UAV alone, would keep a target near the old
    // anchor until a late switch; let the choice start afresh near the new one.
    let anchor_now = alloc.anchor.map(|a| (a, mem.allocator.n_anchors()));
    let anchor_changed = anchor_now != mem.anchor;
    mem.anchor = anchor_now;
    sc.claims.clear();
    sc.claims
        .extend(inbox.iter().filter(|m| m.target >= 0).map(|m| Claim {
            sender: m.sender,
            target: m.target as u32,
            strength: m.target_claim,
        }));
    let committed = mem
        .target
        .filter(|id| mem.last_t_go < COMMIT_T_GO_S && obs.targets.iter().any(|t| t.id == *id))
        .or(mem
            .frozen
            .filter(|id| obs.targets.iter().any(|t| t.id == *id)));
    let selection = match (committed, alloc.anchor_pos, &alloc.sphere) {
        (Some(id), _, _) => Some(id),
        (None, Some(anchor), Some(sphere)) => {
            select_target_with(
                &SelectionInput {
                    id: mem.cfg.id,
                    pos: own.pos,
                    vel: own.vel,
                    anchor,
                    targets: &obs.targets,
                    d_env: sphere.d_env,
                    claims: &sc.claims,
                    strength: alloc.bid,
                    current: if anchor_changed { None } else { mem.target },
                },
                p,
                &mut sc.selection,
            )
            .target
        }
        _ => None,
    };
    mem.target = selection;
    if p.freeze_selection && alloc.converged && mem.frozen.is_none() {
        mem.frozen = selection;
    }
    selection
}

/// Middle layer: PN+PP pursuit (32)–(39) of the selected target and the time-to-go
/// consensus (40)–(45) over the neighbours' t_go, combined into u_nom (46).
fn guide(track: Option<&Track>, inbox: &[PeerMessage], own: &Own, mem: &mut Memory) -> Nominal {
    let sc = &mut mem.scratch;
    let p = &mem.cfg.params;
    let (pos, vel) = (&own.pos, &own.vel);
    sc.neighbours.clear();
    sc.neighbours.extend(inbox.iter().map(|m| m.t_go));
    let (pur, sync) = match track {
        Some(t) => {
            let (pt, vt) = (v3(t.pos), v3(t.vel));
            let pur = pursuit(pos, vel, &pt, &vt, p);
            let sync = sync_step(
                pos,
                vel,
                &pt,
                &vt,
                &sc.neighbours,
                &mut mem.sync,
                mem.cfg.dt,
                p,
            );
            (Some(pur), Some(sync))
        }
        None => (None, None),
    };
    let u_pn = pur.map_or_else(Vec3::zeros, |x| x.u_pn);
    let u_pp = pur.map_or_else(Vec3::zeros, |x| x.u_pp);
    let u_t = sync.map_or_else(Vec3::zeros, |x| x.u_t);
    let u_nom = nominal(&(u_pn + u_pp), &u_t, vel, p.a_uav_max);
    Nominal {
        sync,
        u_pn,
        u_pp,
        u_t,
        u_nom,
    }
}

/// Lower layer: the safety filter (47)–(58) of u_nom against the nearest observed threat and
/// the peers heard within [`PEER_HOLD_S`], then the loads (4)–(5) of the result.
fn protect(
    obs: &Observation,
    inbox: &[PeerMessage],
    own: &Own,
    nominal: &Nominal,
    mem: &mut Memory,
) -> Safe {
    let sc = &mut mem.scratch;
    let p = &mem.cfg.params;
    let now = obs.t;
    sc.peers.clear();
    for m in inbox {
        let newer = mem
            .heard
            .get(m.sender as usize)
            .is_some_and(|h| h.is_none_or(|(t, _, _)| m.tick >= t));
        if newer && m.sender != mem.cfg.id {
            mem.heard[m.sender as usize] = Some((m.tick, v3(m.pos), v3(m.vel)));
        }
    }
    let dt = mem.cfg.dt;
    sc.peers.extend(
        mem.heard
            .iter()
            .enumerate()
            .filter_map(|(k, h)| h.map(|h| (k as u32, h)))
            .filter_map(|(id, (tick, pos, vel))| {
                // The peer's state was sent at its tick; bring it to now at constant velocity.
                let age = (now - tick as f64 * dt).max(0.0);
                (age <= PEER_HOLD_S).then(|| PeerTrack {
                    id,
                    pos: pos + vel * age,
                    vel,
                })
            }),
    );
    let out = filter_with(
        mem.layer.0,
        &SafetyInput {
            own_pos: &own.pos,
            own_vel: &own.vel,
            u_nom: &nominal.u_nom,
            threats: &obs.threats,
            peers: &sc.peers,
            t_go: nominal.sync.map_or(f64::INFINITY, |x| x.t_go),
        },
        p,
    );
    let loads = dynamics::loads_at(&own.att, &out.u, p.g);
    Safe { out, loads }
}

/// Telemetry and the peer message of the tick: every intermediate of the three layers for
/// `agents.csv`, written into `telemetry`, and what the peers need (own state, t_go, target
/// claim, CBBA tables).
#[allow(clippy::too_many_arguments)]
fn report(
    obs: &Observation,
    inbox: &[PeerMessage],
    own: &Own,
    alloc: &AllocationStep,
    selection: Option<u32>,
    track: Option<&Track>,
    nominal: &Nominal,
    safe: &Safe,
    mem: &mut Memory,
    telemetry: &mut Telemetry,
) -> PeerMessage {
    let sc = &mut mem.scratch;
    let (s, pos, vel) = (&own.state, &own.pos, &own.vel);
    let sync = nominal.sync;
    let (out, loads) = (&safe.out, &safe.loads);
    let u = out.u;
    let t_go = sync.map_or(0.0, |x| x.t_go);
    mem.last_t_go = sync.map_or(f64::INFINITY, |x| x.t_go);
    let t_go_hat = sync.map_or(0.0, |x| x.t_go_hat);
    let anchor = alloc.anchor.map_or(-1, |a| a as i32);
    let target = selection.map_or(-1, |t| t as i32);
    let mut tables = std::mem::take(&mut sc.spare);
    mem.allocator.tables_into(&mut tables);
    let converged = inbox.iter().all(|m| m.cbba.winners == tables.winners);
    // Field by field into the caller's row (a whole new row would be built aside and
    // copied over); destructured so that a new field cannot be forgotten.
    let Telemetry {
        tick: row_tick,
        t: row_t,
        id,
        pos: row_pos,
        vel: row_vel,
        speed,
        chi,
        gamma,
        anchor: row_anchor,
        target: row_target,
        target_pos,
        target_vel,
        anchor_pos,
        u_pn,
        u_pp,
        u_t,
        u_nom,
        u_safe,
        u: row_u,
        n_x,
        n_f,
        mu,
        h,
        psi,
        threat,
        threat_weight,
        peer,
        t_go: row_t_go,
        t_go_hat: row_t_go_hat,
        safety_active,
        threat_active,
        peer_active,
        safety_saturated,
        cbba_converged,
    } = telemetry;
    *row_tick = obs.tick;
    *row_t = obs.t;
    *id = mem.cfg.id;
    *row_pos = arr(pos);
    *row_vel = arr(vel);
    *speed = s.speed;
    *chi = s.chi;
    *gamma = s.gamma;
    *row_anchor = anchor;
    *row_target = target;
    *target_pos = track.map_or([0.0; 3], |t| t.pos);
    *target_vel = track.map_or([0.0; 3], |t| t.vel);
    *anchor_pos = alloc.anchor_pos.map_or([0.0; 3], |p| arr(&p));
    *u_pn = arr(&nominal.u_pn);
    *u_pp = arr(&nominal.u_pp);
    *u_t = arr(&nominal.u_t);
    *u_nom = arr(&nominal.u_nom);
    *u_safe = arr(&out.u_safe);
    *row_u = arr(&u);
    *n_x = loads.n_x;
    *n_f = loads.n_f;
    *mu = loads.mu;
    *h = out.h;
    *psi = out.psi;
    *threat = out.threat.map_or(-1, |t| t as i32);
    *threat_weight = out.threat_weight;
    *peer = out.peer.map_or(-1, |t| t as i32);
    *row_t_go = t_go;
    *row_t_go_hat = t_go_hat;
    *safety_active = out.active;
    *threat_active = out.threat_active;
    *peer_active = out.peer_active;
    *safety_saturated = out.saturated;
    *cbba_converged = converged;
    PeerMessage {
        sender: mem.cfg.id,
        tick: obs.tick,
        pos: arr(pos),
        vel: arr(vel),
        t_go,
        target,
        target_claim: alloc.bid,
        cbba: tables,
    }
}

/// [`decide`], then integrate the own dynamics (1) over dt with the command held.
/// Returns the report for the world and the peer message for the radio.
pub fn tick(
    obs: &Observation,
    inbox: &[PeerMessage],
    mem: &mut Memory,
) -> (AgentReport, PeerMessage) {
    tick_timed(obs, inbox, mem, &mut ())
}

/// [`tick`] with a [`Stopwatch`] over the layers of the decision.
pub fn tick_timed<S: Stopwatch + ?Sized>(
    obs: &Observation,
    inbox: &[PeerMessage],
    mem: &mut Memory,
    sw: &mut S,
) -> (AgentReport, PeerMessage) {
    let mut report = AgentReport::default();
    let message = tick_into(obs, inbox, mem, sw, &mut report);
    (report, message)
}

/// [`tick_timed`], writing the report into `report` (every field of it) and returning the
/// peer message; pass `&mut ()` as `sw` for no timing.
pub fn tick_into<S: Stopwatch + ?Sized>(
    obs: &Observation,
    inbox: &[PeerMessage],
    mem: &mut Memory,
    sw: &mut S,
    report: &mut AgentReport,
) -> PeerMessage {
    let (message, att) = decide_with(obs, inbox, mem, sw, &mut report.telemetry);
    // The decision started from `mem.state` and left it as it was: `att` is its attitude,
    // and the row's loads are those of its command there, with the same g.
    let t = &report.telemetry;
    let u = Vec3::from(t.u);
    let loads = Loads {
        n_x: t.n_x,
        n_f: t.n_f,
        mu: t.mu,
    };
    let flown = Some((&u, &loads));
    mem.state = dynamics::step_at(&mem.state, &att, flown, &u, mem.cfg.dt, &mem.cfg.params);
    report.agent = mem.cfg.id;
    report.tick = obs.tick;
    report.next = StateMsg::from(&mem.state);
    message
}

#[cfg(test)]
mod tests {
    use super::*;
    use hawk_model::msg::Track;

    /// Three agents deciding in place over one report each, kept from tick to tick, fly
    /// exactly what the by-value path flies: [`decide`], then (1) integrated from the state
    /// alone, the report built from the two. Every field of the report is written each tick
    /// (the kept one starts as garbage), and the peer messages go round as on the bus.
    #[test]
    fn tick_into_flies_what_decide_and_step_fly() {
        let n = 3;
        let p = Params::default();
        let cfg = |id| AgentConfig {
            id,
            n_agents: n,
            dt: 0.01,
            params: p.clone(),
            method: SafetyMethod::PROPOSED,
        };
        // One UAV starts climbing beyond the envelope (its start state is clamped).
        let start = [(0.0, 0.1, 0.0), (-400.0, 0.0, 1.55), (300.0, -0.2, -0.1)];
        let mut by_value: Vec<Memory> = (0..n)
            .map(|i| {
                let (y, chi, gamma) = start[i];
                let s = UavState {
                    pos: Vec3::new(0.0, y, -3000.0),
                    speed: 250.0,
                    chi,
                    gamma,
                };
                Memory::new(cfg(i as u32), s)
            })
            .collect();
        let mut in_place = by_value.clone();
        let garbage = Telemetry {
            tick: 77,
            t: f64::NAN,
            n_x: -1.0,
            target: 5,
            safety_active: true,
            ..Telemetry::default()
        };
        let mut reports: Vec<AgentReport> = (0..n)
            .map(|i| AgentReport {
                agent: 9,
                tick: 99,
                telemetry: garbage.clone(),
                next: StateMsg {
                    pos: [1.0; 3],
                    speed: -5.0,
                    chi: 2.0,
                    gamma: 0.5 + i as f64,
                },
            })
            .collect();
        let mut sent: Vec<PeerMessage> = Vec::new();
        let mut acted = 0;
        for k in 0..300u64 {
            let t = k as f64 * 0.01;
            let obs = |agent: u32| Observation {
                tick: k,
                t,
                agent,
                targets: (0..4)
                    .map(|j| Track {
                        id: j,
                        pos: [18_000.0 - 10.0 * t, 900.0 * j as f64 - 1200.0, 0.0],
                        vel: [-10.0, 0.0, 0.0],
                    })
                    .collect(),
                threats: vec![Track {
                    id: 0,
                    pos: [2_500.0 - 300.0 * t, 50.0, -3000.0],
                    vel: [-300.0, 0.0, 0.0],
                }],
            };
            let mut next_sent = Vec::new();
            for i in 0..n {
                let o = obs(i as u32);
                let inbox: Vec<PeerMessage> = sent
                    .iter()
                    .filter(|m| m.sender != i as u32)
                    .cloned()
                    .collect();
                let mem = &mut by_value[i];
                let d = decide(&o, &inbox, mem);
                mem.state = dynamics::step(&mem.state, &d.u, mem.cfg.dt, &mem.cfg.params);
                let want = AgentReport {
                    agent: i as u32,
                    tick: k,
                    telemetry: d.telemetry,
                    next: StateMsg::from(&mem.state),
                };
                let msg = tick_into(&o, &inbox, &mut in_place[i], &mut (), &mut reports[i]);
                assert_eq!(format!("{:?}", reports[i]), format!("{want:?}"), "tick {k}");
                assert_eq!(format!("{msg:?}"), format!("{:?}", d.message), "tick {k}");
                acted += usize::from(reports[i].telemetry.safety_active);
                let (r, m) = tick(&o, &inbox, &mut in_place[i].clone());
                assert_eq!(r.tick, k);
                assert_eq!(m.tick, k);
                next_sent.push(d.message);
                in_place[i].recycle(msg);
            }
            sent = next_sent;
        }
        // The run did exercise the layers: targets chosen, the safety filter acting.
        assert!(reports.iter().all(|r| r.telemetry.target >= 0));
        assert!(acted > 0);
    }

    #[test]
    fn recycle_keeps_the_allocation_of_a_vector_of_borrows() {
        let x = 1.0_f64;
        let mut v: Vec<(u32, &f64)> = Vec::with_capacity(8);
        v.push((3, &x));
        let ptr = v.as_ptr() as usize;
        let words: Vec<(u32, usize)> = recycle(v);
        assert!(words.is_empty());
        assert_eq!(words.capacity(), 8);
        let back: Vec<(u32, &f64)> = recycle(words);
        assert_eq!(back.as_ptr() as usize, ptr);
    }
}
