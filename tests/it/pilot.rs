//! The pilot flight of nominal-path threats: the placed threats stand on the paths the UAVs
//! really fly; `hawk run` writes them into its effective scenario, which replays byte for
//! byte; campaigns share a seed's pilot between its methods; unresolved or mismatched
//! scenarios are refused.

use crate::common;

use common::{hawk, out_dir};
use hawk_engine::pilot::{fly_nominal, resolve_threats};
use hawk_engine::{run_in_process, RunSpec};
use hawk_launcher::campaign::plan::{Kind, Pilots, Plan, Point};
use hawk_model::scenario::{NominalFlight, Placement, Scenario};
use hawk_model::{SafetyMethod, ThreatState, Vec3};

fn scenario(file: &str, sets: &[(&str, &str)]) -> Scenario {
    let path = format!("{}/configs/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let sets: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Scenario::with_overrides(&text, &path, &sets).unwrap_or_else(|e| panic!("{e}"))
}

const NOMINAL: (&str, &str) = ("init.threat_region.placement", "nominal-path");
const CENTRE: (&str, &str) = ("init.threat_region.placement", "centre-line");

/// Closest approach of a threat flying straight at its initial velocity to the UAV flying its
/// recorded path (linear between samples): the distance it would miss by if neither turned.
fn miss(th: &ThreatState, f: &NominalFlight) -> f64 {
    f.samples
        .windows(2)
        .map(|w| {
            // Relative position UAV − threat, linear in t over the segment.
            let rel = |s: &hawk_model::scenario::PathSample| s.pos - (th.pos + th.vel * s.t);
            let (r0, r1) = (rel(&w[0]), rel(&w[1]));
            let d: Vec3 = r1 - r0;
            let f = if d.norm_squared() > 0.0 {
                (-r0.dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (r0 + d * f).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

fn misses(s: &Scenario, seed: u64, flights: &[NominalFlight]) -> Vec<f64> {
    s.initial_state(seed)
        .threats
        .iter()
        .enumerate()
        .map(|(k, th)| miss(th, &flights[k % flights.len()]))
        .collect()
}

#[test]
fn nominal_path_threats_stand_on_the_flown_paths_and_centre_line_ones_do_not() {
    let nominal = scenario("paper-4.1.toml", &[NOMINAL]);
    let centre = scenario("paper-4.1.toml", &[CENTRE]);
    let off_line = nominal.init.threat_region.off_line;
    let (mut near_nominal, mut near_centre, mut n) = (0, 0, 0);
    for seed in 10..16 {
        let flights = fly_nominal(&nominal, seed).unwrap();
        assert!(flights.iter().all(|f| f.arrival.is_some()), "seed {seed}");
        let resolved = resolve_threats(&nominal, seed).unwrap();
        assert_eq!(resolved.seed, seed);
        assert_eq!(
            resolved.init.threat.as_ref().map(Vec::len),
            Some(nominal.n_threats)
        );
        // UAVs and targets come from their own streams: the pilot, the resolved scenario and
        // the centre-line one start them identically.
        let (a, b, c) = (
            nominal.nominal_pilot().initial_state(seed),
            resolved.initial_state(seed),
            centre.initial_state(seed),
        );
        assert_eq!((&a.uavs, &a.targets), (&b.uavs, &b.targets), "seed {seed}");
        assert_eq!((&b.uavs, &b.targets), (&c.uavs, &c.targets), "seed {seed}");
        // The threat meets its UAV's path at the drawn offset, ≤ off_line, by construction.
        for (k, m) in misses(&resolved, seed, &flights).iter().enumerate() {
            assert!(
                *m <= off_line + 1e-6,
                "seed {seed} threat {k}: misses by {m} m"
            );
            near_nominal += usize::from(*m <= off_line);
        }
        for m in misses(&centre, seed, &flights) {
            near_centre += usize::from(m <= off_line);
            n += 1;
        }
    }
    assert_eq!(near_nominal, n);
    assert!(
        near_centre * 4 < n,
        "centre-line threats within {off_line} m of the flown paths: {near_centre} of {n}"
    );
}

#[test]
fn every_method_of_a_seed_meets_the_same_threats() {
    let base = scenario("paper-4.1.toml", &[NOMINAL]);
    let with = |m: &str| {
        let s = scenario(
            "paper-4.1.toml",
            &[NOMINAL, ("safety", m), ("faults.drop_probability", "0.3")],
        );
        resolve_threats(&s, 12).unwrap().init.threat
    };
    let plain = resolve_threats(&base, 12).unwrap().init.threat;
    assert!(plain.is_some());
    assert_eq!(with("apf"), plain);
    assert_eq!(with("distance-cbf"), plain);
    assert_ne!(resolve_threats(&base, 13).unwrap().init.threat, plain);
}

#[test]
fn a_campaign_places_the_threats_of_each_seed_once_for_all_its_methods() {
    let nominal = scenario("paper-4.1.toml", &[NOMINAL]);
    let plan = Plan {
        kind: Kind::Compare,
        config: "paper-4.1.toml".into(),
        points: vec![Point {
            value: None,
            scenario: nominal.clone(),
        }],
        methods: vec![SafetyMethod::PROPOSED, SafetyMethod::NONE],
        seeds: vec![20, 21],
    };
    let pilots = Pilots::new(&plan);
    let jobs = plan.jobs();
    let specs: Vec<RunSpec> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .iter()
            .map(|&j| {
                let (pilots, plan) = (&pilots, &plan);
                scope.spawn(move || pilots.spec(plan, j).unwrap())
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (j, spec) in jobs.iter().zip(&specs) {
        let direct = resolve_threats(&nominal, j.seed).unwrap();
        assert_eq!(spec.scenario, direct, "{j:?}");
        assert_eq!(spec.method, plan.methods[j.method]);
        run_in_process(spec, &mut ()).unwrap();
    }
    // A centre-line plan plays its scenario as it is.
    let mut centre = plan.clone();
    centre.points[0].scenario = scenario("paper-4.1.toml", &[CENTRE]);
    let spec = Pilots::new(&centre).spec(&centre, jobs[0]).unwrap();
    assert!(spec.scenario.init.threat.is_none());
    // The fingerprint follows the placement; an explicit centre-line is the file without the
    // key (the key is written only when it is not the default).
    let without = scenario("smoke.toml", &[]);
    let explicit = scenario("smoke.toml", &[CENTRE]);
    assert_eq!(without.init.threat_region.placement, Placement::CentreLine);
    let fp = |s: &Scenario| {
        let mut p = centre.clone();
        p.points[0].scenario = s.clone();
        p.fingerprint()
    };
    assert_eq!(fp(&without), fp(&explicit));
    assert_ne!(fp(&centre.points[0].scenario), fp(&nominal));
}

#[test]
fn unresolved_and_mismatched_scenarios_are_refused() {
    let nominal = scenario("paper-4.1.toml", &[NOMINAL]);
    let spec = RunSpec {
        seed: 10,
        method: SafetyMethod::PROPOSED,
        duration: 1.0,
        scenario: nominal.clone(),
    };
    let e = run_in_process(&spec, &mut ()).unwrap_err().to_string();
    assert!(
        e.contains("paper-4.1.toml") && e.contains("init.threat_region.placement"),
        "{e}"
    );
    // A resolved scenario is for its own seed only.
    let resolved = resolve_threats(&nominal, 10).unwrap();
    assert_eq!(resolve_threats(&resolved, 10).unwrap(), resolved);
    let e = format!("{:#}", resolve_threats(&resolved, 11).unwrap_err());
    assert!(
        e.contains("init.threat") && e.contains("seed 10") && e.contains("seed 11"),
        "{e}"
    );
    // No arrival within the duration: no distance back from it.
    let short = scenario("paper-4.1.toml", &[NOMINAL, ("duration", "20")]);
    let e = format!("{:#}", resolve_threats(&short, 10).unwrap_err());
    assert!(
        e.contains("paper-4.1.toml: key `init.threat_region.placement`: threat 0 guards UAV 0"),
        "{e}"
    );
    assert!(e.contains("never arrived") && e.contains("seed 10"), "{e}");
}

fn run_ok(args: &[&str]) {
    let o = hawk(args).output().unwrap();
    assert!(
        o.status.code() == Some(0) || o.status.code() == Some(1),
        "{o:?}"
    );
}

#[test]
fn hawk_run_writes_the_placed_threats_and_the_file_replays_to_the_same_bytes() {
    let first = out_dir("pilot-first");
    let again = out_dir("pilot-again");
    // paper-4.1 places its threats on the nominal paths itself.
    let cfg = "configs/paper-4.1.toml";
    let common = ["--in-process", "--no-plots", "--quiet", "--force"];
    let first_s = first.to_str().unwrap();
    run_ok(&[&["run", cfg, "--out", first_s][..], &common].concat());
    let effective = first.join("scenario.toml");
    let text = std::fs::read_to_string(&effective).unwrap();
    assert!(
        text.starts_with("# The [[init.threat]] states below were placed"),
        "{text}"
    );
    let back = Scenario::from_toml_str(&text, "scenario.toml").unwrap();
    let placed = back.init.threat.clone().expect("explicit threats");
    assert_eq!(placed.len(), 6);
    assert_eq!(back.seed, 10);
    assert_eq!(back.init.threat_region.placement, Placement::NominalPath);
    let direct = resolve_threats(&scenario("paper-4.1.toml", &[NOMINAL]), 10).unwrap();
    assert_eq!(back.init.threat, direct.init.threat);

    let again_s = again.to_str().unwrap();
    let eff = effective.to_str().unwrap();
    run_ok(&[&["run", eff, "--out", again_s][..], &common].concat());
    for f in ["agents.csv", "world.csv"] {
        let (a, b) = (
            std::fs::read(first.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
        );
        assert!(!a.is_empty());
        assert!(a == b, "{f} differs on replay");
    }
    assert_eq!(
        std::fs::read_to_string(again.join("scenario.toml")).unwrap(),
        text
    );
    // Replaying it for another seed would meet threats placed for seed 10.
    let o = hawk(&[&["run", eff, "--seed", "11", "--out", again_s][..], &common].concat())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("seed 10"),
        "{o:?}"
    );
    let _ = std::fs::remove_dir_all(first);
    let _ = std::fs::remove_dir_all(again);
}

#[test]
fn a_run_folder_replays_the_method_it_played() {
    // Every method, with a flag that is not the file's own: the folder's scenario.toml says
    // what was played, and replaying it plays that again.
    let cfg = "configs/smoke.toml";
    let common = ["--in-process", "--no-plots", "--quiet", "--force"];
    for m in hawk_agent::safety::methods::builtin() {
        let out = out_dir(&format!("played-{m}"));
        let out_s = out.to_str().unwrap();
        let args = [
            "run",
            cfg,
            "--safety",
            m.name(),
            "--duration",
            "0.3",
            "--seed",
            "4",
        ];
        run_ok(&[&args[..], &["--out", out_s], &common].concat());
        let text = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
        let back = Scenario::from_toml_str(&text, "scenario.toml").unwrap();
        assert_eq!(back.safety, m, "{m}: {text}");
        assert_eq!((back.seed, back.duration), (4, 0.3), "{m}");
        let _ = std::fs::remove_dir_all(out);
    }
}

#[test]
fn a_uav_that_misses_its_target_without_threats_still_has_its_threat_placed() {
    // Seed 50029 of paper-4.1: without threats a UAV–UAV dodge takes UAV 1 past its target at
    // 32 m, and it never arrives. Its threat is placed against its closest pass, so the seed
    // is played rather than refused.
    let s = scenario("paper-4.1.toml", &[]);
    let flights = fly_nominal(&s, 50029).unwrap();
    let t = flights[1]
        .arrival
        .expect("the closest pass stands in for the arrival");
    assert!((50.0..70.0).contains(&t), "{t}");
    let resolved = resolve_threats(&s, 50029).unwrap();
    assert_eq!(resolved.init.threat.as_ref().map(Vec::len), Some(6));
}
