//! `--shard I/K` and `hawk merge`: a campaign split over shards and merged is the campaign
//! run on one machine (wall-clock fields aside); bad specs and bad sets of shards are refused
//! with one line and exit 2.

use crate::common;

use common::{out_dir, run};
use std::path::{Path, PathBuf};
use std::process::Output;

/// The smoke scenario, 4 seeds, 2 methods, one thread: a few seconds in all.
fn compare(extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "compare",
        "configs/smoke.toml",
        "--seeds",
        "4",
        "--methods",
        "proposed,none",
        "--jobs",
        "1",
        "--quiet",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

fn sweep(extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "sweep",
        "configs/smoke.toml",
        "--set",
        "params.D_com=2000,4000",
        "--seeds",
        "3",
        "--methods",
        "proposed,none",
        "--jobs",
        "1",
        "--quiet",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

fn hawk(args: &[String]) -> Output {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    run(&args)
}

fn ok(args: &[String]) -> Output {
    let out = hawk(args);
    assert!(
        out.status.success(),
        "hawk {args:?}: {:?}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn with_out(mut args: Vec<String>, dir: &Path) -> Vec<String> {
    args.extend(["--out".to_string(), dir.display().to_string()]);
    args
}

/// Plays shards 1..=k of `args` into `<base>/1`, …; returns the folders.
fn shards(args: &[String], k: u32, base: &Path) -> Vec<PathBuf> {
    (1..=k)
        .map(|i| {
            let dir = base.join(i.to_string());
            let mut a = with_out(args.to_vec(), &dir);
            a.extend(["--shard".to_string(), format!("{i}/{k}")]);
            ok(&a);
            dir
        })
        .collect()
}

fn merge(out: &Path, dirs: &[PathBuf]) -> Output {
    let mut a = vec![
        "merge".to_string(),
        out.display().to_string(),
        "--quiet".into(),
    ];
    a.extend(dirs.iter().map(|d| d.display().to_string()));
    hawk(&a)
}

/// The CSV without its last column (wall_s).
fn csv_without_wall(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The JSON without the fields of how it ran (wall clock, threads, command line).
fn json_without_wall(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["wall_s", "command_line", "jobs"] {
        v.as_object_mut().unwrap().remove(key);
    }
    v
}

fn refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "`{needle}` not in: {err}");
}

fn same_campaign(whole: &Path, merged: &Path, stem: &str) {
    assert_eq!(
        csv_without_wall(&merged.join(format!("{stem}.csv"))),
        csv_without_wall(&whole.join(format!("{stem}.csv")))
    );
    assert_eq!(
        json_without_wall(&merged.join(format!("{stem}.json"))),
        json_without_wall(&whole.join(format!("{stem}.json")))
    );
    assert_eq!(
        std::fs::read_to_string(merged.join("campaign.json")).unwrap(),
        std::fs::read_to_string(whole.join("campaign.json")).unwrap()
    );
    assert!(
        std::fs::metadata(merged.join(format!("{stem}.png")))
            .unwrap()
            .len()
            > 1000
    );
}

#[test]
fn a_compare_in_3_shards_merges_into_the_unsplit_campaign() {
    let base = out_dir("shard-compare");
    let whole = base.join("whole");
    ok(&with_out(compare(&[]), &whole));
    let dirs = shards(&compare(&[]), 3, &base.join("shards"));

    // Each shard holds its share (4 seeds → groups 0..3: shard 1 has seeds 3 and 6, the
    // others one seed each), every method of a seed together, marked with the campaign.
    let whole_json = json_without_wall(&whole.join("compare.json"));
    let mut runs = 0;
    for (i, dir) in dirs.iter().enumerate() {
        let j = json_without_wall(&dir.join("compare.json"));
        assert_eq!(j["shard"]["index"], i + 1);
        assert_eq!(j["shard"]["count"], 3);
        assert_eq!(j["complete"], true);
        assert_eq!(j["fingerprint"], whole_json["fingerprint"]);
        let n = j["shard"]["run_count"].as_u64().unwrap();
        assert_eq!(j["shard"]["runs"].as_array().unwrap().len() as u64, n);
        assert_eq!(n, if i == 0 { 4 } else { 2 });
        runs += n;
    }
    assert_eq!(runs, 8);
    let seeds = |dir: &Path| -> Vec<u64> {
        let j = json_without_wall(&dir.join("compare.json"));
        j["shard"]["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["seed"].as_u64().unwrap())
            .collect()
    };
    assert_eq!(seeds(&dirs[0]), [3, 6, 3, 6]);
    assert_eq!(seeds(&dirs[1]), [4, 4]);

    // Any order of the folders gives the same merge.
    let merged = base.join("merged");
    let out = merge(
        &merged,
        &[dirs[2].clone(), dirs[0].clone(), dirs[1].clone()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    same_campaign(&whole, &merged, "compare");

    // The merged folder is a campaign like any other: --resume finds nothing to play.
    ok(&with_out(compare(&["--resume"]), &merged));
    assert_eq!(
        csv_without_wall(&merged.join("compare.csv")),
        csv_without_wall(&whole.join("compare.csv"))
    );
}

#[test]
fn a_sweep_in_2_shards_merges_into_the_unsplit_sweep() {
    let base = out_dir("shard-sweep");
    let whole = base.join("whole");
    ok(&with_out(sweep(&[]), &whole));
    let dirs = shards(&sweep(&[]), 2, &base.join("shards"));
    let merged = base.join("merged");
    let out = merge(&merged, &dirs);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    same_campaign(&whole, &merged, "sweep");
}

#[test]
fn bad_shard_specs_are_one_line_and_exit_2() {
    let base = out_dir("shard-specs");
    for spec in ["0/3", "4/3", "a/b", "1/0", "3"] {
        let mut a = with_out(compare(&[]), &base.join("x"));
        a.extend(["--shard".to_string(), spec.to_string()]);
        refused(&hawk(&a), &format!("--shard {spec}"));
        assert!(!base.join("x").exists(), "{spec}: nothing is written");
    }
    // A shard needs a folder of its own.
    let mut a = compare(&[]);
    a.extend(["--shard".to_string(), "1/2".to_string()]);
    refused(&hawk(&a), "--out");
}

#[test]
fn merge_refuses_shards_that_do_not_make_one_campaign() {
    let base = out_dir("shard-refusals");
    let dirs = shards(&compare(&[]), 3, &base.join("a"));
    // The same split of another campaign: other seeds, then another scenario.
    let seeds = shards(&compare(&["--first-seed", "10"]), 3, &base.join("b"));
    let other = shards(
        &compare(&["--set", "params.D_com=2000"]),
        3,
        &base.join("c"),
    );
    let out = |n: &str| base.join(n);

    let r = merge(
        &out("m1"),
        &[dirs[0].clone(), dirs[1].clone(), seeds[2].clone()],
    );
    refused(
        &r,
        &format!("{}: a shard of another campaign", seeds[2].display()),
    );
    assert!(String::from_utf8_lossy(&r.stderr).contains("seeds"));
    let r = merge(
        &out("m2"),
        &[dirs[0].clone(), other[1].clone(), dirs[2].clone()],
    );
    refused(
        &r,
        &format!("{}: a shard of another campaign", other[1].display()),
    );
    assert!(String::from_utf8_lossy(&r.stderr).contains("scenario"));

    refused(&merge(&out("m3"), &dirs[..2]), "shard 3/3 of the campaign");
    refused(
        &merge(
            &out("m4"),
            &[dirs[0].clone(), dirs[1].clone(), dirs[1].clone()],
        ),
        "shard 2/3 is given twice",
    );
    // Mixed K: shard 1/2 next to shards of 3.
    let half = shards(&compare(&[]), 1, &base.join("k1"));
    refused(
        &merge(&out("m5"), &[dirs[0].clone(), half[0].clone()]),
        &format!("{}: shard 1/1", half[0].display()),
    );
    // A folder of a whole campaign is not a shard.
    let whole = out("whole");
    ok(&with_out(compare(&[]), &whole));
    refused(
        &merge(&out("m6"), std::slice::from_ref(&whole)),
        &format!("{}: holds a whole campaign", whole.display()),
    );
    // An unfinished shard (its last run lost) is refused, naming it.
    let csv = dirs[0].join("compare.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let cut: Vec<&str> = text.lines().collect();
    std::fs::write(&csv, cut[..cut.len() - 1].join("\n") + "\n").unwrap();
    refused(
        &merge(&out("m7"), &dirs),
        &format!("{}: shard 1/3 is not complete", dirs[0].display()),
    );
    for m in ["m1", "m2", "m3", "m4", "m5", "m6", "m7"] {
        assert!(!out(m).exists(), "{m}: a refused merge writes nothing");
    }

    // --resume works per shard: it finishes the cut shard, and refuses another shard's spec.
    let mut a = with_out(compare(&["--resume"]), &dirs[0]);
    a.extend(["--shard".to_string(), "2/3".to_string()]);
    refused(&hawk(&a), "holds shard 1/3");
    let mut a = with_out(compare(&["--resume"]), &dirs[0]);
    a.extend(["--shard".to_string(), "1/3".to_string()]);
    ok(&a);
    let r = merge(&out("m8"), &dirs);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}
