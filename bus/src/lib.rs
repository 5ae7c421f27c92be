//! hawk's bus: the wire codec of the model's messages and the transports that carry them.
//!
//! One interface ([`transport`]) with two implementations: [`memory`] (one process, the
//! in-process engine) and iceoryx2 shared memory (between processes). Guidance code never sees
//! a transport: the agent side of a transport hands it only the peer messages the radio
//! medium delivered.
#![warn(missing_docs)]

pub mod codec;
pub mod ipc;
pub mod memory;
pub mod transport;
