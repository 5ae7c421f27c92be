//! The world's side of the zenoh transport: the run's router, its join desk, one tick
//! publisher per agent, and one subscriber for every agent's reports.

use super::auth::Sealing;
use super::join::{Desk, JoinRequest, Setup};
use super::{last_number, open_router, zerr, Endpoint, Keys, Link, Outlet};
use crate::codec;
use crate::reports::ReportJudge;
use crate::stats::{count, WorldStats};
use crate::transport::{AgentTick, ProcessWorld, TransportError, WorldPort};
use ::zenoh::liveliness::LivelinessToken;
use ::zenoh::pubsub::Subscriber;
use ::zenoh::query::Queryable;
use ::zenoh::sample::SampleKind;
use ::zenoh::Wait;
use hawk_model::msg::{AgentFinal, AgentReport};
use std::collections::VecDeque;
use std::convert::Infallible;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Report frames kept per agent between collects: in lockstep one is in flight; the spare
/// absorbs a late one and the end-of-run account that follows the last report. Reports of
/// ticks before the one collected are dropped on arrival ([`ReportJudge::outdated`]), so
/// copies replayed by another session on the router cannot fill it.
const QUEUED: usize = 4;

/// What zenoh's threads hand the world's thread.
enum Event {
    /// A frame on `report/{i}` (None: a key that names no agent).
    Report(Option<u32>, Vec<u8>),
    /// A frame whose tag did not verify (the run has a key).
    Forged,
    /// A join refused for want of the run's key, by cause.
    Unproven(&'static str),
    /// A liveliness token under the agents' prefix appeared (true) or vanished (false): its
    /// agent id and tag (None: a key of no such shape).
    Presence(Option<(u32, String)>, bool),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Presence {
    Absent,
    Alive,
    Gone,
}

/// Sends a remote agent its scheduled death (a kill fault): an agent on the world's own
/// host is SIGKILLed instead, by the caller.
#[derive(Clone)]
pub struct Killer {
    session: ::zenoh::Session,
    keys: Keys,
    sealing: Sealing,
}

impl Killer {
    /// Tells agent `id` to die at once (it exits without an account, as a killed process).
    pub fn kill(&self, id: u32) -> Result<(), TransportError> {
        let key = self.keys.kill(id);
        let mut frame = Vec::new();
        self.sealing.sign(&key, &mut frame);
        self.session
            .put(key, frame)
            .wait()
            .map_err(|e| zerr("sending a kill", e))
    }
}

/// The world's ports over zenoh.
pub struct ZenohWorld {
    session: ::zenoh::Session,
    keys: Keys,
    endpoint: Endpoint,
    n_agents: usize,
    events: Receiver<Event>,
    desk: Arc<Mutex<Desk>>,
    _queryable: Queryable<()>,
    _reports: Subscriber<()>,
    _presence: Subscriber<()>,
    _token: LivelinessToken,
    ticks: Vec<Outlet>,
    end: Outlet,
    sealing: Sealing,
    queued: Vec<VecDeque<Vec<u8>>>,
    presence: Vec<Presence>,
    pending: crate::pending::Pending,
    frame: Vec<u8>,
    ready: bool,
    ready_timeout: Duration,
    /// What the report frames are judged by, and the world side's counters.
    judge: ReportJudge,
}

fn lock(desk: &Mutex<Desk>) -> std::sync::MutexGuard<'_, Desk> {
    desk.lock().unwrap_or_else(PoisonError::into_inner)
}

impl ZenohWorld {
    /// Opens the run's router on `endpoint` with `link`'s lease and key and starts
    /// answering join queries with `setup` (whose `run` prefixes every key and whose
    /// `n_agents` agents are awaited).
    pub fn listen(
        endpoint: &Endpoint,
        setup: Setup,
        link: Link,
    ) -> Result<ZenohWorld, TransportError> {
        let n_agents = setup.n_agents;
        crate::run::check_n(n_agents)?;
        let keys = Keys::new(&setup.run);
        let sealing = Sealing::new(link.key.as_ref(), &setup.run);
        let session = open_router(endpoint, &link)?;
        let (tx, events) = mpsc::channel();
        let reports_tx = tx.clone();
        let opening = sealing.clone();
        let reports = session
            .declare_subscriber(keys.reports())
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                let bytes = sample.payload().to_bytes();
                let event = match opening.open(key, &bytes) {
                    Some(frame) => Event::Report(last_number(key), frame.to_vec()),
                    None => Event::Forged,
                };
                let _ = reports_tx.send(event);
            })
            .wait()
            .map_err(|e| zerr("subscribing to reports", e))?;
        let refused_tx = tx.clone();
        let presence_keys = keys.clone();
        let presence = session
            .liveliness()
            .declare_subscriber(keys.agents_alive())
            .history(true)
            .callback(move |sample| {
                let of = presence_keys
                    .presence_of(sample.key_expr().as_str())
                    .map(|(id, tag)| (id, tag.to_owned()));
                let _ = tx.send(Event::Presence(of, sample.kind() == SampleKind::Put));
            })
            .wait()
            .map_err(|e| zerr("watching the agents' presence", e))?;
        let ticks = (0..n_agents as u32)
            .map(|i| Outlet::declare(&session, keys.tick(i)))
            .collect::<Result<Vec<_>, _>>()?;
        let end = Outlet::declare(&session, keys.end())?;
        let token = session
            .liveliness()
            .declare_token(keys.world_alive())
            .wait()
            .map_err(|e| zerr("declaring the world's presence", e))?;
        let desk = Arc::new(Mutex::new(Desk::new(setup, link.key)));
        let answering = desk.clone();
        let queryable = session
            .declare_queryable("hawk/join/*")
            .callback(move |query| {
                let id = last_number(query.key_expr().as_str());
                let body = query
                    .payload()
                    .map(|p| p.to_bytes().into_owned())
                    .unwrap_or_default();
                let answer = lock(&answering).answer(id, &body);
                let sent = match answer {
                    Ok(setup) => query.reply(query.key_expr().clone(), json(&setup)).wait(),
                    Err(refusal) => {
                        // A challenge is the first half of a keyed join, not a refusal.
                        if refusal.challenge.is_none() {
                            lock(&answering).refusals.push(refusal.reason.clone());
                        }
                        if let Some(cause) = refusal.cause {
                            let _ = refused_tx.send(Event::Unproven(cause));
                        }
                        query.reply_err(json(&refusal)).wait()
                    }
                };
                // An asker that has gone cannot be answered; it will not join.
                drop(sent);
            })
            .wait()
            .map_err(|e| zerr("answering joins", e))?;
        Ok(ZenohWorld {
            session,
            keys,
            endpoint: endpoint.clone(),
            n_agents,
            events,
            desk,
            _queryable: queryable,
            _reports: reports,
            _presence: presence,
            _token: token,
            ticks,
            end,
            sealing,
            queued: vec![VecDeque::new(); n_agents],
            presence: vec![Presence::Absent; n_agents],
            pending: crate::pending::Pending::with_capacity(n_agents),
            frame: Vec::with_capacity(4096),
            ready: false,
            ready_timeout: Duration::from_secs(60),
            judge: ReportJudge::new(n_agents),
        })
    }

    /// Where the world listens.
    pub fn endpoint(&self) -> &Endpoint {
        &self.endpoint
    }

    /// The run's number of agents.
    pub fn n_agents(&self) -> usize {
        self.n_agents
    }

    /// How long the first publish waits for every agent to join (60 s by default).
    pub fn set_ready_timeout(&mut self, timeout: Duration) {
        self.ready_timeout = timeout;
    }

    /// Per UAV, the request of the agent that joined for it (its pid and host).
    pub fn joined(&self) -> Vec<Option<JoinRequest>> {
        lock(&self.desk).claimed.clone()
    }

    /// Why agents were refused so far, in order.
    pub fn refusals(&self) -> Vec<String> {
        lock(&self.desk).refusals.clone()
    }

    /// A handle that tells remote agents to die (scheduled kills).
    pub fn killer(&self) -> Killer {
        Killer {
            session: self.session.clone(),
            keys: self.keys.clone(),
            sealing: self.sealing.clone(),
        }
    }

    /// Takes what zenoh's threads delivered, waiting at most `wait` for the first of it.
    fn pump(&mut self, wait: Duration) -> Result<(), TransportError> {
        let first = if wait.is_zero() {
            self.events.try_recv().ok()
        } else {
            match self.events.recv_timeout(wait) {
                Ok(ev) => Some(ev),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => return Err(TransportError::SessionClosed),
            }
        };
        let Some(first) = first else {
            return Ok(());
        };
        self.apply(first);
        while let Ok(ev) = self.events.try_recv() {
            self.apply(ev);
        }
        Ok(())
    }

    fn apply(&mut self, ev: Event) {
        match ev {
            Event::Report(Some(i), frame) if (i as usize) < self.n_agents => {
                if self.judge.outdated(&frame) {
                    return;
                }
                let q = &mut self.queued[i as usize];
                if q.len() == QUEUED {
                    q.pop_front();
                    self.judge.stats.stale_reports += 1;
                }
                q.push_back(frame);
            }
            Event::Report(..) => count(&mut self.judge.stats.rejected, "misaddressed"),
            Event::Forged => count(&mut self.judge.stats.rejected, "unauthenticated"),
            Event::Unproven(cause) => count(&mut self.judge.stats.rejected, cause),
            Event::Presence(of, up) => {
                // Anyone on the router can declare and drop a token; only the one tagged for
                // the agent that joined as i is i's presence.
                let Some(i) = of.and_then(|(i, tag)| self.proven_presence(i, &tag)) else {
                    count(&mut self.judge.stats.rejected, "presence_unproven");
                    return;
                };
                let p = &mut self.presence[i];
                *p = match (up, *p) {
                    (true, Presence::Absent) => Presence::Alive,
                    (true, seen) => seen,
                    (false, _) => Presence::Gone,
                };
            }
        }
    }

    /// Agent `i`'s index, if `tag` is the presence tag of the agent that joined as `i`.
    fn proven_presence(&self, i: u32, tag: &str) -> Option<usize> {
        let desk = lock(&self.desk);
        let joined = desk.claimed.get(i as usize)?.as_ref()?;
        let expected = self
            .sealing
            .presence_tag(&self.keys.agent_alive_topic(i), &joined.nonce);
        (expected == tag).then_some(i as usize)
    }

    /// Every UAV has an agent that joined and holds its presence token (declared after all
    /// its subscribers: the router knows where to send its ticks).
    fn all_present(&self) -> bool {
        let desk = lock(&self.desk);
        desk.claimed.iter().all(Option::is_some)
            && self.presence.iter().all(|p| *p == Presence::Alive)
    }

    /// Blocks until every agent joined and is present; fails at once when a joined agent
    /// leaves before the start, and after `timeout` naming the agents missing.
    pub fn wait_for_agents(&mut self, timeout: Duration) -> Result<(), TransportError> {
        let start = Instant::now();
        loop {
            self.pump(Duration::ZERO)?;
            if let Some(i) = self.presence.iter().position(|p| *p == Presence::Gone) {
                return Err(TransportError::NotStarted(format!(
                    "agent {i} left before the run started"
                )));
            }
            if self.all_present() {
                self.ready = true;
                return Ok(());
            }
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                let claimed = self.joined();
                let missing: Vec<usize> = (0..self.n_agents)
                    .filter(|&i| claimed[i].is_none() || self.presence[i] != Presence::Alive)
                    .collect();
                return Err(TransportError::NotStarted(format!(
                    "after {timeout:?} agents {missing:?} had not joined the world at {}",
                    self.endpoint
                )));
            }
            // Joins arrive on the queryable, not as events: look at the desk again soon.
            self.pump(left.min(Duration::from_millis(20)))?;
        }
    }

    /// The run's last tick is over: every agent is told, and sends its account.
    pub fn end_ticks(&mut self) {
        self.frame.clear();
        let _ = self.end.put(&self.sealing, &mut self.frame);
    }

    /// After [`Self::end_ticks`]: the accounts of the agents in `expected`, waiting at most
    /// `deadline` in all; sorted by agent.
    pub fn collect_finals(
        &mut self,
        expected: &[u32],
        deadline: Duration,
    ) -> Result<Vec<AgentFinal>, TransportError> {
        let mut got = Vec::with_capacity(expected.len());
        self.gather(expected, deadline, false, &mut got, |w, i| w.drain_final(i))?;
        got.sort_by_key(|f: &AgentFinal| f.agent);
        Ok(got)
    }

    /// What the world side saw so far.
    pub fn stats(&self) -> &WorldStats {
        &self.judge.stats
    }

    /// As the iceoryx2 world's `gather`: drains the agents in `expected` until each gave one
    /// item or `deadline` passed, sleeping on zenoh's deliveries in between; with `deaths`
    /// it stops waiting for agents whose presence vanished. Returns how many gave none.
    fn gather<T>(
        &mut self,
        expected: &[u32],
        deadline: Duration,
        deaths: bool,
        got: &mut Vec<T>,
        mut drain: impl FnMut(&mut Self, usize) -> Option<T>,
    ) -> Result<usize, TransportError> {
        let start = Instant::now();
        let mut pending = std::mem::take(&mut self.pending);
        pending.expect(expected, self.n_agents);
        let mut dead_dropped = 0;
        let result = loop {
            let Ok(_) = pending.drain_into(got, |i| Ok::<_, Infallible>(drain(self, i)));
            if deaths {
                dead_dropped += pending.drop_gone(|i| self.presence[i as usize] == Presence::Gone);
            }
            let left = deadline.saturating_sub(start.elapsed());
            if pending.is_empty() || left.is_zero() {
                break Ok(pending.len() + dead_dropped);
            }
            if let Err(e) = self.pump(left) {
                break Err(e);
            }
        };
        self.pending = pending;
        result
    }

    /// Agent `i`'s queued frames: the report of `tick`, if there (judged by the desk).
    fn drain(&mut self, i: usize, tick: u64) -> Option<AgentReport> {
        let mut found = None;
        while let Some(bytes) = self.queued[i].pop_front() {
            if let Some(r) = self.judge.report(i, tick, &bytes) {
                found = Some(r);
            }
        }
        found
    }

    fn drain_final(&mut self, i: usize) -> Option<AgentFinal> {
        let mut found = self.judge.early_final(i);
        while let Some(bytes) = self.queued[i].pop_front() {
            if let Some(f) = self.judge.account(i, &bytes) {
                found = Some(f);
            }
        }
        found
    }
}

fn json<T: serde::Serialize>(value: &T) -> Vec<u8> {
    // Plain structs of strings and numbers: serialising them cannot fail.
    serde_json::to_vec(value).unwrap_or_default()
}

impl ZenohWorld {
    pub(super) fn ensure_ready(&mut self) -> Result<(), TransportError> {
        if !self.ready {
            self.wait_for_agents(self.ready_timeout)?;
        }
        Ok(())
    }

    pub(super) fn put_tick(&mut self, i: usize, frame: &[u8]) -> Result<(), TransportError> {
        self.frame.clear();
        self.frame.extend_from_slice(frame);
        self.ticks[i].put(&self.sealing, &mut self.frame)
    }

    /// The bare barrier's gather: any frame of each agent counts.
    pub(super) fn gather_raw(
        &mut self,
        expected: &[u32],
        deadline: Duration,
        got: &mut Vec<()>,
    ) -> Result<usize, TransportError> {
        self.gather(expected, deadline, false, got, |w, i| {
            let any = !w.queued[i].is_empty();
            w.queued[i].clear();
            any.then_some(())
        })
    }
}

impl WorldPort for ZenohWorld {
    fn publish(&mut self, ticks: &[AgentTick]) -> Result<(), TransportError> {
        self.ensure_ready()?;
        for tick in ticks {
            let i = tick.observation.agent as usize;
            crate::run::check_id(i as u32, self.n_agents)?;
            self.frame.clear();
            codec::encode_into(tick, self.n_agents, &mut self.frame)
                .map_err(|e| zerr("encoding tick", e))?;
            self.ticks[i].put(&self.sealing, &mut self.frame)?;
        }
        Ok(())
    }

    /// Waits on zenoh's deliveries until every expected report is in, the agents still
    /// missing have lost their presence, or `deadline` passed. As over iceoryx2, a missing
    /// agent whose frames carried another protocol version makes this a version mismatch.
    fn collect_into(
        &mut self,
        tick: u64,
        expected: &[u32],
        deadline: Duration,
        out: &mut Vec<AgentReport>,
    ) -> Result<(), TransportError> {
        self.judge.start_collect(tick);
        let missing = self.gather(expected, deadline, true, out, |w, i| w.drain(i, tick))?;
        self.judge.end_collect(missing)
    }

    /// The agents whose presence token vanished: their process (or its host, or the link
    /// to it) is gone.
    fn dead_agents(&mut self) -> Result<Vec<u32>, TransportError> {
        self.pump(Duration::ZERO)?;
        Ok((0..self.n_agents as u32)
            .filter(|&i| self.presence[i as usize] == Presence::Gone)
            .collect())
    }
}

impl ProcessWorld for ZenohWorld {
    fn end_ticks(&mut self) {
        ZenohWorld::end_ticks(self)
    }
    fn collect_finals(
        &mut self,
        expected: &[u32],
        deadline: Duration,
    ) -> Result<Vec<AgentFinal>, TransportError> {
        ZenohWorld::collect_finals(self, expected, deadline)
    }
    fn stats(&self) -> &WorldStats {
        ZenohWorld::stats(self)
    }
}
