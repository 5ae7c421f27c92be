//! hawk-bus's integration tests, one binary: one module per concern (the allocation-counting
//! test keeps a binary of its own: it installs a global allocator).
mod codec_props;
#[cfg(feature = "iceoryx2")]
#[path = "../common/mod.rs"]
mod common;
#[cfg(feature = "iceoryx2")]
mod contract;
mod final_account;
#[cfg(feature = "iceoryx2")]
mod hostile_live;
#[cfg(feature = "iceoryx2")]
mod ipc_lockstep;
