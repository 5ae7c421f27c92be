//! hawk-launcher's integration tests, one binary: one module per concern.
mod engine;
mod faults;
mod output;
mod streaming;
mod transports;
