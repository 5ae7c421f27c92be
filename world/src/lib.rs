//! hawk's world: the ground truth of threats and targets, the referee and the radio medium
//! (range and faults).
//!
//! Pure: [`World`] is stepped with the agents' reports and returns what each agent may see
//! next. The in-process engine and the world process drive the same code, so both produce
//! the same bits for the same scenario and seed.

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
