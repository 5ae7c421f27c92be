//! Threat placement on the nominal path, both rules: the straight-flying threat starts or
//! meets the nominal flight `distance` before arrival and passes it at the drawn offset at the
//! UAV's time; reproducible per seed; resolved scenarios round-trip; errors.

use hawk_model::scenario::{
    place_on_nominal_paths, DistanceOf, ErrorKind, NominalFlight, PathSample, Placement,
    PlacementError, Scenario, ThreatRegion,
};
use hawk_model::{ThreatState, Vec3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const P41: &str = include_str!("../../../configs/paper-4.1.toml");
const SMOKE: &str = include_str!("../../../configs/smoke.toml");

const DT: f64 = 0.01;

/// The test's own copy of the threat stream's draws (seed stream 3, in the documented order
/// distance, offset radius, offset angle, speed): what the placement must have used.
struct Draw {
    distance: f64,
    radius: f64,
    speed: f64,
}

fn draws(region: &ThreatRegion, seed: u64, n: usize) -> Vec<Draw> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(3);
    let mut u = |r: [f64; 2]| r[0] + (r[1] - r[0]) * rng.random::<f64>();
    (0..n)
        .map(|_| {
            let distance = u(region.distance);
            let radius = region.off_line * u([0.0, 1.0]).sqrt();
            let _angle = u([0.0, 1.0]);
            let speed = u(region.speed);
            Draw {
                distance,
                radius,
                speed,
            }
        })
        .collect()
}

/// A flight sampled every tick from `state(t)` = (pos, vel) until `arrival`, plus one sample
/// after it (the state the world holds at the end of the arrival tick).
fn flight(arrival: f64, state: impl Fn(f64) -> (Vec3, Vec3)) -> NominalFlight {
    let ticks = (arrival / DT).floor() as u64 + 1;
    let samples = (0..=ticks)
        .map(|k| {
            let t = k as f64 * DT;
            let (pos, vel) = state(t);
            PathSample { t, pos, vel }
        })
        .collect();
    NominalFlight {
        samples,
        arrival: Some(arrival),
    }
}

/// Flies straight from `p0` at velocity `v`.
fn straight(p0: Vec3, v: Vec3, arrival: f64) -> NominalFlight {
    flight(arrival, move |t| (p0 + v * t, v))
}

fn at(th: &ThreatState, t: f64) -> Vec3 {
    th.pos + th.vel * t
}

/// The test's own walk along the sampled path: back from the arrival point (interpolated at
/// `arrival`) by `distance` of polyline length. Returns the point, its time and its velocity.
fn walk_back(f: &NominalFlight, distance: f64) -> (Vec3, f64, Vec3) {
    let ta = f.arrival.unwrap();
    let s = &f.samples;
    let i = s.iter().position(|x| x.t >= ta).unwrap();
    let g = (ta - s[i - 1].t) / (s[i].t - s[i - 1].t);
    let mut cur = (
        s[i - 1].pos + (s[i].pos - s[i - 1].pos) * g,
        ta,
        s[i - 1].vel + (s[i].vel - s[i - 1].vel) * g,
    );
    let mut left = distance;
    let mut j = i - 1;
    loop {
        let seg = (cur.0 - s[j].pos).norm();
        if seg >= left {
            let h = left / seg;
            return (
                cur.0 + (s[j].pos - cur.0) * h,
                cur.1 + (s[j].t - cur.1) * h,
                cur.2 + (s[j].vel - cur.2) * h,
            );
        }
        left -= seg;
        cur = (s[j].pos, s[j].t, s[j].vel);
        j -= 1;
    }
}

fn region() -> ThreatRegion {
    ThreatRegion {
        placement: Placement::NominalPath,
        ..ThreatRegion::default()
    }
}

fn meet_region() -> ThreatRegion {
    ThreatRegion {
        distance_of: DistanceOf::Meet,
        ..region()
    }
}

/// The sampled path's state at time `t`, linear between the samples (as the placement reads
/// it).
fn path_at(f: &NominalFlight, t: f64) -> Vec3 {
    let s = &f.samples;
    let i = s
        .iter()
        .position(|x| x.t >= t)
        .unwrap_or(s.len() - 1)
        .max(1);
    let g = (t - s[i - 1].t) / (s[i].t - s[i - 1].t);
    s[i - 1].pos + (s[i].pos - s[i - 1].pos) * g
}

/// The first time the UAV's sampled path is `speed`·t from `start`, which the UAV passes at
/// `t_start`: the test's own root, by bisection over [0, t_start]. g(t_start) = −speed·t_start
/// < 0 brackets it; past t_start a slow threat may never catch up before the arrival.
fn meet_time(f: &NominalFlight, start: &Vec3, t_start: f64, speed: f64) -> f64 {
    let g = |t: f64| (path_at(f, t) - start).norm() - speed * t;
    let (mut lo, mut hi) = (0.0, t_start);
    assert!(g(lo) > 0.0 && g(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

#[test]
fn a_straight_threat_starts_distance_before_arrival_and_passes_at_the_drawn_offset() {
    let r = region();
    assert_eq!(r.distance_of, DistanceOf::Start, "the default rule");
    let p0 = Vec3::new(-20_000.0, 1000.0, -2500.0);
    let v = Vec3::new(340.0, -20.0, 5.0);
    let ta = 61.234;
    let flights = vec![straight(p0, v, ta)];
    for seed in 0..20 {
        let threats = place_on_nominal_paths(&r, 3, &flights, seed).unwrap();
        for (th, d) in threats.iter().zip(draws(&r, seed, 3)) {
            // It starts at the drawn offset from the point `distance` before arrival...
            let t_s = ta - d.distance / v.norm();
            let start = p0 + v * t_s;
            let off = th.pos - start;
            assert!(
                (off.norm() - d.radius).abs() <= 1e-6 * d.radius.max(1.0),
                "seed {seed}: starts {} off, drawn {}",
                off.norm(),
                d.radius
            );
            let t_hat = v.normalize();
            assert!(
                off.dot(&t_hat).abs() < 1e-6,
                "the offset is across the path"
            );
            assert!(
                (th.vel + t_hat * d.speed).norm() < 1e-9,
                "head-on at the drawn speed"
            );
            // ...and flown straight, passes the UAV's position at the UAV's time, off it by the
            // offset: the pair closes at V + speed over the gap of t_s·V.
            let tm = t_s * v.norm() / (v.norm() + d.speed);
            let miss = at(th, tm) - (p0 + v * tm);
            assert!(
                (miss.norm() - d.radius).abs() <= 1e-6 * d.radius.max(1.0),
                "seed {seed}: passes {} off, drawn {}",
                miss.norm(),
                d.radius
            );
            assert!(th.vel.norm() <= d.speed);
        }
    }
}

#[test]
fn a_straight_threat_meets_a_straight_uav_at_the_drawn_offset_and_time() {
    let r = meet_region();
    let p0 = Vec3::new(-20_000.0, 1000.0, -2500.0);
    let v = Vec3::new(340.0, -20.0, 5.0);
    let ta = 61.234;
    let flights = vec![straight(p0, v, ta)];
    for seed in 0..20 {
        let threats = place_on_nominal_paths(&r, 3, &flights, seed).unwrap();
        for (th, d) in threats.iter().zip(draws(&r, seed, 3)) {
            let tm = ta - d.distance / v.norm();
            let nominal = p0 + v * tm;
            let miss = at(th, tm) - nominal;
            assert!(
                (miss.norm() - d.radius).abs() <= 1e-6 * d.radius.max(1.0),
                "seed {seed}: {} vs drawn {}",
                miss.norm(),
                d.radius
            );
            let t_hat = v.normalize();
            assert!(
                miss.dot(&t_hat).abs() < 1e-6,
                "the offset is across the path"
            );
            assert!(
                (th.vel + t_hat * d.speed).norm() < 1e-9,
                "head-on at the drawn speed"
            );
            assert!(th.vel.norm() <= d.speed);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A UAV turning and climbing at a constant rate: the threat, flown straight, is at the
    /// drawn offset from the nominal position at the nominal time, across the path there.
    #[test]
    fn a_straight_threat_meets_a_turning_uav_at_the_drawn_offset(
        seed in 0u64..1_000_000,
        speed in 250.0f64..390.0,
        turn in -0.02f64..0.02,
        climb in -15.0f64..15.0,
        arrival in 40.0f64..80.0,
        n_uavs in 1usize..4,
        start_rule: bool,
    ) {
        let r = if start_rule { region() } else { meet_region() };
        let flights: Vec<NominalFlight> = (0..n_uavs)
            .map(|i| {
                let w = turn * (1.0 + i as f64);
                let p0 = Vec3::new(-20_000.0, 3000.0 * i as f64, -2000.0);
                flight(arrival, move |t| {
                    let chi = w * t;
                    let pos = if w.abs() < 1e-12 {
                        p0 + Vec3::new(speed * t, 0.0, -climb * t)
                    } else {
                        p0 + Vec3::new(
                            speed / w * chi.sin(),
                            speed / w * (1.0 - chi.cos()),
                            -climb * t,
                        )
                    };
                    (pos, Vec3::new(speed * chi.cos(), speed * chi.sin(), -climb))
                })
            })
            .collect();
        let n = 2 * n_uavs;
        let threats = place_on_nominal_paths(&r, n, &flights, seed).unwrap();
        prop_assert_eq!(threats.len(), n);
        for (k, (th, d)) in threats.iter().zip(draws(&r, seed, n)).enumerate() {
            let f = &flights[k % n_uavs];
            let (p, tm, vel) = walk_back(f, d.distance);
            if start_rule {
                // Starts at the offset from P, flies straight to pass the path at the UAV's
                // time, off it by the offset, across its own line of flight.
                let off = th.pos - p;
                prop_assert!((off.norm() - d.radius).abs() <= 1e-6 * d.radius.max(1.0));
                prop_assert!((th.vel.norm() - d.speed).abs() <= 1e-9 * d.speed);
                prop_assert!(off.dot(&th.vel).abs() <= 1e-6 * d.radius.max(1.0) * d.speed);
                let t_m = meet_time(f, &p, tm, d.speed);
                let miss = at(th, t_m) - path_at(f, t_m);
                prop_assert!(
                    (miss.norm() - d.radius).abs() <= 1e-5 * d.radius.max(1.0),
                    "threat {}: passes {} off, drawn {}", k, miss.norm(), d.radius
                );
                continue;
            }
            let miss = at(th, tm) - p;
            prop_assert!(
                (miss.norm() - d.radius).abs() <= 1e-6 * d.radius.max(1.0),
                "threat {}: {} vs drawn {}", k, miss.norm(), d.radius
            );
            prop_assert!(miss.dot(&vel.normalize()).abs() <= 1e-6 * d.radius.max(1.0));
            prop_assert!((th.vel + vel.normalize() * d.speed).norm() < 1e-9);
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_threats_and_other_seeds_others() {
    let r = region();
    let flights = vec![
        straight(
            Vec3::new(-20_000.0, 0.0, -2000.0),
            Vec3::new(350.0, 0.0, 0.0),
            57.0,
        ),
        straight(
            Vec3::new(-19_000.0, 5000.0, -3000.0),
            Vec3::new(320.0, -80.0, 0.0),
            58.0,
        ),
    ];
    let a = place_on_nominal_paths(&r, 4, &flights, 7).unwrap();
    assert_eq!(a, place_on_nominal_paths(&r, 4, &flights, 7).unwrap());
    let b = place_on_nominal_paths(&r, 4, &flights, 8).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_ne!(x.pos, y.pos);
        assert_ne!(x.vel.norm(), y.vel.norm());
    }
    // Threat k guards UAV k mod N: threats 0 and 2 fly along UAV 0's path, 1 and 3 along 1's.
    for (k, th) in a.iter().enumerate() {
        let v = flights[k % 2].samples[0].vel.normalize();
        assert!((th.vel.normalize() + v).norm() < 1e-12, "threat {k}");
    }
}

/// Each of paper-4.1's UAVs flown straight on at its initial velocity: a stand-in for the
/// pilot flight (the real one needs the engine).
fn straight_flights(s: &Scenario, seed: u64) -> Vec<NominalFlight> {
    s.initial_state(seed)
        .uavs
        .iter()
        .map(|u| straight(u.pos, u.velocity(), 60.0))
        .collect()
}

fn p41_nominal() -> Scenario {
    let sets = [(
        "init.threat_region.placement".to_string(),
        "nominal-path".to_string(),
    )];
    Scenario::with_overrides(P41, "p41.toml", &sets).unwrap()
}

#[test]
fn a_resolved_scenario_reloads_from_its_toml_to_the_same_states() {
    let s = p41_nominal();
    assert!(s.needs_pilot());
    let seed = 23;
    let resolved = s
        .with_nominal_threats(seed, &straight_flights(&s, seed))
        .unwrap();
    assert!(!resolved.needs_pilot());
    assert_eq!(
        resolved.seed, seed,
        "the file names the seed its threats were placed for"
    );
    let text = toml::to_string(&resolved).unwrap();
    assert!(text.contains("placement = \"nominal-path\""));
    let back = Scenario::from_toml_str(&text, "p41.toml").unwrap();
    assert_eq!(back, resolved);
    let (a, b) = (resolved.initial_state(seed), back.initial_state(seed));
    assert_eq!(a, b);
    // Targets and UAVs are the scenario's own; the threats are the placed ones.
    let own = s.initial_state(seed);
    assert_eq!(a.uavs, own.uavs);
    assert_eq!(a.targets, own.targets);
    let placed =
        place_on_nominal_paths(&s.init.threat_region, 6, &straight_flights(&s, seed), seed)
            .unwrap();
    assert_eq!(a.threats, placed);
    assert_ne!(a.threats, own.threats, "not the centre-line threats");
}

#[test]
fn placement_defaults_to_centre_line_and_is_written_only_when_not_the_default() {
    // A file without the key keeps today's rule, and writes itself out as before.
    let smoke = Scenario::from_toml_str(SMOKE, "smoke.toml").unwrap();
    assert_eq!(smoke.init.threat_region.placement, Placement::CentreLine);
    assert!(!toml::to_string(&smoke).unwrap().contains("placement"));
    let mut centre = p41_nominal();
    assert!(toml::to_string(&centre)
        .unwrap()
        .contains("placement = \"nominal-path\""));
    centre.init.threat_region.placement = Placement::CentreLine;
    assert!(!toml::to_string(&centre).unwrap().contains("placement"));
    assert!(!centre.needs_pilot());
    assert_eq!(ThreatRegion::default().placement, Placement::CentreLine);
    let bad = [(
        "init.threat_region.placement".to_string(),
        "on-target".to_string(),
    )];
    let e = Scenario::with_overrides(P41, "p41.toml", &bad).unwrap_err();
    assert!(e.to_string().contains("nominal-path"), "{e}");
}

#[test]
fn the_pilot_has_no_threats_faults_or_safety_layer() {
    let sets = [
        (
            "init.threat_region.placement".to_string(),
            "nominal-path".to_string(),
        ),
        ("faults.drop_probability".to_string(), "0.3".to_string()),
    ];
    let s = Scenario::with_overrides(P41, "p41.toml", &sets).unwrap();
    let pilot = s.nominal_pilot();
    assert_eq!(pilot.n_threats, 0);
    assert!(pilot.init.threat.is_none());
    assert_eq!(pilot.faults, Default::default());
    assert_eq!(pilot.safety, hawk_model::SafetyMethod::NONE);
    assert!(!pilot.needs_pilot());
    let (a, b) = (pilot.initial_state(4), s.initial_state(4));
    assert_eq!(a.uavs, b.uavs);
    assert_eq!(a.targets, b.targets);
    assert!(a.threats.is_empty());
}

#[test]
fn a_uav_that_never_arrives_is_an_error_naming_it() {
    let r = region();
    let mut flights = vec![
        straight(
            Vec3::new(-20_000.0, 0.0, -2000.0),
            Vec3::new(350.0, 0.0, 0.0),
            57.0,
        ),
        straight(
            Vec3::new(-19_000.0, 5000.0, -3000.0),
            Vec3::new(320.0, -80.0, 0.0),
            58.0,
        ),
    ];
    flights[1].arrival = None;
    let e = place_on_nominal_paths(&r, 2, &flights, 1).unwrap_err();
    assert_eq!(e, PlacementError::NoArrival { threat: 1, uav: 1 });
    let msg = e.to_string();
    assert!(msg.starts_with("init.threat_region.placement: "), "{msg}");
    assert!(
        msg.contains("UAV 1") && msg.contains("never arrived"),
        "{msg}"
    );
    // One threat guards UAV 0 only: UAV 1 need not arrive.
    assert_eq!(place_on_nominal_paths(&r, 1, &flights, 1).unwrap().len(), 1);

    // Through the scenario: the file, the key, the UAV and the seed.
    let s = p41_nominal();
    let mut fl = straight_flights(&s, 3);
    fl[4].arrival = None;
    let e = s.with_nominal_threats(3, &fl).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Invalid);
    let msg = e.to_string();
    assert!(
        msg.starts_with("p41.toml: key `init.threat_region.placement`: threat 4 guards UAV 4"),
        "{msg}"
    );
    assert!(msg.contains("seed 3"), "{msg}");
}

#[test]
fn a_path_shorter_than_the_distance_is_an_error_naming_the_uav() {
    let r = region();
    // 30 s at 100 m/s = 3000 m, while the distance is drawn from [4000, 5000].
    let short = ThreatRegion {
        distance: [4000.0, 5000.0],
        ..r
    };
    let flights = vec![
        straight(
            Vec3::new(-20_000.0, 0.0, -2000.0),
            Vec3::new(350.0, 0.0, 0.0),
            57.0,
        ),
        straight(Vec3::zeros(), Vec3::new(0.0, 100.0, 0.0), 30.0),
    ];
    let e = place_on_nominal_paths(&short, 2, &flights, 5).unwrap_err();
    let PlacementError::PathTooShort {
        threat,
        uav,
        length,
        distance,
    } = e
    else {
        panic!("{e:?}");
    };
    assert_eq!((threat, uav), (1, 1));
    assert!((length - 3000.0).abs() < 1e-6, "{length}");
    assert!((4000.0..=5000.0).contains(&distance));
    let msg = e.to_string();
    assert!(msg.starts_with("init.threat_region.distance: threat 1 guards UAV 1"));
    assert!(msg.contains("3000.0 m"), "{msg}");
}

#[test]
fn threats_without_uavs_are_an_error() {
    let e = place_on_nominal_paths(&region(), 3, &[], 0).unwrap_err();
    assert_eq!(e, PlacementError::NoUavs { n_threats: 3 });
    assert!(e.to_string().contains("init.threat_region"), "{e}");
    assert!(place_on_nominal_paths(&region(), 0, &[], 0)
        .unwrap()
        .is_empty());
}

#[test]
fn a_threat_stream_of_its_own_draws_other_threats_for_the_same_seed() {
    let flights = vec![straight(
        Vec3::new(-20_000.0, 0.0, -2000.0),
        Vec3::new(350.0, 0.0, 0.0),
        57.0,
    )];
    let own = ThreatRegion {
        stream: 1,
        ..region()
    };
    let a = place_on_nominal_paths(&region(), 2, &flights, 7).unwrap();
    let b = place_on_nominal_paths(&own, 2, &flights, 7).unwrap();
    assert_ne!(a, b);
    assert_eq!(b, place_on_nominal_paths(&own, 2, &flights, 7).unwrap());
    // Centre-line threats too, and the UAVs and targets stay the same.
    let base = Scenario::from_toml_str(SMOKE, "smoke.toml").unwrap();
    let sets = [("init.threat_region.stream".to_string(), "1".to_string())];
    let other = Scenario::with_overrides(SMOKE, "smoke.toml", &sets).unwrap();
    let (x, y) = (base.initial_state(3), other.initial_state(3));
    assert_eq!((x.uavs, x.targets), (y.uavs, y.targets));
    if base.n_threats > 0 {
        assert_ne!(x.threats, y.threats);
    }
    assert!(toml::to_string(&other).unwrap().contains("stream = 1"));
    assert!(!toml::to_string(&base).unwrap().contains("stream"));
}

#[test]
fn the_meet_rule_needs_the_nominal_path() {
    let sets = [
        (
            "init.threat_region.placement".to_string(),
            "centre-line".to_string(),
        ),
        (
            "init.threat_region.distance_of".to_string(),
            "meet".to_string(),
        ),
    ];
    let e = Scenario::with_overrides(P41, "p41.toml", &sets).unwrap_err();
    assert_eq!(e.key, "init.threat_region.distance_of", "{e}");
    assert!(e.reason.contains("nominal-path"), "{e}");
    let bad = [(
        "init.threat_region.distance_of".to_string(),
        "middle".to_string(),
    )];
    let e = Scenario::with_overrides(P41, "p41.toml", &bad).unwrap_err();
    assert!(
        e.to_string().contains("start") && e.to_string().contains("meet"),
        "{e}"
    );
}
