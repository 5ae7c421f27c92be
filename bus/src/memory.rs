//! The in-memory transport: world and agents in one process, stepped by one thread.
//!
//! It carries exactly the messages the iceoryx2 transport carries, with the same delivery
//! rule, so the in-process engine and the multi-process runtime hand guidance the same
//! inputs. Peer messages are kept per sender for the last `max_delay + 2` sends: an agent that
//! decides tick k reads the messages of tick k−1 even when a peer has already sent its tick-k
//! one, and a message delayed by d ≤ max_delay ticks (sent at k−1−d) is still there.

use crate::transport::{AgentPort, AgentTick, TransportError, WorldPort};
use hawk_model::msg::{AgentReport, Observation, PeerMessage};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Duration;

#[derive(Debug, Default)]
struct Shared {
    /// Per agent: the tick published to it; a buffer kept from tick to tick so that
    /// publishing copies into allocations that already exist.
    ticks: Vec<AgentTick>,
    /// Per agent: `ticks[i]` holds a tick not yet read.
    ready: Vec<bool>,
    /// Per agent: its latest report, and whether it was sent since the world last collected.
    /// The slot stays filled so that the next report is copied over it, not moved in.
    reports: Vec<AgentReport>,
    sent: Vec<bool>,
    /// Per sender: its latest `history` peer messages, oldest first.
    radio: Vec<VecDeque<PeerMessage>>,
    history: usize,
}

/// `*dst = src.clone()`, but into `dst`'s existing vectors (the derived `Clone` has no
/// allocation-reusing `clone_from`). Destructured so that a new field cannot be forgotten.
fn copy_tick(dst: &mut AgentTick, src: &AgentTick) {
    let AgentTick {
        observation:
            Observation {
                tick,
                t,
                agent,
                targets,
                threats,
            },
        deliver_from,
        late,
        stop,
    } = src;
    let o = &mut dst.observation;
    o.tick = *tick;
    o.t = *t;
    o.agent = *agent;
    o.targets.clone_from(targets);
    o.threats.clone_from(threats);
    dst.deliver_from.clone_from(deliver_from);
    dst.late.clone_from(late);
    dst.stop = *stop;
}

/// `*dst = src.clone()` into `dst`'s existing CBBA vectors (see [`copy_tick`]).
fn copy_peer(dst: &mut PeerMessage, src: &PeerMessage) {
    let PeerMessage {
        sender,
        tick,
        pos,
        vel,
        t_go,
        target,
        target_claim,
        cbba,
    } = src;
    dst.sender = *sender;
    dst.tick = *tick;
    dst.pos = *pos;
    dst.vel = *vel;
    dst.t_go = *t_go;
    dst.target = *target;
    dst.target_claim = *target_claim;
    let hawk_model::msg::CbbaTables {
        generation,
        winners,
        bids,
        stamps,
    } = cbba;
    dst.cbba.generation = *generation;
    dst.cbba.winners.clone_from(winners);
    dst.cbba.bids.clone_from(bids);
    dst.cbba.stamps.clone_from(stamps);
}

/// One run's in-memory bus; hand out one world port and one port per agent.
#[derive(Debug, Clone)]
pub struct MemoryBus {
    shared: Rc<RefCell<Shared>>,
}

impl MemoryBus {
    /// A bus for a run without delayed messages.
    pub fn new(n_agents: usize) -> Self {
        Self::with_max_delay(n_agents, 0)
    }

    /// A bus that can hand over messages up to `max_delay` ticks late.
    pub fn with_max_delay(n_agents: usize, max_delay: u64) -> Self {
        let history = usize::try_from(max_delay)
            .unwrap_or(usize::MAX - 2)
            .saturating_add(2);
        MemoryBus {
            shared: Rc::new(RefCell::new(Shared {
                ticks: (0..n_agents).map(|_| AgentTick::default()).collect(),
                ready: vec![false; n_agents],
                reports: vec![AgentReport::default(); n_agents],
                sent: vec![false; n_agents],
                radio: vec![VecDeque::new(); n_agents],
                history,
            })),
        }
    }

    /// The world's port on this bus.
    pub fn world(&self) -> MemoryWorld {
        MemoryWorld {
            shared: self.shared.clone(),
        }
    }

    /// Agent `id`'s port on this bus.
    pub fn agent(&self, id: u32) -> MemoryAgent {
        MemoryAgent {
            id,
            shared: self.shared.clone(),
            wanted: Vec::new(),
        }
    }
}

/// The world's side of the in-memory bus.
#[derive(Debug)]
pub struct MemoryWorld {
    shared: Rc<RefCell<Shared>>,
}

/// One agent's side of the in-memory bus.
#[derive(Debug)]
pub struct MemoryAgent {
    id: u32,
    shared: Rc<RefCell<Shared>>,
    /// Scratch: the (sender, tick) pairs the current tick delivers.
    wanted: Vec<(u32, u64)>,
}

impl WorldPort for MemoryWorld {
    fn publish(&mut self, ticks: &[AgentTick]) -> Result<(), TransportError> {
        let mut sh = self.shared.borrow_mut();
        for t in ticks {
            let i = t.observation.agent as usize;
            let n_agents = sh.ticks.len();
            let slot = sh.ticks.get_mut(i).ok_or(TransportError::NoAgent {
                id: t.observation.agent,
                n_agents,
            })?;
            copy_tick(slot, t);
            sh.ready[i] = true;
        }
        Ok(())
    }

    /// Takes what is there: one thread drives the world and the agents, so every report of
    /// the tick was sent before the world collects; nothing more can arrive by waiting.
    fn collect_into(
        &mut self,
        tick: u64,
        expected: &[u32],
        _deadline: Duration,
        out: &mut Vec<AgentReport>,
    ) -> Result<(), TransportError> {
        let mut sh = self.shared.borrow_mut();
        let sh = &mut *sh;
        for &id in expected {
            let i = id as usize;
            if sh.sent.get(i).is_some_and(|&s| s) {
                sh.sent[i] = false;
                let r = &sh.reports[i];
                if r.tick == tick {
                    out.push(r.clone());
                }
            }
        }
        Ok(())
    }
}

impl MemoryAgent {
    /// Takes this agent's waiting tick out of the bus into `tick` (the bus keeps `tick`'s old
    /// buffer for the next publish). One thread drives everything: if no tick is waiting,
    /// none will arrive.
    fn take_tick(
        &self,
        sh: &mut Shared,
        timeout: Duration,
        tick: &mut AgentTick,
    ) -> Result<(), TransportError> {
        let i = self.id as usize;
        match sh.ready.get_mut(i) {
            Some(r) if *r => *r = false,
            _ => return Err(TransportError::Timeout(timeout)),
        }
        std::mem::swap(&mut sh.ticks[i], tick);
        Ok(())
    }

    /// The peer messages `tick` delivers, sorted by sender then tick, copied into `inbox`.
    fn fill_inbox(
        wanted: &mut Vec<(u32, u64)>,
        sh: &Shared,
        tick: &AgentTick,
        inbox: &mut Vec<PeerMessage>,
    ) {
        wanted.clear();
        if let Some(prev) = tick.observation.tick.checked_sub(1) {
            wanted.extend(tick.deliver_from.iter().map(|&s| (s, prev)));
        }
        wanted.extend_from_slice(&tick.late);
        wanted.sort_unstable();
        wanted.dedup();
        let mut n = 0;
        for &(s, t) in wanted.iter() {
            let Some(m) = sh
                .radio
                .get(s as usize)
                .and_then(|r| r.iter().find(|m| m.tick == t))
            else {
                continue;
            };
            match inbox.get_mut(n) {
                Some(slot) => copy_peer(slot, m),
                None => inbox.push(m.clone()),
            }
            n += 1;
        }
        inbox.truncate(n);
    }
}

impl AgentPort for MemoryAgent {
    fn next_into(
        &mut self,
        timeout: Duration,
        tick: &mut AgentTick,
        inbox: &mut Vec<PeerMessage>,
    ) -> Result<(), TransportError> {
        let mut sh = self.shared.borrow_mut();
        self.take_tick(&mut sh, timeout, tick)?;
        Self::fill_inbox(&mut self.wanted, &sh, tick, inbox);
        Ok(())
    }

    fn send(&mut self, report: &AgentReport, peer: &PeerMessage) -> Result<(), TransportError> {
        let mut sh = self.shared.borrow_mut();
        let i = self.id as usize;
        if i >= sh.reports.len() {
            return Err(TransportError::NoAgent {
                id: self.id,
                n_agents: sh.reports.len(),
            });
        }
        sh.reports[i].clone_from(report);
        sh.sent[i] = true;
        let history = sh.history;
        let slots = &mut sh.radio[i];
        // The oldest message leaves the history: its vectors take the new one.
        let leaving = if slots.len() >= history {
            slots.pop_front()
        } else {
            None
        };
        match leaving {
            Some(mut m) => {
                copy_peer(&mut m, peer);
                slots.push_back(m);
            }
            None => slots.push_back(peer.clone()),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hawk_model::msg::{CbbaTables, Observation};

    fn peer(sender: u32, tick: u64) -> PeerMessage {
        PeerMessage {
            sender,
            tick,
            pos: [0.0; 3],
            vel: [0.0; 3],
            t_go: 1.0,
            target: -1,
            target_claim: 0.0,
            cbba: CbbaTables::default(),
        }
    }

    fn agent_tick(agent: u32, tick: u64, from: Vec<u32>, late: Vec<(u32, u64)>) -> AgentTick {
        AgentTick {
            observation: Observation {
                tick,
                t: tick as f64,
                agent,
                targets: vec![],
                threats: vec![],
            },
            deliver_from: from,
            late,
            stop: false,
        }
    }

    #[test]
    fn hands_over_exactly_the_listed_messages_sorted_by_sender_then_tick() {
        let bus = MemoryBus::with_max_delay(3, 3);
        let mut w = bus.world();
        let mut a: Vec<MemoryAgent> = (0..3).map(|i| bus.agent(i)).collect();
        let report = |agent: u32, tick: u64| AgentReport {
            agent,
            tick,
            telemetry: Default::default(),
            next: hawk_model::msg::StateMsg {
                pos: [0.0; 3],
                speed: 1.0,
                chi: 0.0,
                gamma: 0.0,
            },
        };
        // Agents 1 and 2 send at ticks 0..=5.
        for k in 0..=5 {
            for s in [2, 1] {
                a[s as usize].send(&report(s, k), &peer(s, k)).unwrap();
            }
        }
        w.publish(&[agent_tick(0, 6, vec![2], vec![(1, 2), (2, 3), (1, 4)])])
            .unwrap();
        let (_, inbox) = a[0].next(Duration::ZERO).unwrap();
        let got: Vec<(u32, u64)> = inbox.iter().map(|m| (m.sender, m.tick)).collect();
        assert_eq!(got, vec![(1, 2), (1, 4), (2, 3), (2, 5)]);
        // Older than the last max_delay + 2 sends is gone.
        w.publish(&[agent_tick(0, 6, vec![], vec![(1, 0)])])
            .unwrap();
        assert!(a[0].next(Duration::ZERO).unwrap().1.is_empty());
    }

    #[test]
    fn a_report_is_collected_once_and_only_for_its_tick() {
        let bus = MemoryBus::new(2);
        let mut w = bus.world();
        let mut a: Vec<MemoryAgent> = (0..2).map(|i| bus.agent(i)).collect();
        let report = |agent: u32, tick: u64, n_x: f64| AgentReport {
            agent,
            tick,
            telemetry: hawk_model::msg::Telemetry {
                n_x,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut out = Vec::new();
        a[0].send(&report(0, 3, 1.5), &peer(0, 3)).unwrap();
        a[1].send(&report(1, 2, 2.5), &peer(1, 2)).unwrap();
        w.collect_into(3, &[0, 1], Duration::ZERO, &mut out)
            .unwrap();
        assert_eq!(out, vec![report(0, 3, 1.5)]);
        // Taken: a second look finds nothing, the stale one of agent 1 is gone too.
        out.clear();
        w.collect_into(3, &[0, 1], Duration::ZERO, &mut out)
            .unwrap();
        assert!(out.is_empty());
        // A new report over the old slot is the new one, whole.
        a[1].send(&report(1, 4, -0.5), &peer(1, 4)).unwrap();
        w.collect_into(4, &[1, 0, 7], Duration::ZERO, &mut out)
            .unwrap();
        assert_eq!(out, vec![report(1, 4, -0.5)]);
    }

    #[test]
    fn next_into_reused_buffers_hands_over_what_next_does() {
        let bus = MemoryBus::with_max_delay(3, 2);
        let mut w = bus.world();
        let mut a: Vec<MemoryAgent> = (0..3).map(|i| bus.agent(i)).collect();
        let mut tick = AgentTick::default();
        let mut inbox = Vec::new();
        for k in 1..8u64 {
            for s in [1, 2] {
                let mut m = peer(s, k - 1);
                // Tables of changing lengths, so that reused vectors must shrink and grow.
                m.cbba.winners = vec![s as i32; (k % 3) as usize];
                m.cbba.bids = vec![k as f64; (k % 4) as usize];
                m.cbba.stamps = vec![s as f64; 3];
                let report = AgentReport {
                    agent: s,
                    tick: k - 1,
                    telemetry: Default::default(),
                    next: hawk_model::msg::StateMsg {
                        pos: [0.0; 3],
                        speed: 1.0,
                        chi: 0.0,
                        gamma: 0.0,
                    },
                };
                a[s as usize].send(&report, &m).unwrap();
            }
            // Inboxes that grow and shrink from tick to tick.
            let from: Vec<u32> = if k % 2 == 0 { vec![1, 2] } else { vec![2] };
            let late = if k > 3 { vec![(1, k - 3)] } else { vec![] };
            let published = agent_tick(0, k, from, late);
            w.publish(std::slice::from_ref(&published)).unwrap();
            let (want_tick, want_inbox) = a[0].next(Duration::ZERO).unwrap();
            w.publish(std::slice::from_ref(&published)).unwrap();
            a[0].next_into(Duration::ZERO, &mut tick, &mut inbox)
                .unwrap();
            assert_eq!(tick, want_tick);
            assert_eq!(tick, published);
            assert_eq!(inbox, want_inbox);
            assert!(!inbox.is_empty());
            // Read once: nothing waits any more.
            assert!(a[0]
                .next_into(Duration::ZERO, &mut tick, &mut inbox)
                .is_err());
        }
    }
}
