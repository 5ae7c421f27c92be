//! `hawk view` and `hawk run --rerun`: the Rerun recording of a run folder.
//!
//! The recording tests decode the `.rrd` with rerun-sdk's own reader
//! (`tools/rerun/check_rrd.py`) and need Python with rerun-sdk==0.47.0: `$HAWK_PYTHON`, else
//! `tools/rerun/.venv/bin/python` (what `bash tools/rerun/setup` makes, and CI runs), else
//! `python3`. Without it they fail, saying so — they never pass silently. The error-path
//! tests need no rerun-sdk (one needs a `python3`, to show what a python without rerun-sdk
//! gives).

use crate::common;

use common::{out_dir, repo, run};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The interpreter with rerun-sdk the recording tests use, or a panic saying how to get one.
fn rerun_python() -> PathBuf {
    let venv = repo().join("tools/rerun/.venv/bin/python");
    let py = match std::env::var_os("HAWK_PYTHON").filter(|p| !p.is_empty()) {
        Some(p) => PathBuf::from(p),
        None if venv.exists() => venv,
        None => PathBuf::from("python3"),
    };
    let probe = Command::new(&py)
        .args(["-c", "import rerun; print(rerun.__version__)"])
        .output();
    let version = probe
        .as_ref()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned());
    assert_eq!(
        version.as_deref(),
        Some("0.47.0"),
        "tests/it/rerun.rs needs Python with rerun-sdk==0.47.0 and {} has {}: run \
         `bash tools/rerun/setup` once (it makes tools/rerun/.venv, which this test finds), \
         or set HAWK_PYTHON to a python that has it",
        py.display(),
        version.as_deref().unwrap_or("none"),
    );
    py
}

/// `hawk ARGS` with `HAWK_PYTHON=python`.
fn hawk_with(python: &Path, args: &[&str]) -> Output {
    let mut c = common::hawk(args);
    c.env("HAWK_PYTHON", python);
    c.output().expect("run hawk")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `o` exited with `code` and printed exactly one line, holding every one of `needles`.
fn one_line_error(o: &Output, code: i32, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{o:?}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in: {err}");
    }
}

/// A finished run folder of the smoke scenario (in-process: fast).
fn smoke_run(name: &str) -> common::OutDir {
    let out = out_dir(name);
    let o = run(&[
        "run",
        "configs/smoke.toml",
        "--in-process",
        "--no-plots",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.code().is_some_and(|c| c <= 1), "{o:?}");
    out
}

fn check_recording(python: &Path, rrd: &Path, dir: &Path) {
    let o = Command::new(python)
        .arg(repo().join("tools/rerun/check_rrd.py"))
        .arg(rrd)
        .arg(dir)
        .output()
        .expect("run check_rrd.py");
    assert!(
        o.status.success(),
        "check_rrd.py: {}{}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
    eprintln!("{}", String::from_utf8_lossy(&o.stdout).trim_end());
}

/// paper-4.1 with no threat layer: threat 4 kills UAV 4, the others arrive (a kill, arrivals
/// and every kind of entity in one short run).
const PAPER: [&str; 5] = [
    "configs/paper-4.1.toml",
    "--safety",
    "none",
    "--no-plots",
    "--quiet",
];

#[test]
fn run_rerun_writes_a_recording_of_the_folder_and_both_modes_record_the_same() {
    let py = rerun_python();
    let mp = out_dir("rr-mp");
    let o = hawk_with(
        &py,
        &[
            &["run"],
            &PAPER[..],
            &["--rerun", "--out", mp.to_str().unwrap()],
        ]
        .concat(),
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "the kill fails the mission: {o:?}"
    );
    let rrd = mp.join("run.rrd");
    assert!(rrd.is_file(), "no {}", rrd.display());
    check_recording(&py, &rrd, &mp);

    // The same run in-process: the files the recording is made of are the same bytes.
    let ip = out_dir("rr-ip");
    let o = hawk_with(
        &py,
        &[
            &["run"],
            &PAPER[..],
            &["--in-process", "--rerun", "--out", ip.to_str().unwrap()],
        ]
        .concat(),
    );
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    for f in ["agents.csv", "world.csv", "deliveries.csv", "anchors.csv"] {
        let read = |dir: &Path| std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(read(&mp) == read(&ip), "{f} differs between the modes");
    }

    // hawk view of the finished folder, elsewhere.
    let other = ip.join("elsewhere/view.rrd");
    let o = hawk_with(
        &py,
        &["view", ip.to_str().unwrap(), "-o", other.to_str().unwrap()],
    );
    assert!(o.status.success(), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("rerun "));
    check_recording(&py, &other, &ip);
    let _ = std::fs::remove_dir_all(mp);
    let _ = std::fs::remove_dir_all(ip);
}

#[test]
fn view_of_what_is_not_a_finished_run_folder_is_refused_in_one_line() {
    let missing = out_dir("rr-missing");
    let o = run(&["view", missing.to_str().unwrap()]);
    one_line_error(&o, 2, &["no such folder"]);

    let o = run(&["view", "configs"]);
    one_line_error(&o, 2, &["configs: not a run folder", "summary.json"]);

    let dir = smoke_run("rr-unfinished");
    let summary = dir.join("summary.json");
    let text = std::fs::read_to_string(&summary).unwrap();
    assert!(text.contains("\"interrupted\": false"));
    std::fs::write(
        &summary,
        text.replace("\"interrupted\": false", "\"interrupted\": true"),
    )
    .unwrap();
    let o = run(&["view", dir.to_str().unwrap()]);
    one_line_error(&o, 2, &["unfinished run folder"]);
    std::fs::write(&summary, &text).unwrap();

    std::fs::remove_file(dir.join("agents.csv")).unwrap();
    let o = run(&["view", dir.to_str().unwrap()]);
    one_line_error(&o, 2, &["not a run folder", "agents.csv"]);
    assert!(!dir.join("run.rrd").exists());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn view_and_run_rerun_without_python_or_rerun_sdk_say_what_to_install() {
    let dir = smoke_run("rr-nopython");
    let dir_s = dir.to_str().unwrap();
    let nowhere = Path::new("/nonexistent/python3");
    let o = hawk_with(nowhere, &["view", dir_s]);
    one_line_error(
        &o,
        2,
        &[
            "/nonexistent/python3",
            "rerun-sdk 0.47.0",
            "pip install -r tools/rerun/requirements.txt",
        ],
    );

    // A python that cannot import rerun (-I -S: no site-packages).
    let bare = dir.join("bare-python");
    std::fs::write(&bare, "#!/bin/sh\nexec python3 -I -S \"$@\"\n").unwrap();
    let mut perms = std::fs::metadata(&bare).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o755);
    std::fs::set_permissions(&bare, perms).unwrap();
    let o = hawk_with(&bare, &["view", dir_s]);
    one_line_error(
        &o,
        2,
        &[
            "rerun-sdk 0.47.0 is not installed",
            "no module rerun",
            "pip install -r tools/rerun/requirements.txt",
        ],
    );
    assert!(!dir.join("run.rrd").exists());

    // hawk run --rerun checks before the run: no folder is written.
    let out = out_dir("rr-norun");
    let args = [
        "run",
        "configs/smoke.toml",
        "--rerun",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = hawk_with(nowhere, &args);
    one_line_error(&o, 2, &["rerun-sdk"]);
    assert!(!out.exists(), "a run was played");
    let o = run(&[
        "run",
        "configs/smoke.toml",
        "--rerun",
        "rec.txt",
        "--out",
        out.to_str().unwrap(),
    ]);
    one_line_error(&o, 2, &["rec.txt", "*.rrd"]);
    assert!(!out.exists(), "a run was played");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_plain_run_folder_is_recorded_with_a_note_and_one_it_cannot_read_fails_with_exit_3() {
    let py = rerun_python();
    let dir = smoke_run("rr-garbled");
    // A run without --rerun has no deliveries.csv or anchors.csv: recorded without them, and
    // said so.
    let o = hawk_with(&py, &["view", dir.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{o:?}");
    let note = stderr(&o);
    assert!(
        note.contains("no comm links (deliveries.csv) and no anchors (anchors.csv)"),
        "{note}"
    );
    assert!(dir.join("run.rrd").is_file());
    std::fs::remove_file(dir.join("run.rrd")).unwrap();
    // Right header, garbled rows: hawk's own check passes, the script's reading fails.
    let agents = dir.join("agents.csv");
    let text = std::fs::read_to_string(&agents).unwrap();
    let header = text.lines().next().unwrap();
    std::fs::write(&agents, format!("{header}\nnot,a,row\n")).unwrap();
    let o = hawk_with(&py, &["view", dir.to_str().unwrap()]);
    one_line_error(&o, 3, &["recording script"]);
    assert!(!dir.join("run.rrd").exists());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let _ = std::fs::remove_dir_all(dir);
}
