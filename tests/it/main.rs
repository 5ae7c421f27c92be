//! hawk's end-to-end tests, one binary: the real `hawk` binary and the launcher's library
//! driven as a user drives them. One binary links the launcher once instead of once per file;
//! each module is one concern.
mod bad_configs;
mod bench;
mod campaign;
mod common;
mod faults_mp;
mod golden;
mod hardening;
mod hosts;
mod multiprocess;
mod no_latency;
mod pilot;
mod python;
mod rerun;
mod shard;
mod soak;
mod without_zenoh;
mod zenoh;
