//! Middle layer: hawk-inspired pursuit and time synchronisation (paper §3.2).

pub mod pursuit;
pub mod timesync;
