//! hawk's bus: the wire codec of the model's messages and the transports that carry them.
//!
//! One interface ([`transport`]) with three implementations: [`memory`] (one process, the
//! in-process engine), [`ipc`] (iceoryx2 shared memory between the processes of one host) and
//! [`zenoh`] (TCP, between processes on one host or many; the `zenoh` feature). Guidance code never sees
//! a transport: the agent side of a transport hands it only the peer messages the radio
//! medium delivered.
#![warn(missing_docs)]

pub mod codec;
mod inbox;
pub mod ipc;
pub mod memory;
mod pending;
mod reports;
pub mod stats;
pub mod transport;
pub mod zenoh;
