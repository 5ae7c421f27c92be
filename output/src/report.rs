//! The report `hawk run` prints when a run is written: the per-UAV outcome table, message
//! counts, faults and decide latencies, then where the run folder is.

use crate::summary::Summary;
use crate::table::{outcome_table, UavOutcomeRow};
use std::path::Path;

/// Prints the report of summary `s`, whose folder is `out`.
pub fn print_report(s: &Summary, out: &Path) {
    let rows: Vec<UavOutcomeRow> = s
        .uavs
        .iter()
        .map(|u| UavOutcomeRow {
            id: u.id,
            status: u.status.to_string(),
            anchor: u.anchor,
            target: u.target,
            arrival_time_s: u.arrival_time_s,
            min_threat_distance_m: u.min_threat_distance_m.unwrap_or(f64::NAN),
            min_uav_distance_m: u.min_uav_distance_m.unwrap_or(f64::NAN),
        })
        .collect();
    println!("{} seed {} · {} · {}", s.scenario, s.seed, s.method, s.mode);
    print!("{}", outcome_table(&rows, s.arrival_spread_s, s.success));
    if let Some(f) = &s.failure {
        println!("mission failed: {f}");
    }
    let m = &s.messages;
    println!(
        "{} ticks, {:.2} s simulated in {:.2} s wall; messages: {} sent, {} delivered ({} late), {} out of range, {} lost to faults",
        s.ticks, s.end_time_s, s.wall_time_s, m.sent, m.delivered, m.delivered_late, m.dropped_range, m.dropped_fault
    );
    for f in &s.faults {
        let when = |t: Option<f64>| t.map_or_else(|| "never".to_string(), |t| format!("{t:.2} s"));
        println!(
            "fault: {} UAV {} at {:.2} s; detected {}; re-admitted {}",
            f.kind,
            f.agent,
            f.at_s,
            when(f.detected_s),
            when(f.readmitted_s)
        );
    }
    if let Some(lat) = &s.latency {
        println!("decide latency (µs), wall clock and (thread CPU time):");
        println!(
            "  {:>3} {:>9} {:>9}  ({:>9} {:>9})  [{:>11}]  deadline misses",
            "UAV", "p50", "p99", "CPU p50", "CPU p99", "obs→pub p99"
        );
        for a in &lat.agents {
            println!(
                "  {:>3} {:>9.1} {:>9.1}  ({:>9.1} {:>9.1})  [{:>11.1}]  {}",
                a.id,
                a.timings.decide.p50,
                a.timings.decide.p99,
                a.timings.decide_cpu.p50,
                a.timings.decide_cpu.p99,
                a.timings.observe_to_publish.p99,
                a.deadline_misses
            );
        }
        println!(
            "  world tick p50 {:.1} µs, p99 {:.1} µs",
            lat.world_tick.p50, lat.world_tick.p99
        );
    }
    println!("run folder: {}", out.display());
}
