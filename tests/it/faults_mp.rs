//! Faults and latency with the real `hawk` binary, in both modes: multi-process runs replay
//! the in-process engine byte for byte under loss, kills and stalls; every run reports
//! plausible latency; a real-time run takes its simulated time.
//!
//! Each launcher runs in its own process group under a watchdog that kills the whole group,
//! and is always reaped.

use crate::common;

use common::{assert_same_run, out_dir, repo, run_mode, summary, Group};
use hawk_model::scenario::Scenario;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::time::Instant;

/// Rows of agents.csv as maps column → value.
fn agent_rows(out: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(out.join("agents.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(str::to_owned))
                .collect()
        })
        .collect()
}

/// Every agent in the latency section has the ticks it flew and ordered, positive figures.
fn assert_plausible_latency(out: &Path, n: usize, dead: &[u32]) {
    let s = summary(out);
    let lat = &s["latency"];
    assert_eq!(lat["unit"], "us");
    let mut flown: BTreeMap<u64, u64> = BTreeMap::new();
    for r in agent_rows(out) {
        *flown.entry(r["id"].parse().unwrap()).or_default() += 1;
    }
    let agents = lat["agents"].as_array().expect("latency.agents");
    let ids: BTreeSet<u64> = agents.iter().map(|a| a["id"].as_u64().unwrap()).collect();
    let want: BTreeSet<u64> = (0..n as u64)
        .filter(|i| !dead.contains(&(*i as u32)))
        .collect();
    assert_eq!(ids, want, "{}", out.display());
    let check = |what: &str, h: &Value, count: Option<u64>| {
        let f = |k: &str| h[k].as_f64().unwrap_or_else(|| panic!("{what}.{k}: {h}"));
        if let Some(c) = count {
            assert_eq!(h["count"].as_u64(), Some(c), "{what}: {h}");
        }
        assert!(f("p50") > 0.0, "{what}: {h}");
        assert!(f("p90") >= f("p50") && f("p99") >= f("p90"), "{what}: {h}");
        assert!(
            f("p999") >= f("p99") && f("max") >= f("p999"),
            "{what}: {h}"
        );
    };
    check("world_tick", &lat["world_tick"], s["ticks"].as_u64());
    for a in agents {
        let id = a["id"].as_u64().unwrap();
        let ticks = flown.get(&id).copied();
        for layer in [
            "allocation",
            "selection",
            "guidance",
            "safety",
            "decide",
            "decide_cpu",
            "observe_to_publish",
        ] {
            check(&format!("agent {id} {layer}"), &a[layer], ticks);
        }
        // Each decision's CPU time is at most its wall time (the CPU clock is read inside the
        // wall-clock span), so every order statistic is too: the k-th shortest CPU time is
        // at most the k-th shortest wall time. The slack covers the two clocks' rates (ppm)
        // and a CPU clock that moves in ticks — never the load, which only adds wall time.
        for q in ["p50", "p90", "p99"] {
            let (cpu, wall) = (
                a["decide_cpu"][q].as_f64().unwrap(),
                a["decide"][q].as_f64().unwrap(),
            );
            assert!(
                cpu <= wall * 1.01 + 0.01,
                "agent {id} decide {q}: CPU {cpu} µs > wall {wall} µs"
            );
        }
        assert_eq!(a["deadline_misses"], 0);
    }
}

#[test]
fn twenty_percent_loss_multi_process_is_the_in_process_run_and_replays() {
    let (mp1, mp2, ip) = (out_dir("loss-mp1"), out_dir("loss-mp2"), out_dir("loss-ip"));
    let cfg = "configs/paper-4.1.toml";
    run_mode(cfg, &[], &["--drop", "0.2"], &mp1);
    run_mode(cfg, &[], &["--drop", "0.2"], &mp2);
    run_mode(cfg, &[], &["--drop", "0.2", "--in-process"], &ip);
    assert_same_run(&mp1, &mp2);
    assert_same_run(&mp1, &ip);
    let s = summary(&mp1);
    assert_eq!(s["link_faults"]["drop_probability"], 0.2);
    assert!(s["messages"]["dropped_fault"].as_u64().unwrap() > 0);
    // The children played the launcher's effective scenario, written to the folder.
    let played = std::fs::read_to_string(mp1.join("scenario.toml")).unwrap();
    assert!(played.contains("drop_probability = 0.2"), "{played}");
    assert_plausible_latency(&mp1, 6, &[]);
    assert_plausible_latency(&ip, 6, &[]);
    let lat = &s["latency"];
    assert!(lat["world_peak_rss_kib"].as_u64().unwrap() > 0);
    for a in lat["agents"].as_array().unwrap() {
        assert!(a["peak_rss_kib"].as_u64().unwrap() > 0, "{a}");
    }
    // In-process, the one process's peak: world, agents and recording.
    assert!(
        summary(&ip)["latency"]["world_peak_rss_kib"]
            .as_u64()
            .unwrap()
            > 0
    );
    // CPU time of the ticks, from the scheduler's accounts of all seven processes.
    let cpu = &lat["cpu"];
    assert_eq!(cpu["agents_read"], 6, "{cpu}");
    let part = |k: &str| cpu[k].as_f64().unwrap();
    assert!(
        part("world_per_tick_us") > 0.0 && part("agents_per_tick_us") > 0.0,
        "{cpu}"
    );
    assert!(
        (part("per_tick_us") - part("world_per_tick_us") - part("agents_per_tick_us")).abs() < 1e-6,
        "{cpu}"
    );
    assert!(summary(&ip)["latency"]["cpu"].is_null());
    let bus = &s["bus"];
    assert_eq!(bus["agents"].as_array().unwrap().len(), 6);
    assert!(bus["world"]["rejected"].as_object().unwrap().is_empty());
}

#[test]
fn kill_one_of_six_multi_process_matches_in_process_and_five_survivors_arrive() {
    let (mp, ip) = (out_dir("kill-mp"), out_dir("kill-ip"));
    let cfg = "configs/paper-4.1.toml";
    run_mode(cfg, &[], &["--kill", "2@10"], &mp);
    run_mode(cfg, &[], &["--kill", "2@10", "--in-process"], &ip);
    assert_same_run(&mp, &ip);
    let s = summary(&mp);
    let f = &s["faults"][0];
    assert_eq!(
        (f["kind"].as_str(), f["agent"].as_u64()),
        (Some("kill"), Some(2))
    );
    let detected = f["detected_s"].as_f64().expect("the kill was detected");
    assert!(detected > 10.0 && detected < 11.0, "{f}");
    let deaths = s["processes"]["deaths"].as_array().unwrap();
    assert_eq!(deaths.len(), 1, "{deaths:?}");
    assert_eq!(deaths[0]["agent"], 2);
    assert_eq!(deaths[0]["scheduled"], true);
    assert_eq!(deaths[0]["cleaned"], true);
    assert!(deaths[0]["detected_tick"].as_u64().unwrap() >= 1000);
    let uavs = s["uavs"].as_array().unwrap();
    let survivors: Vec<&Value> = uavs.iter().filter(|u| u["id"] != 2).collect();
    assert_eq!(uavs[2]["status"], "lost");
    let anchors: BTreeSet<i64> = survivors
        .iter()
        .map(|u| u["anchor"].as_i64().unwrap())
        .collect();
    let targets: BTreeSet<i64> = survivors
        .iter()
        .map(|u| u["target"].as_i64().unwrap())
        .collect();
    assert!(
        survivors.iter().all(|u| u["status"] == "arrived"),
        "{uavs:?}"
    );
    assert_eq!(anchors.len(), 5, "distinct anchors: {uavs:?}");
    assert!(anchors.iter().all(|&a| (0..5).contains(&a)), "{anchors:?}");
    assert_eq!(targets.len(), 5, "distinct targets: {uavs:?}");
    assert_plausible_latency(&mp, 6, &[2]);
}

#[test]
fn a_two_second_stall_multi_process_is_readmitted_and_ends_conflict_free() {
    let (mp, ip) = (out_dir("stall-mp"), out_dir("stall-ip"));
    let cfg = "configs/paper-4.1.toml";
    run_mode(cfg, &[], &["--stall", "3@20+2"], &mp);
    run_mode(cfg, &[], &["--stall", "3@20+2", "--in-process"], &ip);
    assert_same_run(&mp, &ip);
    let s = summary(&mp);
    let f = &s["faults"][0];
    assert_eq!(f["kind"], "stall");
    assert!(f["detected_s"].as_f64().is_some(), "{f}");
    assert_eq!(f["readmitted_s"].as_f64(), Some(22.0), "{f}");
    let uavs = s["uavs"].as_array().unwrap();
    let anchors: BTreeSet<i64> = uavs.iter().map(|u| u["anchor"].as_i64().unwrap()).collect();
    assert_eq!(anchors.len(), 6, "conflict-free allocation: {uavs:?}");
    assert_eq!(s["success"], true, "{uavs:?}");
    assert!(s["processes"]["deaths"].as_array().unwrap().is_empty());
    assert_plausible_latency(&mp, 6, &[]);
}

/// A stalled agent drains nothing, and the tick it resumes with delivers messages sent up to
/// `max_delay + 1` ticks before: the radio must have kept them (each sender's last
/// `max_delay + 2`), as the in-memory radio does. deliveries.csv lists every message a
/// receiver was handed, the late ones with the tick they were sent, the same in both modes.
#[test]
fn a_stall_with_delayed_messages_multi_process_is_the_in_process_run() {
    let (mp, ip) = (out_dir("stall-delay-mp"), out_dir("stall-delay-ip"));
    let cfg = "configs/paper-4.1.toml";
    let args = [
        "--delay",
        "0..3",
        "--stall",
        "3@20+2",
        "--duration",
        "30",
        "--log-deliveries",
    ];
    run_mode(cfg, &[], &args, &mp);
    run_mode(cfg, &[], &[&args[..], &["--in-process"]].concat(), &ip);
    assert_same_run(&mp, &ip);
    let s = summary(&mp);
    assert!(
        s["messages"]["delivered_late"].as_u64().unwrap() > 0,
        "{}",
        s["messages"]
    );
    let log = std::fs::read_to_string(mp.join("deliveries.csv")).unwrap();
    assert!(log == std::fs::read_to_string(ip.join("deliveries.csv")).unwrap());
    let mut lines = log.lines();
    assert_eq!(lines.next(), Some("tick,sender,receiver,sent"));
    let (mut rows, mut late) = (0, 0);
    for l in lines {
        let f: Vec<u64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        assert!(f[3] < f[0], "sent after delivered: {l}");
        // Agent 3 is silent over 20–22 s: it gets no tick, so it is handed nothing.
        assert!(
            !(f[2] == 3 && (2005..2195).contains(&f[0])),
            "to the stalled agent: {l}"
        );
        rows += 1;
        late += u64::from(f[3] + 1 < f[0]);
    }
    // The radio's counts include what it decided for the stalled agent, which was never
    // handed over; the file lists what the receivers were handed.
    let m = &s["messages"];
    assert!(
        late > 0 && late <= m["delivered_late"].as_u64().unwrap(),
        "{late}: {m}"
    );
    assert!(rows <= m["delivered"].as_u64().unwrap(), "{rows}: {m}");
    for a in s["bus"]["agents"].as_array().unwrap() {
        assert_eq!(
            a["missing_peers"], 0,
            "every delivered message was there: {a}"
        );
    }
}

#[test]
fn a_realtime_run_takes_its_simulated_duration_and_completes() {
    let out = out_dir("realtime");
    let started = Instant::now();
    run_mode(
        "configs/smoke.toml",
        &[],
        &["--realtime", "--speed", "1"],
        &out,
    );
    let wall = started.elapsed().as_secs_f64();
    let s = summary(&out);
    let simulated = s["end_time_s"].as_f64().unwrap();
    assert!(simulated > 4.9, "{s}");
    assert!(
        wall >= simulated,
        "{wall} s wall for {simulated} s simulated"
    );
    assert!(s["wall_time_s"].as_f64().unwrap() >= simulated - 1e-6);
    let rt = &s["realtime"];
    assert_eq!(rt["speed"], 1.0);
    assert!((rt["tick_period_s"].as_f64().unwrap() - 0.01).abs() < 1e-12);
    let agents = s["latency"]["agents"].as_array().unwrap();
    assert_eq!(agents.len(), 2, "every agent's account arrived: {s}");
    let misses: u64 = agents
        .iter()
        .map(|a| a["deadline_misses"].as_u64().unwrap())
        .sum();
    assert_eq!(rt["held_commands"].as_u64(), Some(misses));
}

#[test]
fn realtime_needs_a_positive_speed() {
    let out = out_dir("bad-speed");
    let o = Group::start(&[
        "run",
        "configs/smoke.toml",
        "--realtime",
        "--speed",
        "0",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ])
    .finish();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--speed"),
        "{o:?}"
    );
}

#[test]
fn the_effective_scenario_round_trips_through_its_toml() {
    for entry in std::fs::read_dir(repo().join("configs")).unwrap().flatten() {
        let path = entry.path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let overrides = [
            ("faults.drop_probability".to_owned(), "0.3".to_owned()),
            (
                "faults.kill".to_owned(),
                "[{agent = 0, at_s = 1.5}]".to_owned(),
            ),
        ];
        let scn = Scenario::with_overrides(&text, "x", &overrides).unwrap();
        let written = hawk_output::folder::scenario_toml(&scn).unwrap();
        let back = Scenario::from_toml_str(&written, "x").unwrap();
        assert_eq!(back, scn, "{}", path.display());
    }
}
