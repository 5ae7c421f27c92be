//! A recording streamed into the run folder as the run goes writes the bytes of one written
//! at the end, and the same summary.

use hawk_engine::{run_in_process, RunSpec};
use hawk_launcher::input::load_scenario;
use hawk_output::folder::{finish_run, FolderOptions, FolderRecorder};
use hawk_output::summary::Summary;
use std::path::{Path, PathBuf};

fn spec(sets: &[String], duration: f64) -> RunSpec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/paper-4.1.toml");
    let scenario = load_scenario(&path, sets).unwrap();
    RunSpec {
        seed: scenario.seed,
        method: scenario.safety,
        duration,
        scenario,
    }
}

fn out(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hawk-streaming-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Plays `spec` in-process into `out` with `rec`; returns whether it streamed.
fn record(spec: &RunSpec, out: &Path, rec: FolderRecorder) -> bool {
    let mut rec = rec;
    let world = run_in_process(spec, &mut rec).unwrap();
    let streamed = rec.streamed();
    let summary = Summary::from_world(
        &spec.scenario.name,
        spec.seed,
        "in-process",
        spec.method.name(),
        &world,
        0.0,
    );
    let folder = FolderOptions {
        out: out.to_path_buf(),
        plots: false,
        force: true,
        quiet: true,
    };
    finish_run(&folder, &summary, rec, &spec.scenario).unwrap();
    streamed
}

fn same_files(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(!x.is_empty(), "{f}");
        assert!(x == y, "{f} differs ({} vs {} bytes)", x.len(), y.len());
    }
}

#[test]
fn a_streamed_recording_is_the_buffered_one() {
    // With delays, so deliveries.csv has late rows too; anchors.csv streams with the rows.
    let sets = vec![
        "faults.delay_ticks=[0, 2]".to_string(),
        "init.threat_region.placement=centre-line".to_string(),
    ];
    let spec = spec(&sets, 3.0);
    let n = spec.scenario.n_uavs;
    let dt = spec.scenario.dt;
    let buffered = out("buffered");
    let streamed = out("streamed");
    assert!(!record(&spec, &buffered, FolderRecorder::new(true, true)));
    // Chunks of a few ticks: the run streams some 60 chunks.
    let rec = FolderRecorder::new(true, true).streaming_in_chunks(&streamed, n, dt, 20_000);
    assert!(record(&spec, &streamed, rec));
    same_files(
        &buffered,
        &streamed,
        &[
            "agents.csv",
            "world.csv",
            "deliveries.csv",
            "anchors.csv",
            "summary.json",
        ],
    );
    // The default chunk holds this whole run: nothing streams, nothing changes.
    let default = out("default");
    let rec = FolderRecorder::new(true, true).streaming_to(&default, n, dt);
    assert!(!record(&spec, &default, rec));
    same_files(
        &buffered,
        &default,
        &["agents.csv", "world.csv", "summary.json"],
    );
    // No temporary folder is left next to any of them.
    for d in [&buffered, &streamed, &default] {
        let parent = d.parent().unwrap();
        let name = d.file_name().unwrap().to_string_lossy().into_owned();
        let left = std::fs::read_dir(parent).unwrap().flatten().any(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(&format!(".{name}."))
        });
        assert!(!left, "a temporary folder of {name} is left");
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_run_over_the_old_memory_budget_is_accepted() {
    // 1000 UAVs for 150 s record 5.3 GiB of rows: refused while every row was held until
    // the end (4 GiB), accepted now that they stream.
    let sets: Vec<String> = ["n_uavs=1000", "n_targets=1004", "n_threats=10"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/paper-4.1.toml");
    let mut scenario = load_scenario(&path, &sets).unwrap();
    scenario.duration = 150.0;
    assert!(scenario.recording_bytes(150.0) > 4.0 * 1024.0 * 1024.0 * 1024.0);
    scenario.validate().unwrap();
    scenario.check_memory_budget(150.0, "").unwrap();
}
