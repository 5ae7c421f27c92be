//! One run = one iceoryx2 namespace.
//!
//! Every process of a run builds its iceoryx2 [`Config`] from the same [`RunId`]: the run id
//! becomes `global.prefix`, so every shared-memory object and file of the run carries it, two
//! runs (or two tests) on one machine never see each other, and a dead node's resources are
//! cleaned with the same config that created them (ARCHITECTURE.md, "iceoryx2 facts").

use crate::run::RunId;
use crate::transport::TransportError;
use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use std::fmt;
use std::path::{Path, PathBuf};

/// What the name of every shared-memory object and file of every run starts with, before
/// the run id ([`run_prefix`]).
pub const RUN_PREFIX: &str = "hawk_";

/// Where iceoryx2 keeps the files of every run (its `global.root-path`: node and service
/// descriptions, and one tag file per node and service it opens — N² of them for N agents,
/// as every agent opens every peer's radio): in tmpfs, beside the run's shared memory,
/// instead of iceoryx2's default `/tmp/iceoryx2/`. On a disk file system creating those
/// files was most of a run's start-up — 2.0 to 6.1 s at N = 64 on ext4, where each new inode
/// scans for recently deleted ones, against 0.3 to 0.4 s here (measured in BENCHMARKS.md) —
/// and nothing of it needs to outlive the machine's uptime.
pub const ROOT_PATH: &str = "/dev/shm/hawk-iceoryx2/";

/// The iceoryx2 `global.prefix` of `run`: [`RUN_PREFIX`], the id, `_`.
pub fn run_prefix(run: &RunId) -> String {
    format!("{RUN_PREFIX}{}_", run.as_str())
}

pub(crate) fn other(context: &str, e: impl fmt::Debug) -> TransportError {
    TransportError::Backend {
        what: context.to_owned(),
        detail: format!("{e:?}"),
    }
}

/// Connections a subscriber keeps to publishers that have left while it still had their
/// samples queued or borrowed. Each radio, tick and report service has one publisher, so
/// over a run a subscriber sees at most a few leave (a killed agent, its replacement); above
/// this, iceoryx2 drops the oldest such connection's undelivered data with a warning.
///
/// iceoryx2's default is 128, and every subscriber allocates `128 + max_publishers`
/// connection slots up front (~3.6 KiB each, written when created): 460 KiB of heap per
/// subscriber, 29 MiB of an agent's 41 MiB peak at N = 64 (63 radio subscribers and a tick
/// subscriber). It must not be below `subscriber_max_borrowed_samples`.
const EXPIRED_CONNECTIONS: usize = 4;

/// The iceoryx2 config of a run: the defaults with the run's prefix, its files in
/// [`ROOT_PATH`], and iceoryx2's automatic
/// dead-node cleanup (on node creation, node drop and service open) switched off: with it on,
/// nodes created concurrently (agents starting together) intermittently broke each other's
/// ports in our tests. Dead nodes are cleaned explicitly with [`clean_dead_nodes`] instead —
/// by the world or launcher, at points where no node is being created. And a small expired
/// connection buffer (`EXPIRED_CONNECTIONS`).
pub fn run_config(run: &RunId) -> Result<Config, TransportError> {
    let mut config = Config::default();
    config.global.prefix =
        FileName::new(run_prefix(run).as_bytes()).map_err(|e| other("run prefix", e))?;
    config.global.set_root_path(
        &iceoryx2::prelude::Path::new(ROOT_PATH.as_bytes()).map_err(|e| other("root path", e))?,
    );
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    config.global.service.cleanup_dead_nodes_on_open = false;
    config
        .defaults
        .publish_subscribe
        .subscriber_expired_connection_buffer = EXPIRED_CONNECTIONS;
    Ok(config)
}

/// What [`clean_dead_nodes`] / [`remove_run`] found and did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Nodes of the run still alive (their owners have not exited).
    pub alive: usize,
    /// Dead nodes (crashed or SIGKILLed processes) whose stale resources were removed.
    pub dead_cleaned: usize,
    /// Dead nodes that could not be cleaned (another process is cleaning, or permissions).
    pub dead_failed: usize,
    /// Nodes in an inaccessible or undefined state.
    pub unknown: usize,
    /// Leftover files of the run removed by [`remove_run`].
    pub files_removed: usize,
}

/// Remove the stale resources of every dead node of the run, and count the live ones.
///
/// Safe to call while the run is going on: live nodes are left alone. This is what lets a
/// replacement agent reuse the services of one that was killed.
pub fn clean_dead_nodes(run: &RunId) -> Result<CleanupReport, TransportError> {
    clean_dead_nodes_of(&run_config(run)?)
}

/// [`clean_dead_nodes`] for the run whose iceoryx2 config is `config`.
pub(crate) fn clean_dead_nodes_of(config: &Config) -> Result<CleanupReport, TransportError> {
    let mut report = CleanupReport::default();
    Node::<ipc::Service>::list(config, |state| {
        match state {
            NodeState::Alive(_) => report.alive += 1,
            NodeState::Dead(dead) => match dead.try_remove_stale_resources() {
                Ok(()) => report.dead_cleaned += 1,
                Err(_) => report.dead_failed += 1,
            },
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => report.unknown += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| other("listing nodes", e))?;
    Ok(report)
}

/// The names of the nodes registered with `config` that are alive (`alive`) or dead.
pub(crate) fn node_names(config: &Config, alive: bool) -> Result<Vec<String>, TransportError> {
    let mut names = Vec::new();
    Node::<ipc::Service>::list(config, |state| {
        let view = match (&state, alive) {
            (NodeState::Alive(view), true) => view.details(),
            (NodeState::Dead(view), false) => view.details(),
            _ => &None,
        };
        if let Some(details) = view {
            names.push(details.name().as_str().to_owned());
        }
        CallbackProgression::Continue
    })
    .map_err(|e| other("listing nodes", e))?;
    Ok(names)
}

/// The names of the run's dead nodes: their process is gone but their resources are still
/// registered (remove them with [`clean_dead_nodes`]).
pub fn dead_node_names(run: &RunId) -> Result<Vec<String>, TransportError> {
    node_names(&run_config(run)?, false)
}

/// The names of the live nodes of the run (for diagnostics and readiness checks).
pub fn alive_node_names(run: &RunId) -> Result<Vec<String>, TransportError> {
    node_names(&run_config(run)?, true)
}

/// Where iceoryx2 puts the run's objects: POSIX shared memory (`/dev/shm` on Linux) and the
/// config's root path with its subdirectories — once, when the root is inside `/dev/shm`
/// ([`ROOT_PATH`]), which the search of `/dev/shm` goes through anyway.
fn run_dirs(config: &Config) -> Vec<PathBuf> {
    let shm = PathBuf::from("/dev/shm");
    let root = PathBuf::from(config.global.root_path().to_string());
    if root.starts_with(&shm) {
        vec![shm]
    } else {
        vec![shm, root]
    }
}

fn prefixed_files(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        if kind.is_dir() {
            prefixed_files(&path, prefix, out);
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path);
        }
    }
}

/// The ids of the runs that have objects on this machine (shared memory, iceoryx2's root
/// path), as far as a file name tells them: an id is read up to the first `_` after
/// [`RUN_PREFIX`], so an id with `_` in it is listed by its head only (the ids of
/// [`RunId::unique`] with a label without `_` are listed whole).
pub fn runs_on_disk() -> Vec<String> {
    let dirs = match RunId::new("probe").and_then(|r| run_config(&r)) {
        Ok(config) => run_dirs(&config),
        Err(_) => vec![PathBuf::from("/dev/shm")],
    };
    let mut files = Vec::new();
    for dir in dirs {
        prefixed_files(&dir, RUN_PREFIX, &mut files);
    }
    let mut ids: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let name = f.file_name()?.to_string_lossy();
            let (id, _) = name.strip_prefix(RUN_PREFIX)?.split_once('_')?;
            Some(id.to_owned())
        })
        .collect();
    ids.sort();
    ids.dedup();
    ids
}

/// Every file of the run still on disk or in shared memory.
pub fn leftover_files(run: &RunId) -> Result<Vec<PathBuf>, TransportError> {
    let config = run_config(run)?;
    let prefix = run_prefix(run);
    let mut out = Vec::new();
    for dir in run_dirs(&config) {
        prefixed_files(&dir, &prefix, &mut out);
    }
    out.sort();
    Ok(out)
}

/// End of a run: clean dead nodes, then — only when no node of the run is alive — remove the
/// run's remaining files (after a clean exit that is the one `*.global_mgmt` segment per prefix
/// iceoryx2 keeps on purpose, ARCHITECTURE.md, "iceoryx2 facts").
///
/// Refuses (returns an error) while a node of the run is alive, since removing the management
/// segment under a live process would break it.
pub fn remove_run(run: &RunId) -> Result<CleanupReport, TransportError> {
    let mut report = clean_dead_nodes(run)?;
    if report.alive > 0 {
        return Err(TransportError::RunInUse {
            run: run.to_string(),
            alive: report.alive,
        });
    }
    for path in leftover_files(run)? {
        // A file that vanished in between (another cleaner) is fine.
        match std::fs::remove_file(&path) {
            Ok(()) => report.files_removed += 1,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(other(&format!("removing {}", path.display()), e)),
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_has_its_own_prefix_and_config() {
        let a = RunId::unique("t");
        assert_eq!(run_prefix(&a), format!("hawk_{a}_"));
        assert!(run_config(&a).is_ok());
    }
}
