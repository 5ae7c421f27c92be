//! Properties of the threat interception model (7)–(12).

use hawk_model::threat::{attraction_weight, step_threat, threat_accel};
use hawk_model::{Params, ThreatState, Vec3};
use proptest::prelude::*;

fn threat(pos: Vec3, vel: Vec3) -> ThreatState {
    ThreatState { pos, vel }
}

fn still(x: f64, y: f64, z: f64) -> ThreatState {
    threat(Vec3::new(x, y, z), Vec3::zeros())
}

#[test]
fn attraction_points_toward_the_uav() {
    let p = Params::default();
    let th = [still(0.0, 0.0, -1000.0)];
    let uav_pos = Vec3::new(3000.0, 4000.0, -1000.0);
    // Same velocity as the threat: only the line-of-sight term of (9) acts.
    let u = threat_accel(0, &th, &[(uav_pos, Vec3::zeros())], &p);
    let los = (uav_pos - th[0].pos).normalize();
    assert!((u.normalize() - los).norm() < 1e-12);
    let expect = p.K_ap * attraction_weight(5000.0, p.D_det_thr);
    assert!((u.norm() - expect).abs() < 1e-12);

    // A UAV moving along +z makes the threat match that velocity too.
    let u2 = threat_accel(0, &th, &[(uav_pos, Vec3::new(0.0, 0.0, 300.0))], &p);
    assert!(u2.dot(&los) > 0.0 && u2.z > 0.0);
    let w = attraction_weight(5000.0, p.D_det_thr);
    let expect2 = (p.K_ap * w * los + p.K_av * w * Vec3::z()).norm();
    assert!((u2.norm() - expect2).abs() < 1e-12);
}

#[test]
fn closer_uavs_pull_harder() {
    let p = Params::default();
    let th = [still(0.0, 0.0, 0.0)];
    let near = threat_accel(0, &th, &[(Vec3::new(500.0, 0.0, 0.0), Vec3::zeros())], &p);
    let far = threat_accel(0, &th, &[(Vec3::new(5500.0, 0.0, 0.0), Vec3::zeros())], &p);
    assert!(near.norm() > far.norm(), "erratum (10): negative exponent");
}

#[test]
fn out_of_range_uavs_are_ignored() {
    let p = Params::default();
    let th = [still(0.0, 0.0, 0.0)];
    let v = Vec3::new(250.0, 0.0, 0.0);
    let beyond = (Vec3::new(0.0, p.D_det_thr + 1.0, 0.0), v);
    assert_eq!(threat_accel(0, &th, &[beyond], &p), Vec3::zeros());
    let edge = (Vec3::new(0.0, p.D_det_thr, 0.0), v);
    assert!(
        threat_accel(0, &th, &[edge], &p).norm() > 0.0,
        "D_det,thr is inclusive"
    );
    // An out-of-range UAV does not change the pull of an in-range one.
    let near = (Vec3::new(1000.0, 0.0, 0.0), v);
    assert_eq!(
        threat_accel(0, &th, &[near, beyond], &p),
        threat_accel(0, &th, &[near], &p)
    );
}

#[test]
fn avoidance_pushes_two_close_threats_apart() {
    let p = Params::default();
    let mut th = vec![still(0.0, 0.0, -500.0), still(200.0, 0.0, -500.0)];
    let u0 = threat_accel(0, &th, &[], &p);
    let u1 = threat_accel(1, &th, &[], &p);
    assert!((u0 - Vec3::new(-p.K_sp * 0.8, 0.0, 0.0)).norm() < 1e-12);
    assert!((u0 + u1).norm() < 1e-12);
    let d0 = (th[0].pos - th[1].pos).norm();
    for _ in 0..100 {
        let u: Vec<Vec3> = (0..2).map(|j| threat_accel(j, &th, &[], &p)).collect();
        th = th
            .iter()
            .zip(&u)
            .map(|(s, u)| step_threat(s, u, 0.01, &p))
            .collect();
    }
    assert!((th[0].pos - th[1].pos).norm() > d0 + 1.0);
    // Beyond D_avoid,thr there is no repulsion.
    let apart = [still(0.0, 0.0, 0.0), still(p.D_avoid_thr + 1.0, 0.0, 0.0)];
    assert_eq!(threat_accel(0, &apart, &[], &p), Vec3::zeros());
}

#[test]
fn command_is_saturated() {
    let p = Params::default();
    let th = [still(0.0, 0.0, 0.0)];
    let uavs: Vec<(Vec3, Vec3)> = (0..5)
        .map(|_| (Vec3::new(100.0, 0.0, 0.0), Vec3::new(0.0, 300.0, 0.0)))
        .collect();
    let u = threat_accel(0, &th, &uavs, &p);
    assert!((u.norm() - p.a_thr_max).abs() < 1e-12);
}

#[test]
fn step_is_exact_for_constant_acceleration_and_bounds_speed() {
    let p = Params::default();
    let s0 = threat(Vec3::new(10.0, 20.0, -30.0), Vec3::new(100.0, -50.0, 0.0));
    let u = Vec3::new(3.0, 4.0, -12.0); // ‖u‖ = 13 < a_thr,max
    let mut s = s0;
    for _ in 0..100 {
        s = step_threat(&s, &u, 0.01, &p);
    }
    let t = 1.0;
    assert!((s.vel - (s0.vel + u * t)).norm() < 1e-10);
    assert!((s.pos - (s0.pos + s0.vel * t + u * (0.5 * t * t))).norm() < 1e-9);

    let fast = threat(Vec3::zeros(), Vec3::new(p.V_thr_max, 0.0, 0.0));
    let next = step_threat(&fast, &Vec3::new(20.0, 0.0, 0.0), 0.01, &p);
    assert!((next.vel.norm() - p.V_thr_max).abs() < 1e-9);
    // An over-limit command is held to a_thr,max.
    let slow = threat(Vec3::zeros(), Vec3::zeros());
    let next = step_threat(&slow, &Vec3::new(0.0, 1000.0, 0.0), 0.1, &p);
    assert!((next.vel.norm() - p.a_thr_max * 0.1).abs() < 1e-12);
}

/// Positions and velocities drawn from a tiny grid so coincidences are frequent.
fn grid_vec() -> impl Strategy<Value = Vec3> {
    (0..3i32, 0..3i32, 0..2i32)
        .prop_map(|(x, y, z)| Vec3::new(f64::from(x) * 300.0, f64::from(y) * 300.0, f64::from(z)))
}

proptest! {
    #[test]
    fn never_nan_and_always_bounded(
        threats in prop::collection::vec((grid_vec(), grid_vec()), 1..5),
        uavs in prop::collection::vec((grid_vec(), grid_vec()), 0..5),
    ) {
        let p = Params::default();
        let th: Vec<ThreatState> = threats.iter().map(|&(a, b)| threat(a, b)).collect();
        for j in 0..th.len() {
            let u = threat_accel(j, &th, &uavs, &p);
            prop_assert!(u.iter().all(|c| c.is_finite()), "{u:?}");
            prop_assert!(u.norm() <= p.a_thr_max * (1.0 + 1e-12));
            let s = step_threat(&th[j], &u, 0.01, &p);
            prop_assert!(s.pos.iter().chain(s.vel.iter()).all(|c| c.is_finite()));
            prop_assert!(s.vel.norm() <= p.V_thr_max * (1.0 + 1e-12));
        }
    }

    #[test]
    fn coincident_uav_and_threat_contribute_nothing(pos in grid_vec(), vel in grid_vec()) {
        let p = Params::default();
        let th = [threat(pos, vel)];
        prop_assert_eq!(threat_accel(0, &th, &[(pos, vel)], &p), Vec3::zeros());
        let twin = [threat(pos, vel), threat(pos, vel)];
        prop_assert_eq!(threat_accel(0, &twin, &[], &p), Vec3::zeros());
    }
}
