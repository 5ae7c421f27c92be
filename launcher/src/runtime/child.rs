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
    tie_to_parent(args.parent)?;
    raise_open_files();
    Ok(())
}

/// A child of a launcher dies with it: SIGKILL when the launcher (`parent`) goes, and a
/// runtime failure (exit 3) if it is already gone.
pub fn tie_to_parent(parent: u32) -> Result<(), Failure> {
    // SIGKILL, not SIGTERM: a child stuck in a wait must not outlive a dead launcher.
    set_pdeathsig(Signal::SIGKILL)
        .map_err(|e| anyhow!("setting the parent-death signal: {e}"))
        .runtime()?;
    // The launcher may have died between fork and prctl; then the signal never comes.
    let now = getppid().as_raw();
    if u32::try_from(now).ok() != Some(parent) {
        return Err(Failure::Runtime(anyhow!(
            "the launcher (pid {parent}) is gone (parent is now {now})"
        )));
    }
    Ok(())
}
