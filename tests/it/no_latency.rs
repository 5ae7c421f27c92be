//! `hawk run --no-latency`: nothing is timed per tick, and nothing else changes — the
//! recordings are the bytes of a timed run, in both modes.

use crate::common;

use common::*;
use std::path::Path;

fn run_into(out: &Path, extra: &[&str]) {
    let mut args = vec![
        "run",
        "configs/paper-4.1.toml",
        "--duration",
        "0.5",
        "--no-plots",
        "--quiet",
        "--force",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let o = run(&args);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{args:?}: {o:?}");
}

fn same_recordings(a: &Path, b: &Path) {
    for f in ["agents.csv", "world.csv"] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(!x.is_empty());
        assert!(x == y, "{f} differs between {a:?} and {b:?}");
    }
}

#[test]
fn untimed_runs_record_the_same_bytes_and_no_percentiles() {
    let timed = out_dir("nolat-timed");
    let ip = out_dir("nolat-ip");
    let mp = out_dir("nolat-mp");
    run_into(&timed, &["--in-process"]);
    run_into(&ip, &["--in-process", "--no-latency"]);
    run_into(&mp, &["--no-latency"]);
    same_recordings(&timed, &ip);
    same_recordings(&timed, &mp);

    let s = summary(&timed);
    assert_eq!(s["latency"]["timed"], true);
    assert!(s["latency"]["world_tick"]["count"].as_u64().unwrap() > 0);
    // In-process, untimed: nothing is timed, the process's peak RSS is still there.
    let l = &summary(&ip)["latency"];
    assert_eq!(l["timed"], false);
    assert_eq!(l["world_tick"]["count"], 0);
    assert!(l["world_peak_rss_kib"].as_u64().unwrap() > 0, "{l}");
    // Multi-process, untimed: the CPU and RSS figures stay, every distribution is empty.
    let l = &summary(&mp)["latency"];
    assert_eq!(l["timed"], false);
    assert_eq!(l["world_tick"]["count"], 0);
    assert!(l["cpu"]["per_tick_us"].as_f64().unwrap() > 0.0, "{l}");
    let agents = l["agents"].as_array().unwrap();
    assert_eq!(agents.len(), 6);
    for a in agents {
        assert_eq!(a["decide"]["count"], 0, "{a}");
        assert!(a["peak_rss_kib"].as_u64().unwrap() > 0, "{a}");
    }
}
