//! `[faults]`: parsing, defaults, and validation errors that name the key.

use hawk_model::scenario::{DelayTicks, ErrorKind, Faults, Scenario};

const BASE: &str = r#"
name = "f"
duration = 5.0
n_uavs = 3
n_targets = 2
[init.uav_region]
require_connected = false
"#;

fn load(faults: &str) -> Result<Scenario, hawk_model::scenario::ScenarioError> {
    Scenario::from_toml_str(&format!("{BASE}\n{faults}"), "t.toml")
}

fn err_key(faults: &str) -> (ErrorKind, String, String) {
    let e = load(faults).unwrap_err();
    (e.kind, e.key, e.reason)
}

#[test]
fn absent_table_is_no_fault() {
    let s = load("").unwrap();
    assert_eq!(s.faults, Faults::default());
    assert!(!s.faults.has_link_faults());
    assert!(!s.faults.silent(0, 100.0));
}

#[test]
fn full_table_parses() {
    let s = load(
        r#"
[faults]
drop_probability = 0.1
delay_ticks = [1, 4]
[faults.gilbert_elliott]
p_good_to_bad = 0.01
p_bad_to_good = 0.2
loss_good = 0.0
loss_bad = 0.9
[[faults.kill]]
agent = 2
at_s = 3.0
[[faults.stall]]
agent = 0
from_s = 1.0
duration_s = 0.5
"#,
    )
    .unwrap();
    let f = &s.faults;
    assert_eq!(f.delay_ticks, DelayTicks::Uniform([1, 4]));
    assert_eq!(f.max_delay(), 4);
    assert!(f.has_link_faults());
    let ge = f.gilbert_elliott.unwrap();
    assert!((ge.stationary_bad() - 0.01 / 0.21).abs() < 1e-12);
    assert!(!f.killed(2, 2.99) && f.killed(2, 3.0) && f.killed(2, 40.0));
    // 300 ticks of 0.01 s hit 3.0 although 300·0.01 ≠ 3 exactly.
    assert!(f.killed(2, 300.0 * 0.01));
    assert!(!f.stalled(0, 0.99) && f.stalled(0, 1.0) && f.stalled(0, 1.49));
    assert!(!f.stalled(0, 1.5) && !f.silent(1, 2.0));
    assert!(
        load("[faults]\ndelay_ticks = 3")
            .unwrap()
            .faults
            .delay_ticks
            == DelayTicks::Fixed(3)
    );
}

#[test]
fn invalid_faults_name_their_key() {
    let cases = [
        (
            "[faults]\ndrop_probability = 1.5",
            "faults.drop_probability",
        ),
        (
            "[faults]\ndrop_probability = -0.1",
            "faults.drop_probability",
        ),
        (
            "[faults.gilbert_elliott]\np_good_to_bad = 0.1\np_bad_to_good = 0.0",
            "faults.gilbert_elliott.p_bad_to_good",
        ),
        (
            "[faults.gilbert_elliott]\nloss_bad = 2.0",
            "faults.gilbert_elliott.loss_bad",
        ),
        ("[faults]\ndelay_ticks = [5, 2]", "faults.delay_ticks"),
        ("[faults]\ndelay_ticks = 100000", "faults.delay_ticks"),
        (
            "[[faults.kill]]\nagent = 3\nat_s = 1.0",
            "faults.kill[0].agent",
        ),
        (
            "[[faults.kill]]\nagent = 0\nat_s = -1.0",
            "faults.kill[0].at_s",
        ),
        (
            "[[faults.kill]]\nagent = 0\nat_s = 1.0\n[[faults.kill]]\nagent = 0\nat_s = 2.0",
            "faults.kill[1].agent",
        ),
        (
            "[[faults.stall]]\nagent = 1\nfrom_s = 1.0\nduration_s = 0.0",
            "faults.stall[0].duration_s",
        ),
        (
            "[[faults.stall]]\nagent = 9\nfrom_s = 1.0\nduration_s = 1.0",
            "faults.stall[0].agent",
        ),
    ];
    for (text, key) in cases {
        let (kind, k, reason) = err_key(text);
        assert_eq!(kind, ErrorKind::Invalid, "{text}: {reason}");
        assert_eq!(k, key, "{text}: {reason}");
    }
    // A chain that cannot leave good needs no way back.
    assert!(load("[faults.gilbert_elliott]\np_good_to_bad = 0.0\np_bad_to_good = 0.0").is_ok());
}

#[test]
fn unknown_fault_keys_are_schema_errors() {
    for text in [
        "[faults]\ndrop = 0.1",
        "[faults.gilbert_elliott]\np_gb = 0.1",
        "[[faults.kill]]\nagent = 0\nat = 1.0",
    ] {
        let e = load(text).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Schema, "{text}: {e}");
    }
}

#[test]
fn overrides_reach_faults() {
    let text = BASE;
    let o = |k: &str, v: &str| (k.to_string(), v.to_string());
    let s = Scenario::with_overrides(
        text,
        "t.toml",
        &[
            o("faults.drop_probability", "0.2"),
            o("faults.kill", "[{agent = 1, at_s = 2.0}]"),
        ],
    )
    .unwrap();
    assert_eq!(s.faults.drop_probability, 0.2);
    assert_eq!(s.faults.kill.len(), 1);
    let e =
        Scenario::with_overrides(text, "t.toml", &[o("faults.drop_probability", "2")]).unwrap_err();
    assert_eq!(e.key, "faults.drop_probability");
    assert!(e.reason.contains("override"), "{}", e.reason);
}
