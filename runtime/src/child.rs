//! What every child process the launcher starts (`hawk run-world`, `hawk run-agent`) does
//! first: read its run file, agree on the protocol, and tie its life to the launcher's.

use super::setup::RunFile;
use crate::error::{Classify, Failure};
use anyhow::anyhow;
use nix::sys::prctl::set_pdeathsig;
use nix::sys::signal::Signal;
use nix::unistd::getppid;
use std::path::Path;

/// The start of a launcher's child: an unreadable run file or another protocol is bad input
/// (exit 2); a launcher that is already gone is a runtime failure (exit 3).
pub fn start_child(run: &Path, parent: u32) -> Result<RunFile, Failure> {
    let file = RunFile::read(run).bad_input()?;
    file.setup.check_protocol().bad_input()?;
    tie_to_parent(parent)?;
    Ok(file)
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
