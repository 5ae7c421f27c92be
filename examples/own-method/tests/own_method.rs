//! The example binary flies a method hawk's crates do not contain: listed, refused by name
//! when misspelt, played multi-process (its agents are this binary) and compared against the
//! paper's method.

use nix::sys::signal::{killpg, Signal};
use nix::unistd::Pid;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const METHOD: &str = "closing-speed-cbf";
const WATCHDOG: Duration = Duration::from_secs(180);

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs the example binary in its own process group under a watchdog; the group is killed
/// and reaped whatever happens.
fn own_method(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_own-method"))
        .current_dir(repo())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("start own-method");
    let group = Pid::from_raw(child.id() as i32);
    let t0 = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if t0.elapsed() > WATCHDOG {
            let _ = killpg(group, Signal::SIGKILL);
            let _ = child.wait();
            panic!("own-method {args:?} outlived the watchdog");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("collect output");
    let _ = killpg(group, Signal::SIGKILL);
    out
}

/// A fresh folder under the temp dir for this test process; removed when the test passes.
struct OutDir(PathBuf);

impl OutDir {
    fn new(name: &str) -> OutDir {
        let d = std::env::temp_dir().join(format!("own-method-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        OutDir(d)
    }
    fn s(&self) -> &str {
        self.0.to_str().unwrap()
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn the_method_is_listed_and_a_misspelt_one_is_refused_naming_it() {
    let out = own_method(&["methods"]);
    assert!(out.status.success());
    let listed = String::from_utf8_lossy(&out.stdout);
    assert!(listed.lines().any(|l| l.starts_with(METHOD)), "{listed}");
    assert!(
        listed.lines().any(|l| l.starts_with("proposed")),
        "{listed}"
    );

    let dir = OutDir::new("misspelt");
    let out = own_method(&[
        "run",
        "configs/smoke.toml",
        "--safety",
        "closing-speed",
        "--out",
        dir.s(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("unknown safety method `closing-speed`"),
        "{err}"
    );
    assert!(
        err.contains(METHOD),
        "the known names list the method: {err}"
    );
    assert!(!dir.0.exists(), "a refused run leaves no folder");
}

#[test]
fn a_multi_process_run_flies_the_method_in_every_agent_process() {
    let dir = OutDir::new("run");
    let out = own_method(&[
        "run",
        "configs/smoke.toml",
        "--safety",
        METHOD,
        "--no-plots",
        "-q",
        "--out",
        dir.s(),
    ]);
    assert!(
        matches!(out.status.code(), Some(0 | 1)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = json(&dir.0.join("summary.json"));
    assert_eq!(summary["method"], METHOD);
    assert_eq!(summary["processes"]["transport"], "iceoryx2", "{summary}");
    let played = std::fs::read_to_string(dir.0.join("scenario.toml")).unwrap();
    assert!(
        played.contains(&format!("safety = \"{METHOD}\"")),
        "{played}"
    );
}

#[test]
fn the_method_differs_from_the_baseline_it_builds_on() {
    // The radius grows with the closing speed, so against a closing threat the commands differ
    // from `distance-cbf`'s, which is the same barrier with the radius fixed.
    let csv = |method: &str| {
        let dir = OutDir::new(&format!("differs-{method}"));
        let out = own_method(&[
            "run",
            "configs/paper-4.1.toml",
            "--in-process",
            "--seed",
            "11",
            "--safety",
            method,
            "--no-plots",
            "-q",
            "--out",
            dir.s(),
        ]);
        assert!(matches!(out.status.code(), Some(0 | 1)));
        std::fs::read(dir.0.join("agents.csv")).unwrap()
    };
    assert_ne!(csv(METHOD), csv("distance-cbf"));
}

#[test]
fn compare_plays_the_method_beside_the_papers() {
    let dir = OutDir::new("compare");
    let methods = format!("proposed,{METHOD}");
    let out = own_method(&[
        "compare",
        "configs/smoke.toml",
        "--methods",
        &methods,
        "--seeds",
        "3",
        "--no-plots",
        "-q",
        "--out",
        dir.s(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let compare = json(&dir.0.join("compare.json"));
    let text = compare.to_string();
    assert!(text.contains(METHOD), "{text}");
    let csv = std::fs::read_to_string(dir.0.join("compare.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.starts_with(METHOD)).count(),
        3,
        "{csv}"
    );
}
