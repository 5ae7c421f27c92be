//! hawk's guidance: the three layers of the paper, one folder each, and [`decide()`](decide::decide), which
//! composes them for one UAV and one tick.
//!
//! - [`allocation`] — upper layer: task sphere and anchors (21)–(23), CBBA, target choice (24)–(31)
//! - [`guidance`] — middle layer: PN+PP pursuit (32)–(39), time-to-go consensus (40)–(46)
//! - [`safety`] — lower layer: velocity-obstacle CBF (47)–(58) and the paper's baselines
//!
//! Pure: no transport, no clock, no files. Peers are known only from the messages delivered.

#![warn(missing_docs)]

pub mod allocation;
pub mod decide;
pub mod guidance;
pub mod safety;

pub use decide::{
    decide, decide_timed, tick, tick_timed, AgentConfig, Decision, Layer, Memory, Stopwatch,
};
