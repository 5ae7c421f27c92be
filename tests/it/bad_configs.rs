//! Broken scenario files through the real binary: each gives exit code 2 and one clear line
//! naming the file, the key (with line and column where TOML gives them) and the reason —
//! never a panic, never a run folder.

use std::path::PathBuf;
use std::process::Command;

const BASE: &str = include_str!("../../configs/smoke.toml");

/// (case name, file text, the key the message must name, a word of the reason, line expected)
fn cases() -> Vec<(&'static str, String, &'static str, &'static str, bool)> {
    let sub = |from: &str, to: &str| {
        assert!(BASE.contains(from), "fixture lost `{from}`");
        BASE.replacen(from, to, 1)
    };
    let add = |extra: &str| format!("{BASE}\n{extra}\n");
    vec![
        ("syntax", sub("dt = 0.01", "dt = = 0.01"), "dt", "", true),
        (
            "unknown top-level key",
            sub("dt = 0.01", "dt = 0.01\nbogus = 3"),
            "bogus",
            "unknown",
            true,
        ),
        (
            "unknown param",
            add("[params]\nD_comm = 1.0"),
            "D_comm",
            "unknown",
            true,
        ),
        (
            "wrong type",
            sub("n_uavs = 2", "n_uavs = \"two\""),
            "n_uavs",
            "",
            true,
        ),
        (
            "nan",
            add("[params]\nD_com = nan"),
            "params.D_com",
            "finite",
            true,
        ),
        (
            "infinity",
            add("[params]\na_uav_max = inf"),
            "params.a_uav_max",
            "finite",
            true,
        ),
        (
            "negative radius",
            add("[outcome]\nkill_radius = -1.0"),
            "outcome.kill_radius",
            "",
            true,
        ),
        (
            "zero capture radius",
            add("[outcome]\ncapture_radius = 0.0"),
            "outcome.capture_radius",
            "",
            true,
        ),
        (
            "zero D_safe",
            add("[params]\nD_safe_uav = 0.0"),
            "params.D_safe_uav",
            "",
            true,
        ),
        (
            "no UAVs",
            sub("n_uavs = 2", "n_uavs = 0"),
            "n_uavs",
            "",
            true,
        ),
        (
            "no targets",
            sub("n_targets = 3", "n_targets = 0"),
            "n_targets",
            "",
            true,
        ),
        ("zero dt", sub("dt = 0.01", "dt = 0.0"), "dt", "", true),
        (
            "negative dt",
            sub("dt = 0.01", "dt = -0.01"),
            "dt",
            "",
            true,
        ),
        (
            "zero duration",
            sub("duration = 5.0", "duration = 0.0"),
            "duration",
            "",
            true,
        ),
        (
            "negative duration",
            sub("duration = 5.0", "duration = -5.0"),
            "duration",
            "",
            true,
        ),
        (
            "inverted region",
            sub("distance = [3000.0, 4000.0]", "distance = [4000.0, 3000.0]"),
            "init.uav_region.distance",
            "",
            true,
        ),
        (
            "empty region",
            sub("radius = 300.0", "radius = 0.0"),
            "init.target_region.radius",
            "",
            true,
        ),
        (
            "unknown safety method",
            sub("safety = \"proposed\"", "safety = \"magic\""),
            "safety",
            "magic",
            true,
        ),
        (
            "stall above max speed",
            add("[params]\nV_uav_min = 500.0"),
            "params.V_uav_min",
            "",
            true,
        ),
        (
            "too many UAVs",
            sub("n_uavs = 2", "n_uavs = 100000000"),
            "n_uavs",
            "",
            true,
        ),
        (
            "missing duration",
            sub("duration = 5.0", ""),
            "duration",
            "",
            false,
        ),
        (
            "explicit list of the wrong length",
            add("[[init.uav]]\npos = [0.0, 0.0, -1000.0]\nspeed = 300.0\nchi_deg = 0.0"),
            "init.uav",
            "",
            false,
        ),
        (
            "d outside [0, 1]",
            add("[params]\nd = 1.5"),
            "params.d",
            "",
            true,
        ),
        (
            "kill of an agent that does not exist",
            add("[[faults.kill]]\nagent = 7\nat_s = 1.0"),
            "faults.kill[0].agent",
            "does not exist",
            true,
        ),
        (
            "kill of a negative agent id",
            add("[[faults.kill]]\nagent = -1\nat_s = 1.0"),
            "faults.kill[0].agent",
            "",
            true,
        ),
        (
            "stall of an agent that does not exist",
            add("[[faults.stall]]\nagent = 2\nfrom_s = 1.0\nduration_s = 1.0"),
            "faults.stall[0].agent",
            "does not exist",
            true,
        ),
        (
            "kill before the start",
            add("[[faults.kill]]\nagent = 0\nat_s = -1.0"),
            "faults.kill[0].at_s",
            "",
            true,
        ),
        (
            "drop probability above 1",
            add("[faults]\ndrop_probability = 1.5"),
            "faults.drop_probability",
            "probability",
            true,
        ),
        (
            "negative loss probability",
            add("[faults.gilbert_elliott]\nloss_bad = -0.5"),
            "faults.gilbert_elliott.loss_bad",
            "probability",
            true,
        ),
        (
            "Gilbert-Elliott chain with no way back",
            add("[faults.gilbert_elliott]\np_good_to_bad = 0.1\np_bad_to_good = 0.0"),
            "faults.gilbert_elliott.p_bad_to_good",
            "no way back",
            true,
        ),
        (
            "negative delay",
            add("[faults]\ndelay_ticks = -1"),
            "faults.delay_ticks",
            "negative",
            true,
        ),
        (
            "negative delay bound",
            add("[faults]\ndelay_ticks = [2, -3]"),
            "faults.delay_ticks",
            "negative",
            true,
        ),
        (
            "fractional delay",
            add("[faults]\ndelay_ticks = 1.5"),
            "faults.delay_ticks",
            "whole number",
            true,
        ),
        (
            "inverted delay range",
            add("[faults]\ndelay_ticks = [5, 2]"),
            "faults.delay_ticks",
            "inverted",
            true,
        ),
        (
            // 10 000 UAVs for an hour: 1.2 TiB of rows (a thousand would stream 120 GiB).
            "UAVs × ticks over the recording budget",
            sub("n_uavs = 2", "n_uavs = 10000").replacen("duration = 5.0", "duration = 3600.0", 1),
            "n_uavs",
            "recording",
            true,
        ),
        (
            "targets × ticks over the recording budget",
            sub("n_targets = 3", "n_targets = 100000").replacen(
                "duration = 5.0",
                "duration = 3600.0",
                1,
            ),
            "n_targets",
            "recording",
            true,
        ),
    ]
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hawk-bad-configs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn every_broken_file_is_rejected_with_exit_2_and_a_clear_line() {
    let cases = cases();
    assert!(cases.len() >= 20);
    let dir = scratch("all");
    let mut failures = Vec::new();
    for (i, (name, text, key, word, line_col)) in cases.iter().enumerate() {
        let file = dir.join(format!("case{i}.toml"));
        std::fs::write(&file, text).unwrap();
        let out_dir = dir.join(format!("run{i}"));
        let out = Command::new(env!("CARGO_BIN_EXE_hawk"))
            .args(["run", "--in-process", "--no-plots", "--out"])
            .arg(&out_dir)
            .arg(&file)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        let file_name = format!("case{i}.toml");
        let mut why = Vec::new();
        if out.status.code() != Some(2) {
            why.push(format!("exit {:?}", out.status.code()));
        }
        if lines.len() != 1 {
            why.push(format!("{} lines", lines.len()));
        }
        let msg = lines.first().copied().unwrap_or("");
        if !msg.contains(&file_name) {
            why.push("no file name".into());
        }
        if !msg.contains(key) {
            why.push(format!("no key `{key}`"));
        }
        if !msg.to_lowercase().contains(word) {
            why.push(format!("no `{word}`"));
        }
        if *line_col && !msg.contains(&format!("{file_name}:")) {
            why.push("no line:column".into());
        }
        if msg.contains("panicked") {
            why.push("panic".into());
        }
        if out_dir.exists() {
            why.push("a run folder was written".into());
        }
        if !why.is_empty() {
            failures.push(format!("{name}: {} — {msg}", why.join(", ")));
        }
    }
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "partial folders left: {leftovers:?}");
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_file_and_bad_flags_are_bad_input() {
    let dir = scratch("flags");
    let good = dir.join("smoke.toml");
    std::fs::write(&good, BASE).unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_hawk"))
            .args(args)
            .output()
            .unwrap()
    };
    let missing = dir.join("nope.toml");
    let o = run(&["run", "--in-process", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.toml"));
    let g = good.to_str().unwrap();
    for bad in [
        vec!["run", "--in-process", "--safety", "magic", g],
        vec!["run", "--in-process", "--duration=-1", g],
        vec!["run", "--in-process", "--set", "params.D_cm=3", g],
        vec!["run", "--in-process", "--set", "noequals", g],
        vec!["run", "--in-process", "--duration", "1e9", g],
        vec!["run", "--in-process", "--kill", "5@1", g],
        vec!["run", "--in-process", "--drop", "2", g],
        vec!["run", "--in-process", "--delay", "3..1", g],
        vec!["run", "--set", "faults.delay_ticks=-4", g],
    ] {
        let o = run(&bad);
        assert!(
            !String::from_utf8_lossy(&o.stderr).contains("panicked"),
            "{bad:?}"
        );
        assert_eq!(
            o.status.code(),
            Some(2),
            "{bad:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&o.stderr).lines().count(),
            1,
            "{bad:?}"
        );
    }
    // Levels that are not levels: one line naming the variable, before anything runs.
    let out = dir.join("never");
    let o = Command::new(env!("CARGO_BIN_EXE_hawk"))
        .args(["run", "--in-process", g, "--out", out.to_str().unwrap()])
        .env("HAWK_LOG", "hawk=loud")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("HAWK_LOG=\"hawk=loud\""), "{err}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
