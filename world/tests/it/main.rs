//! hawk-world's integration tests, one binary: one module per concern.
mod common;
mod lost;
mod referee;
