//! Tests of the safety layer (paper §3.3, eqs. (47)–(58)).

use hawk_agent::safety::{constraint, filter, vo_cbf};
use hawk_model::msg::Track;
use hawk_model::{frame::arr, Params, SafetyMethod, Vec3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.01;

fn track(id: u32, p: Vec3, v: Vec3) -> Track {
    Track {
        id,
        pos: arr(&p),
        vel: arr(&v),
    }
}

fn rand_vec(rng: &mut ChaCha8Rng, scale: f64) -> Vec3 {
    Vec3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    ) * scale
}

fn h_at(p: &Vec3, v: &Vec3, d: f64, ds: f64) -> f64 {
    vo_cbf::eval(p, v, d, ds).h
}

// ---------------------------------------------------------------------------------------
// Analytic gradients and Lie derivatives against central finite differences.
// ---------------------------------------------------------------------------------------

#[test]
fn lie_derivatives_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(47);
    let mut checked = 0;
    for _ in 0..2000 {
        let d = if rng.random_bool(0.5) {
            0.5
        } else {
            rng.random_range(0.0..0.9)
        };
        let ds = rng.random_range(10.0..100.0);
        let p = rand_vec(&mut rng, 5000.0);
        let v = rand_vec(&mut rng, 800.0);
        let r = p.norm();
        // Stay clear of the danger-zone boundary (the derivative diverges there) and of
        // v_r = 0 (‖v_r‖ is not differentiable).
        if r < 1.5 * vo_cbf::danger_radius(r, d, ds).max(ds) || v.norm() < 1.0 {
            continue;
        }
        let cbf = vo_cbf::eval(&p, &v, d, ds);
        assert!(!cbf.inside);
        let lie = vo_cbf::lie(&cbf, &v);
        let u_i = rand_vec(&mut rng, 30.0);
        let u_th = rand_vec(&mut rng, 20.0);

        // Gradient, component by component.
        for k in 0..3 {
            let mut e = Vec3::zeros();
            let ep = 1e-5 * r;
            e[k] = ep;
            let fd_p = (h_at(&(p + e), &v, d, ds) - h_at(&(p - e), &v, d, ds)) / (2.0 * ep);
            let ev = 1e-5 * v.norm();
            e[k] = ev;
            let fd_v = (h_at(&p, &(v + e), d, ds) - h_at(&p, &(v - e), d, ds)) / (2.0 * ev);
            let scale_p = cbf.dh_dp.norm().max(1e-3);
            let scale_v = cbf.dh_dv.norm().max(1e-3);
            assert!(
                (fd_p - cbf.dh_dp[k]).abs() <= 1e-5 * scale_p,
                "dh/dp[{k}] {fd_p} vs {}",
                cbf.dh_dp[k]
            );
            assert!(
                (fd_v - cbf.dh_dv[k]).abs() <= 1e-5 * scale_v,
                "dh/dv[{k}] {fd_v} vs {}",
                cbf.dh_dv[k]
            );
        }

        // ḣ along (50): ṗ_r = v_r, v̇_r = u_th − u_i, by a central difference in time.
        let tau = 1e-4;
        let vdot = u_th - u_i;
        let h_fwd = h_at(&(p + v * tau), &(v + vdot * tau), d, ds);
        let h_bwd = h_at(&(p - v * tau), &(v - vdot * tau), d, ds);
        let fd_hdot = (h_fwd - h_bwd) / (2.0 * tau);
        let hdot = lie.lf + lie.lg_own.dot(&u_i) + lie.lg_thr.dot(&u_th);
        let scale = lie.lf.abs() + lie.lg_own.norm() * 30.0 + lie.lg_thr.norm() * 20.0;
        assert!(
            (fd_hdot - hdot).abs() <= 1e-5 * scale,
            "hdot {fd_hdot} vs {hdot}"
        );

        // L_f alone: u = 0, u_th = 0.
        let fd_lf =
            (h_at(&(p + v * tau), &v, d, ds) - h_at(&(p - v * tau), &v, d, ds)) / (2.0 * tau);
        assert!(
            (fd_lf - lie.lf).abs() <= 1e-5 * lie.lf.abs().max(scale * 1e-3),
            "lf {fd_lf} vs {}",
            lie.lf
        );
        assert_eq!(lie.lg_thr, -lie.lg_own);
        checked += 1;
    }
    assert!(checked > 1000, "only {checked} samples checked");
}

#[test]
fn h_sign_matches_collision_cone() {
    // Threat straight ahead at 2 km, closing head-on: inside the cone (h < 0); flying the
    // relative velocity 45° off the line of sight: outside (h > 0).
    let p = Vec3::new(2000.0, 0.0, 0.0);
    let closing = Vec3::new(-700.0, 0.0, 0.0);
    assert!(vo_cbf::eval(&p, &closing, 0.5, 40.0).h < 0.0);
    let off = Vec3::new(-500.0, 500.0, 0.0);
    assert!(vo_cbf::eval(&p, &off, 0.5, 40.0).h > 0.0);
    // Exactly on the cone surface: sin φ = ρ / r.
    let rho = vo_cbf::danger_radius(2000.0, 0.5, 40.0);
    assert!((rho - (2000.0f64 * 40.0).sqrt()).abs() < 1e-9);
    let sin_phi: f64 = rho / 2000.0;
    let cos_phi = (1.0 - sin_phi * sin_phi).sqrt();
    let on = Vec3::new(-cos_phi, sin_phi, 0.0) * 600.0;
    assert!(vo_cbf::eval(&p, &on, 0.5, 40.0).h.abs() < 1e-6);
}

#[test]
fn danger_zone_is_finite_and_continuous() {
    let v = Vec3::new(-300.0, 10.0, 0.0);
    let inside = vo_cbf::eval(&Vec3::new(30.0, 0.0, 0.0), &v, 0.5, 40.0);
    assert!(inside.inside);
    assert_eq!(inside.h, 30.0 * -300.0);
    let just_out = vo_cbf::eval(&Vec3::new(40.0 + 1e-12, 0.0, 0.0), &v, 0.5, 40.0);
    let just_in = vo_cbf::eval(&Vec3::new(40.0 - 1e-12, 0.0, 0.0), &v, 0.5, 40.0);
    assert!(!just_out.inside && just_in.inside);
    assert!((just_out.h - just_in.h).abs() < 1e-2);
    let zero_v = vo_cbf::eval(&Vec3::new(500.0, 0.0, 0.0), &Vec3::zeros(), 0.5, 40.0);
    assert_eq!(zero_v.h, 0.0);
    assert!(zero_v
        .dh_dp
        .iter()
        .chain(zero_v.dh_dv.iter())
        .all(|x| x.is_finite()));
}

// ---------------------------------------------------------------------------------------
// Finite outputs on singular geometry, for every method.
// ---------------------------------------------------------------------------------------

fn mag() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        -1e-300..1e-300f64,
        -1.0..1.0f64,
        -5000.0..5000.0f64,
        -1e9..1e9f64,
    ]
}

fn vec3() -> impl Strategy<Value = Vec3> {
    (mag(), mag(), mag()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Singular relative geometry: zero relative velocity, inside / on the danger zone,
/// colocated, receding, huge and tiny values.
fn geometry() -> impl Strategy<Value = (Vec3, Vec3)> {
    prop_oneof![
        (vec3(), vec3()),
        (vec3(), Just(Vec3::zeros())),
        (Just(Vec3::zeros()), vec3()),
        (
            vec3().prop_map(|p| p.try_normalize(0.0).unwrap_or(Vec3::x()) * 40.0),
            vec3()
        ),
        (
            vec3().prop_map(|p| p.try_normalize(0.0).unwrap_or(Vec3::x()) * 20.0),
            vec3()
        ),
        // receding: v_r along p_r
        (vec3(), 0.0..1000.0f64)
            .prop_map(|(p, k)| (p, p.try_normalize(0.0).unwrap_or(Vec3::x()) * k)),
    ]
}

fn finite(v: &Vec3) -> bool {
    v.iter().all(|x| x.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn vo_cbf_is_finite_on_singular_geometry((p_r, v_r) in geometry(), d in prop_oneof![Just(0.0), Just(0.5), 0.0..1.0f64]) {
        let cbf = vo_cbf::eval(&p_r, &v_r, d, 40.0);
        let lie = vo_cbf::lie(&cbf, &v_r);
        prop_assert!(cbf.h.is_finite() && cbf.rho.is_finite() && cbf.s.is_finite());
        prop_assert!(finite(&cbf.dh_dp) && finite(&cbf.dh_dv));
        prop_assert!(lie.lf.is_finite() && finite(&lie.lg_own) && finite(&lie.lg_thr));
    }

    #[test]
    fn filter_is_finite_for_every_method(
        own_pos in vec3(),
        own_vel in vec3(),
        (p_r, v_r) in geometry(),
        u_nom in vec3(),
        peer in geometry(),
        n_thr in 0usize..3,
    ) {
        let p = Params::default();
        let threats: Vec<Track> = (0..n_thr)
            .map(|k| track(k as u32, own_pos + p_r * (k as f64 + 1.0), own_vel + v_r))
            .collect();
        let peers = [(own_pos + peer.0, own_vel + peer.1)];
        for m in SafetyMethod::ALL {
            let out = filter(m, &own_pos, &own_vel, &u_nom, &threats, &peers, &p);
            prop_assert!(finite(&out.u) && finite(&out.u_safe), "{m}: {out:?}");
            prop_assert!(out.h.is_finite() && out.psi.is_finite(), "{m}: {out:?}");
            if m == SafetyMethod::None {
                prop_assert_eq!(out.u, u_nom);
            } else {
                prop_assert!(out.u.norm() <= p.a_uav_max * (1.0 + 1e-9), "{m}: {out:?}");
            }
            prop_assert_eq!(out.threat.is_some(), n_thr > 0);
            // The relative state exactly as the filter sees it (rounding matters at ‖p_r‖ = D_s).
            let (pr, vr) = ((own_pos + p_r) - own_pos, (own_vel + v_r) - own_vel);
            if m == SafetyMethod::Proposed && n_thr > 0 && !out.saturated && con_a_ok(&pr, &vr, &p) {
                // The nearest threat's constraint (56) holds at the output.
                let (con, _) = vo_cbf::threat_constraint(&pr, &vr, p.d, p.D_safe_uav, p.kappa, p.a_thr_max, true);
                let scale = con.c.abs() + con.a.norm() * (u_nom.norm() + out.u.norm());
                prop_assert!(con.psi(&out.u) >= -1e-6 * scale, "{:?} psi {}", out, con.psi(&out.u));
            }
        }
    }

    #[test]
    fn bound_keeps_the_constraint_when_feasible(a in vec3(), c in -1e4..1e4f64, u in vec3()) {
        let con = constraint::Constraint { a, c };
        let b = constraint::bound(&u, Some(&con), 30.0);
        prop_assert!(finite(&b.u));
        prop_assert!(b.u.norm() <= 30.0 * (1.0 + 1e-9));
        let an = a.norm();
        if b.saturated && an > 1e-6 && an < 1e6 && con.psi(&u) >= 0.0 && c > -30.0 * an * 0.999 {
            // The ball holds a command with ψ ≥ 0: bounding must keep ψ ≥ 0.
            prop_assert!(con.psi(&b.u) >= -1e-6 * (c.abs() + an * 30.0), "{:?} psi {}", b, con.psi(&b.u));
        }
    }
}

// ---------------------------------------------------------------------------------------
// Filter behaviour.
// ---------------------------------------------------------------------------------------

#[test]
fn nominal_passes_when_comfortably_safe() {
    let p = Params::default();
    let own_pos = Vec3::zeros();
    let own_vel = Vec3::new(350.0, 0.0, 0.0);
    let u_nom = Vec3::new(1.0, -12.0, 4.0);
    let cases = [
        // far to the side, passing in the opposite direction
        track(3, Vec3::new(0.0, 2000.0, 0.0), Vec3::new(-300.0, 0.0, 0.0)),
        // behind and receding
        track(
            4,
            Vec3::new(-1500.0, 100.0, 0.0),
            Vec3::new(-200.0, 0.0, 0.0),
        ),
        // crossing well ahead of us
        track(
            5,
            Vec3::new(3000.0, -3000.0, 0.0),
            Vec3::new(0.0, -300.0, 0.0),
        ),
    ];
    for t in cases {
        for m in SafetyMethod::ALL {
            if m == SafetyMethod::Apf {
                continue; // the potential field acts on distance alone
            }
            let out = filter(
                m,
                &own_pos,
                &own_vel,
                &u_nom,
                std::slice::from_ref(&t),
                &[],
                &p,
            );
            assert_eq!(out.u, u_nom, "{m} changed u_nom for threat {}", t.id);
            assert!(!out.active && !out.saturated, "{m}: {out:?}");
            assert_eq!(out.threat, Some(t.id));
            if m != SafetyMethod::None && m != SafetyMethod::DistanceCbf {
                assert!(out.h > 0.0 && out.psi > 0.0, "{m}: {out:?}");
            }
        }
    }
    // Beyond the APF's influence radius APF also passes u_nom.
    let far = track(9, Vec3::new(0.0, 3000.0, 0.0), Vec3::zeros());
    let out = filter(
        SafetyMethod::Apf,
        &own_pos,
        &own_vel,
        &u_nom,
        &[far],
        &[],
        &p,
    );
    assert_eq!(out.u, u_nom);
}

#[test]
fn closed_form_restores_psi() {
    // (57)–(58) without saturation: ψ(u) = 0 exactly where ψ(u_nom) < 0.
    let p = Params {
        a_uav_max: 1e9,
        ..Params::default()
    };
    let own_vel = Vec3::new(300.0, 0.0, 0.0);
    let t = track(
        1,
        Vec3::new(3000.0, 150.0, -20.0),
        Vec3::new(-300.0, 0.0, 0.0),
    );
    for m in [
        SafetyMethod::Proposed,
        SafetyMethod::VoCbfNothreat,
        SafetyMethod::DistanceCbf,
    ] {
        let out = filter(
            m,
            &Vec3::zeros(),
            &own_vel,
            &Vec3::zeros(),
            std::slice::from_ref(&t),
            &[],
            &p,
        );
        assert!(
            out.psi < 0.0 && out.active && !out.saturated,
            "{m}: {out:?}"
        );
        let p_r = Vec3::new(3000.0, 150.0, -20.0);
        let v_r = Vec3::new(-600.0, 0.0, 0.0);
        let con = match m {
            SafetyMethod::DistanceCbf => {
                hawk_agent::safety::distance_cbf::constraint(&p_r, &v_r, 40.0, p.kappa).0
            }
            _ => {
                vo_cbf::threat_constraint(
                    &p_r,
                    &v_r,
                    p.d,
                    40.0,
                    p.kappa,
                    p.a_thr_max,
                    m == SafetyMethod::Proposed,
                )
                .0
            }
        };
        assert!(
            con.psi(&out.u).abs() < 1e-6 * out.psi.abs(),
            "{m}: {}",
            con.psi(&out.u)
        );
    }
}

// ---------------------------------------------------------------------------------------
// Encounters: UAV (2) with ‖u‖ ≤ 30, threat (7), dt = 0.01.
// ---------------------------------------------------------------------------------------

/// Closest distance between two points moving linearly from a0→a1 and b0→b1 over one step.
fn segment_min(r0: &Vec3, r1: &Vec3) -> f64 {
    let d = r1 - r0;
    let t = if d.norm_squared() > 0.0 {
        (-r0.dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (r0 + d * t).norm()
}

type ThreatLaw = dyn Fn(&Vec3, &Vec3, &Vec3, &Vec3) -> Vec3;

struct Encounter {
    min_dist: f64,
    max_correction: f64,
    saturated_ticks: usize,
}

fn simulate(
    method: SafetyMethod,
    uav: (Vec3, Vec3),
    thr: (Vec3, Vec3),
    law: &ThreatLaw,
    seconds: f64,
) -> Encounter {
    let p = Params::default();
    let (mut pu, mut vu) = uav;
    let (mut pt, mut vt) = thr;
    let mut out = Encounter {
        min_dist: (pt - pu).norm(),
        max_correction: 0.0,
        saturated_ticks: 0,
    };
    let steps = (seconds / DT).round() as usize;
    for _ in 0..steps {
        let observed: Vec<Track> = if (pt - pu).norm() <= p.D_det_uav {
            vec![track(7, pt, vt)]
        } else {
            vec![]
        };
        let s = filter(method, &pu, &vu, &Vec3::zeros(), &observed, &[], &p);
        assert!(s.u.norm() <= p.a_uav_max * (1.0 + 1e-9));
        out.max_correction = out.max_correction.max(s.u_safe.norm());
        out.saturated_ticks += s.saturated as usize;
        let mut ut = law(&pu, &vu, &pt, &vt);
        if ut.norm() > p.a_thr_max {
            ut *= p.a_thr_max / ut.norm();
        }
        let r0 = pt - pu;
        pu += vu * DT + s.u * (0.5 * DT * DT);
        vu += s.u * DT;
        pt += vt * DT + ut * (0.5 * DT * DT);
        vt += ut * DT;
        out.min_dist = out.min_dist.min(segment_min(&r0, &(pt - pu)));
    }
    out
}

fn threat_laws() -> Vec<(String, Box<ThreatLaw>)> {
    let a = Params::default().a_thr_max;
    let mut laws: Vec<(String, Box<ThreatLaw>)> =
        vec![("zero".into(), Box::new(|_, _, _, _| Vec3::zeros()))];
    let dirs = [
        Vec3::x(),
        -Vec3::x(),
        Vec3::y(),
        -Vec3::y(),
        Vec3::z(),
        -Vec3::z(),
        Vec3::new(1.0, 1.0, 1.0).normalize(),
        Vec3::new(-1.0, 1.0, -1.0).normalize(),
        Vec3::new(0.0, -1.0, 1.0).normalize(),
    ];
    for dir in dirs {
        laws.push((
            format!("const {dir:?}"),
            Box::new(move |_, _, _, _| dir * a),
        ));
    }
    // Pure pursuit: full acceleration toward the UAV's current position.
    laws.push((
        "pursuit".into(),
        Box::new(move |pu, _, pt, _| (pu - pt).try_normalize(0.0).unwrap_or_else(Vec3::zeros) * a),
    ));
    // Proportional navigation (N = 4) toward the UAV, saturated.
    laws.push((
        "pn".into(),
        Box::new(|pu, vu, pt, vt| {
            let r = pu - pt;
            let v = vu - vt;
            let omega = r.cross(&v) / r.norm_squared().max(1.0);
            let closing = (-r.dot(&v) / r.norm().max(1.0)).max(0.0);
            4.0 * closing * omega.cross(&r.try_normalize(0.0).unwrap_or_else(Vec3::zeros))
        }),
    ));
    // Min–max adversary: the acceleration that decreases h fastest, −a ∇_v h / ‖∇_v h‖.
    laws.push((
        "min-max".into(),
        Box::new(move |pu, vu, pt, vt| {
            let cbf = vo_cbf::eval(&(pt - pu), &(vt - vu), 0.5, 40.0);
            -cbf.dh_dv.try_normalize(0.0).unwrap_or_else(Vec3::zeros) * a
        }),
    ));
    laws
}

/// UAV at 400 m/s and threat at 350 m/s, 3.99 km apart, closing at 750 m/s with `offset`
/// metres of lateral miss distance.
fn head_on(offset: Vec3) -> ((Vec3, Vec3), (Vec3, Vec3)) {
    (
        (Vec3::zeros(), Vec3::new(400.0, 0.0, 0.0)),
        (
            Vec3::new(3990.0, 0.0, 0.0) + offset,
            Vec3::new(-350.0, 0.0, 0.0),
        ),
    )
}

#[test]
fn head_on_threat_is_avoided_by_the_proposed_filter_for_every_threat_law() {
    let offsets = [
        Vec3::new(0.0, 20.0, 0.0),
        Vec3::new(0.0, 10.0, -10.0),
        Vec3::new(0.0, 0.0, 1.0),
    ];
    for off in offsets {
        let (uav, thr) = head_on(off);
        for (name, law) in threat_laws() {
            let e = simulate(SafetyMethod::Proposed, uav, thr, &*law, 12.0);
            assert!(
                e.min_dist > 40.0,
                "offset {off:?}, threat {name}: min distance {}",
                e.min_dist
            );
            assert!(e.max_correction > 0.0);
        }
    }
}

#[test]
fn head_on_threat_hits_without_safety() {
    let (uav, thr) = head_on(Vec3::new(0.0, 20.0, 0.0));
    for (name, law) in threat_laws() {
        if !["zero", "pursuit", "pn", "min-max"].contains(&name.as_str()) {
            continue; // a constant lateral threat acceleration misses by itself
        }
        let e = simulate(SafetyMethod::None, uav, thr, &*law, 12.0);
        assert!(
            e.min_dist < 40.0,
            "threat {name}: min distance {}",
            e.min_dist
        );
        assert_eq!(e.max_correction, 0.0);
    }
}

#[test]
fn distance_cbf_acts_when_closing() {
    let p = Params::default();
    let (uav, thr) = head_on(Vec3::new(0.0, 20.0, 0.0));
    let t = track(2, thr.0, thr.1);
    let out = filter(
        SafetyMethod::DistanceCbf,
        &uav.0,
        &uav.1,
        &Vec3::zeros(),
        &[t],
        &[],
        &p,
    );
    assert!(out.active && out.psi < 0.0, "{out:?}");
    assert!(out.u_safe.norm() > 1.0, "{out:?}");
    // It brakes: the correction points away from the threat (a = −2p_r).
    assert!(out.u_safe.dot(&(thr.0 - uav.0)) < 0.0);
    let e = simulate(
        SafetyMethod::DistanceCbf,
        uav,
        thr,
        &|_, _, _, _| Vec3::zeros(),
        12.0,
    );
    assert!(e.max_correction > 1.0 && e.saturated_ticks > 0);
}

/// Two UAVs, each running the filter against the other (no threats), u_nom = 0.
fn two_uavs(method: SafetyMethod, a: (Vec3, Vec3), b: (Vec3, Vec3), seconds: f64) -> f64 {
    let p = Params::default();
    let (mut pa, mut va) = a;
    let (mut pb, mut vb) = b;
    let mut min_d = (pa - pb).norm();
    for _ in 0..(seconds / DT).round() as usize {
        let ua = filter(method, &pa, &va, &Vec3::zeros(), &[], &[(pb, vb)], &p).u;
        let ub = filter(method, &pb, &vb, &Vec3::zeros(), &[], &[(pa, va)], &p).u;
        let r0 = pb - pa;
        pa += va * DT + ua * (0.5 * DT * DT);
        va += ua * DT;
        pb += vb * DT + ub * (0.5 * DT * DT);
        vb += ub * DT;
        min_d = min_d.min(segment_min(&r0, &(pb - pa)));
    }
    min_d
}

#[test]
fn converging_uavs_keep_their_safe_distance() {
    let d_safe = Params::default().D_safe_uav;
    let cases = [
        // crossing at 90°, meeting at the origin after 10 s
        (
            (Vec3::new(-3000.0, 0.0, 0.0), Vec3::new(300.0, 0.0, 0.0)),
            (Vec3::new(0.0, -3000.0, 5.0), Vec3::new(0.0, 300.0, 0.0)),
        ),
        // nearly head-on
        (
            (Vec3::zeros(), Vec3::new(300.0, 0.0, 0.0)),
            (Vec3::new(4000.0, 5.0, 0.0), Vec3::new(-300.0, 0.0, 0.0)),
        ),
        // overtaking in the same direction
        (
            (Vec3::zeros(), Vec3::new(380.0, 0.0, 0.0)),
            (Vec3::new(800.0, 0.0, -3.0), Vec3::new(200.0, 0.0, 0.0)),
        ),
    ];
    for (a, b) in cases {
        let with = two_uavs(SafetyMethod::Proposed, a, b, 15.0);
        assert!(with >= d_safe, "{a:?} {b:?}: min distance {with}");
        let without = two_uavs(SafetyMethod::None, a, b, 15.0);
        assert!(
            without < d_safe,
            "{a:?} {b:?}: the case must be a conflict ({without})"
        );
    }
}

#[test]
fn threat_constraint_wins_over_a_peer() {
    // The peer correction would push us one way; the final command must satisfy the threat's
    // constraint (it is applied last).
    let p = Params {
        a_uav_max: 1e6,
        ..Params::default()
    };
    let own_vel = Vec3::new(300.0, 0.0, 0.0);
    let thr_p = Vec3::new(2500.0, 30.0, 0.0);
    let thr_v = Vec3::new(-300.0, 0.0, 0.0);
    let peer = (Vec3::new(1500.0, -10.0, 0.0), Vec3::new(-300.0, 0.0, 0.0));
    let out = filter(
        SafetyMethod::Proposed,
        &Vec3::zeros(),
        &own_vel,
        &Vec3::zeros(),
        &[track(1, thr_p, thr_v)],
        &[peer],
        &p,
    );
    let (con, _) = vo_cbf::threat_constraint(
        &thr_p,
        &(thr_v - own_vel),
        p.d,
        p.D_safe_uav,
        p.kappa,
        p.a_thr_max,
        true,
    );
    assert!(out.active && !out.saturated);
    assert!(
        con.psi(&out.u) >= -1e-6 * con.c.abs(),
        "{}",
        con.psi(&out.u)
    );
    let peer_only = filter(
        SafetyMethod::Proposed,
        &Vec3::zeros(),
        &own_vel,
        &Vec3::zeros(),
        &[],
        &[peer],
        &p,
    );
    assert!(peer_only.active && peer_only.threat.is_none() && peer_only.h == 0.0);
}

/// The threat constraint can be acted on (‖L_g h^i‖ is not negligible).
fn con_a_ok(p_r: &Vec3, v_r: &Vec3, p: &Params) -> bool {
    let (con, _) =
        vo_cbf::threat_constraint(p_r, v_r, p.d, p.D_safe_uav, p.kappa, p.a_thr_max, true);
    con.a.norm_squared() > 1e-24
}
