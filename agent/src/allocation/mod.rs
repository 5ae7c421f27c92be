//! Upper layer: blockade anchor allocation and target selection (paper §3.1).

pub mod cbba;
pub mod replan;
pub mod selection;
pub mod sphere;
