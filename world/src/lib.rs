//! hawk's world: the ground truth of threats and targets, the referee and the radio medium
//! (range and faults).
//!
//! Pure: [`World`] is stepped with the agents' reports and returns what each agent may see
//! next. The in-process engine and the world process drive the same code, so both produce
//! the same bits for the same scenario and seed.
//!
//! One world tick: the agents' ticks published, and no report back (every UAV silent, so the
//! world flies each on its last command and counts the miss):
//!
//! ```
//! use hawk_model::scenario::Scenario;
//! use hawk_world::{World, WorldConfig};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
//! let scenario = Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
//! let seed = 1;
//! let cfg = WorldConfig::of_scenario(&scenario, scenario.duration, seed);
//! let mut world = World::new(cfg, &scenario.initial_state(seed));
//! let ticks = world.begin_tick();
//! assert_eq!(ticks.len(), scenario.n_uavs);
//! let result = world.end_tick(&[]);
//! assert!(!result.done);
//! assert_eq!(world.tick(), 1);
//! assert!(world.uavs().iter().all(|u| u.missed == 1));
//! ```

#![warn(missing_docs)]

pub mod faults;
pub mod medium;
pub mod referee;
pub mod truth;
pub mod world;

pub use medium::{Delivery, Medium, MessageCounts};
pub use referee::{FailureCause, Failures, Outcome};
pub use truth::{UavStatus, UavTruth};
pub use world::{
    TickResult, World, WorldConfig, WorldEvent, WorldEventKind, LOST_AFTER_MISSED_DEFAULT,
};
