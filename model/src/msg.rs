//! The messages the processes exchange, as plain data.
//!
//! These are values, not a wire format: bus/ encodes them (and rejects malformed bytes). The
//! agent and world libraries use them without ever seeing a transport. Vectors are plain
//! `[f64; 3]` in the z-down inertial frame. "None" is encoded as `-1` in id fields so that a
//! row of telemetry is a fixed set of numbers (never agent 0 — docs/cbba.md).

use serde::{Deserialize, Serialize};

/// Protocol version every process of a run must agree on.
pub const PROTOCOL_VERSION: u32 = 8;

/// One tracked object (target or threat) as an agent observes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Target or threat id: its index in the scenario's list, fixed for the run.
    pub id: u32,
    /// Position (m, inertial z-down frame).
    pub pos: [f64; 3],
    /// Velocity (m/s, inertial z-down frame).
    pub vel: [f64; 3],
}

/// What the world tells agent `agent` at tick `tick` (step 1 of a tick, ARCHITECTURE.md).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Tick index k, counted from 0.
    pub tick: u64,
    /// Simulation time t = tick · dt (s).
    pub t: f64,
    /// The agent (UAV id) the observation is for.
    pub agent: u32,
    /// Every live target (target tracks go to every agent).
    pub targets: Vec<Track>,
    /// Only the threats within the UAV's detection range D_det,uav.
    pub threats: Vec<Track>,
}

/// What the world publishes to one agent at one tick.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentTick {
    /// What the agent observes at this tick.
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
    /// The sending agent's id.
    pub sender: u32,
    /// Tick at which it was sent.
    pub tick: u64,
    /// The sender's position (m, z-down) at the start of `tick`.
    pub pos: [f64; 3],
    /// The sender's velocity (m/s, z-down) at the start of `tick`.
    pub vel: [f64; 3],
    /// The sender's time-to-go (40) (s), already bounded (finite).
    pub t_go: f64,
    /// Target the sender pursues, or −1.
    pub target: i32,
    /// The sender's claim strength for that target (its winning anchor bid); higher wins.
    pub target_claim: f64,
    /// The sender's CBBA tables after this tick's auction round (docs/cbba.md).
    pub cbba: CbbaTables,
}

/// Everything an agent logs for one tick: the state at the start of the tick and every
/// intermediate of the command computed from it. One row of `agents.csv`.
///
/// When `threat` is −1 (no threat within D_det,uav) `h` and `psi` are 0 and carry no meaning.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Telemetry {
    /// Tick index k.
    pub tick: u64,
    /// Simulation time t = k·dt (s).
    pub t: f64,
    /// The UAV (agent id).
    pub id: u32,
    /// Position p_i (m, z-down) at the start of the tick.
    pub pos: [f64; 3],
    /// Velocity v_i (m/s, z-down) at the start of the tick, from (1).
    pub vel: [f64; 3],
    /// Speed V (m/s) of (1).
    pub speed: f64,
    /// Heading χ (rad) of (1), from +x toward +y.
    pub chi: f64,
    /// Flight-path angle γ (rad) of (1), positive climbing.
    pub gamma: f64,
    /// Won anchor index, or −1.
    pub anchor: i32,
    /// Selected target id, or −1.
    pub target: i32,
    /// The selected target as the agent observed it (zeros when none).
    pub target_pos: [f64; 3],
    /// The selected target's observed velocity (m/s; zeros when none).
    pub target_vel: [f64; 3],
    /// Position of the won anchor p_env,m on the task sphere (21)–(22) as the agent derived it
    /// this tick (m, z-down; zeros when `anchor` is −1). Not in `agents.csv` (whose columns
    /// are fixed); `hawk run --rerun` writes it to `anchors.csv` for the viewer.
    pub anchor_pos: [f64; 3],
    /// PN pursuit term u_PN (m/s²), eq. (36) with the gain of (39).
    pub u_pn: [f64; 3],
    /// PP pursuit term u_PP (m/s²), eq. (37) with the gain of (39).
    pub u_pp: [f64; 3],
    /// Time-synchronisation term u_t (m/s²), eq. (45), along the velocity.
    pub u_t: [f64; 3],
    /// Nominal command u_nom (m/s²), eq. (46), within a_uav,max.
    pub u_nom: [f64; 3],
    /// Everything the safety layer added, u − u_nom (m/s²); the u_safe of (57)–(58).
    pub u_safe: [f64; 3],
    /// The command flown, u (m/s²) of (58), ‖u‖ ≤ a_uav,max: the virtual control of (2).
    pub u: [f64; 3],
    /// Tangential load n_x (g) that flies `u`, from (4)–(5).
    pub n_x: f64,
    /// Normal load n_f (g) that flies `u`, from (4)–(5).
    pub n_f: f64,
    /// Bank angle μ (rad) that flies `u`, from (4)–(5).
    pub mu: f64,
    /// h of the threat barrier the method enforces (VO-CBF (47) or the distance CBF; for
    /// `none` and `apf` the proposed (47) as a diagnostic).
    pub h: f64,
    /// ψ of that barrier, (57), at the reference command u_ref (u_nom; for `apf` with its
    /// repulsion added): negative when the constraint has to correct it.
    pub psi: f64,
    /// Id of the threat the safety filter considered (nearest within D_det,uav), or −1.
    pub threat: i32,
    /// Weight of the worst-case threat term in the threat constraint: 1 for `proposed`, the
    /// reachability weight for `vo-cbf-horizon`, 0 otherwise.
    pub threat_weight: f64,
    /// Id of the peer whose UAV–UAV constraint the safety filter enforced, or −1.
    pub peer: i32,
    /// Own time-to-go t_go,i (s), eq. (40), bounded (finite).
    pub t_go: f64,
    /// Desired time-to-go t̂_go,i (s), eq. (41): the mean over the own and the neighbours' t_go.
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
            self.anchor_pos,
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
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StateMsg {
    /// Position (m, z-down).
    pub pos: [f64; 3],
    /// Speed V (m/s).
    pub speed: f64,
    /// Heading χ (rad), from +x toward +y.
    pub chi: f64,
    /// Flight-path angle γ (rad), positive climbing.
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct AgentReport {
    /// The reporting agent (UAV id).
    pub agent: u32,
    /// The tick decided.
    pub tick: u64,
    /// The tick's telemetry row (state at the start of the tick, every intermediate).
    pub telemetry: Telemetry,
    /// The UAV's state at the start of tick + 1, after one step of (1) over dt.
    pub next: StateMsg,
}

/// Kind of a ground-truth object in `world.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ObjectKind {
    /// A target: a straight line at constant velocity (Table 1).
    Target,
    /// A threat of the interception model (7)–(12).
    Threat,
}

/// One row of `world.csv`: a target or threat at the start of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorldRow {
    /// Tick index k.
    pub tick: u64,
    /// Simulation time t = k·dt (s).
    pub t: f64,
    /// Target or threat.
    pub kind: ObjectKind,
    /// Index of the object in its kind's list.
    pub id: u32,
    /// Position (m, z-down).
    pub pos: [f64; 3],
    /// Velocity (m/s, z-down).
    pub vel: [f64; 3],
    /// False once a threat is expended (it killed a UAV); targets are never removed.
    pub alive: bool,
}

/// A latency distribution as the summary reports it: percentiles and maximum in
/// microseconds, over `count` samples (all zero when there are none).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LatencyStats {
    /// Number of samples.
    pub count: u64,
    /// Median (µs).
    pub p50: f64,
    /// 90th percentile (µs).
    pub p90: f64,
    /// 99th percentile (µs).
    pub p99: f64,
    /// 99.9th percentile (µs).
    pub p999: f64,
    /// Largest sample (µs).
    pub max: f64,
}

/// One agent's timings of its decisions over the run, layer by layer: what its
/// [`AgentFinal`] carries to the world and what `summary.json` reports of it (its
/// `latency.agents[]`, flattened there beside the agent's id).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DecisionLatency {
    /// Upper layer, CBBA allocation, (21)–(23).
    pub allocation: LatencyStats,
    /// Upper layer, target selection, (24)–(31).
    pub selection: LatencyStats,
    /// Middle layer, pursuit + time synchronisation: PN+PP and the time-to-go consensus,
    /// (32)–(46).
    pub guidance: LatencyStats,
    /// Lower layer, the safety filter of the method, (47)–(58) for the proposed one.
    pub safety: LatencyStats,
    /// The whole decision with the integration of the own dynamics (wall clock: what the
    /// swarm waits for, preemption included; on a loaded machine an agent descheduled
    /// mid-decide shows here).
    pub decide: LatencyStats,
    /// The same decisions in the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`): what the code
    /// costs, free of the time the agent spent descheduled. One sample per `decide` sample
    /// (`count` equal, each at most its wall-clock sample), or none (`count` 0) where the OS
    /// has no such clock.
    pub decide_cpu: LatencyStats,
    /// From the observation in hand to the state published.
    pub observe_to_publish: LatencyStats,
}

/// What an agent process sends the world once, after its last tick: its own timings of every
/// tick and what its transport saw. The timings are a nested struct, which the codec's
/// bincode lays out exactly as the same fields written inline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentFinal {
    /// The reporting agent (UAV id).
    pub agent: u32,
    /// Its decisions' timings.
    pub timings: DecisionLatency,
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
    /// The CPU time of the agent's process over the ticks it served, if the OS told: how a
    /// world meters an agent on another host, whose process it cannot read.
    pub cpu: Option<ProcessCpu>,
}

/// CPU time of a process, every thread of it, over a number of ticks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProcessCpu {
    /// Nanoseconds of CPU time (user and system).
    pub ns: u64,
    /// Ticks served over that time.
    pub ticks: u64,
}
