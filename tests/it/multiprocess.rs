//! The multi-process runtime end to end: the real `hawk` binary, its world and agent
//! processes. Every launcher is started in its own process group, so a watchdog can kill the
//! whole run (launcher and children) if it hangs, and the test can see which processes of
//! the run are still there.

use crate::common;

use common::*;
use hawk_bus::ipc;
use hawk_bus::run::RunId;
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;

fn code(status: ExitStatus) -> Option<i32> {
    status.code()
}

/// Checks N + 1 distinct processes took part and returns the agents' pids.
fn check_processes(s: &serde_json::Value, n: usize) {
    assert_eq!(s["mode"], "multi-process");
    let p = &s["processes"];
    let mut pids: Vec<u64> = p["agent_pids"]
        .as_array()
        .expect("agent_pids")
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(pids.len(), n);
    pids.push(p["world_pid"].as_u64().unwrap());
    pids.push(p["launcher_pid"].as_u64().unwrap());
    pids.sort_unstable();
    pids.dedup();
    assert_eq!(pids.len(), n + 2, "distinct launcher, world and agent pids");
    let run = RunId::new(p["run_id"].as_str().unwrap()).unwrap();
    assert!(
        ipc::leftover_files(&run).unwrap().is_empty(),
        "a finished run leaves nothing behind"
    );
}

/// One run multi-process and in-process, both finished with the same exit code.
fn both_modes(config: &str, sets: &[&str], name: &str) -> (common::OutDir, common::OutDir) {
    let mp = out_dir(&format!("{name}-mp"));
    let ip = out_dir(&format!("{name}-ip"));
    let sets: Vec<&str> = sets.iter().flat_map(|s| ["--set", s]).collect();
    let code = run_mode(config, &[], &sets, &mp);
    assert_eq!(
        run_mode(config, &["--in-process"], &sets, &ip),
        code,
        "in-process"
    );
    (mp, ip)
}

#[test]
fn paper_scenarios_are_byte_identical_in_both_modes_with_seven_processes() {
    for name in ["paper-4.1", "paper-4.2"] {
        // The runs the golden digests read too (`paper_run`): played once for both.
        let (mp_run, ip_run) = (paper_run(name, false), paper_run(name, true));
        assert_eq!(mp_run.code, ip_run.code, "{name}: the modes' exit codes");
        let (mp, ip) = (&*mp_run.dir, &*ip_run.dir);
        assert_same_run(mp, ip);
        // The world process writes the scenario it loaded: the launcher's, with the threats
        // it placed on the nominal paths.
        let effective = std::fs::read_to_string(mp.join("scenario.toml")).unwrap();
        assert!(effective.contains("[[init.threat]]"), "{name}");
        assert_eq!(
            effective,
            std::fs::read_to_string(ip.join("scenario.toml")).unwrap()
        );
        let s = summary(mp);
        assert_eq!(s["success"], true, "{name}");
        check_processes(&s, 6);
        assert_eq!(summary(ip)["mode"], "in-process");
        paper_run_read(name, false);
        paper_run_read(name, true);
    }
}

#[test]
fn sixteen_uavs_in_seventeen_processes() {
    // The runtime is under test here, not the guidance: whatever the mission's outcome (one
    // UAV may miss after a late dodge), both modes must reach it UAV by UAV.
    let sets = ["n_uavs=16", "n_targets=20", "n_threats=8"];
    let (mp, ip) = both_modes("configs/paper-4.1.toml", &sets, "n16");
    assert_same_run(&mp, &ip);
    let (s, si) = (summary(&mp), summary(&ip));
    check_processes(&s, 16);
    // The outcome is the in-process engine's, UAV by UAV.
    assert_eq!(s["success"], si["success"]);
    assert_eq!(s["failure"], si["failure"]);
    assert_eq!(s["uavs"], si["uavs"]);
    let arrived = s["uavs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|u| u["status"] == "arrived")
        .count();
    assert!(arrived >= 12, "only {arrived} of 16 UAVs arrived");
    assert_eq!(s["uavs"].as_array().unwrap().len(), 16);
    let _ = std::fs::remove_dir_all(mp);
    let _ = std::fs::remove_dir_all(ip);
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

#[test]
fn uavs_beyond_d_com_exchange_nothing_until_they_close() {
    let out = out_dir("far");
    let o = run(&[
        "run",
        "configs/far-apart.toml",
        "--no-plots",
        "--quiet",
        "--log-deliveries",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{o:?}");
    let s = summary(&out);
    check_processes(&s, 3);
    let m = &s["messages"];
    assert!(m["dropped_range"].as_u64().unwrap() > 0, "{m}");
    assert!(m["delivered"].as_u64().unwrap() > 0, "{m}");
    // The world's delivery log against the agents' own positions (agents.csv).
    let (h, agents) = csv_rows(&out.join("agents.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (ct, ci, cx, cy, cz) = (col("tick"), col("id"), col("x"), col("y"), col("z"));
    let mut pos = std::collections::HashMap::new();
    for r in &agents {
        let p: [f64; 3] = [&r[cx], &r[cy], &r[cz]].map(|v| v.parse().unwrap());
        pos.insert(
            (r[ct].parse::<u64>().unwrap(), r[ci].parse::<u32>().unwrap()),
            p,
        );
    }
    let (_, log) = csv_rows(&out.join("deliveries.csv"));
    assert_eq!(log.len() as u64, m["delivered"].as_u64().unwrap());
    let d_com = 10_000.0;
    let mut first = u64::MAX;
    for r in &log {
        let (tick, from, to): (u64, u32, u32) = (
            r[0].parse().unwrap(),
            r[1].parse().unwrap(),
            r[2].parse().unwrap(),
        );
        let (a, b) = (pos[&(tick, from)], pos[&(tick, to)]);
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        assert!(
            d <= d_com,
            "tick {tick}: {from} -> {to} delivered at {d:.1} m"
        );
        first = first.min(tick);
    }
    // ~55 s of flight before the first pair is within D_com (configs/far-apart.toml).
    assert!(first > 4000, "first delivery at tick {first}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn sigkill_of_the_launcher_leaves_no_process_and_the_next_run_cleans_up() {
    let out = out_dir("killed");
    let g = start_run("configs/paper-4.2.toml", &[], &out);
    // Let the run get going, then kill only the launcher.
    let run_id = wait_until_playing(&g, 6);
    kill(g.pid(), Signal::SIGKILL).unwrap();
    wait_until_gone(g.pid());
    drop(g);
    assert!(
        !ipc::leftover_files(&run_id).unwrap().is_empty(),
        "killed processes leave shared memory behind (else this test shows nothing)"
    );
    next_run_is_clean(&run_id, "after-kill");
    assert!(
        !out.exists(),
        "a killed run never leaves a finished-looking folder"
    );
}

#[test]
fn sigterm_stops_every_child_and_cleans_the_run() {
    let out = out_dir("term");
    let g = start_run("configs/paper-4.1.toml", &[], &out);
    let run_id = wait_until_playing(&g, 6);
    kill(g.pid(), Signal::SIGTERM).unwrap();
    let pgid = g.pid();
    let o = g.finish();
    assert_eq!(code(o.status), Some(3), "{o:?}");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("interrupted"),
        "{o:?}"
    );
    wait_until_gone(pgid);
    assert_eq!(ipc::leftover_files(&run_id).unwrap(), Vec::<PathBuf>::new());
    assert!(!out.exists());
}

#[test]
fn a_crashed_agent_is_recorded_lost_and_the_run_goes_on() {
    let out = out_dir("crash");
    let g = start_run("configs/paper-4.1.toml", &[], &out);
    // Crash an agent once the run plays (every agent connected: an agent killed before its
    // last port exists leaves the world waiting for it), long before anyone arrives.
    let run_id = wait_until_playing(&g, 6);
    let agent = group_members(g.pid())
        .into_iter()
        .find(|(_, cmd)| cmd.contains(" run-agent ") && cmd.trim_end().ends_with(" --id 1"))
        .expect("agent 1's process");
    kill(Pid::from_raw(agent.0), Signal::SIGKILL).unwrap();
    let pgid = g.pid();
    let o = g.finish();
    assert_eq!(
        code(o.status),
        Some(1),
        "mission failed, run finished: {o:?}"
    );
    wait_until_gone(pgid);
    assert_eq!(ipc::leftover_files(&run_id).unwrap(), Vec::<PathBuf>::new());
    let s = summary(&out);
    assert_eq!(s["uavs"][1]["status"], "lost", "{s}");
    let deaths = s["processes"]["deaths"].as_array().unwrap();
    assert_eq!(deaths.len(), 1, "{deaths:?}");
    assert_eq!(deaths[0]["agent"], 1);
    assert_eq!(deaths[0]["scheduled"], false);
    assert_eq!(deaths[0]["pid"].as_i64(), Some(i64::from(agent.0)));
    let lost = s["events"].as_array().unwrap();
    assert!(
        lost.iter().any(|e| e["agent"] == 1 && e["kind"] == "lost"),
        "{lost:?}"
    );
    for u in s["uavs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|u| u["id"] != 1)
    {
        assert_eq!(u["status"], "arrived", "{u}");
    }
}

/// A run file for `hawk run-agent` as the launcher writes it, with `edit` applied to its JSON.
/// The folder holds the file; it goes when the folder is dropped.
fn run_file(name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> (OutDir, PathBuf) {
    use hawk_runtime::setup::{RunFile, RunSetup, WorldDuties};
    let dir = out_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    let file = RunFile {
        setup: RunSetup {
            run_id: "run-file-check".to_owned(),
            protocol: hawk_model::msg::PROTOCOL_VERSION,
            scenario: std::fs::read_to_string("configs/smoke.toml").unwrap(),
            seed: 1,
            safety: "proposed".to_owned(),
            duration: 1.0,
            realtime_speed: None,
            no_latency: false,
        },
        world: WorldDuties {
            out: dir.join("run"),
            force: false,
            plots: false,
            quiet: true,
            log_deliveries: false,
            log_anchors: false,
            ready_timeout: 1.0,
            deadline: 1.0,
        },
        startup_timeout: 1.0,
    };
    let mut json = serde_json::to_value(&file).unwrap();
    edit(&mut json);
    let path = dir.join("run.json");
    std::fs::write(&path, json.to_string()).unwrap();
    (dir, path)
}

#[test]
fn a_child_of_another_protocol_version_refuses_clearly() {
    let (_dir, path) = run_file("proto", |j| j["setup"]["protocol"] = 999.into());
    let o = run(&[
        "run-agent",
        "--run",
        path.to_str().unwrap(),
        "--id",
        "0",
        "--parent",
        "1",
    ]);
    assert_eq!(code(o.status), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("protocol version mismatch"), "{err}");
}

#[test]
fn a_bad_run_file_is_refused_naming_the_file_and_the_key() {
    let (_dir, path) = run_file("badrunfile", |j| j["world"]["deadline"] = "soon".into());
    let o = run(&[
        "run-world",
        "--run",
        path.to_str().unwrap(),
        "--parent",
        "1",
        "--agent-pids",
        "1",
    ]);
    assert_eq!(code(o.status), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("run.json") && err.contains("world.deadline"),
        "{err}"
    );
}

#[test]
fn bad_input_is_exit_two_before_any_process_starts() {
    let o = run(&["run", "configs/no-such-file.toml", "--quiet"]);
    assert_eq!(code(o.status), Some(2), "{o:?}");
}
