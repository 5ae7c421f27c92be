//! Not the transport: the bare barrier of `hawk bench`'s baseline and the test hooks.
//!
//! The baseline ("the floor": the least a lockstep tick over iceoryx2 can cost) moves opaque
//! frames through the very ports and wake-ups of [`IpcWorld`] and [`IpcAgent`] — no encoding,
//! decoding or validation — so it costs what iceoryx2 and the lockstep cost and nothing
//! else. The hooks let tests send what a broken or hostile process could, or lose wake-ups
//! as iceoryx2 might. The runtime calls none of this.

use super::config::other;
use super::*;
use std::time::Duration;

impl IpcWorld {
    /// Test hook: the next `n` wake-ups of the agents [`WorldPort::publish`](crate::transport::WorldPort::publish) would send are
    /// not sent, as if iceoryx2 had lost them (the ticks themselves are published).
    pub fn lose_wakeups(&mut self, n: u32) {
        self.withheld = n;
    }
}

impl IpcAgent {
    /// Publishes `frame` as it is — no encoding, no validation — on one of this agent's own
    /// services (and wakes the world after a report): the bytes a broken or hostile agent
    /// process could send, and what `hawk bench`'s floor sends. The runtime never calls it.
    /// A frame larger than the service's samples is refused here, as iceoryx2 would.
    pub fn send_raw(&mut self, to: OwnService, frame: &[u8]) -> Result<(), TransportError> {
        match to {
            OwnService::Radio => send_frame(&self.radio, frame),
            OwnService::Report => {
                send_frame(&self.report, frame)?;
                self.wake_world()
            }
        }
    }

    /// Test hook: the next `n` wake-ups of the world this agent would send are not sent, as
    /// if iceoryx2 had lost them (the frames themselves are published).
    pub fn lose_wakeups(&mut self, n: u32) {
        self.withheld = n;
    }
}

/// The world side of the bare barrier.
impl IpcWorld {
    /// Send `frames[i]` to agent i (as a tick would be) and wake the agents.
    pub fn publish_raw(&mut self, frames: &[Vec<u8>]) -> Result<(), TransportError> {
        if !self.ready {
            self.wait_for_agents(self.ready_timeout)?;
        }
        for (publisher, frame) in self.ticks.iter().zip(frames) {
            send_frame(publisher, frame)?;
        }
        let Some(wake) = &self.wake_agents else {
            return Err(TransportError::TicksOver);
        };
        wake.notify().map_err(|e| other("waking agents", e))?;
        Ok(())
    }

    /// Wait until every agent has sent at least one report frame since the last call (their
    /// bytes are dropped unread); false when `deadline` passed first. The same barrier as
    /// [`WorldPort::collect_into`](crate::transport::WorldPort::collect_into) (`gather`), with a drain that reads nothing.
    pub fn collect_raw(&mut self, deadline: Duration) -> Result<bool, TransportError> {
        let all: Vec<u32> = (0..self.n_agents as u32).collect();
        let mut got: Vec<()> = Vec::new();
        let missing = self.gather(
            &all,
            deadline,
            false,
            "waiting for reports",
            &mut got,
            |w, i| {
                let mut any = false;
                while w.reports[i]
                    .receive()
                    .map_err(|e| other("receiving report", e))?
                    .is_some()
                {
                    any = true;
                }
                Ok(any.then_some(()))
            },
        )?;
        Ok(missing == 0)
    }
}

/// The agent side of the bare barrier.
impl IpcAgent {
    /// Wait for a tick frame and hand each pending one's bytes to `on_tick` (oldest first).
    /// Err(Closed) once the world has left and no tick is waiting.
    pub fn next_raw(
        &mut self,
        timeout: Duration,
        mut on_tick: impl FnMut(&[u8]),
    ) -> Result<(), TransportError> {
        self.await_tick(timeout, |me| {
            let mut got = false;
            while let Some(sample) = me.tick.receive().map_err(|e| other("receiving tick", e))? {
                on_tick(sample.payload());
                got = true;
            }
            Ok(got)
        })
    }

    /// Drain the pending frames of the peers `ids` unread, as the runtime drains the peers a
    /// tick delivers from (ids that are not a peer are ignored).
    pub fn drain_peers_raw(&mut self, ids: &[u32]) -> Result<(), TransportError> {
        for peer in self.peers.iter_mut().filter(|p| ids.contains(&p.id)) {
            while peer
                .subscriber
                .receive()
                .map_err(|e| other("receiving peer message", e))?
                .is_some()
            {}
        }
        Ok(())
    }
}
