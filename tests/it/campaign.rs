//! `hawk compare` / `hawk sweep`: statistics, reproducibility across worker counts, resume,
//! interruption, input errors and the output files.

use crate::common;

use clap::Parser;
use hawk_engine::{run_in_process, MemoryRecorder};
use hawk_launcher::campaign::args::{
    compare_plan, parse_methods, split_values, sweep_plan, sweep_sets,
};
use hawk_launcher::campaign::plan::{Pilots, Plan};
use hawk_launcher::campaign::record::{from_line, header, to_line, RunRecord};
use hawk_launcher::campaign::stats::{median, quantile, wilson, Z95};
use hawk_launcher::campaign::{run_campaign, runner, Finished, Options};
use hawk_launcher::cli::{Cli, Command};
use hawk_model::SafetyMethod;
use hawk_output::plots::fig5_size;
use hawk_runtime::error::Failure;
use hawk_world::FailureCause;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

fn config(file: &str) -> String {
    format!("{}/configs/{file}", env!("CARGO_MANIFEST_DIR"))
}

/// A fresh campaign folder ([`common::out_dir`]: removed when the test passes).
fn tmp(name: &str) -> common::OutDir {
    common::out_dir(&format!("campaign-{name}"))
}

/// The smoke scenario, long enough that runs end in every way (arrive, killed, time out).
fn compare_args(extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "hawk",
        "compare",
        &config("smoke.toml"),
        "--set",
        "duration=30",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

fn plan_of(argv: &[String]) -> Plan {
    match Cli::try_parse_from(argv).expect("arguments parse").command {
        Command::Compare(a) => compare_plan(&a).expect("plan"),
        Command::Sweep(a) => sweep_plan(&a).expect("plan"),
        _ => panic!("not a campaign command"),
    }
}

fn opts(out: &Path, jobs: usize) -> Options {
    Options {
        out: out.to_path_buf(),
        jobs,
        resume: false,
        force: false,
        plots: false,
        progress: false,
        command_line: vec!["test".into()],
        shard: None,
    }
}

fn run(plan: &Plan, o: &Options) -> Finished {
    run_campaign(plan, o, &AtomicBool::new(false)).expect("campaign runs")
}

fn without_wall(rs: &[RunRecord]) -> Vec<RunRecord> {
    rs.iter()
        .cloned()
        .map(|mut r| {
            r.wall_s = 0.0;
            r
        })
        .collect()
}

fn csv_without_wall(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn wilson_matches_known_intervals() {
    // 5/10: the textbook value (0.2366, 0.7634).
    let (lo, hi) = wilson(5, 10, Z95);
    assert!(
        (lo - 0.236_593).abs() < 1e-5 && (hi - 0.763_407).abs() < 1e-5,
        "{lo} {hi}"
    );
    // 0/n: closed form [0, z²/(n+z²)]; n/n: its mirror.
    let z2 = Z95 * Z95;
    let (lo, hi) = wilson(0, 10, Z95);
    assert_eq!(lo, 0.0);
    assert!((hi - z2 / (10.0 + z2)).abs() < 1e-12);
    let (lo, hi) = wilson(10, 10, Z95);
    assert!((lo - 10.0 / (10.0 + z2)).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12);
    // 84/100 (as R's prop.test(84, 100, correct = FALSE)): (0.7558, 0.8990).
    let (lo, hi) = wilson(84, 100, Z95);
    assert!(
        (lo - 0.7558).abs() < 1e-4 && (hi - 0.8990).abs() < 1e-4,
        "{lo} {hi}"
    );
    // Nothing known without trials; never outside [0, 1].
    assert_eq!(wilson(0, 0, Z95), (0.0, 1.0));
    assert_eq!(wilson(7, 3, Z95), wilson(3, 3, Z95));
}

#[test]
fn quantiles_interpolate_between_order_statistics() {
    let v = [4.0, 1.0, 3.0, 2.0, f64::NAN];
    assert_eq!(median(&v), Some(2.5));
    assert_eq!(quantile(&v, 0.9), Some(3.7));
    assert_eq!(quantile(&v, 0.0), Some(1.0));
    assert_eq!(quantile(&[], 0.5), None);
    assert_eq!(quantile(&[7.0], 0.9), Some(7.0));
}

#[test]
fn csv_lines_round_trip_exactly() {
    let r = RunRecord {
        value: Some("[1, \"a\"]".into()),
        method: SafetyMethod::DISTANCE_CBF,
        seed: 17,
        success: false,
        n_arrived: 4,
        n_killed: 1,
        n_collided: 0,
        n_missed: 2,
        n_duplicate: 2,
        n_flying: 1,
        n_lost: 1,
        anchor_changes: 7,
        target_switches: 11,
        arrival_spread_s: Some(0.1 + 0.2),
        min_threat_distance_m: None,
        end_time_s: 150.0,
        wall_s: 0.123,
    };
    assert_eq!(from_line(&to_line(&r, true), true).unwrap(), r);
    let mut c = r.clone();
    c.value = None;
    assert_eq!(from_line(&to_line(&c, false), false).unwrap(), c);
    assert!(header(true).starts_with("value,method,seed,success,"));
    assert!(from_line("proposed,1,true", false).is_err());
}

#[test]
fn the_table_does_not_depend_on_the_number_of_workers() {
    let plan = plan_of(&compare_args(&[
        "--seeds",
        "6",
        "--methods",
        "proposed,none,apf",
    ]));
    let (d1, d2) = (tmp("j1"), tmp("j2"));
    let one = run(&plan, &opts(&d1, 1));
    let two = run(&plan, &opts(&d2, 2));
    assert_eq!(one.executed, 18);
    assert_eq!(one.table, two.table);
    assert_eq!(without_wall(&one.records), without_wall(&two.records));
    assert_eq!(
        csv_without_wall(&d1.join("compare.csv")),
        csv_without_wall(&d2.join("compare.csv"))
    );
    // The runs end in more than one way, so the equality is not between empty tables.
    let rates: Vec<_> = one.table[0].methods.iter().map(|m| m.successes).collect();
    assert!(
        rates.iter().any(|&s| s > 0) && rates.iter().any(|&s| s < 6),
        "{rates:?}"
    );
}

#[test]
fn resume_plays_only_the_missing_runs() {
    let dir = tmp("resume");
    let small = plan_of(&compare_args(&[
        "--seeds",
        "3",
        "--methods",
        "proposed,none",
    ]));
    assert_eq!(run(&small, &opts(&dir, 2)).executed, 6);

    // Simulate a kill: keep two rows and half of a third.
    let csv = dir.join("compare.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let cut = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        &lines[3][..10]
    );
    std::fs::write(&csv, cut).unwrap();

    let big = plan_of(&compare_args(&[
        "--seeds",
        "5",
        "--methods",
        "proposed,none",
    ]));
    let mut o = opts(&dir, 2);
    o.resume = true;
    let resumed = run(&big, &o);
    assert_eq!((resumed.resumed, resumed.executed), (2, 8));
    let again = run(&big, &o);
    assert_eq!((again.resumed, again.executed), (10, 0));

    let fresh = run(&big, &opts(&tmp("resume-fresh"), 1));
    assert_eq!(resumed.table, fresh.table);
    assert_eq!(again.table, fresh.table);
}

#[test]
fn resume_refuses_a_different_campaign() {
    let dir = tmp("other");
    let a = plan_of(&compare_args(&["--seeds", "1", "--methods", "proposed"]));
    run(&a, &opts(&dir, 1));
    let mut o = opts(&dir, 1);
    o.resume = true;
    for other in [
        compare_args(&["--seeds", "1", "--methods", "proposed,apf"]),
        compare_args(&[
            "--seeds",
            "1",
            "--methods",
            "proposed",
            "--set",
            "params.D_com=2000",
        ]),
    ] {
        match run_campaign(&plan_of(&other), &o, &AtomicBool::new(false)) {
            Err(Failure::BadInput(e)) => {
                assert!(e.to_string().contains("different campaign"), "{e}")
            }
            r => panic!("expected a refusal, got {r:?}"),
        }
    }
    // Without --resume an existing campaign is not overwritten either.
    assert!(matches!(
        run_campaign(&a, &opts(&dir, 1), &AtomicBool::new(false)),
        Err(Failure::BadInput(_))
    ));
    // --resume into a folder without a campaign says so.
    let empty = tmp("empty");
    let mut o = opts(&empty, 1);
    o.resume = true;
    assert!(matches!(
        run_campaign(&a, &o, &AtomicBool::new(false)),
        Err(Failure::BadInput(_))
    ));
}

#[test]
fn a_stopped_pool_starts_no_new_runs() {
    let plan = plan_of(&compare_args(&["--seeds", "8", "--methods", "proposed"]));
    let jobs = plan.jobs();
    let stop = AtomicBool::new(false);
    let mut seen = 0;
    let out = runner::execute(&plan, &jobs, 1, &stop, |_| {
        seen += 1;
        stop.store(true, Ordering::SeqCst);
        Ok(())
    })
    .unwrap();
    // One worker: the run it had already taken may finish, nothing after it.
    assert!((1..=2).contains(&out.executed), "{}", out.executed);
    assert_eq!(out.executed, seen);
    assert!(out.stopped);
}

#[test]
fn an_interrupted_campaign_writes_what_finished() {
    let dir = tmp("interrupted");
    let plan = plan_of(&compare_args(&["--seeds", "2"]));
    let f = run_campaign(&plan, &opts(&dir, 2), &AtomicBool::new(true)).unwrap();
    assert!(f.interrupted);
    assert_eq!((f.executed, f.planned), (0, 10));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["complete"], false);
    assert_eq!(json["runs_finished"], 0);
}

#[test]
fn unknown_methods_and_bad_keys_are_rejected() {
    let e = parse_methods(&["proposed".into(), "potential".into()]).unwrap_err();
    assert!(
        e.to_string().contains("unknown safety method `potential`"),
        "{e}"
    );
    assert!(parse_methods(&["apf".into(), "apf".into()]).is_err());

    let bin = env!("CARGO_BIN_EXE_hawk");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let cfg = config("smoke.toml");
    let out = run(&[
        "compare",
        &cfg,
        "--methods",
        "proposed,bogus",
        "--seeds",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("bogus"), "{err}");
    let out = run(&["sweep", &cfg, "--set", "params.D_nope=1,2", "--seeds", "1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("params.D_nope") && err.contains("smoke.toml"),
        "{err}"
    );
}

#[test]
fn sweep_values_split_outside_brackets() {
    assert_eq!(split_values("2000, 4000,1e4"), ["2000", "4000", "1e4"]);
    assert_eq!(split_values("[1,2],[3, 4]"), ["[1,2]", "[3, 4]"]);
    assert_eq!(split_values("\"a,b\",c"), ["\"a,b\"", "c"]);
    let (key, values, fixed) =
        sweep_sets(&["duration=30".into(), "params.D_com=1,2".into()]).unwrap();
    assert_eq!(
        (key.as_str(), values.len(), fixed),
        ("params.D_com", 2, vec!["duration=30".to_string()])
    );
    assert!(sweep_sets(&["a=1,2".into(), "b=3,4".into()]).is_err());
    assert!(sweep_sets(&["a=1,1".into()]).is_err());
}

#[test]
fn a_sweep_has_rows_for_every_value_and_outputs_that_parse() {
    let dir = tmp("sweep");
    let argv: Vec<String> = [
        "hawk",
        "sweep",
        &config("smoke.toml"),
        "--set",
        "duration=30",
        "--set",
        "params.D_com=2000,4000",
        "--seeds",
        "2",
        "--methods",
        "proposed,none",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let plan = plan_of(&argv);
    let mut o = opts(&dir, 2);
    o.plots = true;
    let f = run(&plan, &o);
    assert_eq!(f.executed, 8);

    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(header(true).as_str()));
    let rows: Vec<RunRecord> = lines.map(|l| from_line(l, true).unwrap()).collect();
    for v in ["2000", "4000"] {
        assert_eq!(
            rows.iter()
                .filter(|r| r.value.as_deref() == Some(v))
                .count(),
            4
        );
    }

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(json["key"], "params.D_com");
    assert_eq!(json["complete"], true);
    let table = json["table"].as_array().unwrap();
    assert_eq!(table.len(), 2);
    assert_eq!(table[1]["value"], "4000");
    assert_eq!(table[1]["methods"][0]["method"], "proposed");
    assert_eq!(table[1]["methods"][0]["runs"], 2);
    assert!(std::fs::metadata(dir.join("sweep.png")).unwrap().len() > 1000);

    // A compare's JSON table is the list of methods.
    let cdir = tmp("compare-json");
    let mut o = opts(&cdir, 2);
    o.plots = true;
    run(&plan_of(&compare_args(&["--seeds", "2"])), &o);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cdir.join("compare.json")).unwrap()).unwrap();
    let methods: Vec<_> = json["table"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["method"].clone())
        .collect();
    assert_eq!(
        methods,
        ["proposed", "none", "apf", "distance-cbf", "vo-cbf-horizon"]
    );
    assert_eq!(json["seeds"]["first"], 3);
    assert!(std::fs::metadata(cdir.join("compare.png")).unwrap().len() > 1000);
}

/// A compare of the smoke scenario with extra `--set`s, as parsed arguments.
fn smoke_with(sets: &[&str], extra: &[&str]) -> Vec<String> {
    let mut v = compare_args(&[]);
    for s in sets {
        v.push("--set".into());
        v.push(s.to_string());
    }
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

#[test]
fn every_failed_run_names_its_cause() {
    // Scenarios in which every run fails for one known reason, whatever the guidance does.
    let cases: [(&[&str], FailureCause); 4] = [
        // One second: nobody can reach targets 3–4 km away.
        (&["duration=1"], FailureCause::Missed),
        // A kill sphere that holds every UAV at the first tick.
        (&["outcome.kill_radius=1e6"], FailureCause::Killed),
        (&["outcome.collision_radius=1e6"], FailureCause::Collided),
        // One target, no threats, a 500 m capture sphere: both UAVs arrive at target 0.
        (
            &["n_targets=1", "n_threats=0", "outcome.capture_radius=500"],
            FailureCause::Duplicate,
        ),
    ];
    for (sets, cause) in cases {
        let dir = tmp(&format!("cause-{cause}"));
        let plan = plan_of(&smoke_with(
            sets,
            &["--seeds", "2", "--methods", "proposed,none"],
        ));
        let f = run(&plan, &opts(&dir, 2));
        assert_eq!(f.records.len(), 4);
        for r in &f.records {
            assert!(!r.success, "{cause}: {r:?}");
            assert_eq!(r.failure(), cause.name(), "{r:?}");
            let n = r.failures().count(cause);
            assert!(n >= 1 && n <= r.n_uavs(), "{r:?}");
            assert_eq!(r.n_uavs(), 2, "{r:?}");
        }
        if cause == FailureCause::Missed {
            assert!(f.records.iter().all(|r| r.n_missed == 2 && r.n_flying == 2));
        }
        if cause == FailureCause::Duplicate {
            assert!(f
                .records
                .iter()
                .all(|r| r.n_duplicate == 2 && r.n_arrived == 2));
        }
        // The table: every run failed for this cause and no other.
        for m in &f.table[0].methods {
            assert_eq!((m.runs, m.failed_runs), (2, 2), "{m:?}");
            for c in FailureCause::ALL {
                let got = m.failures.get(c);
                if c == cause {
                    assert_eq!(got.runs, 2, "{m:?}");
                    assert!(got.uavs >= 2, "{m:?}");
                } else {
                    assert_eq!((got.runs, got.uavs), (0, 0), "{c} in {m:?}");
                }
            }
        }
        // The CSV row and the JSON say the same.
        let csv = std::fs::read_to_string(dir.join("compare.csv")).unwrap();
        let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let col = head.iter().position(|&c| c == "failure").unwrap();
        for line in csv.lines().skip(1) {
            assert_eq!(line.split(',').nth(col), Some(cause.name()), "{line}");
        }
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap())
                .unwrap();
        let m = &json["table"][0];
        assert_eq!(m["failed_runs"], 2);
        assert_eq!(m["failures"][cause.name()]["runs"], 2, "{m}");
    }
}

#[test]
fn a_successful_run_has_an_empty_failure() {
    // Seeds of the smoke scenario end in several ways; whichever succeed say nothing.
    let plan = plan_of(&compare_args(&["--seeds", "6", "--methods", "none"]));
    let f = run(&plan, &opts(&tmp("success"), 2));
    assert!(f.records.iter().any(|r| r.success), "{:?}", f.records);
    for r in &f.records {
        assert_eq!(r.success, r.failure().is_empty(), "{r:?}");
        assert_eq!(r.success, r.failures().is_empty(), "{r:?}");
    }
}

/// Anchor changes and target switches counted the slow way, from every telemetry row.
fn recount(rows: &[hawk_model::msg::Telemetry]) -> (u64, u64) {
    let mut ids: Vec<u32> = rows.iter().map(|r| r.id).collect();
    ids.sort_unstable();
    ids.dedup();
    let changes = |pick: &dyn Fn(&hawk_model::msg::Telemetry) -> i32| -> u64 {
        ids.iter()
            .map(|&id| {
                let mut mine: Vec<_> = rows.iter().filter(|r| r.id == id).collect();
                mine.sort_by_key(|r| r.tick);
                let seq: Vec<i32> = mine.iter().map(|r| pick(r)).filter(|&a| a >= 0).collect();
                seq.windows(2).filter(|w| w[0] != w[1]).count() as u64
            })
            .sum()
    };
    (changes(&|r| r.anchor), changes(&|r| r.target))
}

#[test]
fn churn_is_counted_from_the_telemetry() {
    let plan = plan_of(&compare_args(&[
        "--seeds",
        "4",
        "--methods",
        "proposed,none",
    ]));
    let pilots = Pilots::new(&plan);
    let mut total = (0, 0);
    for job in plan.jobs() {
        let r = runner::run_job(&plan, &pilots, job).unwrap();
        let mut rec = MemoryRecorder::default();
        run_in_process(&pilots.spec(&plan, job).unwrap(), &mut rec).unwrap();
        let want = recount(&rec.agents);
        assert_eq!(
            (r.anchor_changes, r.target_switches),
            want,
            "seed {}",
            job.seed
        );
        total = (total.0 + want.0, total.1 + want.1);
    }
    // The runs do change their minds, so the equality is not between zeros.
    assert!(total.0 > 0 && total.1 > 0, "{total:?}");
}

#[test]
fn rows_that_disagree_with_themselves_are_refused() {
    let plan = plan_of(&smoke_with(
        &["duration=1"],
        &["--seeds", "1", "--methods", "none"],
    ));
    let r = runner::run_job(&plan, &Pilots::new(&plan), plan.jobs()[0]).unwrap();
    let line = to_line(&r, false);
    assert!(line.contains(",false,missed,"), "{line}");
    assert_eq!(from_line(&line, false).unwrap(), r);
    for (from, to, why) in [
        (
            ",false,missed,",
            ",false,killed,",
            "disagrees with the counts",
        ),
        (",false,missed,", ",true,,", "disagrees with the counts"),
        (
            ",false,missed,",
            ",false,late,",
            "disagrees with the counts",
        ),
    ] {
        let bad = line.replacen(from, to, 1);
        let e = from_line(&bad, false).unwrap_err();
        assert!(e.contains(why), "{bad}: {e}");
    }
}

#[test]
fn resume_refuses_a_csv_of_the_earlier_format() {
    let dir = tmp("legacy");
    let plan = plan_of(&compare_args(&["--seeds", "1", "--methods", "none"]));
    run(&plan, &opts(&dir, 1));
    std::fs::write(
        dir.join("compare.csv"),
        "method,seed,success,n_arrived,n_killed,n_collided,n_flying,arrival_spread_s,min_threat_distance_m,end_time_s,wall_s\n\
         none,3,true,2,0,0,0,0.01,80.5,10.8,0.02\n",
    )
    .unwrap();
    let mut o = opts(&dir, 1);
    o.resume = true;
    match run_campaign(&plan, &o, &AtomicBool::new(false)) {
        Err(Failure::BadInput(e)) => {
            let e = e.to_string();
            assert!(e.contains("earlier hawk") && e.contains("--force"), "{e}");
        }
        r => panic!("expected a refusal, got {r:?}"),
    }
}

/// Width and height of a PNG file, from its IHDR chunk; `None` if it is not a PNG.
fn png_size(path: &Path) -> Option<(u32, u32)> {
    let b = std::fs::read(path).ok()?;
    let be = |i: usize| u32::from_be_bytes(b[i..i + 4].try_into().unwrap());
    (b.len() > 33 && b[..8] == *b"\x89PNG\r\n\x1a\n" && &b[12..16] == b"IHDR")
        .then(|| (be(16), be(20)))
}

#[test]
fn figure_5_draws_one_panel_per_method_and_runs_no_campaign() {
    let bin = env!("CARGO_BIN_EXE_hawk");
    let cfg = config("smoke.toml");
    let dir = tmp("fig5");
    let d = dir.display().to_string();
    let hawk = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let base = ["compare", &cfg, "--set", "duration=30", "--out", &d];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter().chain(extra).map(|s| s.to_string()).collect()
    };
    let argv = with(&["--figure", "4", "--methods", "proposed,none,apf"]);
    let out = hawk(&argv.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("fig5_4.png"), "{stdout}");
    let png = dir.join("fig5_4.png");
    assert_eq!(png_size(&png), Some(fig5_size(3)));
    assert_eq!(fig5_size(3), (3 * 760 + 140, 700 + 50));
    // Only the figure: no campaign files, no temporary file left.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["fig5_4.png"]);

    for (extra, says) in [
        (&["--figure", "four"][..], "--figure"),
        (&["--figure=-1"][..], "--figure"),
        (&["--figure", "4", "--resume"][..], "--resume"),
        (&["--figure", "4", "--seeds", "3"][..], "--seeds"),
        (&["--figure", "4", "--methods", "proposed,nope"][..], "nope"),
    ] {
        let argv = with(extra);
        let out = hawk(&argv.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {out:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{extra:?}: {err}");
    }
    // --out naming a file is refused, with the path.
    let file = dir.join("fig5_4.png").display().to_string();
    let out = hawk(&[
        "compare",
        &cfg,
        "--figure",
        "4",
        "--out",
        &file,
        "--methods",
        "none",
    ]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a folder"));
}
