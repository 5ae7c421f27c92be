//! `hawk view RUN_DIR [-o FILE.rrd]`: a Rerun recording of a finished run folder, and the
//! same for `hawk run … --rerun` once its folder is written ([`write_recording`]).
//!
//! The recording is written by Rerun's Python SDK (`rerun-sdk`, pinned in
//! `tools/rerun/requirements.txt`), by the script `tools/rerun/hawk_rerun.py`, of which this
//! binary holds a copy ([`SCRIPT`]) that it feeds to the interpreter on standard input, so
//! `hawk view` works from any directory. The interpreter is `$HAWK_PYTHON`, else `python3`.
//! (The Rust `rerun` crate would add ~415 crates and ~9.5 min of cold release build on two
//! cores to a workspace that builds in ~6; the Python SDK is one `pip install` of wheels.)
//!
//! What is checked here, before any Python runs ([`check_run_folder`]): the folder exists, is
//! a run folder (`summary.json`, `agents.csv`, `world.csv`, `scenario.toml`, the CSVs with
//! hawk's headers) and is finished (`"interrupted": false`). A bad folder or output name, no
//! interpreter, or an interpreter without rerun-sdk is bad input (exit 2, one line saying
//! what to install); the script failing otherwise is a runtime failure (exit 3). The `.rrd`
//! is written under a temporary name and renamed when complete.

use anyhow::{anyhow, Context};
use clap::Args;
use hawk_output::{AGENT_COLUMNS, WORLD_COLUMNS};
use hawk_runtime::error::{Classify, Failure};
use std::ffi::OsString;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The recording script, `tools/rerun/hawk_rerun.py`, as this binary was built with it.
pub const SCRIPT: &str = include_str!("../../../tools/rerun/hawk_rerun.py");

/// The rerun-sdk version the script is written and tested against (its `REQUIRED`; pinned in
/// `tools/rerun/requirements.txt`).
pub const RERUN_SDK: &str = "0.47.0";

/// The environment variable naming the Python interpreter (default `python3`).
pub const PYTHON_VAR: &str = "HAWK_PYTHON";

/// The recording's file name in the run folder when none is given.
pub const DEFAULT_RRD: &str = "run.rrd";

/// The flags of `hawk view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// A finished run folder (what `hawk run` wrote).
    pub run_dir: PathBuf,
    /// The recording to write (must end in .rrd). Default: RUN_DIR/run.rrd.
    #[arg(short, long, value_name = "FILE.rrd")]
    pub out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Why a folder cannot be viewed.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// No folder of that name.
    #[error("{0}: no such folder")]
    Missing(PathBuf),
    /// A folder, but not one `hawk run` wrote.
    #[error("{dir}: not a run folder ({reason})")]
    NotARun {
        /// The folder.
        dir: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },
    /// A run folder whose writing never completed.
    #[error("{0}: an unfinished run folder (its summary.json says \"interrupted\": true)")]
    Unfinished(PathBuf),
}

/// The `interrupted` mark of a `summary.json` ([`hawk_output::summary::Summary::interrupted`]).
#[derive(serde::Deserialize)]
struct WritingMark {
    interrupted: Option<bool>,
}

/// Checks that `dir` is a finished run folder the recording script can read.
pub fn check_run_folder(dir: &Path) -> Result<(), FolderError> {
    if !dir.is_dir() {
        return Err(FolderError::Missing(dir.to_path_buf()));
    }
    let not_a_run = |reason: String| FolderError::NotARun {
        dir: dir.to_path_buf(),
        reason,
    };
    let path = dir.join("summary.json");
    let text =
        std::fs::read_to_string(&path).map_err(|e| not_a_run(format!("summary.json: {e}")))?;
    // Only the mark is read: a folder still being written holds `{"interrupted": true}` alone.
    let mark: WritingMark =
        hawk_output::json_file::from_text(&path, &text).map_err(|e| not_a_run(e.to_string()))?;
    match mark.interrupted {
        Some(false) => {}
        Some(true) => return Err(FolderError::Unfinished(dir.to_path_buf())),
        None => {
            return Err(not_a_run(
                "summary.json has no \"interrupted\" field".into(),
            ))
        }
    }
    for (file, columns) in [
        ("agents.csv", &AGENT_COLUMNS[..]),
        ("world.csv", &WORLD_COLUMNS[..]),
    ] {
        let header = first_line(&dir.join(file)).map_err(|e| not_a_run(format!("{file}: {e}")))?;
        if header != columns.join(",") {
            return Err(not_a_run(format!("{file}: not the header hawk writes")));
        }
    }
    if !dir.join("scenario.toml").is_file() {
        return Err(not_a_run("no scenario.toml".into()));
    }
    Ok(())
}

fn first_line(path: &Path) -> std::io::Result<String> {
    let mut line = String::new();
    BufReader::new(std::fs::File::open(path)?).read_line(&mut line)?;
    Ok(line.trim_end().to_owned())
}

/// The interpreter to run: `$HAWK_PYTHON`, else `python3`.
pub fn python() -> OsString {
    std::env::var_os(PYTHON_VAR)
        .filter(|p| !p.is_empty())
        .unwrap_or_else(|| "python3".into())
}

/// The other way to get rerun-sdk, for the end of an error line.
const VENV_HINT: &str =
    "or `bash tools/rerun/setup` and HAWK_PYTHON=$PWD/tools/rerun/.venv/bin/python";

/// Runs the script with `args`; its standard error (notes) on success.
fn run_script(args: &[&std::ffi::OsStr]) -> Result<String, Failure> {
    let py = python();
    let mut child = Command::new(&py)
        .arg("-")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            Failure::BadInput(anyhow!(
                "a Rerun recording needs Python with rerun-sdk {RERUN_SDK}: cannot run `{}` \
                 ({e}); set {PYTHON_VAR} to a python that has it (pip install -r \
                 tools/rerun/requirements.txt), {VENV_HINT}",
                py.to_string_lossy(),
            ))
        })?;
    let fed = child
        .stdin
        .take()
        .expect("stdin is piped")
        .write_all(SCRIPT.as_bytes());
    let out = child
        .wait_with_output()
        .with_context(|| format!("waiting for {}", py.to_string_lossy()))
        .runtime()?;
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let last = stderr
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .to_owned();
    match out.status.code() {
        Some(0) => {
            fed.context("feeding the recording script to python")
                .runtime()?;
            Ok(stderr)
        }
        Some(2) => Err(Failure::BadInput(anyhow!("{last}, {VENV_HINT}"))),
        code => Err(Failure::Runtime(anyhow!(
            "the recording script ({} -) failed ({}): {}",
            py.to_string_lossy(),
            code.map_or("killed by a signal".into(), |c| format!("exit {c}")),
            if last.is_empty() { "no message" } else { &last }
        ))),
    }
}

/// Checks, before a run, that the interpreter runs and has rerun-sdk (`hawk run --rerun`
/// fails fast rather than after the run).
pub fn probe() -> Result<(), Failure> {
    run_script(&["--check".as_ref()]).map(|_| ())
}

/// Checks an output name: it must end in `.rrd` (the viewer goes by the extension).
pub fn check_rrd_name(rrd: &Path) -> Result<(), Failure> {
    if rrd.extension().is_some_and(|e| e == "rrd") {
        Ok(())
    } else {
        Err(Failure::BadInput(anyhow!(
            "{}: a Rerun recording must be named *.rrd",
            rrd.display()
        )))
    }
}

/// Writes the Rerun recording of the finished run folder `run_dir` to `rrd` (whole or not at
/// all); returns the script's notes (standard error), if any.
pub fn write_recording(run_dir: &Path, rrd: &Path) -> Result<String, Failure> {
    check_run_folder(run_dir).bad_input()?;
    check_rrd_name(rrd)?;
    if let Some(parent) = rrd.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))
            .bad_input()?;
    }
    let name = rrd
        .file_name()
        .expect("a name ending in .rrd")
        .to_string_lossy();
    let tmp = rrd.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let written = run_script(&[run_dir.as_os_str(), tmp.as_os_str()]).and_then(|notes| {
        std::fs::rename(&tmp, rrd)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), rrd.display()))
            .runtime()?;
        Ok(notes)
    });
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Where the recording of `run_dir` goes: `out`, else `RUN_DIR/run.rrd`.
pub fn rrd_path(run_dir: &Path, out: Option<&Path>) -> PathBuf {
    out.map_or_else(|| run_dir.join(DEFAULT_RRD), Path::to_path_buf)
}

/// Prints the script's notes and where the recording is.
pub fn report(rrd: &Path, notes: &str, quiet: bool) {
    for line in notes.lines().filter(|l| !l.trim().is_empty()) {
        eprintln!("hawk: {line}");
    }
    if !quiet {
        let size = std::fs::metadata(rrd).map(|m| m.len()).unwrap_or(0);
        println!(
            "Rerun recording: {} ({:.1} MB); open it with `rerun {}`",
            rrd.display(),
            size as f64 / 1e6,
            rrd.display()
        );
    }
}

/// Runs `hawk view`.
pub fn view_main(args: &ViewArgs) -> Result<(), Failure> {
    let rrd = rrd_path(&args.run_dir, args.out.as_deref());
    let notes = write_recording(&args.run_dir, &rrd)?;
    report(&rrd, &notes, args.quiet);
    Ok(())
}
