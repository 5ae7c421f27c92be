//! hawk-model's integration tests, one binary: one module per concern.
mod dynamics;
mod faults;
mod placement;
mod scenario;
mod threat;
