//! hawk's pure model: the frame, the fixed-wing UAV dynamics (1)–(5), the threat interception
//! model (7)–(12), targets, the communication graph (6), the parameters of Table 1, scenarios
//! and the messages the processes exchange.
//!
//! Nothing here touches a clock, a file, a process or a transport: every function is a pure
//! function of its arguments, so the same inputs give the same bits.

#![warn(missing_docs)]

pub mod comm;
pub mod dynamics;
pub mod frame;
pub mod method;
pub mod msg;
pub mod params;
pub mod scenario;
pub mod state;
pub mod target;
pub mod threat;

pub use frame::{Vec3, G};
pub use method::SafetyMethod;
pub use params::{Params, PeerRule};
pub use state::{Loads, TargetState, ThreatState, UavState};
