//! Leftovers of earlier runs that crashed (a SIGKILLed launcher, a power cut): every
//! shared-memory object and file of a run carries the prefix `hawk_<run id>_`. A run is stale
//! when the launcher that named it is gone (its pid is in the id, see [`run_id_launcher`])
//! and none of its iceoryx2 nodes is alive; then all of it is removed.

use hawk_bus::ipc::{self, CleanupReport, RunId};
use nix::errno::Errno;
use nix::sys::signal::kill;
use nix::unistd::Pid;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The label of the launcher's run ids; with no `_` in it, a file name's run id ends at the
/// first `_` after `hawk_`.
pub const RUN_LABEL: &str = "hawk";

/// The pid of the process that made run id `id` with [`RunId::unique`]
/// (`<label>-<pid>-<clock>-<counter>`), if it has that form.
pub fn run_id_launcher(id: &str) -> Option<u32> {
    let mut parts = id.rsplitn(4, '-');
    let (_counter, _clock, pid, label) =
        (parts.next()?, parts.next()?, parts.next()?, parts.next()?);
    if label.is_empty() {
        return None;
    }
    pid.parse().ok()
}

fn process_exists(pid: u32) -> bool {
    let Ok(raw) = i32::try_from(pid) else {
        return false;
    };
    // Signal 0 only checks; EPERM means it exists under another user.
    !matches!(kill(Pid::from_raw(raw), None), Err(Errno::ESRCH))
}

/// Where iceoryx2 keeps a run's objects: POSIX shared memory and its root path.
fn resource_dirs() -> Vec<PathBuf> {
    let mut dirs = vec![PathBuf::from("/dev/shm")];
    if let Ok(probe) = RunId::new("probe").and_then(|r| ipc::run_config(&r)) {
        dirs.push(PathBuf::from(probe.global.root_path().to_string()));
    }
    dirs
}

fn collect_ids(dir: &Path, out: &mut BTreeSet<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            collect_ids(&entry.path(), out);
            continue;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(rest) = name.strip_prefix("hawk_") {
            if let Some((id, _)) = rest.split_once('_') {
                out.insert(id.to_owned());
            }
        }
    }
}

/// Run ids with objects on this machine.
pub fn runs_on_disk() -> BTreeSet<String> {
    let mut ids = BTreeSet::new();
    for dir in resource_dirs() {
        collect_ids(&dir, &mut ids);
    }
    ids
}

/// Removes every stale run; returns the ids removed and what was cleaned.
pub fn clean_stale_runs() -> Vec<(String, CleanupReport)> {
    let mut cleaned = Vec::new();
    for id in runs_on_disk() {
        let Some(launcher) = run_id_launcher(&id) else {
            continue;
        };
        if process_exists(launcher) {
            continue;
        }
        let Ok(run) = RunId::new(&id) else {
            continue;
        };
        // remove_run refuses while any node of the run is alive.
        if let Ok(report) = ipc::remove_run(&run) {
            cleaned.push((id, report));
        }
    }
    cleaned
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_launcher_pid_is_read_from_a_unique_id() {
        let id = RunId::unique(RUN_LABEL);
        assert_eq!(run_id_launcher(id.as_str()), Some(std::process::id()));
        assert_eq!(run_id_launcher("a-b-c-12-ff-0"), Some(12));
        assert_eq!(run_id_launcher("12-ff-0"), None);
        assert_eq!(run_id_launcher("x-notapid-ff-0"), None);
    }

    #[test]
    fn a_live_process_exists_and_a_huge_pid_does_not() {
        assert!(process_exists(std::process::id()));
        assert!(!process_exists(u32::MAX));
    }
}
