//! hawk-bus's integration tests, one binary: one module per concern (the allocation-counting
//! test keeps a binary of its own: it installs a global allocator).
mod codec_props;
#[path = "../common/mod.rs"]
mod common;
mod final_account;
mod hostile_live;
mod ipc_lockstep;
