//! Lower layer: the safety filter (paper §3.3) and the baselines of §4.2.
//!
//! - [`vo_cbf`] — the adaptive 3D velocity-obstacle CBF (47), its Lie derivatives (corrected
//!   (51)) and the threat-aware robust constraint (48)/(54) in both readings of its worst case
//! - [`horizon`] — beyond the paper: the worst-case threat term counted only while the threat
//!   could reach the danger zone within T_h (`vo-cbf-horizon`)
//! - [`multi`] — beyond the paper: the constraint against every threat that can reach the
//!   danger zone within T_h, not only the nearest (`vo-cbf-multi`)
//! - [`constraint`] — the closed-form CBF-QP solution (20)/(57) and the acceleration bound
//! - [`qp`] — the exact QP over the threat and peer half-spaces and the acceleration ball
//! - [`distance_cbf`] — baseline: high-order distance CBF with the adaptive ρ, threat
//!   behaviour ignored
//! - [`apf`] — baseline: artificial potential field repulsion
//! - [`uav_conflict`] — UAV–UAV deconfliction (constant-radius VO-CBF, shared responsibility)
//! - [`layer`] — what a method is: its threat layer ([`ThreatLayer`])
//! - [`methods`] — the methods, one file each, and their registry ([`threat_layer`])
//! - [`filter`](mod@filter) — the one entry point, [`filter()`](filter::filter)

pub mod apf;
pub mod constraint;
pub mod distance_cbf;
pub mod filter;
pub mod horizon;
pub mod layer;
pub mod methods;
pub mod multi;
pub mod qp;
pub mod uav_conflict;
pub mod vo_cbf;

pub use filter::{filter, filter_with, SafetyInput, SafetyOutput};
pub use layer::{Barrier, ThreatLayer, ThreatView};
pub use methods::threat_layer;
pub use uav_conflict::PeerTrack;
