//! The messages the processes exchange, as plain data.
//!
//! These are values, not a wire format: bus/ encodes them (and rejects malformed bytes). The
//! agent and world libraries use them without ever seeing a transport. Vectors are plain
//! `[f64; 3]` in the z-down inertial frame. "None" is encoded as `-1` in id fields so that a
//! row of telemetry is a fixed set of numbers (never agent 0 — docs/cbba.md).

use serde::{Deserialize, Serialize};

/// Protocol version every process of a run must agree on.
pub const PROTOCOL_VERSION: u32 = 5;

/// One tracked object (target or threat) as an agent observes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Track {
    pub id: u32,
    pub pos: [f64; 3],
    pub vel: [f64; 3],
}

/// What the world tells agent `agent` at tick `tick` (step 1 of a tick, ARCHITECTURE.md).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    pub tick: u64,
    /// Simulation time t = tick · dt (s).
    pub t: f64,
    pub agent: u32,
    /// Every live target (target tracks go to every agent).
    pub targets: Vec<Track>,
    /// Only the threats within the UAV's detection range D_det,uav.
    pub threats: Vec<Track>,
}

/// What the world publishes to one agent at one tick.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentTick {
    pub observation: Observation,
    /// Senders whose peer message of the previous tick reach this agent (ascending ids).
    pub deliver_from: Vec<u32>,
    /// Delayed peer messages that reach this agent at this tick: (sender, tick it was sent at),
    /// each sent before the previous tick, sorted by sender then tick.
    #[serde(default)]
    pub late: Vec<(u32, u64)>,
    /// The world asks the agent to stop after this tick (end of run).
    pub stop: bool,
}

/// CBBA tables of one agent (Choi, Brunet & How 2009), one entry per task (anchor) and one
/// timestamp per agent.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CbbaTables {
    /// Re-plan generation: bumped when the allocation re-opens; a newer generation wins.
    pub generation: u32,
    /// z_ij: the agent i believes wins task j, or −1 for none.
    pub winners: Vec<i32>,
    /// y_ij: that winning bid (0 when none).
    pub bids: Vec<f64>,
    /// s_ik: time (s) of the latest information i has from agent k (directly or relayed).
    pub stamps: Vec<f64>,
}

/// The peer message an agent broadcasts to the agents in radio range (its CBBA tables, t_go,
/// own state, target claim).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PeerMessage {
    pub sender: u32,
    /// Tick at which it was sent.
    pub tick: u64,
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    /// The sender's time-to-go (40) (s), already bounded (finite).
    pub t_go: f64,
    /// Target the sender pursues, or −1.
    pub target: i32,
    /// The sender's claim strength for that target (its winning anchor bid); higher wins.
    pub target_claim: f64,
    pub cbba: CbbaTables,
}

/// Everything an agent logs for one tick: the state at the start of the tick and every
/// intermediate of the command computed from it. One row of `agents.csv`.
///
/// When `threat` is −1 (no threat within D_det,uav) `h` and `psi` are 0 and carry no meaning.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Telemetry {
    pub tick: u64,
    pub t: f64,
    pub id: u32,
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub speed: f64,
    pub chi: f64,
    pub gamma: f64,
    /// Won anchor index, or −1.
    pub anchor: i32,
    /// Selected target id, or −1.
    pub target: i32,
    /// The selected target as the agent observed it (zeros when none).
    pub target_pos: [f64; 3],
    pub target_vel: [f64; 3],
    pub u_pn: [f64; 3],
    pub u_pp: [f64; 3],
    pub u_t: [f64; 3],
    pub u_nom: [f64; 3],
    pub u_safe: [f64; 3],
    pub u: [f64; 3],
    pub n_x: f64,
    pub n_f: f64,
    pub mu: f64,
    pub h: f64,
    pub psi: f64,
    /// Id of the threat the safety filter considered (nearest within D_det,uav), or −1.
    pub threat: i32,
    /// Weight of the worst-case threat term in the threat constraint: 1 for `proposed`, the
    /// reachability weight for `vo-cbf-horizon`, 0 otherwise.
    pub threat_weight: f64,
    /// Id of the peer whose UAV–UAV constraint the safety filter enforced, or −1.
    pub peer: i32,
    pub t_go: f64,
    pub t_go_hat: f64,
    /// The safety filter changed u_nom this tick.
    pub safety_active: bool,
    /// The threat constraint (or the APF) shaped the command.
    pub threat_active: bool,
    /// The peer constraint shaped the command.
    pub peer_active: bool,
    /// The safety correction was cut by ‖u‖ ≤ a_max (the constraint may not hold).
    pub safety_saturated: bool,
    /// The agent's CBBA tables agree with every table it heard this tick.
    pub cbba_converged: bool,
}

impl Telemetry {
    /// Every number of the row is finite (what the no-NaN guarantees of hawk promise).
    pub fn all_finite(&self) -> bool {
        let vectors = [
            self.pos,
            self.vel,
            self.target_pos,
            self.target_vel,
            self.u_pn,
            self.u_pp,
            self.u_t,
            self.u_nom,
            self.u_safe,
            self.u,
        ];
        let scalars = [
            self.t,
            self.speed,
            self.chi,
            self.gamma,
            self.n_x,
            self.n_f,
            self.mu,
            self.h,
            self.psi,
            self.t_go,
            self.t_go_hat,
            self.threat_weight,
        ];
        vectors
            .iter()
            .flatten()
            .chain(scalars.iter())
            .all(|x| x.is_finite())
    }
}

/// Kinematic state of a UAV as it goes on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateMsg {
    pub pos: [f64; 3],
    pub speed: f64,
    pub chi: f64,
    pub gamma: f64,
}

impl From<&crate::state::UavState> for StateMsg {
    fn from(s: &crate::state::UavState) -> Self {
        StateMsg {
            pos: crate::frame::arr(&s.pos),
            speed: s.speed,
            chi: s.chi,
            gamma: s.gamma,
        }
    }
}

impl From<&StateMsg> for crate::state::UavState {
    fn from(s: &StateMsg) -> Self {
        crate::state::UavState {
            pos: crate::frame::v3(s.pos),
            speed: s.speed,
            chi: s.chi,
            gamma: s.gamma,
        }
    }
}

/// What an agent sends the world after deciding tick `tick` (step 2 of a tick, ARCHITECTURE.md):
/// its telemetry for the tick and its state after integrating its own dynamics over dt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentReport {
    pub agent: u32,
    pub tick: u64,
    pub telemetry: Telemetry,
    pub next: StateMsg,
}

/// Kind of a ground-truth object in `world.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ObjectKind {
    Target,
    Threat,
}

/// One row of `world.csv`: a target or threat at the start of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorldRow {
    pub tick: u64,
    pub t: f64,
    pub kind: ObjectKind,
    pub id: u32,
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub alive: bool,
}

/// A latency distribution as the summary reports it: percentiles and maximum in
/// microseconds, over `count` samples (all zero when there are none).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LatencyStats {
    pub count: u64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

/// What an agent process sends the world once, after its last tick (protocol 4: protocol 2
/// plus `decide_cpu` (3) and `lost_wakeups` (4)): its own timings of every tick and what its
/// transport saw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentFinal {
    pub agent: u32,
    /// Upper layer, CBBA allocation.
    pub allocation: LatencyStats,
    /// Upper layer, target selection.
    pub selection: LatencyStats,
    /// Middle layer, pursuit + time synchronisation.
    pub guidance: LatencyStats,
    /// Lower layer, the safety filter.
    pub safety: LatencyStats,
    /// The whole decision with the integration of the own dynamics (wall clock: what the
    /// swarm waits for, preemption included).
    pub decide: LatencyStats,
    /// The same decisions in the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`): what the code
    /// costs, free of the time the agent spent descheduled. One sample per `decide` sample
    /// (`count` equal), or none (`count` 0) where the OS has no such clock.
    pub decide_cpu: LatencyStats,
    /// From the observation in hand to the state published.
    pub observe_to_publish: LatencyStats,
    /// Frames rejected by cause (cause names are short ASCII labels).
    pub rejected: Vec<(String, u64)>,
    /// Ticks skipped because a newer one was waiting.
    pub skipped_ticks: u64,
    /// Peer messages listed for delivery that had not arrived.
    pub missing_peers: u64,
    /// Ticks the agent found only by re-checking, not by the world's wake-up (a lost
    /// notification, see `hawk_bus::ipc::RECHECK`).
    pub lost_wakeups: u64,
    /// Peak resident set size of the agent's process (KiB), if the OS told.
    pub peak_rss_kib: Option<u64>,
}
