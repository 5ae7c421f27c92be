//! Middle layer: pursuit (32)–(39) and time synchronisation (40)–(46), checked on geometry and
//! in closed loop on a point mass p' = v, v' = u (speed kept inside [V_min, V_max], ‖u‖ ≤ a_max).

use hawk_agent::guidance::pursuit::{deviation, pursuit};
use hawk_agent::guidance::timesync::{
    consensus_t_go, nominal, speed_error, sync_step, time_to_go, u_time, TimeSync,
};
use hawk_model::{Params, Vec3};
use proptest::prelude::*;

const DT: f64 = 0.01;

fn finite(v: &Vec3) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[test]
fn collision_course_gives_no_pp_command() {
    let prm = Params::default();
    let p = Vec3::new(0.0, 0.0, -1000.0);
    let v = Vec3::new(250.0, 100.0, -20.0);
    let out = pursuit(&p, &v, &(p + v * 40.0), &Vec3::zeros(), &prm);
    assert_eq!(out.delta, 0.0);
    assert_eq!(out.u_pp, Vec3::zeros());
    assert!(out.u_pn.norm() < 1e-9, "no LOS rate on a collision course");
    // A moving target on a collision course (constant bearing): the PN term stays zero too.
    let vt = Vec3::new(0.0, 10.0, 0.0);
    let pt = p + (v - vt) * 30.0;
    let out = pursuit(&p, &(v), &(pt), &vt, &prm);
    assert!(out.los_rate.norm() < 1e-12);
    assert!(out.u_pn.norm() < 1e-9);
}

#[test]
fn pp_rotates_velocity_toward_the_los() {
    let prm = Params::default();
    let cases = [
        (Vec3::new(200.0, 0.0, 0.0), Vec3::new(0.0, 1000.0, 0.0)),
        (Vec3::new(200.0, 0.0, 0.0), Vec3::new(500.0, -800.0, 300.0)),
        (
            Vec3::new(0.0, 150.0, 50.0),
            Vec3::new(-400.0, 100.0, -900.0),
        ),
        (Vec3::new(300.0, 0.0, 0.0), Vec3::new(-1000.0, 1.0, 0.0)),
        // Exactly away: the fixed axis still turns v (the angle must shrink).
        (Vec3::new(300.0, 0.0, 0.0), Vec3::new(-1000.0, 0.0, 0.0)),
    ];
    for (v, r) in cases {
        let out = pursuit(&Vec3::zeros(), &v, &r, &Vec3::zeros(), &prm);
        assert!(out.delta > 0.0);
        // u_pp is lateral and has a positive component toward r's part ⊥ v.
        assert!(out.u_pp.dot(&v).abs() < 1e-9 * out.u_pp.norm().max(1.0));
        let r_perp = r - v * (r.dot(&v) / v.norm_squared());
        if r_perp.norm() > 1e-9 {
            assert!(
                out.u_pp.dot(&r_perp) > 0.0,
                "u_pp turns away for v={v:?} r={r:?}"
            );
        }
        // A short step along u_pp reduces the deviation angle.
        let v2 = v + out.u_pp * 1e-4;
        assert!(deviation(&r, &v2).norm() < out.delta, "v={v:?} r={r:?}");
    }
}

/// Outcome of a closed-loop engagement.
struct Run {
    miss: f64,
    arrival: f64,
}

/// Closest distance between two points moving linearly over one step (relative positions a
/// at the start and b at the end of the step), and the fraction of the step where it occurs.
fn segment_closest(a: &Vec3, b: &Vec3) -> (f64, f64) {
    let d = b - a;
    let dd = d.norm_squared();
    let s = if dd > 0.0 {
        (-a.dot(&d) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a + d * s).norm(), s)
}

struct Body {
    p: Vec3,
    v: Vec3,
    pt: Vec3,
    vt: Vec3,
    sync: TimeSync,
    t_go: f64,
    done: Option<Run>,
}

/// Fly every body against its own target until each reaches closest approach (within `t_max`).
/// Each body hears the t_go of all others from the previous tick (full graph); a body that
/// has arrived stops broadcasting.
fn engage(bodies: &mut [Body], prm: &Params, t_max: f64) {
    let mut t = 0.0;
    let mut best = vec![f64::INFINITY; bodies.len()];
    while t < t_max && bodies.iter().any(|b| b.done.is_none()) {
        let heard: Vec<Option<f64>> = bodies
            .iter()
            .map(|b| b.done.is_none().then_some(b.t_go))
            .collect();
        for (i, b) in bodies.iter_mut().enumerate() {
            if b.done.is_some() {
                continue;
            }
            let nb: Vec<f64> = heard
                .iter()
                .enumerate()
                .filter_map(|(j, h)| if j != i { *h } else { None })
                .collect();
            let pu = pursuit(&b.p, &b.v, &b.pt, &b.vt, prm);
            let s = sync_step(&b.p, &b.v, &b.pt, &b.vt, &nb, &mut b.sync, DT, prm);
            b.t_go = s.t_go;
            let u = nominal(&pu.total(), &s.u_t, &b.v, prm.a_uav_max);
            assert!(u.norm() <= prm.a_uav_max * (1.0 + 1e-9) && finite(&u));
            let rel0 = b.p - b.pt;
            let mut v = b.v + u * DT;
            let sp = v.norm().clamp(prm.V_uav_min, prm.V_uav_max);
            v = v.normalize() * sp;
            b.p += v * DT;
            b.v = v;
            b.pt += b.vt * DT;
            let rel1 = b.p - b.pt;
            let (d, s_frac) = segment_closest(&rel0, &rel1);
            if d < best[i] {
                best[i] = d;
            }
            // Closest approach reached inside this step (distance starts to grow) near the target.
            if s_frac < 1.0 && best[i] < 500.0 {
                b.done = Some(Run {
                    miss: best[i],
                    arrival: t + s_frac * DT,
                });
            }
        }
        t += DT;
    }
}

fn body(p: Vec3, v: Vec3, pt: Vec3, vt: Vec3) -> Body {
    Body {
        p,
        v,
        pt,
        vt,
        sync: TimeSync::new(),
        t_go: 0.0,
        done: None,
    }
}

#[test]
fn stationary_target_is_reached() {
    let prm = Params::default();
    let starts = [
        (Vec3::new(0.0, 0.0, -2000.0), Vec3::new(300.0, 0.0, 0.0)),
        (Vec3::new(0.0, 0.0, -2000.0), Vec3::new(0.0, 300.0, 0.0)),
        (
            Vec3::new(-5000.0, 4000.0, -3000.0),
            Vec3::new(250.0, 0.0, 30.0),
        ),
    ];
    for (p, v) in starts {
        let pt = Vec3::new(15_000.0, 3000.0, -1000.0);
        let mut b = [body(p, v, pt, Vec3::zeros())];
        engage(&mut b, &prm, 200.0);
        let run = b[0].done.as_ref().expect("closest approach reached");
        assert!(run.miss < 20.0, "miss {} m from {p:?}", run.miss);
    }
}

#[test]
fn moving_target_is_intercepted() {
    let prm = Params::default();
    let heading = (-45.0f64).to_radians();
    for vt_speed in [10.0, 60.0] {
        let vt = Vec3::new(heading.cos(), heading.sin(), 0.0) * vt_speed;
        let mut b = [body(
            Vec3::new(-18_000.0, 2000.0, -2500.0),
            Vec3::new(320.0, -40.0, 0.0),
            Vec3::new(0.0, 0.0, -1000.0),
            vt,
        )];
        engage(&mut b, &prm, 200.0);
        let run = b[0].done.as_ref().expect("closest approach reached");
        assert!(run.miss < 20.0, "miss {} m at {vt_speed} m/s", run.miss);
    }
}

#[test]
fn three_uavs_converge_to_a_common_arrival() {
    let prm = Params::default();
    let heading = (-45.0f64).to_radians();
    let vt = Vec3::new(heading.cos(), heading.sin(), 0.0) * prm.V_tg;
    let mut bodies = [
        body(
            Vec3::new(-16_000.0, 1000.0, -2000.0),
            Vec3::new(300.0, 0.0, 0.0),
            Vec3::new(0.0, 600.0, -1000.0),
            vt,
        ),
        body(
            Vec3::new(-13_000.0, -14_000.0, -3000.0),
            Vec3::new(250.0, 250.0, 0.0) * 0.9,
            Vec3::new(400.0, -300.0, -1100.0),
            vt,
        ),
        body(
            Vec3::new(1000.0, -23_000.0, -1500.0),
            Vec3::new(30.0, 330.0, -5.0),
            Vec3::new(-500.0, 0.0, -900.0),
            vt,
        ),
    ];
    let t0: Vec<f64> = bodies
        .iter()
        .map(|b| time_to_go(&b.p, &b.v, &b.pt, &b.vt, &prm))
        .collect();
    let spread0 =
        t0.iter().cloned().fold(f64::MIN, f64::max) - t0.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread0 > 10.0, "the test must start desynchronised: {t0:?}");
    engage(&mut bodies, &prm, 300.0);
    let arrivals: Vec<f64> = bodies
        .iter()
        .map(|b| {
            let r = b.done.as_ref().expect("arrived");
            assert!(r.miss < 20.0, "miss {}", r.miss);
            r.arrival
        })
        .collect();
    let spread = arrivals.iter().cloned().fold(f64::MIN, f64::max)
        - arrivals.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        spread < 1.0,
        "arrival spread {spread} s: {arrivals:?} (t_go at start {t0:?})"
    );
}

#[test]
fn coincident_and_zero_velocity_are_finite() {
    let prm = Params::default();
    let p = Vec3::new(1.0, 2.0, 3.0);
    let out = pursuit(&p, &Vec3::new(100.0, 0.0, 0.0), &p, &Vec3::zeros(), &prm);
    assert_eq!(out.total(), Vec3::zeros());
    let out = pursuit(&p, &Vec3::zeros(), &(p * 2.0), &Vec3::zeros(), &prm);
    assert_eq!(out.total(), Vec3::zeros());
    assert!(time_to_go(&p, &Vec3::zeros(), &p, &Vec3::zeros(), &prm).is_finite());
}

fn vec3() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        4 => (-1e5..1e5f64, -1e5..1e5f64, -1e5..1e5f64).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
        1 => Just(Vec3::zeros()),
        1 => (-1.0..1.0f64).prop_map(|x| Vec3::new(x, 0.0, 0.0)),
    ]
}

proptest! {
    #[test]
    fn outputs_are_finite(
        p in vec3(), v in vec3(), pt in vec3(), vt in vec3(),
        k in -3.0..3.0f64, aligned in any::<bool>(), nb in proptest::collection::vec(0.0..500.0f64, 0..4),
        dt in 0.0..1.0f64, tau in 0.0..2.0f64,
    ) {
        let prm = Params::default();
        // Half the cases put the target exactly on the velocity line (ahead, behind or on p).
        let pt = if aligned { p + v * k } else { pt };
        let out = pursuit(&p, &v, &pt, &vt, &prm);
        prop_assert!(finite(&out.u_pn) && finite(&out.u_pp) && finite(&out.los_rate));
        prop_assert!(out.delta.is_finite() && (0.0..=std::f64::consts::PI + 1e-12).contains(&out.delta));
        let t = time_to_go(&p, &v, &pt, &vt, &prm);
        prop_assert!(t.is_finite() && t >= 0.0);
        let th = consensus_t_go(t, &nb);
        prop_assert!(th.is_finite());
        let e = speed_error(&p, &v, &pt, &vt, t, th);
        prop_assert!(e.is_finite());
        let mut f = TimeSync::new();
        let a = f.step(e, dt, tau);
        prop_assert!(a.is_finite());
        let ut = u_time(&v, a);
        let u = nominal(&out.total(), &ut, &v, prm.a_uav_max);
        prop_assert!(finite(&u) && u.norm() <= prm.a_uav_max * (1.0 + 1e-9));
    }
}
