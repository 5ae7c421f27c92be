//! The Python package's tests (`python/tests`, pytest), run with the interpreter that
//! `bash tools/python/setup` makes (`tools/python/.venv`, where it installs `hawkswarm`): runs
//! with the CLI's bytes, Python layers in-process and multi-process, the NumPy VO-CBF against
//! `proposed`, and a failing layer's one line.

use crate::common::{repo, Group};
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};

#[test]
fn the_python_package_passes_its_tests() {
    let python = repo().join("tools/python/.venv/bin/python");
    assert!(
        python.exists(),
        "no {}: run `bash tools/python/setup` once (it builds and installs the Python package \
         hawkswarm and its test requirements there)",
        python.display()
    );
    let child = Command::new(&python)
        .current_dir(repo())
        .args([
            "-m",
            "pytest",
            "python/tests",
            "-q",
            "-p",
            "no:cacheprovider",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("start pytest");
    let o = Group(child).finish();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "pytest failed ({}):\n{out}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains(" passed"), "{out}");
}
