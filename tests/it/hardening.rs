//! Crashes, isolation and interrupted outputs through the real binary: SIGKILL of the world
//! or of an agent, two runs at once, signals and write failures, `hawk compare` stopped
//! half-way. Every launcher runs in its own process group under a watchdog (`common`).

use crate::common;

use common::*;
use hawk_bus::ipc;
use hawk_bus::run::RunId;
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn long_run(out: &Path) -> Group {
    start_run("configs/paper-4.1.toml", &LONG, out)
}

#[test]
fn sigkill_of_the_world_ends_every_agent_and_is_a_runtime_failure() {
    let out = out_dir("world-killed");
    let g = long_run(&out);
    let run_id = wait_until_playing(&g, 6);
    let world = children(&g, "world");
    assert_eq!(world.len(), 1, "{world:?}");
    kill(Pid::from_raw(world[0].0), Signal::SIGKILL).unwrap();
    let killed = Instant::now();
    // The launcher only stops the agents itself 10 s after the world ended: an agent gone
    // before that noticed the world's death on its own.
    while !children(&g, "agent").is_empty() {
        assert!(
            killed.elapsed() < Duration::from_secs(5),
            "agents still running {:?} after the world died",
            killed.elapsed()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!(
        "every agent exited {:?} after the world's SIGKILL",
        killed.elapsed()
    );
    let pgid = g.pid();
    let o = g.finish();
    assert_eq!(o.status.code(), Some(3), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("world"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    wait_until_gone(pgid);
    assert!(
        !out.exists(),
        "a failed run never has the final folder name"
    );
    assert!(partials_of(&out).is_empty(), "{:?}", partials_of(&out));
    next_run_is_clean(&run_id, "after-world-kill");
}

#[test]
fn sigkill_of_an_agent_at_a_random_tick_is_handled_and_the_next_run_is_clean() {
    let mut rng = Rng(8);
    for round in 0..3 {
        let agent = rng.below(0, 6) as usize;
        let after = Duration::from_millis(rng.below(0, 600));
        let out = out_dir(&format!("agent-killed-{round}"));
        // 10 000 ticks: 1 s even at 10 000 ticks/s, so that a kill up to 0.6 s in still lands
        // mid-run (a test build plays ~2 000 ticks/s of this run beside the other tests). The
        // run plays on to its end after the kill: a longer one would only play more ticks of
        // the same survivors.
        let g = start_run(
            "configs/paper-4.1.toml",
            &[&LONG[..], &["--duration", "100"]].concat(),
            &out,
        );
        // A random tick of the run, not of its startup.
        let run_id = wait_until_playing(&g, 6);
        std::thread::sleep(after);
        let victim = children(&g, "agent")
            .into_iter()
            .find(|(_, cmd)| cmd.contains(&format!(" --id {agent} ")))
            .unwrap_or_else(|| {
                panic!(
                    "agent {agent}'s process is gone {after:?} into the run: the run ended first"
                )
            });
        kill(Pid::from_raw(victim.0), Signal::SIGKILL).unwrap();
        let pgid = g.pid();
        let o = g.finish();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!err.contains("panicked"), "{err}");
        // The runtime either fails the run naming the agent (exit 3, no folder), or — when an
        // unscheduled death is handled like a `[[faults.kill]]` — finishes with that UAV
        // `lost` and every other UAV with a defined outcome.
        match o.status.code() {
            Some(3) => {
                assert!(err.contains(&format!("agent {agent}")), "{err}");
                assert!(!out.exists());
            }
            Some(0 | 1) => {
                let s = summary(&out);
                let uavs = s["uavs"].as_array().unwrap();
                assert_eq!(uavs.len(), 6);
                assert_eq!(uavs[agent]["status"], "lost", "{s}");
                for u in uavs {
                    let st = u["status"].as_str().unwrap();
                    assert!(
                        ["arrived", "killed", "collided", "lost", "flying"].contains(&st),
                        "{st}"
                    );
                }
            }
            c => panic!("agent {agent} killed after {after:?}: exit {c:?}: {err}"),
        }
        eprintln!(
            "round {round}: agent {agent} SIGKILLed {after:?} into the run → exit {:?}",
            o.status.code()
        );
        wait_until_gone(pgid);
        assert!(partials_of(&out).is_empty());
        assert_eq!(ipc::leftover_files(&run_id).unwrap(), Vec::<PathBuf>::new());
        next_run_is_clean(&run_id, &format!("after-agent-kill-{round}"));
        let _ = std::fs::remove_dir_all(out);
    }
}

#[test]
fn two_runs_at_once_are_identical_to_one_alone() {
    let args = |out: &Path| -> Vec<String> {
        [
            "run",
            "configs/paper-4.1.toml",
            "--no-plots",
            "--quiet",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.to_str().unwrap().to_string()])
        .collect()
    };
    let alone = out_dir("alone");
    let a = args(&alone);
    let o = run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(matches!(o.status.code(), Some(0 | 1)), "{o:?}");
    let (b, c) = (out_dir("together-b"), out_dir("together-c"));
    let (ab, ac) = (args(&b), args(&c));
    let gb = Group::start(&ab.iter().map(String::as_str).collect::<Vec<_>>());
    let gc = Group::start(&ac.iter().map(String::as_str).collect::<Vec<_>>());
    let (ob, oc) = (gb.finish(), gc.finish());
    assert_eq!(ob.status.code(), o.status.code(), "{ob:?}");
    assert_eq!(oc.status.code(), o.status.code(), "{oc:?}");
    let (sb, sc) = (summary(&b), summary(&c));
    assert_ne!(
        sb["processes"]["run_id"], sc["processes"]["run_id"],
        "each run has its own namespace"
    );
    for s in [&sb, &sc] {
        let id = RunId::new(s["processes"]["run_id"].as_str().unwrap()).unwrap();
        assert!(ipc::leftover_files(&id).unwrap().is_empty());
    }
    for f in ["agents.csv", "world.csv"] {
        let want = std::fs::read(alone.join(f)).unwrap();
        assert!(!want.is_empty());
        for d in [&b, &c] {
            assert!(
                std::fs::read(d.join(f)).unwrap() == want,
                "{f} of a concurrent run differs from the run alone"
            );
        }
    }
    for d in [alone, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn sigint_to_a_multi_process_launcher_leaves_no_folder_and_no_process() {
    for (sig, name) in [(Signal::SIGINT, "int"), (Signal::SIGTERM, "term")] {
        let out = out_dir(&format!("mp-{name}"));
        let g = long_run(&out);
        let run_id = wait_until_playing(&g, 6);
        // The launcher alone, as a terminal's Ctrl-C would not be: it must stop its children.
        kill(g.pid(), sig).unwrap();
        let pgid = g.pid();
        let o = g.finish();
        assert_eq!(o.status.code(), Some(3), "{sig:?}: {o:?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("interrupted"));
        wait_until_gone(pgid);
        assert!(!out.exists(), "{sig:?}");
        assert!(
            partials_of(&out).is_empty(),
            "{sig:?}: {:?}",
            partials_of(&out)
        );
        assert_eq!(ipc::leftover_files(&run_id).unwrap(), Vec::<PathBuf>::new());
    }
}

#[test]
fn a_kill_while_writing_leaves_only_a_hidden_folder_marked_interrupted() {
    let out = out_dir("ip-write");
    let mut a = vec!["run", "configs/paper-4.1.toml", "--in-process", "--quiet"];
    a.extend(LONG);
    a.extend(["--out", out.to_str().unwrap()]);
    // The run relies on SIGINT's default action: under a shell that started the tests as a
    // background job the signal would be ignored, so it is restored for the run.
    let g = Group(common::hawk_default_sigint(&a).spawn().expect("start hawk"));
    // Plots are on: the writing phase lasts long enough to be caught in.
    let partial = loop {
        if let Some(p) = partials_of(&out)
            .into_iter()
            .find(|p| p.join("summary.json").exists())
        {
            break p;
        }
        assert!(
            !out.exists(),
            "the run finished before it could be interrupted"
        );
        std::thread::sleep(Duration::from_millis(1));
    };
    kill(g.pid(), Signal::SIGINT).unwrap();
    let o = g.finish();
    assert_eq!(o.status.code(), None, "killed by the signal: {o:?}");
    assert!(!out.exists(), "no folder with the final name");
    let s = summary(&partial);
    assert_eq!(s["interrupted"], true, "{s}");
    // The next run into the same folder completes, says so, and sweeps the dead one's folder.
    let mut b = vec![
        "run",
        "configs/smoke.toml",
        "--in-process",
        "--quiet",
        "--no-plots",
    ];
    b.extend(["--out", out.to_str().unwrap()]);
    let o = run(&b);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{o:?}");
    assert_eq!(summary(&out)["interrupted"], false);
    assert!(partials_of(&out).is_empty(), "{:?}", partials_of(&out));
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_failure_while_writing_leaves_nothing() {
    let dir = out_dir("write-fail");
    std::fs::create_dir_all(&dir).unwrap();
    // --force may replace a run folder, not a file: the final rename fails.
    let out = dir.join("a-file");
    std::fs::write(&out, "not a run folder").unwrap();
    let o = run(&[
        "run",
        "configs/smoke.toml",
        "--in-process",
        "--quiet",
        "--no-plots",
        "--force",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "not a run folder");
    assert!(partials_of(&out).is_empty(), "{:?}", partials_of(&out));
    let _ = std::fs::remove_dir_all(dir);
}

fn compare_rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("compare.csv"))
        .map(|t| t.lines().skip(1).filter(|l| !l.is_empty()).count())
        .unwrap_or(0)
}

/// Waits until the campaign's CSV has at least `n` rows.
fn wait_rows(dir: &Path, n: usize) {
    let start = Instant::now();
    while compare_rows(dir) < n {
        assert!(start.elapsed() < WATCHDOG, "no rows in {}", dir.display());
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn compare_args<'a>(dir: &'a Path, seeds: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "compare",
        "configs/paper-4.1.toml",
        "--seeds",
        seeds,
        "--jobs",
        "2",
        "--quiet",
        "--no-plots",
        "--out",
        dir.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    a
}

#[test]
fn an_interrupted_compare_never_claims_to_be_complete() {
    // Ctrl-C: finishes the running runs, writes what finished, marked incomplete, exit 130.
    let dir = out_dir("compare-int");
    let g = Group::start(&compare_args(&dir, "200", &[]));
    wait_rows(&dir, 2);
    kill(g.pid(), Signal::SIGINT).unwrap();
    let o = g.finish();
    assert_eq!(o.status.code(), Some(130), "{o:?}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["complete"], false);
    assert_eq!(
        json["runs_finished"].as_u64().unwrap() as usize,
        compare_rows(&dir)
    );
    assert!(compare_rows(&dir) < 800);

    // SIGTERM (no handler) to a resumed campaign of a folder that once was complete: the
    // old compare.json must not survive to say the new, larger campaign is.
    let done = out_dir("compare-term");
    let o = run(&compare_args(&done, "1", &[]));
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let g = Group::start(&compare_args(&done, "200", &["--resume"]));
    wait_rows(&done, 6);
    kill(g.pid(), Signal::SIGTERM).unwrap();
    let o = g.finish();
    assert_ne!(o.status.code(), Some(0), "{o:?}");
    if let Ok(text) = std::fs::read_to_string(done.join("compare.json")) {
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(json["complete"], false, "{json}");
    }
    // And `--resume` picks up from the CSV.
    let o = run(&compare_args(&done, "3", &["--resume"]));
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(done.join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["complete"], true);
    for d in [dir, done] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn rogue_ports_cannot_join_a_live_run_and_the_run_is_unchanged() {
    let mp = out_dir("rogue-mp");
    let ip = out_dir("rogue-ip");
    let g = long_run(&mp);
    // Only once every agent has all its ports may a rogue try: earlier, it would simply take
    // a slot that is still free.
    let run_id = wait_until_playing(&g, 6);
    // A second agent 0 / 5 (its tick, report and radio services each admit one publisher and
    // their subscribers are all taken) and a second world are refused by the service limits.
    assert!(ipc::agent_port(&run_id, 0, 6).is_err());
    assert!(ipc::agent_port(&run_id, 5, 6).is_err());
    assert!(ipc::world_port(&run_id, 6).is_err());
    let o = g.finish();
    let mut a = vec![
        "run",
        "configs/paper-4.1.toml",
        "--no-plots",
        "--quiet",
        "--in-process",
    ];
    a.extend(LONG);
    a.extend(["--out", ip.to_str().unwrap()]);
    let oi = run(&a);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{o:?}");
    assert_eq!(o.status.code(), oi.status.code(), "{oi:?}");
    for f in ["agents.csv", "world.csv"] {
        assert!(
            std::fs::read(mp.join(f)).unwrap() == std::fs::read(ip.join(f)).unwrap(),
            "{f} differs from the clean in-process run"
        );
    }
    assert!(ipc::leftover_files(&run_id).unwrap().is_empty());
    for d in [mp, ip] {
        let _ = std::fs::remove_dir_all(d);
    }
}
