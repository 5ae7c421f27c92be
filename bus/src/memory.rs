//! The in-memory transport: world and agents in one process, stepped by one thread.
//!
//! It carries exactly the messages the iceoryx2 transport carries, with the same delivery
//! rule, so the in-process engine and the multi-process runtime hand guidance the same
//! inputs. Peer messages are kept per sender for the last `max_delay + 2` sends: an agent that
//! decides tick k reads the messages of tick k−1 even when a peer has already sent its tick-k
//! one, and a message delayed by d ≤ max_delay ticks (sent at k−1−d) is still there.

use crate::transport::{AgentPort, AgentTick, TransportError, WorldPort};
use hawk_model::msg::{AgentReport, PeerMessage};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Duration;

#[derive(Debug, Default)]
struct Shared {
    ticks: Vec<Option<AgentTick>>,
    reports: Vec<Option<AgentReport>>,
    /// Per sender: its latest `history` peer messages, oldest first.
    radio: Vec<VecDeque<PeerMessage>>,
    history: usize,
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
                ticks: vec![None; n_agents],
                reports: vec![None; n_agents],
                radio: vec![VecDeque::new(); n_agents],
                history,
            })),
        }
    }

    pub fn world(&self) -> MemoryWorld {
        MemoryWorld {
            shared: self.shared.clone(),
        }
    }

    pub fn agent(&self, id: u32) -> MemoryAgent {
        MemoryAgent {
            id,
            shared: self.shared.clone(),
        }
    }
}

#[derive(Debug)]
pub struct MemoryWorld {
    shared: Rc<RefCell<Shared>>,
}

#[derive(Debug)]
pub struct MemoryAgent {
    id: u32,
    shared: Rc<RefCell<Shared>>,
}

impl WorldPort for MemoryWorld {
    fn publish(&mut self, ticks: &[AgentTick]) -> Result<(), TransportError> {
        let mut sh = self.shared.borrow_mut();
        for t in ticks {
            let slot = sh
                .ticks
                .get_mut(t.observation.agent as usize)
                .ok_or_else(|| {
                    TransportError::Other(format!("no agent {}", t.observation.agent))
                })?;
            *slot = Some(t.clone());
        }
        Ok(())
    }

    fn collect(
        &mut self,
        tick: u64,
        expected: &[u32],
        _deadline: Duration,
    ) -> Result<Vec<AgentReport>, TransportError> {
        let mut sh = self.shared.borrow_mut();
        let mut out = Vec::with_capacity(expected.len());
        for &id in expected {
            if let Some(slot) = sh.reports.get_mut(id as usize) {
                if let Some(r) = slot.take() {
                    if r.tick == tick {
                        out.push(r);
                    }
                }
            }
        }
        out.sort_by_key(|r| r.agent);
        Ok(out)
    }
}

impl AgentPort for MemoryAgent {
    fn next(&mut self, timeout: Duration) -> Result<(AgentTick, Vec<PeerMessage>), TransportError> {
        let mut sh = self.shared.borrow_mut();
        // One thread drives everything: if no tick is waiting, none will arrive.
        let tick = sh
            .ticks
            .get_mut(self.id as usize)
            .and_then(Option::take)
            .ok_or(TransportError::Timeout(timeout))?;
        let mut wanted: Vec<(u32, u64)> = match tick.observation.tick.checked_sub(1) {
            Some(prev) => tick.deliver_from.iter().map(|&s| (s, prev)).collect(),
            None => Vec::new(),
        };
        wanted.extend_from_slice(&tick.late);
        wanted.sort_unstable();
        wanted.dedup();
        let inbox = wanted
            .iter()
            .filter_map(|&(s, t)| sh.radio.get(s as usize)?.iter().find(|m| m.tick == t))
            .cloned()
            .collect();
        Ok((tick, inbox))
    }

    fn send(&mut self, report: &AgentReport, peer: &PeerMessage) -> Result<(), TransportError> {
        let mut sh = self.shared.borrow_mut();
        let i = self.id as usize;
        if i >= sh.reports.len() {
            return Err(TransportError::Other(format!("no agent {i}")));
        }
        sh.reports[i] = Some(report.clone());
        let history = sh.history;
        let slots = &mut sh.radio[i];
        if slots.len() >= history {
            slots.pop_front();
        }
        slots.push_back(peer.clone());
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
}
