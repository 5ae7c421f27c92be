//! Leftovers of earlier runs that crashed (a SIGKILLed launcher, a power cut). Where a run's
//! objects are and how their names carry its id is the transport's business
//! ([`hawk_bus::ipc::config::runs_on_disk`]); this module only decides: a run is stale when
//! the launcher that named it is gone (its pid is in the id, see [`run_id_launcher`]) and none
//! of its iceoryx2 nodes is alive; then all of it is removed.

use crate::process::pid_alive;
use hawk_bus::ipc::config::runs_on_disk;
use hawk_bus::ipc::{self, CleanupReport, RunId};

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

/// Removes every stale run; returns the ids removed and what was cleaned.
pub fn clean_stale_runs() -> Vec<(String, CleanupReport)> {
    let mut cleaned = Vec::new();
    for id in runs_on_disk() {
        let Some(launcher) = run_id_launcher(&id) else {
            continue;
        };
        if pid_alive(launcher) {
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
}
