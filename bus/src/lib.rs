//! hawk's bus: the wire codec of the model's messages and the transports that carry them.
//!
//! One interface ([`transport`]) with three implementations: [`memory`] (one process, the
//! in-process engine), `ipc` (iceoryx2 shared memory between the processes of one host; the
//! `iceoryx2` feature) and [`zenoh`] (TCP, between processes on one host or many; the `zenoh`
//! feature). What every process transport shares — the run's name, the agent limit, the rule
//! that an agent speaks only as itself — is in [`run`]. Guidance code never sees a transport:
//! the agent side of a transport hands it only the peer messages the radio medium delivered.
#![warn(missing_docs)]

pub mod codec;
#[cfg(any(feature = "iceoryx2", feature = "zenoh"))]
mod inbox;
#[cfg(feature = "iceoryx2")]
pub mod ipc;
pub mod memory;
#[cfg(any(feature = "iceoryx2", feature = "zenoh"))]
mod pending;
#[cfg(any(feature = "iceoryx2", feature = "zenoh"))]
mod reports;
pub mod run;
pub mod stats;
pub mod transport;
pub mod zenoh;
