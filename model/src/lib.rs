//! hawk's pure model: the frame, the fixed-wing UAV dynamics (1)–(5), the threat interception
//! model (7)–(12), targets, the communication graph (6), the parameters of Table 1, scenarios
//! and the messages the processes exchange.
//!
//! Nothing here touches a clock, a file, a process or a transport: every function is a pure
//! function of its arguments, so the same inputs give the same bits.
//!
//! A scenario loaded and its seeded initial state drawn:
//!
//! ```
//! use hawk_model::scenario::Scenario;
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/paper-4.1.toml");
//! let scenario = Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
//! assert_eq!(scenario.n_uavs, 6);
//! let init = scenario.initial_state(scenario.seed);
//! assert_eq!(init.uavs.len(), scenario.n_uavs);
//! // Same seed, same bits.
//! assert_eq!(init.uavs, scenario.initial_state(scenario.seed).uavs);
//! ```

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
pub use state::{Attitude, Loads, TargetState, ThreatState, UavState};
