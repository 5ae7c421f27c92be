//! hawk's guidance: the three layers of the paper, one folder each, and [`decide()`](decide::decide), which
//! composes them for one UAV and one tick.
//!
//! - [`allocation`] — upper layer: task sphere and anchors (21)–(23), CBBA, target choice (24)–(31)
//! - [`guidance`] — middle layer: PN+PP pursuit (32)–(39), time-to-go consensus (40)–(46)
//! - [`safety`] — lower layer: velocity-obstacle CBF (47)–(58) and the paper's baselines
//!
//! Pure: no transport, no clock, no files. Peers are known only from the messages delivered.
//!
//! One decision of UAV 0 at tick 0, with the targets in sight and no peer heard yet:
//!
//! ```
//! use hawk_agent::{decide, AgentConfig, Memory};
//! use hawk_model::msg::{Observation, Track};
//! use hawk_model::scenario::Scenario;
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
//! let scenario = Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
//! let init = scenario.initial_state(1);
//! let cfg = AgentConfig {
//!     id: 0,
//!     n_agents: init.uavs.len(),
//!     dt: scenario.dt,
//!     params: scenario.params.clone(),
//!     method: scenario.safety,
//! };
//! let mut mem = Memory::new(cfg, init.uavs[0]);
//! let targets = init.targets.iter().enumerate().map(|(i, t)| Track {
//!     id: i as u32,
//!     pos: t.pos.into(),
//!     vel: t.vel.into(),
//! });
//! let obs = Observation { tick: 0, t: 0.0, agent: 0, targets: targets.collect(), threats: vec![] };
//! let decision = decide(&obs, &[], &mut mem);
//! assert!(decision.u.iter().all(|c| c.is_finite()));
//! assert_eq!(decision.message.sender, 0);
//! ```

#![warn(missing_docs)]

pub mod allocation;
pub mod decide;
pub mod guidance;
pub mod safety;

pub use decide::{
    decide, decide_into, decide_timed, tick, tick_into, tick_timed, AgentConfig, Decision, Layer,
    Memory, Stopwatch,
};
