//! `hawk bench --quick` end to end, over both transports in one invocation: it runs, exits 0
//! and writes bench.json with every leg's figures for each (never a time asserted: only
//! that they are finite and positive).
#![cfg(feature = "zenoh")]

use serde_json::Value;
use std::process::Command;

fn positive(row: &Value, leg: &str, key: &str) -> f64 {
    let x = row[leg][key]
        .as_f64()
        .unwrap_or_else(|| panic!("{leg}.{key} missing in {row}"));
    assert!(x.is_finite() && x > 0.0, "{leg}.{key} = {x}");
    x
}

#[test]
fn quick_bench_writes_every_figure() {
    let out = std::env::temp_dir().join(format!("hawk-bench-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let status = Command::new(env!("CARGO_BIN_EXE_hawk"))
        .args([
            "bench",
            "--quick",
            "--n",
            "6",
            "--transport",
            "iceoryx2,zenoh",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success(), "hawk bench exited with {status}");
    let text = std::fs::read_to_string(out.join("bench.json")).unwrap();
    let bench: Value = serde_json::from_str(&text).unwrap();
    assert!(bench["machine"]["nproc"].as_u64().unwrap() >= 1);
    let rows = bench["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "one row per transport");
    assert_eq!(rows[0]["transport"], "iceoryx2");
    assert_eq!(rows[1]["transport"], "zenoh");
    // The in-process leg is played once and shared.
    assert_eq!(rows[0]["in_process"], rows[1]["in_process"]);
    for row in rows {
        every_figure(row);
    }
    let md = std::fs::read_to_string(out.join("bench.md")).unwrap();
    assert!(
        md.contains("| 6 | iceoryx2 |"),
        "bench.md has no N = 6 row:\n{md}"
    );
    assert!(
        md.contains("| 6 | zenoh |"),
        "bench.md has no zenoh row:\n{md}"
    );
    assert!(
        md.contains("decide CPU p50/p99"),
        "bench.md has no CPU column:\n{md}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

fn every_figure(row: &Value) {
    assert_eq!(row["n"], 6);
    assert!(row["ticks"].as_u64().unwrap() > 0);
    for leg in ["floor", "runtime", "in_process"] {
        positive(row, leg, "ticks_per_s");
    }
    positive(row, "in_process", "us_per_agent_tick");
    // CPU time per tick of both legs, measured the same way, and their ratio.
    positive(row, "floor", "cpu_per_tick_us");
    positive(row, "runtime", "cpu_per_tick_us");
    for leg in ["floor", "runtime"] {
        let agents = positive(row, leg, "cpu_agents_per_tick_us");
        assert!(
            agents < positive(row, leg, "cpu_per_tick_us"),
            "{leg}: the world's is the rest"
        );
    }
    let cpu = row["runtime_over_floor_cpu"].as_f64().unwrap();
    assert!(
        cpu.is_finite() && cpu > 0.0,
        "runtime_over_floor_cpu = {cpu}"
    );
    for key in ["runtime_over_floor", "multi_over_in_process"] {
        let x = row[key].as_f64().unwrap();
        assert!(x.is_finite() && x > 0.0, "{key} = {x}");
    }
    for key in ["tick_bytes", "report_bytes", "radio_bytes"] {
        assert!(row["frames"][key].as_u64().unwrap() > 0, "frames.{key}");
    }
    // Decide latency on both clocks, from the agents' accounts: CPU time is free of
    // preemption, so never above the wall clock's figure (each sample is at most its own).
    let cpu50 = positive(row, "runtime", "decide_cpu_p50_us");
    let wall50 = positive(row, "runtime", "decide_p50_us");
    assert!(
        cpu50 <= wall50 * 1.01 + 0.01,
        "CPU {cpu50} µs > wall {wall50} µs"
    );
    positive(row, "runtime", "decide_cpu_p99_us");
    // The split of the runtime's CPU: the floor+engine bound is at least 1 (the floor) and
    // the parts of an agent's tick add up to it.
    let split = &row["split"];
    let bound = split["cpu_bound"].as_f64().unwrap();
    assert!(bound.is_finite() && bound > 1.0, "cpu_bound = {bound}");
    let rest = split["cpu_overhead"].as_f64().unwrap();
    assert!(
        (bound + rest - cpu).abs() < 1e-9,
        "bound {bound} + rest {rest} != {cpu}"
    );
    let part = |k: &str| split[k].as_f64().unwrap_or_else(|| panic!("split.{k}"));
    let sum = part("floor_agent_us") + part("decide_us") + part("agent_overhead_us");
    assert!(
        (sum - part("agent_us")).abs() < 1e-6,
        "agent parts {sum} != {}",
        part("agent_us")
    );
    assert!(part("world_us") > 0.0 && part("floor_world_us") > 0.0);
    // The agents' peak RSS is always known: from the summary or sampled from /proc.
    assert!(row["runtime"]["agent_peak_rss_kib"].as_u64().unwrap() > 0);
    assert!(row["floor"]["agent_peak_rss_kib"].as_u64().unwrap() > 0);
}
