//! Soaks (opt-in, `cargo test -p hawk --test it soak -- --ignored --nocapture`):
//! 500 random valid scenarios in-process — no panic, no NaN or infinity in any output, a
//! defined outcome for every UAV — and 50 random multi-process runs through the real binary
//! leaving no shared memory and no process behind. Seeded: a failure names its draw and
//! replays. `HAWK_SOAK_RUNS` / `HAWK_SOAK_MP_RUNS` change the counts.

use crate::common;

use common::*;
use hawk_bus::ipc;
use hawk_bus::run::RunId;
use hawk_engine::{run_in_process, MemoryRecorder, RunSpec};
use hawk_model::scenario::Scenario;
use hawk_output::csv::{write_agents_csv, write_world_csv};
use hawk_output::summary::Summary;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

const BASE: &str = include_str!("../../configs/smoke.toml");
const METHODS: [&str; 6] = [
    "proposed",
    "none",
    "apf",
    "distance-cbf",
    "vo-cbf-nothreat",
    "vo-cbf-horizon",
];
const OUTCOMES: [&str; 5] = ["arrived", "killed", "collided", "lost", "flying"];

fn count(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn f(v: f64) -> String {
    format!("{v:?}")
}

/// One random scenario inside the valid ranges, as `--set` overrides of the smoke file.
/// `mp`: only what the multi-process runtime plays (no kills, stalls or delays yet).
fn draw(rng: &mut Rng, mp: bool) -> Vec<(String, String)> {
    let mut s: Vec<(String, String)> = Vec::new();
    let mut set = |k: &str, v: String| s.push((k.to_string(), v));
    let n_max = if mp { 4 } else { 8 };
    let n = rng.below(1, n_max + 1);
    let duration = rng.uniform(0.5, if mp { 20.0 } else { 25.0 });
    set("seed", (rng.next() >> 2).to_string()); // TOML integers are i64
    set("n_uavs", n.to_string());
    set(
        "n_targets",
        rng.below(1, if mp { 6 } else { 11 }).to_string(),
    );
    set(
        "n_threats",
        rng.below(0, if mp { 3 } else { 7 }).to_string(),
    );
    set("duration", f(duration));
    set(
        "dt",
        f([0.01, 0.005, 0.02, 0.0125][rng.below(0, 4) as usize]),
    );
    set("safety", METHODS[rng.below(0, 5) as usize].to_string());
    set("params.D_com", f(rng.uniform(300.0, 20_000.0)));
    set(
        "init.target_region.centre",
        format!("[0.0, 0.0, {}]", f(-rng.uniform(500.0, 3000.0))),
    );
    let d = rng.uniform(600.0, 4000.0);
    set("init.target_region.radius", f(rng.uniform(5.0, 0.5 * d)));
    set(
        "init.uav_region.distance",
        format!("[{}, {}]", f(d), f(d + rng.uniform(0.0, 1500.0))),
    );
    set(
        "init.uav_region.bearing_spacing_deg",
        f(rng.uniform(0.0, 60.0)),
    );
    let alt = rng.uniform(200.0, 3000.0);
    set(
        "init.uav_region.altitude",
        format!("[{}, {}]", f(alt), f(alt + rng.uniform(0.0, 1000.0))),
    );
    set("init.uav_region.require_connected", "false".into());
    let t0 = rng.uniform(0.0, 0.5 * d);
    set(
        "init.threat_region.distance",
        format!("[{}, {}]", f(t0), f(t0 + rng.uniform(0.0, 0.4 * d))),
    );
    if rng.below(0, 2) == 0 {
        set("faults.drop_probability", f(rng.uniform(0.0, 0.6)));
    }
    if rng.below(0, 3) == 0 {
        set(
            "faults.gilbert_elliott",
            format!(
                "{{ p_good_to_bad = {}, p_bad_to_good = {}, loss_good = {}, loss_bad = {} }}",
                f(rng.uniform(0.0, 0.3)),
                f(rng.uniform(0.01, 1.0)),
                f(rng.uniform(0.0, 0.2)),
                f(rng.uniform(0.0, 1.0))
            ),
        );
    }
    if !mp {
        match rng.below(0, 3) {
            0 => set("faults.delay_ticks", rng.below(0, 6).to_string()),
            1 => {
                let a = rng.below(0, 4);
                set(
                    "faults.delay_ticks",
                    format!("[{a}, {}]", a + rng.below(0, 5)),
                );
            }
            _ => {}
        }
        if rng.below(0, 3) == 0 {
            set(
                "faults.kill",
                format!(
                    "[{{ agent = {}, at_s = {} }}]",
                    rng.below(0, n),
                    f(rng.uniform(0.0, duration))
                ),
            );
        }
        if rng.below(0, 3) == 0 {
            set(
                "faults.stall",
                format!(
                    "[{{ agent = {}, from_s = {}, duration_s = {} }}]",
                    rng.below(0, n),
                    f(rng.uniform(0.0, duration)),
                    f(rng.uniform(0.01, 2.0))
                ),
            );
        }
    }
    s
}

/// Every numeric field of a CSV is finite; the first offending (line, column) otherwise.
fn non_finite(csv: &[u8]) -> Option<(usize, String)> {
    let text = String::from_utf8_lossy(csv);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    for (i, line) in lines.enumerate() {
        for (j, field) in line.split(',').enumerate() {
            if field.parse::<f64>().is_ok_and(|v| !v.is_finite()) {
                return Some((i + 2, header.get(j).unwrap_or(&"?").to_string()));
            }
        }
    }
    None
}

/// What is wrong with one finished in-process run, if anything.
fn check_run(scn: &Scenario, s: &Summary, rec: &MemoryRecorder) -> Vec<String> {
    let mut bad = Vec::new();
    let (mut a, mut w) = (Vec::new(), Vec::new());
    write_agents_csv(&mut a, &rec.agents).unwrap();
    write_world_csv(&mut w, &rec.world).unwrap();
    for (name, csv) in [("agents.csv", &a), ("world.csv", &w)] {
        if let Some((line, col)) = non_finite(csv) {
            bad.push(format!("{name}:{line}: `{col}` is not finite"));
        }
    }
    if s.uavs.len() != scn.n_uavs {
        bad.push(format!("{} UAVs in the summary", s.uavs.len()));
    }
    for u in &s.uavs {
        if !OUTCOMES.contains(&u.status.as_str()) {
            bad.push(format!("UAV {}: status {}", u.id, u.status));
        }
        if (u.status == "arrived") != u.arrival_time_s.is_some() {
            bad.push(format!(
                "UAV {}: {} at {:?}",
                u.id, u.status, u.arrival_time_s
            ));
        }
        let finite = |v: Option<f64>| v.is_none_or(f64::is_finite);
        if !finite(u.arrival_time_s)
            || !finite(u.min_threat_distance_m)
            || !finite(u.min_uav_distance_m)
        {
            bad.push(format!("UAV {}: a non-finite number", u.id));
        }
        if (scn.n_threats > 0) != u.min_threat_distance_m.is_some() {
            bad.push(format!(
                "UAV {}: closest threat {:?}",
                u.id, u.min_threat_distance_m
            ));
        }
    }
    if !(s.end_time_s.is_finite() && s.arrival_spread_s.is_none_or(f64::is_finite)) {
        bad.push("summary times not finite".into());
    }
    bad
}

#[test]
#[ignore = "soak: run with --ignored (README, Development)"]
fn five_hundred_random_scenarios_in_process() {
    let runs = count("HAWK_SOAK_RUNS", 500);
    let started = Instant::now();
    let mut rng = Rng(20_240_601);
    let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
    let (mut successes, mut ticks, mut uavs) = (0, 0u64, 0);
    let mut failures = Vec::new();
    for i in 0..runs {
        let sets = draw(&mut rng, false);
        let scn = match Scenario::with_overrides(BASE, &format!("soak-{i}"), &sets) {
            Ok(s) => s,
            Err(e) => panic!("draw {i} is not a valid scenario ({e}): {sets:?}"),
        };
        let spec = RunSpec {
            seed: scn.seed,
            method: scn.safety,
            duration: scn.duration,
            scenario: scn.clone(),
        };
        let mut rec = MemoryRecorder::default();
        let played = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_in_process(&spec, &mut rec)
        }));
        let world = match played {
            Ok(Ok(w)) => w,
            Ok(Err(e)) => {
                failures.push(format!("draw {i}: runtime error {e:#}: {sets:?}"));
                continue;
            }
            Err(_) => {
                failures.push(format!("draw {i}: panic: {sets:?}"));
                continue;
            }
        };
        let s = Summary::from_world(&scn.name, spec.seed, "in-process", "x", &world, 0.0);
        for why in check_run(&scn, &s, &rec) {
            failures.push(format!("draw {i}: {why}: {sets:?}"));
        }
        successes += s.success as usize;
        ticks += s.ticks;
        uavs += s.uavs.len();
        for u in &s.uavs {
            *outcomes.entry(u.status.clone()).or_default() += 1;
        }
    }
    eprintln!(
        "in-process soak: {runs} runs, {uavs} UAVs, {ticks} ticks in {:.1} s; {successes} missions succeeded; UAV outcomes {outcomes:?}; {} failures",
        started.elapsed().as_secs_f64(),
        failures.len()
    );
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
#[ignore = "soak: run with --ignored (README, Development)"]
fn fifty_multi_process_runs_leave_nothing_behind() {
    let runs = count("HAWK_SOAK_MP_RUNS", 50);
    let started = Instant::now();
    let mut rng = Rng(77);
    let dir = out_dir("soak-mp");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("base.toml");
    std::fs::write(&config, BASE).unwrap();
    let mut ids: Vec<RunId> = Vec::new();
    let mut codes: BTreeMap<i32, usize> = BTreeMap::new();
    let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
    for i in 0..runs {
        let sets: Vec<String> = draw(&mut rng, true)
            .into_iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        let out = dir.join(format!("run{i}"));
        let mut args = vec!["run", config.to_str().unwrap(), "--no-plots", "--quiet"];
        for s in &sets {
            args.extend(["--set", s]);
        }
        args.extend(["--out", out.to_str().unwrap()]);
        let g = Group::start(&args);
        let pgid = g.pid();
        let o = g.finish();
        let code = o.status.code();
        assert!(matches!(code, Some(0 | 1)), "run {i}: {o:?} with {sets:?}");
        wait_until_gone(pgid);
        *codes.entry(code.unwrap()).or_default() += 1;
        let s = summary(&out);
        let id = RunId::new(s["processes"]["run_id"].as_str().unwrap()).unwrap();
        assert_eq!(
            ipc::leftover_files(&id).unwrap(),
            Vec::<PathBuf>::new(),
            "run {i}"
        );
        for u in s["uavs"].as_array().unwrap() {
            *outcomes
                .entry(u["status"].as_str().unwrap().into())
                .or_default() += 1;
        }
        ids.push(id);
        let _ = std::fs::remove_dir_all(&out);
    }
    // At the end, again: nothing of any of the runs in /dev/shm (iceoryx2's files included).
    let left: Vec<PathBuf> = ids
        .iter()
        .flat_map(|id| ipc::leftover_files(id).unwrap())
        .collect();
    assert!(left.is_empty(), "{left:?}");
    eprintln!(
        "multi-process soak: {runs} runs in {:.1} s; exit codes {codes:?}; UAV outcomes {outcomes:?}; leftover files 0",
        started.elapsed().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(dir);
}
