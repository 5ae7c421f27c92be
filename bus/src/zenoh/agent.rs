//! An agent's side of the zenoh transport: a client of the world's router that hears its own
//! ticks, every peer's radio frames, the end of the run and the world's presence — all on one
//! channel, in the order zenoh delivered them.

use super::auth::{RunKey, Sealing};
use super::join::Joined;
use super::{last_number, zerr, Keys, Outlet};
use crate::codec;
use crate::inbox::{accept_tick, wanted_into, HeardFrames};
use crate::stats::{count, AgentStats};
use crate::transport::{AgentPort, AgentTick, ProcessAgent, TransportError};
use ::zenoh::bytes::ZBytes;
use ::zenoh::liveliness::LivelinessToken;
use ::zenoh::pubsub::Subscriber;
use ::zenoh::sample::SampleKind;
use ::zenoh::Wait;
use hawk_model::msg::{AgentFinal, AgentReport, PeerMessage, PROTOCOL_VERSION};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

/// How long an agent waits for a delivery before it looks whether its link to the world's
/// router is still up: a client whose router is gone does not see the router's presence
/// token vanish (it waits to reconnect), so the link itself is asked. The world's host lost,
/// an agent exits within the lease and this.
pub const WATCH: Duration = Duration::from_millis(100);

/// What zenoh's threads hand the agent's thread.
enum Inbound {
    Tick(ZBytes),
    /// A frame on `radio/{j}` (None: a key that names no agent).
    Radio(Option<u32>, ZBytes),
    /// The world's ticks are over (the frame, to be authenticated).
    End(ZBytes),
    /// The world tells this agent to die (the frame, to be authenticated).
    Kill(ZBytes),
    /// The world's presence token vanished: its process, host or link is gone.
    WorldGone,
}

/// Agent `id`'s ports over zenoh.
pub struct ZenohAgent {
    session: ::zenoh::Session,
    id: u32,
    n_agents: usize,
    inbound: Receiver<Inbound>,
    _subscribers: Vec<Subscriber<()>>,
    _token: LivelinessToken,
    report: Outlet,
    radio: Outlet,
    /// Tags this agent's frames and checks the ones it hears (a run with a key).
    sealing: Sealing,
    /// The keys the frames it hears come on: what their tags cover.
    tick_key: String,
    end_key: String,
    kill_key: String,
    radio_keys: Vec<String>,
    /// Frames heard from the peers, still encoded — decoded only when a tick delivers them,
    /// as over iceoryx2.
    heard: HeardFrames,
    last_tick: Option<u64>,
    ended: bool,
    world_gone: bool,
    frame: Vec<u8>,
    stats: AgentStats,
    tick_scratch: AgentTick,
    wanted: Vec<(u32, u64)>,
    other_version: Option<u32>,
}

/// Whether a frame heard on `key` is the world's (it carries the run's tag, if the run has a
/// key); one that is not is counted.
fn authentic(sealing: &Sealing, key: &str, payload: &ZBytes, stats: &mut AgentStats) -> bool {
    let ok = sealing.open(key, &payload.to_bytes()).is_some();
    if !ok {
        count(&mut stats.rejected, "unauthenticated");
    }
    ok
}

fn forward(tx: &Sender<Inbound>, what: Inbound) {
    // The agent's thread gone means the agent is ending: nothing to hand over.
    let _ = tx.send(what);
}

impl ZenohAgent {
    /// Agent `id`'s ports in the run it `joined`, on the session that joined it, its frames
    /// sealed with `key` if the run has one: its subscribers first, then its presence token —
    /// the world starts the run once every agent's token is there, so no tick is published
    /// before its subscriber exists. The token is tagged with the key over the join's nonce
    /// (`Sealing::presence_tag`): the world believes no other.
    pub fn open(
        joined: Joined,
        id: u32,
        key: Option<&RunKey>,
    ) -> Result<ZenohAgent, TransportError> {
        let Joined {
            session,
            setup,
            nonce,
        } = joined;
        let setup = &setup;
        let n_agents = setup.n_agents;
        crate::run::check_id(id, n_agents)?;
        let keys = Keys::new(&setup.run);
        let (tx, inbound) = mpsc::channel();
        let mut subscribers = Vec::with_capacity(4);
        let mut subscribe = |key: String, what: fn(&::zenoh::sample::Sample) -> Inbound| {
            let tx = tx.clone();
            session
                .declare_subscriber(key.clone())
                .callback(move |sample| forward(&tx, what(&sample)))
                .wait()
                .map(|s| subscribers.push(s))
                .map_err(|e| zerr(&format!("subscribing to {key}"), e))
        };
        subscribe(keys.tick(id), |s| Inbound::Tick(s.payload().clone()))?;
        subscribe(keys.radios(), |s| {
            Inbound::Radio(last_number(s.key_expr().as_str()), s.payload().clone())
        })?;
        subscribe(keys.end(), |s| Inbound::End(s.payload().clone()))?;
        subscribe(keys.kill(id), |s| Inbound::Kill(s.payload().clone()))?;
        let gone = tx.clone();
        let world = session
            .liveliness()
            .declare_subscriber(keys.world_alive())
            .callback(move |sample| {
                if sample.kind() == SampleKind::Delete {
                    forward(&gone, Inbound::WorldGone);
                }
            })
            .wait()
            .map_err(|e| zerr("watching the world's presence", e))?;
        subscribers.push(world);
        let report = Outlet::declare(&session, keys.report(id))?;
        let radio = Outlet::declare(&session, keys.radio(id))?;
        let sealing = Sealing::new(key, &setup.run);
        let tag = sealing.presence_tag(&keys.agent_alive_topic(id), &nonce);
        let token = session
            .liveliness()
            .declare_token(keys.agent_alive(id, &tag))
            .wait()
            .map_err(|e| zerr("declaring this agent's presence", e))?;
        Ok(ZenohAgent {
            session,
            id,
            n_agents,
            inbound,
            _subscribers: subscribers,
            _token: token,
            report,
            radio,
            sealing,
            tick_key: keys.tick(id),
            end_key: keys.end(),
            kill_key: keys.kill(id),
            radio_keys: (0..n_agents as u32).map(|j| keys.radio(j)).collect(),
            heard: HeardFrames::new(n_agents, setup.max_delay),
            last_tick: None,
            ended: false,
            world_gone: false,
            frame: Vec::with_capacity(4096),
            stats: AgentStats::default(),
            tick_scratch: AgentTick::default(),
            wanted: Vec::new(),
            other_version: None,
        })
    }

    /// This agent's id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// What this side saw so far.
    pub fn stats(&self) -> &AgentStats {
        &self.stats
    }

    /// Sends the world this agent's end-of-run account, on its report key.
    pub fn send_final(&mut self, account: &AgentFinal) -> Result<(), TransportError> {
        crate::run::own_account(self.id, account)?;
        self.frame.clear();
        codec::encode_into(account, self.n_agents, &mut self.frame)
            .map_err(|e| zerr("encoding final account", e))?;
        self.report.put(&self.sealing, &mut self.frame)
    }

    /// Files peer `sender`'s frame by its tick, undecoded but for the header (the oldest
    /// beyond what any tick can still deliver are dropped, as a radio subscriber of
    /// iceoryx2 drops them).
    fn hear(&mut self, sender: Option<u32>, payload: &ZBytes) {
        let Some(s) = sender.filter(|&s| (s as usize) < self.n_agents && s != self.id) else {
            count(&mut self.stats.rejected, "impostor");
            return;
        };
        let heard = payload.to_bytes();
        let Some(bytes) = self.sealing.open(&self.radio_keys[s as usize], &heard) else {
            return count(&mut self.stats.rejected, "unauthenticated");
        };
        let tick = match codec::peek_peer(bytes) {
            Err(e) => return count(&mut self.stats.rejected, e.label()),
            Ok((from, _)) if from != s => return count(&mut self.stats.rejected, "impostor"),
            Ok((_, tick)) => tick,
        };
        self.heard.file(s, tick, bytes, &mut self.stats);
    }

    /// The next delivery within `left`, looking at the link to the world's router every
    /// [`WATCH`] while none comes: `Some(WorldGone)` once the link is down, `None` when
    /// `left` passed.
    fn receive(&mut self, left: Duration) -> Result<Option<Inbound>, TransportError> {
        let until = Instant::now() + left;
        loop {
            let slice = until.saturating_duration_since(Instant::now()).min(WATCH);
            match self.inbound.recv_timeout(slice) {
                Ok(what) => return Ok(Some(what)),
                Err(RecvTimeoutError::Disconnected) => return Err(TransportError::SessionClosed),
                Err(RecvTimeoutError::Timeout) => {
                    if !self.router_linked() {
                        return Ok(Some(Inbound::WorldGone));
                    }
                    if Instant::now() >= until {
                        return Ok(None);
                    }
                }
            }
        }
    }

    /// The session still has its link to the world's router.
    fn router_linked(&self) -> bool {
        self.session.info().routers_zid().wait().next().is_some()
    }

    /// Decodes a tick frame into `newest` if it is valid, newer than the last one served
    /// and addressed here; true if it was.
    fn take_tick(&mut self, heard: &[u8], newest: &mut AgentTick, found: bool) -> bool {
        let Some(bytes) = self.sealing.open(&self.tick_key, heard) else {
            count(&mut self.stats.rejected, "unauthenticated");
            return false;
        };
        // Newer than the tick already found in this wait, too: a copy of it (a replay by a
        // session on the router) is an old tick, not a skipped one.
        let newest_seen = if found {
            Some(newest.observation.tick)
        } else {
            self.last_tick
        };
        let fresh = accept_tick(
            bytes,
            self.n_agents,
            self.id,
            newest_seen,
            &mut self.tick_scratch,
            &mut self.stats,
            &mut self.other_version,
        );
        if fresh {
            if found {
                self.stats.skipped_ticks += 1;
            }
            std::mem::swap(newest, &mut self.tick_scratch);
        }
        fresh
    }

    /// Handles one delivery; true if it was a valid tick (now in `newest`).
    fn handle(
        &mut self,
        what: Inbound,
        newest: &mut AgentTick,
        found: bool,
    ) -> Result<bool, TransportError> {
        match what {
            Inbound::Tick(bytes) => Ok(self.take_tick(&bytes.to_bytes(), newest, found)),
            Inbound::Radio(sender, bytes) => {
                self.hear(sender, &bytes);
                Ok(false)
            }
            Inbound::End(frame) => {
                self.ended |= authentic(&self.sealing, &self.end_key, &frame, &mut self.stats);
                Ok(false)
            }
            Inbound::WorldGone => {
                self.world_gone = true;
                Ok(false)
            }
            Inbound::Kill(frame) => {
                if authentic(&self.sealing, &self.kill_key, &frame, &mut self.stats) {
                    Err(TransportError::Killed)
                } else {
                    Ok(false)
                }
            }
        }
    }
}

impl ZenohAgent {
    /// The bare barrier's wait: the next tick frame, undecoded; peer frames dropped.
    pub(super) fn await_raw(
        &mut self,
        timeout: Duration,
        mut on_tick: impl FnMut(&[u8]),
    ) -> Result<(), TransportError> {
        let start = Instant::now();
        loop {
            let left = timeout.saturating_sub(start.elapsed());
            match self.receive(left)? {
                Some(Inbound::Tick(bytes)) => {
                    let heard = bytes.to_bytes();
                    if let Some(frame) = self.sealing.open(&self.tick_key, &heard) {
                        on_tick(frame);
                        return Ok(());
                    }
                }
                Some(Inbound::Radio(..)) => {}
                Some(Inbound::End(_)) => return Err(TransportError::Closed),
                Some(Inbound::Kill(_)) => return Err(TransportError::Killed),
                Some(Inbound::WorldGone) => return Err(TransportError::WorldGone),
                None => return Err(TransportError::Timeout(timeout)),
            }
        }
    }

    pub(super) fn put_own(
        &mut self,
        to: crate::run::OwnService,
        frame: &[u8],
    ) -> Result<(), TransportError> {
        self.frame.clear();
        self.frame.extend_from_slice(frame);
        match to {
            crate::run::OwnService::Radio => self.radio.put(&self.sealing, &mut self.frame),
            crate::run::OwnService::Report => self.report.put(&self.sealing, &mut self.frame),
        }
    }
}

impl AgentPort for ZenohAgent {
    /// Blocks on the agent's one channel until a valid tick arrives (then takes whatever
    /// else is already queued: a newer tick wins, the older is counted skipped), the world
    /// ends the run ([`TransportError::Closed`]) or vanishes (an error: it did not end the
    /// run), a kill arrives ([`TransportError::Killed`]), or `timeout` passes.
    fn next_into(
        &mut self,
        timeout: Duration,
        tick: &mut AgentTick,
        inbox: &mut Vec<PeerMessage>,
    ) -> Result<(), TransportError> {
        self.other_version = None;
        let start = Instant::now();
        let mut found = false;
        loop {
            if found {
                // Whatever is queued behind the tick: a newer tick, the end.
                while let Ok(what) = self.inbound.try_recv() {
                    found |= self.handle(what, tick, found)?;
                }
                break;
            }
            if self.ended {
                return Err(TransportError::Closed);
            }
            if self.world_gone {
                return Err(TransportError::WorldGone);
            }
            let left = timeout.saturating_sub(start.elapsed());
            let Some(what) = self.receive(left)? else {
                return Err(match self.other_version {
                    Some(found) => TransportError::VersionMismatch {
                        found,
                        ours: PROTOCOL_VERSION,
                    },
                    None => TransportError::Timeout(timeout),
                });
            };
            found = self.handle(what, tick, false)?;
        }
        let k = tick.observation.tick;
        self.last_tick = Some(k);
        wanted_into(tick, &mut self.wanted);
        self.heard
            .deliver_into(k, &self.wanted, inbox, &mut self.stats);
        Ok(())
    }

    fn send(&mut self, report: &AgentReport, peer: &PeerMessage) -> Result<(), TransportError> {
        crate::run::own_messages(self.id, report, peer)?;
        // The peer message first: see the module's "Why radio frames never race the ticks".
        self.frame.clear();
        codec::encode_into(peer, self.n_agents, &mut self.frame)
            .map_err(|e| zerr("encoding peer message", e))?;
        self.radio.put(&self.sealing, &mut self.frame)?;
        self.frame.clear();
        codec::encode_into(report, self.n_agents, &mut self.frame)
            .map_err(|e| zerr("encoding report", e))?;
        self.report.put(&self.sealing, &mut self.frame)
    }

    /// The world's router is still connected to this session. A client whose router died
    /// does not see the router's liveliness token vanish (it waits to reconnect), so the
    /// connection itself is asked: zenoh drops it as soon as the TCP link closes.
    fn world_alive(&mut self) -> bool {
        !self.world_gone && self.router_linked()
    }
}

/// A session whose router is gone would spend zenoh's close timeout (10 s) on the way out,
/// retrying the world's unreachable endpoint: an agent whose world is gone leaves its session
/// to the process's exit instead, which closes the sockets.
impl Drop for ZenohAgent {
    fn drop(&mut self) {
        if self.world_gone || !self.router_linked() {
            std::mem::forget(self.session.clone());
        }
    }
}

impl ProcessAgent for ZenohAgent {
    fn id(&self) -> u32 {
        ZenohAgent::id(self)
    }
    fn stats(&self) -> &AgentStats {
        ZenohAgent::stats(self)
    }
    fn send_final(&mut self, account: &AgentFinal) -> Result<(), TransportError> {
        ZenohAgent::send_final(self, account)
    }
}
