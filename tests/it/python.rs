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

/// `tools/python/setup --native LIB` (how CI installs the module its test build made) checks
/// LIB before it installs anything: a missing file, and a module linked against a libpython
/// (it would load a second interpreter into the venv's), are refused with a line that names
/// the file.
#[test]
fn setup_native_refuses_a_missing_module_and_one_linked_to_libpython() {
    let setup = |lib: &str| {
        let o = Command::new("bash")
            .current_dir(repo())
            .args(["tools/python/setup", "--native", lib])
            .stdin(Stdio::null())
            .output()
            .expect("start bash");
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let missing = repo().join("target/no-such-dir/lib_hawkswarm.so");
    let (code, err) = setup(missing.to_str().unwrap());
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("no such file") && err.contains("lib_hawkswarm.so"),
        "{err}"
    );
    // An ELF that needs libpython: an interpreter built with a shared libpython, where there
    // is one (pyenv's is; a distribution's python3 may be static).
    let linked = ["python3", "python3.11", "python3.12"]
        .iter()
        .filter_map(|py| {
            let o = Command::new(py)
                .args(["-c", "import sys; print(sys.executable)"])
                .output()
                .ok()?;
            let exe = String::from_utf8(o.stdout).ok()?.trim().to_owned();
            let elf = Command::new("readelf").args(["-d", &exe]).output().ok()?;
            String::from_utf8_lossy(&elf.stdout)
                .lines()
                .any(|l| l.contains("NEEDED") && l.contains("libpython"))
                .then_some(exe)
        })
        .next();
    match linked {
        Some(exe) => {
            let (code, err) = setup(&exe);
            assert_eq!(code, Some(1), "{err}");
            assert!(
                err.contains("links libpython") && err.contains(&exe),
                "{err}"
            );
        }
        None => eprintln!("no interpreter here links a shared libpython: that refusal is untested"),
    }
}
