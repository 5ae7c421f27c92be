//! Re-planning of the anchor allocation: the CBBA auction (`super::cbba`) that every agent
//! runs every tick, wrapped in *rounds* that hold their result and re-open only when the
//! situation materially changed. [`Allocator::step`] is the one call per tick: task sphere
//! and anchors (21)–(22), scores (23), one CBBA consensus and bundle building per message
//! exchange, and the anchor to fly for.
//!
//! The paper calls the allocation online but gives no re-planning rule (docs/errata.md,
//! (21)–(23)). CBBA converges only for static scores (docs/cbba.md), and (23) changes every
//! tick (targets and UAVs move), so bidding on live scores would keep re-auctioning and could
//! chatter between anchors. Instead an auction *round* freezes this agent's scores when it
//! opens, runs CBBA to agreement and then HOLDS the result. A round re-opens only on a
//! material change:
//! - a peer is newly heard, or lost: no news of it (directly or relayed through the CBBA time
//!   stamps) for [`ReplanConfig::t_loss`] seconds;
//! - the number of targets changed (a capture, a new track);
//! - the sphere changed size: D_task changed by more than [`ReplanConfig::sphere_shift`]·D_task
//!   (at least [`MIN_SPHERE_SHIFT`]) since the round opened. Anchors are fixed in direction
//!   (see [`anchor_points`]) and follow the sphere's centre, so an anchor index keeps meaning
//!   the same sector while the group translates; a drifting centre is not a material change.
//!
//! A round opened by a material change has as many anchors as agents this agent believes
//! alive: itself, every agent with news within T_loss, and every agent never heard of at all
//! (presumed alive: at the start nobody has been heard, and a peer that was never in range is
//! no evidence of a loss). So when agent k dies, every survivor sees k's news age past T_loss
//! at the same instant — the news times are the stamps, identical whether heard directly or
//! relayed — and re-opens with N − 1 anchors on an (N − 1)-point sphere; when k comes back, the
//! peers hear it again and re-open with N.
//!
//! Re-opening bumps [`CbbaTables::generation`]. A table from an older generation is ignored
//! (its claims may name dead agents or stale scores); a newer one makes this agent reset its
//! own tables to that generation, open a round with fresh scores, then process it. Two agents
//! that re-open independently both land on "own generation + 1", so they rarely diverge, and
//! the newest generation floods the graph in one diameter of rounds. An agent that adopts a
//! newer generation takes its anchor count. Two agents that re-open into the same generation
//! with different anchor counts (their views of who is alive differed at that instant) cannot
//! read each other's tables; both then take the larger count, which is the same rule on both
//! sides, so they agree again within the generation.
//!
//! Hysteresis: when a round opens, the anchor this agent held in the previous round scores
//! (1 + [`ReplanConfig::hold_bonus`]) times its value, so a re-plan only moves a UAV when
//! another anchor is clearly better. When the anchor count changed (a re-plan over survivors),
//! indices mean other points, so the bonus goes to the new anchor nearest to the old one's
//! point instead: a UAV keeps its sector of the sphere where it can.

use hawk_model::msg::CbbaTables;
use hawk_model::{Params, Vec3};

use super::cbba::{Cbba, NEVER};
use super::sphere::{
    anchor_dir, anchor_on, anchor_points, anchor_score, task_sphere_with, SphereOrder, TaskSphere,
};

/// Default T_loss (s): a peer with no news for this long is taken as lost. Long against a
/// tick (0.01 s) and the relay delay of a diameter of hops, short against a run (~60 s).
pub const T_LOSS_DEFAULT: f64 = 2.0;

/// Default sphere move (fraction of D_task) that re-opens the auction. Targets at 10 m/s move
/// a 2 km sphere by a quarter of its radius in ~50 s: about one re-plan per run.
pub const SPHERE_SHIFT_DEFAULT: f64 = 0.25;

/// Floor (m) on the sphere move that re-opens the auction, for a degenerate sphere (one target
/// and D_bound = 0) whose radius is zero.
pub const MIN_SPHERE_SHIFT: f64 = 1.0;

/// Default score bonus of the anchor held in the previous round.
pub const HOLD_BONUS_DEFAULT: f64 = 0.1;

/// Tuning of the re-planning rule (none of it is in the paper).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplanConfig {
    /// T_loss (s).
    pub t_loss: f64,
    /// Sphere move that re-opens, as a fraction of D_task.
    pub sphere_shift: f64,
    /// Relative score bonus of the previously held anchor.
    pub hold_bonus: f64,
}

impl Default for ReplanConfig {
    fn default() -> Self {
        ReplanConfig {
            t_loss: T_LOSS_DEFAULT,
            sphere_shift: SPHERE_SHIFT_DEFAULT,
            hold_bonus: HOLD_BONUS_DEFAULT,
        }
    }
}

/// What the allocation decided this tick.
#[derive(Debug, Clone, PartialEq)]
pub struct AllocationStep {
    /// The anchor to fly for: the one won in the last locally converged state of the auction
    /// (held while a re-opened round is still being settled, so the UAV does not follow the
    /// transient bids), or, before any convergence, the tentative one.
    pub anchor: Option<usize>,
    /// Its position on the *current* sphere (it follows the moving targets).
    pub anchor_pos: Option<Vec3>,
    /// Own winning bid on that anchor (0 when none).
    pub bid: f64,
    /// Local convergence: this round did not re-open this tick and the own tables agree with
    /// every table heard this tick (vacuously true with no one in range).
    pub converged: bool,
    /// The current task sphere (None without targets).
    pub sphere: Option<TaskSphere>,
}

/// What a round was opened on.
#[derive(Debug, Clone, PartialEq)]
struct Snapshot {
    alive: Vec<bool>,
    n_targets: usize,
    sphere: Option<TaskSphere>,
}

/// One agent's anchor allocator: CBBA in rounds, re-opened on a material change.
#[derive(Debug, Clone)]
pub struct Allocator {
    id: u32,
    n_agents: usize,
    cfg: ReplanConfig,
    cbba: Cbba,
    /// Latest time of any news of each agent, from any generation.
    last_news: Vec<f64>,
    /// None until the first round opens.
    snapshot: Option<Snapshot>,
    /// Own scores, frozen when the round opened.
    scores: Vec<f64>,
    /// The task sphere's summation order of the last tick, re-sorted each tick (no allocation).
    order: SphereOrder,
    /// Scratch for this tick's liveness vector (compared with the snapshot's).
    alive_now: Vec<bool>,
    /// Set by [`Allocator::set_agents`]: re-open with this many anchors at the next step.
    pending: Option<usize>,
    reopens: u64,
    /// (anchor, bid) at the last locally converged step.
    settled: Option<(Option<usize>, f64)>,
    /// (N, m, direction) of the anchor flown for last tick: its direction depends on (N, m)
    /// alone, and it rarely changes, so its sine and cosine are not taken again every tick.
    dir: Option<(usize, usize, Vec3)>,
}

impl Allocator {
    /// Allocator of agent `id` among `n_agents` (ids 0..n_agents), with N = n_agents anchors
    /// and the default [`ReplanConfig`].
    pub fn new(id: u32, n_agents: usize) -> Allocator {
        Allocator::with_config(id, n_agents, ReplanConfig::default())
    }

    /// [`Allocator::new`] with explicit re-planning tuning.
    pub fn with_config(id: u32, n_agents: usize, cfg: ReplanConfig) -> Allocator {
        let cbba = Cbba::new(id, n_agents, n_agents.max(id as usize + 1));
        let n_agents = cbba.n_agents();
        Allocator {
            id,
            n_agents,
            cfg,
            cbba,
            last_news: vec![NEVER; n_agents],
            snapshot: None,
            scores: Vec::new(),
            order: SphereOrder::default(),
            alive_now: Vec::new(),
            pending: None,
            reopens: 0,
            settled: None,
            dir: None,
        }
    }

    /// Explicit re-plan over a given set of agents: the number of anchors becomes the number
    /// of distinct valid ids in `alive` (at least 1), and if that changed the auction re-opens
    /// with a new generation at the next step. Peers that have not been told adopt the anchor
    /// count of the newer generation when they hear it. A later material change re-opens with
    /// the count of agents believed alive again.
    pub fn set_agents(&mut self, alive: &[u32]) {
        let mut ids: Vec<u32> = alive
            .iter()
            .copied()
            .filter(|&k| (k as usize) < self.n_agents)
            .collect();
        ids.sort_unstable();
        ids.dedup();
        let n = ids.len().max(1);
        self.pending = (n != self.cbba.n_tasks()).then_some(n);
    }

    /// The tables to broadcast after [`Allocator::step`].
    pub fn tables(&self) -> CbbaTables {
        self.cbba.tables()
    }

    /// [`Allocator::tables`] into `out`, reusing its vectors.
    pub fn tables_into(&self, out: &mut CbbaTables) {
        self.cbba.tables_into(out)
    }

    /// The CBBA state (for telemetry and tests).
    pub fn cbba(&self) -> &Cbba {
        &self.cbba
    }

    /// Current generation.
    pub fn generation(&self) -> u32 {
        self.cbba.generation()
    }

    /// Number of anchors (tasks) of the current round.
    pub fn n_anchors(&self) -> usize {
        self.cbba.n_tasks()
    }

    /// How many agents this agent believes alive at `now`: itself, those with news within
    /// T_loss, and those never heard of.
    pub fn believed_alive(&self, now: f64) -> usize {
        let me = self.id as usize;
        self.last_news
            .iter()
            .enumerate()
            .filter(|&(k, &s)| k == me || s == NEVER || now - s <= self.cfg.t_loss)
            .count()
    }

    /// How many rounds this agent has opened (its own re-opens and adoptions).
    pub fn reopens(&self) -> u64 {
        self.reopens
    }

    /// One tick: liveness bookkeeping, adoption of a newer generation, one CBBA consensus on
    /// the tables heard, re-open on a material change, one bundle building with the frozen
    /// scores. `inbox` holds the tables the peers broadcast last tick (only those delivered).
    pub fn step(
        &mut self,
        now: f64,
        own_pos: &Vec3,
        targets: &[Vec3],
        inbox: &[(u32, &CbbaTables)],
        p: &Params,
    ) -> AllocationStep {
        let sphere = task_sphere_with(targets, p.D_bound, &mut self.order);
        self.hear(now, inbox);

        let held = self.cbba.assigned().map(|m| (m, self.cbba.n_tasks()));
        let mut opened = self.snapshot.is_none();
        if let Some((g, n)) = self.newest(inbox) {
            self.cbba.reset(g, n);
            opened = true;
        } else if let Some(n) = self.wider_same_generation(inbox) {
            self.cbba.reset(self.cbba.generation(), n);
            opened = true;
        }

        self.cbba.consensus(now, inbox);

        let mut alive = std::mem::take(&mut self.alive_now);
        self.alive_into(now, &mut alive);
        if !opened
            && (self.pending.is_some() || self.material_change(&alive, targets.len(), &sphere))
        {
            let g = self.cbba.generation().saturating_add(1);
            let n = self
                .pending
                .unwrap_or_else(|| self.believed_alive(now).max(1));
            self.cbba.reset(g, n);
            opened = true;
        }
        if opened {
            self.pending = None;
            self.reopens += 1;
            self.snapshot = Some(Snapshot {
                alive: alive.clone(),
                n_targets: targets.len(),
                sphere,
            });
            self.scores = self.freeze_scores(own_pos, targets, &sphere, held, p);
        }

        self.alive_now = alive;
        self.cbba.build_bundle(&self.scores);

        let heard = inbox.iter().filter(|(k, _)| *k != self.id).map(|&(_, t)| t);
        let converged = !opened && self.cbba.agrees_with(heard);
        if converged {
            self.settled = Some((self.cbba.assigned(), self.cbba.winning_bid()));
        }
        let n_tasks = self.cbba.n_tasks();
        let (anchor, bid) = match self.settled {
            Some((Some(m), b)) if m < n_tasks => (Some(m), b),
            Some((None, _)) => (None, 0.0),
            _ => (self.cbba.assigned(), self.cbba.winning_bid()),
        };
        let anchor_pos = match (anchor, &sphere) {
            (Some(m), Some(s)) => self.anchor_dir(n_tasks, m).map(|d| anchor_on(s, &d)),
            _ => None,
        };
        AllocationStep {
            anchor,
            anchor_pos,
            bid,
            converged,
            sphere,
        }
    }

    /// [`anchor_dir`]`(n, m)`, kept from the last call with the same (n, m).
    fn anchor_dir(&mut self, n: usize, m: usize) -> Option<Vec3> {
        match self.dir {
            Some((kn, km, d)) if (kn, km) == (n, m) => Some(d),
            _ => {
                let d = anchor_dir(n, m)?;
                self.dir = Some((n, m, d));
                Some(d)
            }
        }
    }

    /// News of a peer: a direct message (any generation) is news now; a relayed stamp is news
    /// as of that stamp (never later than now).
    fn hear(&mut self, now: f64, inbox: &[(u32, &CbbaTables)]) {
        for &(k, t) in inbox {
            let k = k as usize;
            if k >= self.n_agents || k == self.id as usize {
                continue;
            }
            self.last_news[k] = self.last_news[k].max(now);
            if t.stamps.len() == self.n_agents {
                // A select, not a conditional store (as in the stamps' merge of the consensus).
                for (last, &s) in self.last_news.iter_mut().zip(&t.stamps) {
                    *last = if s.is_finite() && s > *last {
                        s.min(now)
                    } else {
                        *last
                    };
                }
            }
        }
        let me = self.id as usize;
        self.last_news[me] = self.last_news[me].max(now);
    }

    /// The newest generation heard, if newer than ours, with its anchor count (from a table of
    /// plausible shape: 1..=n_agents anchors).
    fn newest(&self, inbox: &[(u32, &CbbaTables)]) -> Option<(u32, usize)> {
        inbox
            .iter()
            .filter(|(k, t)| {
                (*k as usize) < self.n_agents
                    && *k != self.id
                    && t.generation > self.cbba.generation()
                    && (1..=self.n_agents).contains(&t.winners.len())
            })
            .map(|(_, t)| (t.generation, t.winners.len()))
            .max_by_key(|&(g, _)| g)
    }

    /// A table of our own generation with more anchors than ours (see the module docs).
    fn wider_same_generation(&self, inbox: &[(u32, &CbbaTables)]) -> Option<usize> {
        let g = self.cbba.generation();
        inbox
            .iter()
            .filter(|(k, t)| {
                (*k as usize) < self.n_agents
                    && *k != self.id
                    && t.generation == g
                    && t.winners.len() > self.cbba.n_tasks()
                    && t.winners.len() <= self.n_agents
            })
            .map(|(_, t)| t.winners.len())
            .max()
    }

    fn alive_into(&self, now: f64, out: &mut Vec<bool>) {
        let me = self.id as usize;
        out.clear();
        out.extend(
            self.last_news
                .iter()
                .enumerate()
                .map(|(k, &s)| k == me || (s != NEVER && now - s <= self.cfg.t_loss)),
        );
    }

    fn material_change(
        &self,
        alive: &[bool],
        n_targets: usize,
        sphere: &Option<TaskSphere>,
    ) -> bool {
        let Some(snap) = &self.snapshot else {
            return true;
        };
        if snap.alive != alive || snap.n_targets != n_targets {
            return true;
        }
        match (&snap.sphere, sphere) {
            (Some(a), Some(b)) => {
                let limit = (self.cfg.sphere_shift * a.d_task).max(MIN_SPHERE_SHIFT);
                // The anchors are fixed in direction and ride with the sphere, so a pure
                // translation of the target group (10 m/s for the paper's targets) keeps every
                // anchor's meaning; only a change of the group's size re-opens. Re-opening on
                // the centre's drift re-planned paper-4.1 ~50 s in, seconds before arrival.
                (a.d_task - b.d_task).abs() > limit
            }
            (None, None) => false,
            _ => true,
        }
    }

    fn freeze_scores(
        &self,
        own_pos: &Vec3,
        targets: &[Vec3],
        sphere: &Option<TaskSphere>,
        held: Option<(usize, usize)>,
        p: &Params,
    ) -> Vec<f64> {
        let n = self.cbba.n_tasks();
        let Some(s) = sphere else {
            return vec![0.0; n];
        };
        let anchors = anchor_points(s, n);
        // The held anchor's counterpart in this round: itself when the count is unchanged,
        // else the nearest new anchor to its point on the current sphere.
        let kept = held.and_then(|(m, n_old)| {
            if n_old == n {
                return Some(m);
            }
            let old = *anchor_points(s, n_old).get(m)?;
            anchors
                .iter()
                .enumerate()
                .min_by(|(_, a), (_, b)| (*a - old).norm().total_cmp(&(*b - old).norm()))
                .map(|(j, _)| j)
        });
        anchors
            .iter()
            .enumerate()
            .map(|(m, a)| {
                let b = anchor_score(own_pos, a, targets, s.d_env, p.K_bid);
                if kept == Some(m) {
                    b * (1.0 + self.cfg.hold_bonus.max(0.0))
                } else {
                    b
                }
            })
            .collect()
    }
}
