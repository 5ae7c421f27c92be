//! Leftovers of earlier runs that crashed (a SIGKILLed launcher, a power cut). Where a run's
//! objects are and how their names carry its id is the transport's business
//! ([`hawk_bus::ipc::config::runs_on_disk`]); this module only decides: a run is stale when
//! the launcher that named it is gone (its pid is in the id, see [`run_id_launcher`]) and none
//! of its iceoryx2 nodes is alive; then all of it is removed.

use hawk_bus::ipc::config::runs_on_disk;
use hawk_bus::ipc::{self, CleanupReport};
use hawk_bus::run::RunId;
use hawk_engine::meter::pid_alive;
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

/// The launcher's run file for its children ([`super::setup::RunFile`]), in the temp dir
/// (`hawk-<run id>.run.json`). The launcher removes it when the run ends; a SIGKILLed one
/// cannot, and a zenoh run leaves nothing in shared memory to be found by, so
/// [`clean_stale_runs`] sweeps these by their run id.
pub fn run_file(dir: &Path, run: &str) -> PathBuf {
    dir.join(format!("hawk-{run}{RUN_FILE_SUFFIX}"))
}

const RUN_FILE_SUFFIX: &str = ".run.json";

/// Where agent `id` of the run whose run file is `run_file` leaves the one line of a failed
/// decision for its launcher (`hawk-<run>.agent-<id>.fault`, beside the run file).
pub fn fault_file(run_file: &Path, id: u32) -> PathBuf {
    let name = run_file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(RUN_FILE_SUFFIX).unwrap_or(&name);
    run_file.with_file_name(format!("{stem}.agent-{id}.fault"))
}

/// Removes the run files in `dir` ([`run_file`]) of runs whose launcher is gone; returns how
/// many.
pub fn clean_stale_run_files(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(run) = name
            .to_str()
            .and_then(|n| n.strip_prefix("hawk-")?.strip_suffix(RUN_FILE_SUFFIX))
        else {
            continue;
        };
        let Some(launcher) = run_id_launcher(run) else {
            continue;
        };
        if !pid_alive(launcher) && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Removes every stale run; returns the ids removed and what was cleaned. Stale run files
/// ([`run_file`]) in the temp dir go too.
pub fn clean_stale_runs() -> Vec<(String, CleanupReport)> {
    let swept = clean_stale_run_files(&std::env::temp_dir());
    if swept > 0 {
        tracing::info!(files = swept, "removed stale run files");
    }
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

    /// A SIGKILLed launcher's run file is swept; a live launcher's, and files of other
    /// names, are not.
    #[test]
    fn stale_run_files_are_swept() {
        let dir = std::env::temp_dir().join(format!("hawk-stale-sweep-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let gone = run_file(&dir, &format!("hawk-{dead}-3b43eb06a30-0"));
        let live = run_file(&dir, RunId::unique(RUN_LABEL).as_str());
        let other = dir.join(format!("hawk-{dead}.toml"));
        for f in [&gone, &live, &other] {
            std::fs::write(f, "name = \"x\"\n").unwrap();
        }
        assert_eq!(clean_stale_run_files(&dir), 1);
        assert!(!gone.exists());
        assert!(live.exists() && other.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
