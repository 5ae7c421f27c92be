//! Consensus-Based Bundle Algorithm (Choi, Brunet & How, IEEE T-RO 2009), the auction the
//! paper uses for its anchors (§3.1.1, ref. \[14\]), with one task per agent (bundle of size 1).
//!
//! Agent i keeps per task j the winner z_ij and winning bid y_ij, and per agent k the time
//! s_ik of its latest information from k. One round is [`Cbba::consensus`] on the tables heard
//! (from the previous round) followed by [`Cbba::build_bundle`], then [`Cbba::tables`] is
//! broadcast — so what goes out reflects both phases.
//!
//! Ties: an equal bid is won by the lower agent id, everywhere (bundle building and every bid
//! comparison in the consensus table), so all agents order bids the same way. Between tasks of
//! equal score an agent takes the lower task index.

use hawk_model::msg::CbbaTables;

/// Time stamp meaning "no information yet". Finite (a table may be written to JSON, which has
/// no infinities) and below every real time.
pub const NEVER: f64 = f64::MIN;

/// What agent i does with its entry for one task after reading agent k's (docs/cbba.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Action {
    /// Copy z_kj, y_kj.
    Update,
    /// z_ij = none, y_ij = 0.
    Reset,
    /// Keep z_ij, y_ij.
    Leave,
}

/// Whose claim a table entry names, seen from the receiver i and the sender k.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Who {
    Receiver,
    Sender,
    Other(usize),
    Nobody,
}

/// Whether `ok` holds for every element: a fold without the early exit of `Iterator::all`,
/// which the compiler turns into vector code (a table is checked whole on every message).
fn all_of<T>(xs: &[T], ok: impl Fn(&T) -> bool) -> bool {
    xs.iter().fold(true, |acc, x| acc & ok(x))
}

/// Bid `a` (held by `wa`) beats bid `b` (held by `wb`): higher bid, or equal bid and lower id.
/// A claim by nobody is beaten by any claim.
fn beats(a: f64, wa: Option<u32>, b: f64, wb: Option<u32>) -> bool {
    match (wa, wb) {
        (None, _) => false,
        (Some(_), None) => true,
        (Some(ia), Some(ib)) => a > b || (a == b && ia < ib),
    }
}

/// One agent's CBBA state.
#[derive(Debug, Clone, PartialEq)]
pub struct Cbba {
    id: u32,
    n_agents: usize,
    n_tasks: usize,
    generation: u32,
    /// z_ij.
    winners: Vec<Option<u32>>,
    /// y_ij.
    bids: Vec<f64>,
    /// s_ik.
    stamps: Vec<f64>,
    /// The bundle (at most one task).
    assigned: Option<usize>,
}

impl Cbba {
    /// Fresh state of agent `id` among `n_agents` agents (ids 0..n_agents) and `n_tasks` tasks,
    /// generation 0. An `id` outside 0..n_agents widens the agent range to include it rather
    /// than fail: every table still has a slot for every id it can meet.
    pub fn new(id: u32, n_agents: usize, n_tasks: usize) -> Cbba {
        let n_agents = n_agents.max(id as usize + 1);
        Cbba {
            id,
            n_agents,
            n_tasks,
            generation: 0,
            winners: vec![None; n_tasks],
            bids: vec![0.0; n_tasks],
            stamps: vec![NEVER; n_agents],
            assigned: None,
        }
    }

    /// Forget every claim and every time stamp and start generation `generation` with
    /// `n_tasks` tasks (a re-opened auction). Stamps go too: a stamp vouches for information
    /// held in these tables, and the tables no longer hold any from before the reset.
    pub fn reset(&mut self, generation: u32, n_tasks: usize) {
        let own = self.stamps[self.id as usize];
        *self = Cbba::new(self.id, self.n_agents, n_tasks);
        self.generation = generation;
        self.stamps[self.id as usize] = own;
    }

    /// This agent's id i.
    pub fn id(&self) -> u32 {
        self.id
    }
    /// Number of agents the tables have a slot for (ids 0..n_agents).
    pub fn n_agents(&self) -> usize {
        self.n_agents
    }
    /// Number of tasks (anchor points) being auctioned.
    pub fn n_tasks(&self) -> usize {
        self.n_tasks
    }
    /// The auction's generation ([`CbbaTables::generation`]): tables of another one are
    /// ignored.
    pub fn generation(&self) -> u32 {
        self.generation
    }
    /// z_ij for every task j.
    pub fn winners(&self) -> &[Option<u32>] {
        &self.winners
    }
    /// y_ij for every task j.
    pub fn bids(&self) -> &[f64] {
        &self.bids
    }
    /// s_ik for every agent k.
    pub fn stamps(&self) -> &[f64] {
        &self.stamps
    }

    /// The task in the bundle, if any.
    pub fn assigned(&self) -> Option<usize> {
        self.assigned
    }

    /// Own bid on the own task; 0 when holding none.
    pub fn winning_bid(&self) -> f64 {
        self.assigned.map_or(0.0, |j| self.bids[j])
    }

    /// Bundle building with one task per bundle. First drop the own task if the last consensus
    /// gave it to someone else; then, holding nothing, take the best-scoring task this agent
    /// can outbid (score above the winning bid, or equal and lower id; any positive score
    /// beats no winner). `scores[j]` is c_ij; a missing, non-finite or non-positive score
    /// means "cannot bid on j". A held task keeps its bid.
    pub fn build_bundle(&mut self, scores: &[f64]) {
        if let Some(j) = self.assigned {
            if self.winners[j] != Some(self.id) {
                self.assigned = None;
            }
        }
        if self.assigned.is_some() {
            return;
        }
        let mut best: Option<(usize, f64)> = None;
        for (j, &c) in scores.iter().enumerate().take(self.n_tasks) {
            if !c.is_finite() || c <= 0.0 {
                continue;
            }
            if !beats(c, Some(self.id), self.bids[j], self.winners[j]) {
                continue;
            }
            if best.is_none_or(|(_, b)| c > b) {
                best = Some((j, c));
            }
        }
        if let Some((j, c)) = best {
            self.assigned = Some(j);
            self.winners[j] = Some(self.id);
            self.bids[j] = c;
        }
    }

    /// A table is usable when it is of this generation and shaped like ours, with finite bids
    /// and winner ids in range; anything else is ignored whole (a malformed or foreign table
    /// must not corrupt ours, and never panic).
    fn usable(&self, sender: u32, t: &CbbaTables) -> bool {
        self.usable_frame(sender, t) && self.claims_in_range(t)
    }

    /// [`Cbba::usable`] but for the bids and winners: sender, generation, sizes and stamps.
    fn usable_frame(&self, sender: u32, t: &CbbaTables) -> bool {
        (sender as usize) < self.n_agents
            && sender != self.id
            && t.generation == self.generation
            && t.winners.len() == self.n_tasks
            && t.bids.len() == self.n_tasks
            && t.stamps.len() == self.n_agents
            && all_of(&t.stamps, |s| !s.is_nan())
    }

    /// The rest of [`Cbba::usable`]: finite bids, winner ids in range.
    fn claims_in_range(&self, t: &CbbaTables) -> bool {
        all_of(&t.bids, |b| b.is_finite())
            && all_of(&t.winners, |&w| {
                (-1..self.n_agents as i64).contains(&i64::from(w))
            })
    }

    /// Whether `t` holds every entry exactly as we do: the same winner and the same bid bit
    /// for bit, for every task (and as many tasks). Our own bids are always finite and our
    /// winners in range, so such a table passes [`Cbba::claims_in_range`] without looking.
    fn same_claims(&self, t: &CbbaTables) -> bool {
        t.winners.len() == self.n_tasks
            && t.bids.len() == self.n_tasks
            && self.same_winners(t)
            && t.bids
                .iter()
                .zip(&self.bids)
                .fold(true, |acc, (y, b)| acc & (y.to_bits() == b.to_bits()))
    }

    /// Whether `t` names the same winner as we do for every task, `t.winners` as long as ours.
    /// A fold without early exits (vector code): once converged the tables agree everywhere.
    fn same_winners(&self, t: &CbbaTables) -> bool {
        t.winners.len() == self.winners.len()
            && t.winners
                .iter()
                .zip(&self.winners)
                .fold(true, |acc, (&z, w)| acc & (z == w.map_or(-1, |x| x as i32)))
    }

    fn who(&self, k: u32, w: Option<u32>) -> Who {
        match w {
            None => Who::Nobody,
            Some(x) if x == self.id => Who::Receiver,
            Some(x) if x == k => Who::Sender,
            Some(x) => Who::Other(x as usize),
        }
    }

    /// The decision table of Choi, Brunet & How 2009, Table I (docs/cbba.md), for task j of the
    /// message from k. `sk` are k's stamps; `self.stamps` are still the pre-round stamps.
    fn decide(&self, k: u32, sk: &[f64], zk: Option<u32>, yk: f64, j: usize) -> Action {
        use Action::*;
        let zi = self.winners[j];
        let yi = self.bids[j];
        let si = &self.stamps;
        let k_beats = beats(yk, zk, yi, zi);
        let newer = |m: usize| sk[m] > si[m];
        match (self.who(k, zk), self.who(k, zi)) {
            // k thinks k wins j.
            (Who::Sender, Who::Receiver) => {
                if k_beats {
                    Update
                } else {
                    Leave
                }
            }
            (Who::Sender, Who::Sender) => Update,
            (Who::Sender, Who::Other(m)) => {
                if newer(m) || k_beats {
                    Update
                } else {
                    Leave
                }
            }
            (Who::Sender, Who::Nobody) => Update,
            // k thinks i wins j.
            (Who::Receiver, Who::Receiver) => Leave,
            (Who::Receiver, Who::Sender) => Reset,
            (Who::Receiver, Who::Other(m)) => {
                if newer(m) {
                    Reset
                } else {
                    Leave
                }
            }
            (Who::Receiver, Who::Nobody) => Leave,
            // k thinks a third agent m wins j.
            (Who::Other(m), Who::Receiver) => {
                if newer(m) && k_beats {
                    Update
                } else {
                    Leave
                }
            }
            (Who::Other(m), Who::Sender) => {
                if newer(m) {
                    Update
                } else {
                    Reset
                }
            }
            (Who::Other(m), Who::Other(n)) if m == n => {
                if newer(m) {
                    Update
                } else {
                    Leave
                }
            }
            (Who::Other(m), Who::Other(n)) => {
                if newer(m) && (newer(n) || k_beats) {
                    Update
                } else if sk[m] < si[m] && newer(n) {
                    Reset
                } else {
                    Leave
                }
            }
            (Who::Other(m), Who::Nobody) => {
                if newer(m) {
                    Update
                } else {
                    Leave
                }
            }
            // k thinks nobody wins j.
            (Who::Nobody, Who::Receiver) => Leave,
            (Who::Nobody, Who::Sender) => Update,
            (Who::Nobody, Who::Other(m)) => {
                if newer(m) {
                    Update
                } else {
                    Leave
                }
            }
            (Who::Nobody, Who::Nobody) => Leave,
        }
    }

    /// Consensus on every table heard this round: resolve every task of every message with the
    /// decision table first, against the stamps from *before* the round (updating the stamps
    /// first would make "s_km > s_im" never true), then s_ik = now for each direct sender and
    /// s_in = max(s_in, s_kn) for n ≠ i, and s_ii = now. Messages are taken in the given
    /// order; unusable ones (see the generation rule in [`CbbaTables::generation`]) are
    /// skipped. `now` should grow from round to round.
    pub fn consensus(&mut self, now: f64, msgs: &[(u32, &CbbaTables)]) {
        self.consensus_with(now, msgs, true)
    }

    /// [`Cbba::consensus`]; `shortcut` skips the decision table for an entry the sender
    /// holds exactly as we do (same winner, the same bid bit for bit). That skip is exact:
    /// on such an entry every row of the table either leaves it or copies the sender's,
    /// which is ours (no row resets an entry both sides agree on), so the state after the
    /// round is the same bytes. Once the auction has converged that is every entry of every
    /// message, so the round costs a comparison per entry instead of a table lookup. Tests
    /// run both ways to hold the claim.
    fn consensus_with(&mut self, now: f64, msgs: &[(u32, &CbbaTables)], shortcut: bool) {
        // `usable` reads only the id, sizes and generation, which consensus never changes:
        // checking each message where it is used picks the same ones as checking all first.
        // The first pass remembers its verdicts (bit i for message i; a message past the 64th
        // is simply checked again) so that the second need not re-scan the tables.
        //
        // A table that agrees with ours entry for entry (the converged auction, most of a run)
        // is usable exactly when its frame is (see `same_claims`), and the shortcut would skip
        // every one of its entries: it is settled by one comparison of the tables.
        let mut usable_mask = 0u64;
        for (i, &(k, t)) in msgs.iter().enumerate() {
            let agreed = shortcut && self.same_claims(t);
            if !(self.usable_frame(k, t) && (agreed || self.claims_in_range(t))) {
                continue;
            }
            if i < 64 {
                usable_mask |= 1 << i;
            }
            if agreed {
                continue;
            }
            for j in 0..self.n_tasks {
                let yk = t.bids[j];
                if shortcut
                    && yk.to_bits() == self.bids[j].to_bits()
                    && t.winners[j] == self.winners[j].map_or(-1, |x| x as i32)
                {
                    continue;
                }
                let zk = u32::try_from(t.winners[j]).ok();
                match self.decide(k, &t.stamps, zk, yk, j) {
                    Action::Update => {
                        self.winners[j] = zk;
                        self.bids[j] = if zk.is_some() { yk } else { 0.0 };
                    }
                    Action::Reset => {
                        self.winners[j] = None;
                        self.bids[j] = 0.0;
                    }
                    Action::Leave => {}
                }
            }
        }
        let me = self.id as usize;
        for (i, &(k, t)) in msgs.iter().enumerate() {
            let usable = if i < 64 {
                usable_mask >> i & 1 == 1
            } else {
                self.usable(k, t)
            };
            if !usable {
                continue;
            }
            // s_in = max(s_in, s_kn) for n ≠ i: merged over every n, then s_ii put back (a
            // loop without the exception compiles to vector max; no stamp is NaN here). A
            // select, not a conditional store: which stamps are newer changes every tick, so
            // a branch on it is mispredicted.
            let own = self.stamps[me];
            for (o, &s) in self.stamps.iter_mut().zip(&t.stamps) {
                *o = if s > *o { s } else { *o };
            }
            self.stamps[me] = own;
            self.stamps[k as usize] = self.stamps[k as usize].max(now);
        }
        self.stamps[me] = self.stamps[me].max(now);
    }

    /// The tables to broadcast (winners as i32, −1 for none).
    pub fn tables(&self) -> CbbaTables {
        CbbaTables {
            generation: self.generation,
            winners: self
                .winners
                .iter()
                .map(|w| w.map_or(-1, |x| x as i32))
                .collect(),
            bids: self.bids.clone(),
            stamps: self.stamps.clone(),
        }
    }

    /// Whether this agent's allocation agrees with every table given: same generation, same
    /// winner and same winning bid for every task. When it holds for every pair of neighbours
    /// of a connected graph, no two agents claim one task. An empty list is trivially agreed.
    pub fn conflict_free_with(&self, others: &[&CbbaTables]) -> bool {
        self.agrees_with(others.iter().copied())
    }

    /// [`Cbba::conflict_free_with`] over any sequence of tables, comparing in place (no copy
    /// of the own tables: it runs every tick).
    pub fn agrees_with<'a>(&self, others: impl IntoIterator<Item = &'a CbbaTables>) -> bool {
        // Whole-table folds without early exits (vector code); the tables are a few entries
        // wide and, once converged, agree everywhere, so an early exit would save nothing.
        others.into_iter().all(|t| {
            t.generation == self.generation
                && t.winners.len() == self.winners.len()
                && t.bids.len() == self.bids.len()
                && self.same_winners(t)
                && t.bids
                    .iter()
                    .zip(&self.bids)
                    .fold(true, |acc, (y, b)| acc & (y == b))
        })
    }

    /// [`Cbba::tables`] into `out`, reusing its vectors.
    pub fn tables_into(&self, out: &mut CbbaTables) {
        out.generation = self.generation;
        out.winners.clear();
        out.winners
            .extend(self.winners.iter().map(|w| w.map_or(-1, |x| x as i32)));
        out.bids.clone_from(&self.bids);
        out.stamps.clone_from(&self.stamps);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(gen: u32, winners: &[i32], bids: &[f64], stamps: &[f64]) -> CbbaTables {
        CbbaTables {
            generation: gen,
            winners: winners.to_vec(),
            bids: bids.to_vec(),
            stamps: stamps.to_vec(),
        }
    }

    /// Agent 0 with its entry for task 0 set to (z, y) and stamps `s`.
    fn receiver(z: Option<u32>, y: f64, s: &[f64]) -> Cbba {
        let mut c = Cbba::new(0, 4, 1);
        c.winners[0] = z;
        c.bids[0] = y;
        c.stamps = s.to_vec();
        if z == Some(0) {
            c.assigned = Some(0);
        }
        c
    }

    /// Run one message from agent 1 and return the receiver's (z, y) for task 0.
    fn run(
        rz: Option<u32>,
        ry: f64,
        rs: &[f64],
        kz: i32,
        ky: f64,
        ks: &[f64],
    ) -> (Option<u32>, f64) {
        let mut c = receiver(rz, ry, rs);
        let t = table(0, &[kz], &[ky], ks);
        c.consensus(10.0, &[(1, &t)]);
        (c.winners[0], c.bids[0])
    }

    // Agents: receiver i = 0, sender k = 1, third agents m = 2, n = 3.
    const OLD: [f64; 4] = [0.0, 0.0, 1.0, 1.0];
    const NEW: [f64; 4] = [0.0, 0.0, 5.0, 5.0];

    #[test]
    fn row_k_i() {
        assert_eq!(run(Some(0), 1.0, &OLD, 1, 2.0, &OLD), (Some(1), 2.0));
        assert_eq!(run(Some(0), 3.0, &OLD, 1, 2.0, &OLD), (Some(0), 3.0));
        // Tie: lower id (0) keeps it.
        assert_eq!(run(Some(0), 2.0, &OLD, 1, 2.0, &OLD), (Some(0), 2.0));
    }

    #[test]
    fn row_k_i_tie_goes_to_lower_sender() {
        let mut c = Cbba::new(2, 3, 1);
        c.build_bundle(&[2.0]);
        let t = table(0, &[1], &[2.0], &[0.0; 3]);
        c.consensus(1.0, &[(1, &t)]);
        assert_eq!(c.winners[0], Some(1));
        c.build_bundle(&[2.0]);
        assert_eq!(c.assigned(), None);
    }

    #[test]
    fn row_k_k_and_k_none() {
        assert_eq!(run(Some(1), 5.0, &OLD, 1, 2.0, &OLD), (Some(1), 2.0));
        assert_eq!(run(None, 0.0, &OLD, 1, 2.0, &OLD), (Some(1), 2.0));
    }

    #[test]
    fn row_k_m() {
        // Newer news of m, lower bid: update.
        assert_eq!(run(Some(2), 5.0, &OLD, 1, 2.0, &NEW), (Some(1), 2.0));
        // Older news of m, higher bid: update.
        assert_eq!(run(Some(2), 1.0, &NEW, 1, 2.0, &OLD), (Some(1), 2.0));
        // Older news, lower bid: leave.
        assert_eq!(run(Some(2), 5.0, &NEW, 1, 2.0, &OLD), (Some(2), 5.0));
    }

    #[test]
    fn rows_k_thinks_i() {
        assert_eq!(run(Some(0), 1.0, &OLD, 0, 1.0, &OLD), (Some(0), 1.0));
        assert_eq!(run(Some(1), 1.0, &OLD, 0, 1.0, &OLD), (None, 0.0));
        assert_eq!(run(Some(2), 1.0, &OLD, 0, 1.0, &NEW), (None, 0.0));
        assert_eq!(run(Some(2), 1.0, &NEW, 0, 1.0, &OLD), (Some(2), 1.0));
        assert_eq!(run(None, 0.0, &OLD, 0, 1.0, &OLD), (None, 0.0));
    }

    #[test]
    fn rows_k_thinks_m() {
        // m | i: both newer and higher needed.
        assert_eq!(run(Some(0), 1.0, &OLD, 2, 2.0, &NEW), (Some(2), 2.0));
        assert_eq!(run(Some(0), 3.0, &OLD, 2, 2.0, &NEW), (Some(0), 3.0));
        assert_eq!(run(Some(0), 1.0, &NEW, 2, 2.0, &OLD), (Some(0), 1.0));
        // m | k: update if newer, else reset.
        assert_eq!(run(Some(1), 1.0, &OLD, 2, 2.0, &NEW), (Some(2), 2.0));
        assert_eq!(run(Some(1), 1.0, &NEW, 2, 2.0, &OLD), (None, 0.0));
        // m | m.
        assert_eq!(run(Some(2), 1.0, &OLD, 2, 2.0, &NEW), (Some(2), 2.0));
        assert_eq!(run(Some(2), 1.0, &NEW, 2, 2.0, &OLD), (Some(2), 1.0));
        // m | none.
        assert_eq!(run(None, 0.0, &OLD, 2, 2.0, &NEW), (Some(2), 2.0));
        assert_eq!(run(None, 0.0, &NEW, 2, 2.0, &OLD), (None, 0.0));
    }

    #[test]
    fn row_m_n() {
        // i: z = n (3); k: z = m (2).
        let s = |m: f64, n: f64| [0.0, 0.0, m, n];
        // s_km > s_im and s_kn > s_in: update even with a lower bid.
        assert_eq!(
            run(Some(3), 9.0, &s(1.0, 1.0), 2, 2.0, &s(5.0, 5.0)),
            (Some(2), 2.0)
        );
        // s_km > s_im, older n, higher bid: update.
        assert_eq!(
            run(Some(3), 1.0, &s(1.0, 5.0), 2, 2.0, &s(5.0, 1.0)),
            (Some(2), 2.0)
        );
        // s_km > s_im, older n, lower bid: leave.
        assert_eq!(
            run(Some(3), 9.0, &s(1.0, 5.0), 2, 2.0, &s(5.0, 1.0)),
            (Some(3), 9.0)
        );
        // s_km < s_im and s_kn > s_in: reset.
        assert_eq!(
            run(Some(3), 9.0, &s(5.0, 1.0), 2, 2.0, &s(1.0, 5.0)),
            (None, 0.0)
        );
        // s_km < s_im and s_kn <= s_in: leave.
        assert_eq!(
            run(Some(3), 9.0, &s(5.0, 5.0), 2, 2.0, &s(1.0, 1.0)),
            (Some(3), 9.0)
        );
    }

    #[test]
    fn rows_k_thinks_none() {
        assert_eq!(run(Some(0), 1.0, &OLD, -1, 0.0, &OLD), (Some(0), 1.0));
        assert_eq!(run(Some(1), 1.0, &OLD, -1, 0.0, &OLD), (None, 0.0));
        assert_eq!(run(Some(2), 1.0, &OLD, -1, 0.0, &NEW), (None, 0.0));
        assert_eq!(run(Some(2), 1.0, &NEW, -1, 0.0, &OLD), (Some(2), 1.0));
        assert_eq!(run(None, 0.0, &OLD, -1, 0.0, &OLD), (None, 0.0));
    }

    #[test]
    fn stamps_after_resolution() {
        let mut c = Cbba::new(0, 4, 1);
        let t = table(0, &[-1], &[0.0], &[0.0, 3.0, 7.0, NEVER]);
        c.consensus(10.0, &[(1, &t)]);
        assert_eq!(c.stamps(), &[10.0, 10.0, 7.0, NEVER]);
    }

    #[test]
    fn foreign_tables_ignored() {
        let mut c = Cbba::new(0, 3, 2);
        c.build_bundle(&[1.0, 0.5]);
        let before = c.clone();
        let bad = [
            table(1, &[1, 1], &[5.0, 5.0], &[0.0; 3]), // other generation
            table(0, &[1], &[5.0], &[0.0; 3]),         // wrong task count
            table(0, &[7, 1], &[5.0, 5.0], &[0.0; 3]), // winner out of range
            table(0, &[1, 1], &[f64::NAN, 5.0], &[0.0; 3]), // NaN bid
        ];
        for t in &bad {
            c.consensus(1.0, &[(1, t)]);
            c.consensus(1.0, &[(9, t)]);
        }
        assert_eq!(c.winners, before.winners);
        assert_eq!(c.bids, before.bids);
    }

    #[test]
    fn outbid_agent_releases_and_rebids() {
        let mut c = Cbba::new(1, 2, 2);
        c.build_bundle(&[2.0, 1.0]);
        assert_eq!(c.assigned(), Some(0));
        assert_eq!(c.winning_bid(), 2.0);
        let t = table(0, &[0, -1], &[3.0, 0.0], &[0.0, NEVER]);
        c.consensus(1.0, &[(0, &t)]);
        c.build_bundle(&[2.0, 1.0]);
        assert_eq!(c.assigned(), Some(1));
        assert_eq!(c.winning_bid(), 1.0);
        assert_eq!(c.tables().winners, vec![0, 1]);
    }

    /// The bits of everything consensus writes.
    fn bits(c: &Cbba) -> (Vec<Option<u32>>, Vec<u64>, Vec<u64>) {
        (
            c.winners.clone(),
            c.bids.iter().map(|b| b.to_bits()).collect(),
            c.stamps.iter().map(|s| s.to_bits()).collect(),
        )
    }

    proptest::proptest! {
        /// The shortcut of [`Cbba::consensus`] leaves the same bytes as the full decision
        /// table, from any state and any messages (values drawn from small sets so that equal
        /// entries, ties, ±0 and old/new stamps are all common).
        #[test]
        fn shortcut_is_exact(
            n_agents in 2usize..6,
            n_tasks in 1usize..5,
            me in 0u32..6,
            own in proptest::collection::vec((-1i32..6, 0usize..5, 0usize..4), 5),
            msgs in proptest::collection::vec(
                (0u32..7, proptest::collection::vec((-1i32..7, 0usize..5), 5),
                 proptest::collection::vec(0usize..4, 6)),
                0..6,
            ),
        ) {
            const BIDS: [f64; 5] = [0.0, -0.0, 1.0, 2.0, 2.5];
            const STAMPS: [f64; 4] = [NEVER, 0.0, 1.0, 3.0];
            let me = me % n_agents as u32;
            let mut c = Cbba::new(me, n_agents, n_tasks);
            for (j, &(w, b, s)) in own.iter().enumerate().take(n_tasks) {
                c.winners[j] = u32::try_from(w).ok().filter(|&w| (w as usize) < n_agents);
                c.bids[j] = BIDS[b];
                c.stamps[j % n_agents] = STAMPS[s];
            }
            let tables: Vec<(u32, CbbaTables)> = msgs
                .iter()
                .map(|(k, entries, stamps)| {
                    let t = table(
                        0,
                        &entries[..n_tasks].iter().map(|e| e.0.min(n_agents as i32 - 1)).collect::<Vec<_>>(),
                        &entries[..n_tasks].iter().map(|e| BIDS[e.1]).collect::<Vec<_>>(),
                        &stamps[..n_agents].iter().map(|&s| STAMPS[s]).collect::<Vec<_>>(),
                    );
                    (*k, t)
                })
                .collect();
            let refs: Vec<(u32, &CbbaTables)> = tables.iter().map(|(k, t)| (*k, t)).collect();
            let (mut fast, mut full) = (c.clone(), c);
            fast.consensus_with(5.0, &refs, true);
            full.consensus_with(5.0, &refs, false);
            proptest::prop_assert_eq!(bits(&fast), bits(&full));
        }
    }

    #[test]
    fn no_bid_without_positive_score() {
        let mut c = Cbba::new(0, 1, 2);
        c.build_bundle(&[0.0, f64::NAN]);
        assert_eq!(c.assigned(), None);
        assert_eq!(c.winning_bid(), 0.0);
        c.build_bundle(&[]);
        assert_eq!(c.assigned(), None);
    }
}
