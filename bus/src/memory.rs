//! The in-memory transport: world and agents in one process, stepped by one thread.
//!
//! It carries exactly the messages the iceoryx2 transport carries, with the same delivery
//! rule, so the in-process engine and the multi-process runtime hand guidance the same
//! inputs. Peer messages are kept per sender for the last two ticks: an agent that decides
//! tick k reads the messages of tick k−1 even when a peer has already sent its tick-k one.

use crate::transport::{AgentPort, AgentTick, TransportError, WorldPort};
use hawk_model::msg::{AgentReport, PeerMessage};
use std::cell::RefCell;
use std::rc::Rc;
use std::time::Duration;

#[derive(Debug, Default)]
struct Shared {
    ticks: Vec<Option<AgentTick>>,
    reports: Vec<Option<AgentReport>>,
    /// Per sender: the latest two peer messages.
    radio: Vec<[Option<PeerMessage>; 2]>,
}

/// One run's in-memory bus; hand out one world port and one port per agent.
#[derive(Debug, Clone)]
pub struct MemoryBus {
    shared: Rc<RefCell<Shared>>,
}

impl MemoryBus {
    pub fn new(n_agents: usize) -> Self {
        MemoryBus {
            shared: Rc::new(RefCell::new(Shared {
                ticks: vec![None; n_agents],
                reports: vec![None; n_agents],
                radio: vec![[None, None]; n_agents],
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
        let k = tick.observation.tick;
        let mut inbox = Vec::with_capacity(tick.deliver_from.len());
        if k > 0 {
            for &s in &tick.deliver_from {
                if let Some(slots) = sh.radio.get(s as usize) {
                    if let Some(m) = slots.iter().flatten().find(|m| m.tick == k - 1) {
                        inbox.push(m.clone());
                    }
                }
            }
        }
        Ok((tick, inbox))
    }

    fn send(&mut self, report: &AgentReport, peer: &PeerMessage) -> Result<(), TransportError> {
        let mut sh = self.shared.borrow_mut();
        let i = self.id as usize;
        if i >= sh.reports.len() {
            return Err(TransportError::Other(format!("no agent {i}")));
        }
        sh.reports[i] = Some(report.clone());
        let slots = &mut sh.radio[i];
        slots.swap(0, 1);
        slots[1] = Some(peer.clone());
        Ok(())
    }
}
