//! What every child process of a run (`hawk world`, `hawk agent`) does first: agree on the
//! protocol, tie its life to the launcher's, and make room for the run's shared-memory file
//! descriptors.

use super::args::ChildArgs;
use crate::error::{Classify, Failure};
use crate::process::raise_open_files;
use anyhow::anyhow;
use hawk_model::msg::PROTOCOL_VERSION;
use nix::sys::prctl::set_pdeathsig;
use nix::sys::signal::Signal;
use nix::unistd::getppid;

/// The start of `hawk world` / `hawk agent`: a protocol mismatch is bad input (exit 2); a
/// launcher that is already gone is a runtime failure (exit 3).
pub fn start_child(args: &ChildArgs) -> Result<(), Failure> {
    if args.protocol != PROTOCOL_VERSION {
        return Err(Failure::BadInput(anyhow!(
            "protocol version mismatch: the launcher speaks {}, this hawk binary speaks {PROTOCOL_VERSION}",
            args.protocol
        )));
    }
    // SIGKILL, not SIGTERM: a child stuck in a wait must not outlive a dead launcher.
    set_pdeathsig(Signal::SIGKILL)
        .map_err(|e| anyhow!("setting the parent-death signal: {e}"))
        .runtime()?;
    // The launcher may have died between fork and prctl; then the signal never comes.
    let parent = getppid().as_raw();
    if u32::try_from(parent).ok() != Some(args.parent) {
        return Err(Failure::Runtime(anyhow!(
            "the launcher (pid {}) is gone (parent is now {parent})",
            args.parent
        )));
    }
    raise_open_files();
    Ok(())
}
