//! Scenario schema, validation, overrides and seeded initial states.

use hawk_model::scenario::{predicted_intercept, DistanceOf, ErrorKind, Placement, Scenario};
use hawk_model::{UavState, Vec3};

const P41: &str = include_str!("../../../configs/paper-4.1.toml");
const P42: &str = include_str!("../../../configs/paper-4.2.toml");
const FAR: &str = include_str!("../../../configs/far-apart.toml");
const SMOKE: &str = include_str!("../../../configs/smoke.toml");

fn load(text: &str) -> Scenario {
    Scenario::from_toml_str(text, "test.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// Our own BFS (independent of the crate's helper) over "within D_com" links.
fn connected(pos: &[Vec3], range: f64) -> bool {
    let mut seen = vec![false; pos.len()];
    let mut stack = vec![0];
    seen[0] = true;
    while let Some(i) = stack.pop() {
        for j in 0..pos.len() {
            if !seen[j] && (pos[i] - pos[j]).norm() <= range {
                seen[j] = true;
                stack.push(j);
            }
        }
    }
    seen.iter().all(|&s| s)
}

#[test]
fn all_configs_parse_and_validate() {
    let s41 = load(P41);
    assert_eq!((s41.n_uavs, s41.n_targets, s41.n_threats), (6, 16, 6));
    let s42 = load(P42);
    assert_eq!((s42.n_uavs, s42.n_targets, s42.n_threats), (6, 16, 12));
    // paper-4.2's threats are its own, not paper-4.1's six plus six.
    assert_eq!(
        (s41.init.threat_region.stream, s42.init.threat_region.stream),
        (0, 1)
    );
    for s in [&s41, &s42] {
        assert_eq!(s.init.threat_region.placement, Placement::NominalPath);
        assert!(s.needs_pilot());
        assert_eq!(s.dt, 0.01);
        assert_eq!(s.duration, 150.0);
        // Table 1's values; only the baselines' tuned extensions differ from the defaults.
        let tuned = hawk_model::Params {
            R_apf: 4000.0,
            D_apf: 1000.0,
            kappa_dcbf: 0.5,
            ..hawk_model::Params::default()
        };
        assert_eq!(s.params, tuned);
        assert_eq!(s.init.threat_region.distance_of, DistanceOf::Start);
        assert_eq!(s.origin, "test.toml");
    }
    let smoke = load(SMOKE);
    assert_eq!((smoke.n_uavs, smoke.n_targets, smoke.n_threats), (2, 3, 1));
    let far = load(FAR);
    assert_eq!(far.initial_state(far.seed).uavs.len(), 3);
}

#[test]
fn same_seed_same_state_other_seed_other_state() {
    for text in [P41, P42, SMOKE] {
        let s = load(text);
        let a = s.initial_state(11);
        let b = s.clone().initial_state(11);
        assert_eq!(a, b);
        let c = s.initial_state(12);
        assert_ne!(a.uavs, c.uavs);
        assert_ne!(a.targets, c.targets);
        assert_ne!(a.threats, c.threats);
        assert_eq!(a.uavs.len(), s.n_uavs);
        assert_eq!(a.targets.len(), s.n_targets);
        assert_eq!(a.threats.len(), s.n_threats);
    }
}

#[test]
fn changing_threat_count_keeps_uavs_and_targets() {
    let a = load(P41).initial_state(5);
    let b = load(P42).initial_state(5);
    assert_eq!(a.uavs, b.uavs);
    assert_eq!(a.targets, b.targets);
}

#[test]
fn generated_states_lie_in_their_regions() {
    let s = load(P41);
    let p = &s.params;
    let tgt_v = UavState {
        pos: Vec3::zeros(),
        speed: p.V_tg,
        chi: p.chi_tg_deg.to_radians(),
        gamma: 0.0,
    }
    .velocity();
    for seed in 0..40 {
        let st = s.initial_state(seed);
        for t in &st.targets {
            let h = (t.pos.x.powi(2) + t.pos.y.powi(2)).sqrt();
            assert!(h <= 1500.0 + 1e-9, "target {h} m off centre");
            let alt = -t.pos.z;
            assert!((800.0..=1200.0).contains(&alt), "target altitude {alt}");
            assert!((t.vel - tgt_v).norm() < 1e-12);
            assert!((t.vel.norm() - 10.0).abs() < 1e-12);
        }
        let c = s.target_centre(seed);
        let mut bearings = Vec::new();
        for u in &st.uavs {
            let d = u.pos - c;
            let h = (d.x * d.x + d.y * d.y).sqrt();
            assert!((18_000.0..=24_000.0).contains(&h), "uav distance {h}");
            assert!((1500.0..=3500.0).contains(&-u.pos.z));
            assert!((300.0..=380.0).contains(&u.speed));
            assert_eq!(u.gamma, 0.0);
            let to_c = (-d.y).atan2(-d.x);
            let err = (u.chi - to_c + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            assert!(err.abs().to_degrees() <= 10.0 + 1e-9, "heading error {err}");
            bearings.push(d.y.atan2(d.x).to_degrees().rem_euclid(360.0));
        }
        // Arc centred on 180°, 15° apart ± 3°: neighbours 9°–21° apart, in order.
        for w in bearings.windows(2) {
            let step = w[1] - w[0];
            assert!(
                (9.0 - 1e-9..=21.0 + 1e-9).contains(&step),
                "bearing step {step}"
            );
        }
        let mean = bearings.iter().sum::<f64>() / bearings.len() as f64;
        assert!((mean - 180.0).abs() <= 3.0 + 1e-9, "arc centre {mean}");
        for th in &st.threats {
            let v = th.vel.norm();
            assert!((150.0..=250.0).contains(&v), "threat speed {v}");
        }
    }
}

#[test]
fn comm_graph_connected_at_start() {
    for text in [P41, P42, SMOKE] {
        let s = load(text);
        for seed in 0..60 {
            let pos: Vec<Vec3> = s.initial_state(seed).uavs.iter().map(|u| u.pos).collect();
            assert!(connected(&pos, s.params.D_com), "seed {seed} disconnected");
        }
    }
    // A tight D_com forces re-draws, and the result is still connected and deterministic.
    let tight = Scenario::with_overrides(
        P41,
        "p",
        &[("params.D_com".to_string(), "7000".to_string())],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    for seed in 0..20 {
        let a = tight.initial_state(seed);
        let pos: Vec<Vec3> = a.uavs.iter().map(|u| u.pos).collect();
        assert!(connected(&pos, 7000.0), "seed {seed} disconnected");
        assert_eq!(a, tight.initial_state(seed));
    }
    // far-apart is the opposite on purpose: nobody hears anybody at start.
    let far = load(FAR);
    let st = far.initial_state(far.seed);
    for i in 0..3 {
        for j in 0..i {
            assert!((st.uavs[i].pos - st.uavs[j].pos).norm() > 4.0 * far.params.D_com);
        }
    }
    // … and flying straight in they come into range before they arrive (~71 s).
    let at = |t: f64| -> Vec<Vec3> { st.uavs.iter().map(|u| u.pos + u.velocity() * t).collect() };
    assert!(!connected(&at(50.0), far.params.D_com));
    assert!(connected(&at(60.0), far.params.D_com));
}

#[test]
fn threats_stand_between_uavs_and_targets() {
    // The centre-line rule (the paper configs place theirs on the nominal paths, which needs
    // a flight: tests/it/pilot.rs).
    let sets = [(
        "init.threat_region.placement".to_string(),
        "centre-line".to_string(),
    )];
    let s = Scenario::with_overrides(P42, "p42.toml", &sets).unwrap();
    for seed in 0..40 {
        let st = s.initial_state(seed);
        let c = s.target_centre(seed);
        let v_tg = st.targets[0].vel;
        for (k, th) in st.threats.iter().enumerate() {
            let u = &st.uavs[k % st.uavs.len()];
            let anchor = predicted_intercept(u.pos, u.speed, c, v_tg);
            assert!((anchor - c).norm() < 1000.0);
            let line = (u.pos - anchor).normalize();
            let rel = th.pos - anchor;
            let along = rel.dot(&line);
            let off = (rel - line * along).norm();
            assert!(
                (3000.0 - 1e-6..=7000.0 + 1e-6).contains(&along),
                "along {along}"
            );
            assert!(off <= 100.0 + 1e-6, "off line {off}");
            let uav_to_c = (u.pos - c).norm();
            assert!((th.pos - c).norm() < uav_to_c);
            assert!((th.pos - u.pos).norm() < uav_to_c);
            assert!((th.pos - c).dot(&(u.pos - c)) > 0.0);
            // head-on: the velocity points at the UAV
            let cos = th.vel.normalize().dot(&(u.pos - th.pos).normalize());
            assert!(cos > 1.0 - 1e-12);
        }
    }
}

#[test]
fn predicted_intercept_is_reachable_in_time() {
    let p = Vec3::new(-20_000.0, 3000.0, -2000.0);
    let c0 = Vec3::new(0.0, 0.0, -1000.0);
    let v = Vec3::new(7.0, -7.0, 0.0);
    let i = predicted_intercept(p, 350.0, c0, v);
    let t = (i - c0).norm() / v.norm();
    assert!(t > 0.0);
    assert!(((i - p).norm() - 350.0 * t).abs() < 1e-6);
    // Not faster than the point: fall back to its current position.
    assert_eq!(predicted_intercept(p, 5.0, c0, v), c0);
    assert_eq!(predicted_intercept(p, f64::NAN, c0, v), c0);
}

#[test]
fn explicit_states_are_used_as_given() {
    let s = load(FAR);
    let st = s.initial_state(123);
    assert_eq!(st, s.initial_state(0));
    assert_eq!(st.uavs[0].pos, Vec3::new(-25_000.0, 0.0, -2000.0));
    assert!((st.uavs[1].chi.to_degrees() + 120.0).abs() < 1e-12);
    assert_eq!(st.targets[2].pos, Vec3::new(-400.0, 0.0, -1000.0));
    assert!((st.targets[0].vel.norm() - 10.0).abs() < 1e-12);
    assert!(st.threats.is_empty());
}

const BASE: &str = r#"
name = "t"
duration = 10.0
n_uavs = 2
n_targets = 3
n_threats = 1

[init.target_region]
radius = 300.0

[init.uav_region]
distance = [3000.0, 4000.0]

[init.threat_region]
distance = [1000.0, 2000.0]
"#;

#[test]
fn base_snippet_is_valid() {
    load(BASE);
}

/// (snippet, key the message must name)
fn broken() -> Vec<(String, &'static str)> {
    let with = |extra: &str| format!("{BASE}\n{extra}\n");
    let top = |extra: &str| format!("{extra}\n{BASE}");
    let repl = |from: &str, to: &str| {
        assert!(BASE.contains(from), "{from}");
        BASE.replacen(from, to, 1)
    };
    let uav = "[[init.uav]]\npos = [0.0, 0.0, -1000.0]\nspeed = 300.0\nchi_deg = 0.0";
    vec![
        // syntax errors
        (repl("duration = 10.0", "duration = 10.0.0"), "duration"),
        (repl("n_uavs = 2", "n_uavs = = 2"), "n_uavs"),
        (with("[params\nD_com = 1"), "params"),
        // type / schema errors
        (repl("duration = 10.0", "duration = \"long\""), "duration"),
        (repl("n_uavs = 2", "n_uavs = -2"), "n_uavs"),
        (with("[params]\nD_comm = 2000.0"), "params.D_comm"),
        (
            with("[outcome]\nkill_radius = [1, 2]"),
            "outcome.kill_radius",
        ),
        (top("bogus = 1"), "bogus"),
        (top("safety = \"no such\""), "safety"),
        (
            repl("distance = [3000.0, 4000.0]", "distance = [3000.0]"),
            "init.uav_region.distance",
        ),
        (with(&format!("{uav}\nwings = 2")), "init.uav[0].wings"),
        // validation errors
        (top("dt = 0.0"), "dt"),
        (repl("duration = 10.0", "duration = -1.0"), "duration"),
        (repl("n_uavs = 2", "n_uavs = 0"), "n_uavs"),
        (repl("n_targets = 3", "n_targets = 0"), "n_targets"),
        (repl("n_uavs = 2", "n_uavs = 20000"), "n_uavs"),
        (with("[params]\nD_com = -5.0"), "params.D_com"),
        (with("[params]\nV_uav_min = 500.0"), "params.V_uav_min"),
        (with("[params]\nd = 1.5"), "params.d"),
        (with("[params]\ntau = 0.0"), "params.tau"),
        (with("[params]\nkappa = nan"), "params.kappa"),
        (with("[outcome]\nkill_radius = 0.0"), "outcome.kill_radius"),
        (
            with("[outcome]\ncapture_radius = inf"),
            "outcome.capture_radius",
        ),
        (
            with("[outcome]\ncapture_radius = 1.0"),
            "outcome.capture_radius",
        ),
        (
            repl("distance = [3000.0, 4000.0]", "distance = [4000.0, 3000.0]"),
            "init.uav_region.distance",
        ),
        (
            repl("distance = [1000.0, 2000.0]", "distance = [1000.0, 5000.0]"),
            "init.threat_region.distance",
        ),
        (
            repl("radius = 300.0", "radius = 0.0"),
            "init.target_region.radius",
        ),
        (with("[params]\nD_com = 100.0"), "init.uav_region"),
        (with(uav), "init.uav"),
        (
            with("[[init.threat]]\npos = [0.0, 0.0, -1000.0]\nvel = [400.0, 0.0, 0.0]"),
            "init.threat[0].vel",
        ),
    ]
}

#[test]
fn broken_snippets_are_rejected_naming_the_key() {
    let cases = broken();
    assert!(cases.len() >= 15);
    for (text, key) in cases {
        let e = match Scenario::from_toml_str(&text, "broken.toml") {
            Ok(_) => panic!("accepted a broken scenario (expected error at `{key}`):\n{text}"),
            Err(e) => e,
        };
        let msg = e.to_string();
        assert_eq!(e.key, key, "wrong key in: {msg}");
        assert!(msg.contains(&format!("`{key}`")), "{msg}");
        assert!(msg.starts_with("broken.toml:"), "{msg}");
        assert!(!e.reason.is_empty());
        // Every key of these snippets is in the text, so the line and column are known and
        // point at a line that mentions the key.
        let (line, col) = e
            .line_col
            .unwrap_or_else(|| panic!("no line/col in: {msg}"));
        assert!(
            msg.starts_with(&format!("broken.toml:{line}:{col}:")),
            "{msg}"
        );
        let line_text = text.lines().nth(line - 1).unwrap_or("");
        let leaf = key.rsplit('.').next().unwrap().split('[').next().unwrap();
        assert!(
            line_text.contains(leaf),
            "line {line} `{line_text}` does not hold `{leaf}`: {msg}"
        );
        assert!(col >= 1 && col <= line_text.chars().count() + 1);
    }
}

#[test]
fn error_kinds_and_messages() {
    let e = Scenario::from_toml_str("name = \"x\"\nduration = 1.0.0\n", "a.toml").unwrap_err();
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert_eq!(e.line_col.map(|(l, _)| l), Some(2));
    let e = Scenario::from_toml_str(&BASE.replace("n_uavs = 2", "n_uavs = \"two\""), "a.toml")
        .unwrap_err();
    assert_eq!(e.kind, ErrorKind::Schema);
    // The model checks that `safety` can be a name; which names are known is the method
    // registry's (hawk_agent::safety::methods), checked where the scenario is read.
    let e =
        Scenario::from_toml_str(&format!("safety = \"two words\"\n{BASE}"), "a.toml").unwrap_err();
    assert_eq!(e.key, "safety", "{e}");
    assert!(e.reason.contains("letters, digits"), "{e}");
    let s = Scenario::from_toml_str(&format!("safety = \"py:mod:fn\"\n{BASE}"), "a.toml").unwrap();
    assert_eq!(s.safety.name(), "py:mod:fn");
    let e =
        Scenario::from_toml_str(&BASE.replace("n_uavs = 2", "n_uavs = 0"), "a.toml").unwrap_err();
    assert_eq!(e.kind, ErrorKind::Invalid);
    let e = Scenario::from_toml_str(&BASE.replace("n_uavs = 2", "n_uavs = 20000"), "a.toml")
        .unwrap_err();
    assert!(e.reason.contains("too large to fit"), "{e}");
    let e = Scenario::from_toml_str(&BASE.replace("duration = 10.0", ""), "a.toml").unwrap_err();
    assert_eq!(e.key, "duration", "{e}");
    assert!(e.reason.contains("missing"), "{e}");
    let e = Scenario::from_toml_str(
        &format!("{BASE}\n[[init.uav]]\nspeed = 300.0\nchi_deg = 0.0\n"),
        "a.toml",
    )
    .unwrap_err();
    assert_eq!(e.key, "init.uav[0].pos", "{e}");
    assert!(e.line_col.is_some(), "{e}");
    // validate() on a value built in code names the key too.
    let mut s = load(BASE);
    s.params.D_nei = f64::NAN;
    let e = s.validate().unwrap_err();
    assert_eq!(e.key, "params.D_nei");
    assert!(e.to_string().contains("finite"), "{e}");
    let mut s = load(BASE);
    s.init.uav_region.speed = [100.0, 300.0];
    assert_eq!(s.validate().unwrap_err().key, "init.uav_region.speed");
}

fn ov(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

#[test]
fn overrides_apply_on_dotted_paths() {
    let s = Scenario::with_overrides(
        P41,
        "paper-4.1.toml",
        &ov(&[
            ("params.D_com", "20000"),
            ("n_threats", "12"),
            ("outcome.kill_radius", "100"),
            ("safety", "apf"),
            ("seed", "9"),
            ("init.uav_region.speed", "[320.0, 330]"),
            ("name", "a name with spaces"),
        ]),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.params.D_com, 20_000.0);
    assert_eq!(s.n_threats, 12);
    assert_eq!(s.outcome.kill_radius, 100.0);
    assert_eq!(s.safety, hawk_model::SafetyMethod::APF);
    assert_eq!(s.seed, 9);
    assert_eq!(s.init.uav_region.speed, [320.0, 330.0]);
    assert_eq!(s.name, "a name with spaces");
    let st = s.initial_state(1);
    assert!(st.uavs.iter().all(|u| (320.0..=330.0).contains(&u.speed)));
    assert_eq!(st.threats.len(), 12);

    // A table absent from the file is created.
    let s = Scenario::with_overrides(BASE, "b", &ov(&[("params.D_com", "2000")])).unwrap();
    assert_eq!(s.params.D_com, 2000.0);
    // Array items of explicit lists.
    let s = Scenario::with_overrides(FAR, "far", &ov(&[("init.uav[1].speed", "300")])).unwrap();
    assert_eq!(s.init.uav.as_ref().unwrap()[1].speed, 300.0);
    // An override may supply a key the file lacks.
    let no_dur = BASE.replace("duration = 10.0", "");
    assert!(Scenario::from_toml_str(&no_dur, "b").is_err());
    let s = Scenario::with_overrides(&no_dur, "b", &ov(&[("duration", "3")])).unwrap();
    assert_eq!(s.duration, 3.0);
}

#[test]
fn bad_overrides_are_rejected_naming_the_key() {
    for (k, v) in [
        ("params.D_comm", "2000"),
        ("nonsense", "1"),
        ("outcome.kill", "1"),
        ("init.uav_region.speed.x", "1"),
        ("n_uavs", "many"),
        ("safety", "\"two words\""),
        ("init.uav[0].speed", "300"),
        ("params..D_com", "1"),
    ] {
        let e =
            Scenario::with_overrides(P41, "p.toml", &ov(&[("dt", "0.02"), (k, v)])).expect_err(k);
        assert_eq!(e.key, k, "{e}");
        assert!(e.to_string().contains(k), "{e}");
        assert!(e.to_string().starts_with("p.toml"), "{e}");
    }
    let e = Scenario::with_overrides(P41, "p.toml", &ov(&[("params.D_comm", "1")])).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Override);
    assert!(e.reason.contains("D_comm"), "{e}");
    // A valid key with an invalid value fails validation, blamed on the override.
    let e = Scenario::with_overrides(P41, "p.toml", &ov(&[("params.D_com", "-1")])).unwrap_err();
    assert_eq!(e.key, "params.D_com");
    assert_eq!(e.line_col, None);
    assert!(e.reason.contains("override"), "{e}");
}

#[test]
fn split_override_arguments() {
    use hawk_model::scenario::split_override;
    assert_eq!(
        split_override("params.D_com=2000"),
        Some(("params.D_com".into(), "2000".into()))
    );
    assert_eq!(
        split_override("name=a=b"),
        Some(("name".into(), "a=b".into()))
    );
    assert_eq!(split_override("novalue"), None);
    assert_eq!(split_override("=1"), None);
}

#[test]
fn scenario_round_trips_through_toml() {
    let s = load(P41);
    let text = toml::to_string(&s).unwrap();
    let back = Scenario::from_toml_str(&text, "test.toml").unwrap();
    assert_eq!(back, s);
    let far = load(FAR);
    let back = Scenario::from_toml_str(&toml::to_string(&far).unwrap(), "test.toml").unwrap();
    assert_eq!(back, far);
}

#[test]
fn safety_extensions_are_validated() {
    let with = |line: &str| Scenario::from_toml_str(&format!("{BASE}\n{line}"), "a.toml");
    let e = with("[params]\nD_apf = 1500.0").unwrap_err();
    assert_eq!(e.key, "params.D_apf", "{e}");
    assert!(e.reason.contains("R_apf"), "{e}");
    let e = with("[params]\nT_h = 0.0").unwrap_err();
    assert_eq!(e.key, "params.T_h", "{e}");
    // The APF's radius is its own: a wider one admits a larger D_apf.
    let s = with("[params]\nD_apf = 1500.0\nR_apf = 4000.0").unwrap();
    assert_eq!((s.params.D_apf, s.params.R_apf), (1500.0, 4000.0));
    for key in ["D_s_thr", "kappa_dcbf", "R_apf"] {
        let e = with(&format!("[params]\n{key} = 0.0")).unwrap_err();
        assert_eq!(e.key, format!("params.{key}"), "{e}");
    }
    let e = with("[params]\npeer_rule = \"closest\"").unwrap_err();
    assert_eq!(e.kind, ErrorKind::Schema);
    for name in ["lowest-psi", "nearest", "horizon"] {
        assert!(e.reason.contains(name), "{e}");
    }
    let s =
        with("[params]\npeer_rule = \"nearest\"\nfreeze_selection = true\nD_apf = 100.0").unwrap();
    assert_eq!(s.params.peer_rule, hawk_model::PeerRule::Nearest);
    assert!(s.params.freeze_selection);
    assert_eq!(s.params.D_apf, 100.0);
}
