//! Not the transport: the bare barrier of `hawk bench --transport zenoh`'s floor — opaque
//! frames through the very keys, router and channels of [`ZenohWorld`] and [`ZenohAgent`],
//! no encoding, decoding or validation — so the floor over zenoh costs what zenoh and the
//! lockstep cost and nothing else (as the `ipc::bare` module over iceoryx2). The runtime calls
//! none of this.

use super::agent::ZenohAgent;
use super::world::ZenohWorld;
use crate::run::OwnService;
use crate::transport::TransportError;
use std::time::Duration;

impl ZenohWorld {
    /// Sends `frames[i]` to agent i, as a tick would be (after every agent joined).
    pub fn publish_raw(&mut self, frames: &[Vec<u8>]) -> Result<(), TransportError> {
        self.ensure_ready()?;
        for (i, frame) in frames.iter().enumerate().take(self.n_agents()) {
            self.put_tick(i, frame)?;
        }
        Ok(())
    }

    /// Waits until every agent has sent at least one report frame since the last call (their
    /// bytes are dropped unread); false when `deadline` passed first.
    pub fn collect_raw(&mut self, deadline: Duration) -> Result<bool, TransportError> {
        let all: Vec<u32> = (0..self.n_agents() as u32).collect();
        let mut got: Vec<()> = Vec::new();
        let missing = self.gather_raw(&all, deadline, &mut got)?;
        Ok(missing == 0)
    }
}

impl ZenohAgent {
    /// Waits for a tick frame and hands its bytes to `on_tick` (peer frames queued before it
    /// are dropped unread). Err(Closed) once the world ended the ticks.
    pub fn next_raw(
        &mut self,
        timeout: Duration,
        on_tick: impl FnMut(&[u8]),
    ) -> Result<(), TransportError> {
        self.await_raw(timeout, on_tick)
    }

    /// Publishes `frame` as it is on one of this agent's own keys: the bytes a broken or
    /// hostile agent could send, and what the floor sends.
    pub fn send_raw(&mut self, to: OwnService, frame: &[u8]) -> Result<(), TransportError> {
        self.put_own(to, frame)
    }
}
