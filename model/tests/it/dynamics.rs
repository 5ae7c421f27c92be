//! Properties of the fixed-wing model (1)–(5) and its integrator.

use hawk_model::dynamics::{
    accel_from_loads, loads_from_accel, saturate_accel, step, wrap_angle, GAMMA_MAX,
};
use hawk_model::{Loads, Params, UavState, Vec3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

const G: f64 = 9.8;

fn uav(speed: f64, chi: f64, gamma: f64) -> UavState {
    UavState {
        pos: Vec3::new(-20_000.0, 5_000.0, -2_500.0),
        speed,
        chi,
        gamma,
    }
}

fn arb_state() -> impl Strategy<Value = UavState> {
    (150.0..400.0f64, -PI..PI, -GAMMA_MAX..GAMMA_MAX).prop_map(|(v, c, g)| uav(v, c, g))
}

fn arb_vec(r: f64) -> impl Strategy<Value = Vec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Lateral (horizontal, right of the heading) unit vector.
fn right_of(s: &UavState) -> Vec3 {
    Vec3::new(-s.chi.sin(), s.chi.cos(), 0.0)
}

proptest! {
    #[test]
    fn eq3_inverts_eq5(s in arb_state(), u in arb_vec(60.0)) {
        let l = loads_from_accel(&s, &u, G);
        let back = accel_from_loads(&s, &l, G);
        prop_assert!((back - u).norm() <= 1e-10 * (1.0 + u.norm()), "{u:?} -> {l:?} -> {back:?}");
        prop_assert!(l.n_f >= 0.0 && l.mu > -PI - 1e-15 && l.mu <= PI);
    }

    #[test]
    fn eq5_inverts_eq3(s in arb_state(), n_x in -3.0..3.0f64, n_f in 0.01..5.0f64,
                       mu in -3.1..3.1f64) {
        let l = Loads { n_x, n_f, mu };
        let r = loads_from_accel(&s, &accel_from_loads(&s, &l, G), G);
        prop_assert!((r.n_x - n_x).abs() < 1e-9);
        prop_assert!((r.n_f - n_f).abs() < 1e-9);
        prop_assert!(wrap_angle(r.mu - mu).abs() < 1e-8);
    }

    #[test]
    fn saturation_bounds_norm_and_keeps_direction(u in arb_vec(1e4), a_max in 0.0..100.0f64) {
        let s = saturate_accel(&u, a_max);
        prop_assert!(s.norm() <= a_max * (1.0 + 1e-12));
        if u.norm() > a_max {
            prop_assert!((s.norm() - a_max).abs() <= 1e-9 * (1.0 + a_max));
        } else {
            prop_assert_eq!(s, u);
        }
        if a_max > 0.0 && u.norm() > 1e-9 {
            prop_assert!((s.normalize() - u.normalize()).norm() < 1e-9);
        }
    }

    #[test]
    fn one_step_realises_a_moderate_command(s in arb_state(), u in arb_vec(17.0)) {
        // Away from the envelope limits the held loads give u to first order in dt.
        let s = UavState { speed: 250.0, gamma: s.gamma.clamp(-1.0, 1.0), ..s };
        let dt = 0.01;
        let next = step(&s, &u, dt, &Params::default());
        let realised = (next.velocity() - s.velocity()) / dt;
        prop_assert!((realised - u).norm() < 0.05, "{realised:?} vs {u:?}");
        let mean_v = (next.velocity() + s.velocity()) / 2.0;
        prop_assert!(((next.pos - s.pos) - mean_v * dt).norm() < 1e-4);
    }
}

#[test]
fn zero_command_flies_a_straight_line_for_60_s() {
    let p = Params::default();
    for s0 in [
        uav(300.0, 2.0, 0.3),
        uav(160.0, -2.9, -0.8),
        uav(399.0, 0.0, 0.0),
    ] {
        let v0 = s0.velocity();
        let mut s = s0;
        for _ in 0..6000 {
            s = step(&s, &Vec3::zeros(), 0.01, &p);
        }
        let dv = (s.velocity() - v0).norm();
        assert!(dv < 1e-9 * v0.norm(), "velocity drift {dv}");
        let dp = (s.pos - (s0.pos + v0 * 60.0)).norm();
        assert!(dp < 1e-6, "position drift {dp}");
    }
}

#[test]
fn speed_stays_within_bounds_under_random_commands() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let p = Params::default();
    let mut s = uav(250.0, 0.0, 0.0);
    for k in 0..20_000 {
        // Hold each random command for a while so the speed really reaches both bounds.
        let scale = 30.0 * rng.random_range(0.0..3.0);
        let u = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ) * scale;
        for _ in 0..(1 + k % 50) {
            s = step(&s, &u, 0.01, &p);
            assert!(
                s.speed >= p.V_uav_min && s.speed <= p.V_uav_max,
                "V = {}",
                s.speed
            );
            assert!(s.gamma.abs() <= GAMMA_MAX);
            assert!(s.chi > -PI && s.chi <= PI);
            assert!(s.pos.iter().all(|c| c.is_finite()));
        }
    }
}

#[test]
fn speed_bounds_stop_thrust_and_braking() {
    let mut p = Params {
        V_uav_min: 120.0,
        ..Params::default()
    };
    let mut s = uav(390.0, 0.7, 0.0);
    for _ in 0..2000 {
        let fwd = s.velocity().normalize() * 30.0;
        s = step(&s, &fwd, 0.01, &p);
    }
    assert_eq!(s.speed, p.V_uav_max);
    for _ in 0..3000 {
        let back = -s.velocity().normalize() * 30.0;
        s = step(&s, &back, 0.01, &p);
    }
    assert_eq!(s.speed, 120.0, "stall speed is configurable");
    // Above the bound at the start (e.g. the bound was lowered): clamped, never a thrust.
    p.V_uav_max = 300.0;
    let s = step(&uav(350.0, 0.0, 0.0), &Vec3::new(30.0, 0.0, 0.0), 0.01, &p);
    assert_eq!(s.speed, 300.0);
}

#[test]
fn commands_beyond_a_max_are_saturated_in_step() {
    let p = Params::default();
    let s = uav(250.0, 0.0, 0.0);
    let big = step(&s, &Vec3::new(0.0, 500.0, 0.0), 0.01, &p);
    let max = step(&s, &Vec3::new(0.0, p.a_uav_max, 0.0), 0.01, &p);
    assert!((big.chi - max.chi).abs() < 1e-15);
    assert!((big.velocity() - max.velocity()).norm() < 1e-12);
}

#[test]
fn lateral_command_turns_toward_it() {
    let p = Params::default();
    for chi0 in [-2.5, 0.0, 1.0, 3.0] {
        let s0 = uav(220.0, chi0, 0.1);
        let (mut right, mut left) = (s0, s0);
        for _ in 0..100 {
            right = step(&right, &(right_of(&right) * 20.0), 0.01, &p);
            left = step(&left, &(right_of(&left) * -20.0), 0.01, &p);
        }
        // χ grows from +x toward +y, i.e. turning right in the z-down frame.
        assert!(
            wrap_angle(right.chi - chi0) > 0.05,
            "right turn {}",
            right.chi
        );
        assert!(
            wrap_angle(left.chi - chi0) < -0.05,
            "left turn {}",
            left.chi
        );
        // Expected turn rate a/V for a purely lateral acceleration.
        let rate = wrap_angle(right.chi - chi0) / 1.0;
        let expect = 20.0 / (220.0 * 0.1f64.cos());
        assert!((rate - expect).abs() < 0.01 * expect, "{rate} vs {expect}");
    }
}

#[test]
fn climb_command_increases_gamma() {
    let p = Params::default();
    let s0 = uav(250.0, 0.4, 0.0);
    let (mut up, mut down) = (s0, s0);
    for _ in 0..100 {
        up = step(&up, &Vec3::new(0.0, 0.0, -15.0), 0.01, &p);
        down = step(&down, &Vec3::new(0.0, 0.0, 15.0), 0.01, &p);
    }
    assert!(up.gamma > 0.05, "gamma = {}", up.gamma);
    assert!(up.pos.z < s0.pos.z, "climbs (z down)");
    assert!(down.gamma < -0.05, "gamma = {}", down.gamma);
    assert!(
        (up.chi - 0.4).abs() < 1e-9,
        "a vertical command does not turn"
    );
}
