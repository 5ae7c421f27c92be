//! Typed TOML scenarios: schema, validation, `KEY=VALUE` overrides and seeded initial states.
//!
//! A scenario file has top-level keys (`name`, `seed`, `dt`, `duration`, `safety`, the counts
//! `n_uavs` / `n_targets` / `n_threats`) and one table per concern: `[params]` (Table 1),
//! `[outcome]` (the referee's radii) and `[init]` (where the vehicles start). Every table is its
//! own struct with `deny_unknown_fields`, so a typo is an error; `[faults]` (lossy and late
//! links, killed and stalled agents) is [`Faults`].
//!
//! Units: metres, seconds, m/s; angles in degrees where the key ends in `_deg`. Positions are in
//! the inertial **z-down** frame (altitude = −z), so a point 1 km up is `[x, y, -1000.0]`.
//!
//! Loading ([`Scenario::from_toml_str`], [`Scenario::with_overrides`]) parses, applies overrides,
//! deserialises and validates; every error names the origin, the dotted key and the reason,
//! and carries line and column when the key is in the file.

mod error;
mod faults;
mod generate;
mod load;
mod locate;
mod placement;
mod schema;
mod validate;

pub use error::{ErrorKind, ScenarioError};
pub use faults::{DelayTicks, Faults, GilbertElliott, Kill, Stall, MAX_DELAY_TICKS};
pub use generate::{comm_connected, predicted_intercept, InitialState};
pub use load::split_override;
pub use placement::{place_on_nominal_paths, NominalFlight, PathSample, PlacementError};
pub use schema::{
    DistanceOf, Init, Outcome, Placement, Range, Scenario, TargetInit, TargetRegion, ThreatInit,
    ThreatRegion, UavInit, UavRegion, MAX_RECORDING_BYTES, MAX_TARGETS, MAX_THREATS, MAX_TICKS,
    MAX_UAVS,
};
