//! Tests of the safety layer (paper §3.3, eqs. (47)–(58)).

use hawk_agent::safety::multi::ThreatConstraint;
use hawk_agent::safety::vo_cbf::Worst;
use hawk_agent::safety::{constraint, distance_cbf, horizon, qp, vo_cbf};
use hawk_agent::safety::{filter_with, threat_layer, Barrier, ThreatLayer, ThreatView};
use hawk_agent::safety::{PeerTrack, SafetyInput, SafetyOutput};
use hawk_model::msg::Track;
use hawk_model::{frame::arr, Params, PeerRule, SafetyMethod, Vec3};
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

/// The filter with peers given as (position, velocity), ids 100, 101, … and no own t_go.
fn filter(
    m: SafetyMethod,
    own_pos: &Vec3,
    own_vel: &Vec3,
    u_nom: &Vec3,
    threats: &[Track],
    peers: &[(Vec3, Vec3)],
    p: &Params,
) -> SafetyOutput {
    let peers: Vec<PeerTrack> = peers
        .iter()
        .enumerate()
        .map(|(k, (pos, vel))| PeerTrack {
            id: 100 + k as u32,
            pos: *pos,
            vel: *vel,
        })
        .collect();
    hawk_agent::safety::filter(
        m,
        &SafetyInput {
            own_pos,
            own_vel,
            u_nom,
            threats,
            peers: &peers,
            t_go: f64::INFINITY,
        },
        p,
    )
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

/// A threat layer written outside hawk's registry, as a user would: it delegates every hook
/// to a registered method's, and flies through the one pipeline.
struct Outside(&'static dyn ThreatLayer);

impl ThreatLayer for Outside {
    fn reference(&self, view: &ThreatView<'_>) -> Option<Vec3> {
        self.0.reference(view)
    }
    fn barrier(&self, view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Option<Barrier> {
        self.0.barrier(view, p_r, v_r)
    }
    fn every_threat(&self, view: &ThreatView<'_>) -> Option<Vec<ThreatConstraint>> {
        self.0.every_threat(view)
    }
}

/// A layer that overrides nothing.
struct Nothing;

impl ThreatLayer for Nothing {}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// The registry is the only thing between a method's name and its layer: a layer from
    /// outside it that does what a registered one does gives its output to the bit, and a
    /// layer that overrides nothing is `none`.
    #[test]
    fn a_layer_from_outside_the_registry_flies_the_same_pipeline(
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
        let peers = [PeerTrack { id: 100, pos: own_pos + peer.0, vel: own_vel + peer.1 }];
        let input = SafetyInput {
            own_pos: &own_pos,
            own_vel: &own_vel,
            u_nom: &u_nom,
            threats: &threats,
            peers: &peers,
            t_go: f64::INFINITY,
        };
        for m in hawk_agent::safety::methods::builtin() {
            let registered = hawk_agent::safety::filter(m, &input, &p);
            let outside = filter_with(&Outside(threat_layer(m)), &input, &p);
            prop_assert_eq!(registered, outside, "{}", m);
        }
        prop_assert_eq!(
            filter_with(&Nothing, &input, &p),
            hawk_agent::safety::filter(SafetyMethod::NONE, &input, &p)
        );
    }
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
        for m in hawk_agent::safety::methods::builtin() {
            let out = filter(m, &own_pos, &own_vel, &u_nom, &threats, &peers, &p);
            prop_assert!(finite(&out.u) && finite(&out.u_safe), "{m}: {out:?}");
            prop_assert!(out.h.is_finite() && out.psi.is_finite(), "{m}: {out:?}");
            prop_assert!(out.threat_weight.is_finite(), "{m}: {out:?}");
            prop_assert!(out.u.norm() <= p.a_uav_max * (1.0 + 1e-9), "{m}: {out:?}");
            if m == SafetyMethod::NONE && out.peer.is_none() && u_nom.norm() <= p.a_uav_max {
                prop_assert_eq!(out.u, u_nom);
            }
            prop_assert_eq!(out.threat.is_some(), n_thr > 0);
            // The relative state exactly as the filter sees it (rounding matters at ‖p_r‖ = D_s).
            let (pr, vr) = ((own_pos + p_r) - own_pos, (own_vel + v_r) - own_vel);
            if m == SafetyMethod::PROPOSED && n_thr > 0 && !out.saturated && con_a_ok(&pr, &vr, &p) {
                // The nearest threat's constraint (56) holds at the output.
                let (con, _) = vo_cbf::threat_constraint(&pr, &vr, p.d, p.D_s_thr, p.kappa, p.a_thr_max, Worst::Boundary);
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
        for m in hawk_agent::safety::methods::builtin() {
            if m == SafetyMethod::APF {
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
            if m != SafetyMethod::NONE && m != SafetyMethod::DISTANCE_CBF {
                assert!(out.h > 0.0 && out.psi > 0.0, "{m}: {out:?}");
            }
        }
    }
    // Beyond the APF's influence radius APF also passes u_nom.
    let far = track(9, Vec3::new(0.0, 3000.0, 0.0), Vec3::zeros());
    let out = filter(
        SafetyMethod::APF,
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
        SafetyMethod::PROPOSED,
        SafetyMethod::VO_CBF_ROBUST,
        SafetyMethod::VO_CBF_NOTHREAT,
        SafetyMethod::DISTANCE_CBF,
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
            SafetyMethod::DISTANCE_CBF => {
                distance_cbf::constraint(&p_r, &v_r, p.d, p.D_s_thr, p.kappa_dcbf).0
            }
            _ => {
                let worst = match m {
                    SafetyMethod::PROPOSED => Worst::Boundary,
                    SafetyMethod::VO_CBF_ROBUST => Worst::Everywhere,
                    _ => Worst::None,
                };
                vo_cbf::threat_constraint(&p_r, &v_r, p.d, p.D_s_thr, p.kappa, p.a_thr_max, worst).0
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
    // Min–max adversary: the acceleration that decreases the filter's own h fastest,
    // −a ∇_v h / ‖∇_v h‖.
    laws.push((
        "min-max".into(),
        Box::new(move |pu, vu, pt, vt| {
            let cbf = vo_cbf::eval(&(pt - pu), &(vt - vu), 0.5, Params::default().D_s_thr);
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
            for m in [
                SafetyMethod::PROPOSED,
                SafetyMethod::VO_CBF_ROBUST,
                SafetyMethod::VO_CBF_MULTI,
            ] {
                let e = simulate(m, uav, thr, &*law, 12.0);
                assert!(
                    e.min_dist > 40.0,
                    "{m}, offset {off:?}, threat {name}: min distance {}",
                    e.min_dist
                );
                assert!(e.max_correction > 0.0);
            }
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
        let e = simulate(SafetyMethod::NONE, uav, thr, &*law, 12.0);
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
        SafetyMethod::DISTANCE_CBF,
        &uav.0,
        &uav.1,
        &Vec3::zeros(),
        &[t],
        &[],
        &p,
    );
    assert!(out.active && out.psi < 0.0, "{out:?}");
    assert!(out.u_safe.norm() > 1.0, "{out:?}");
    // It brakes: the correction points away from the threat (a = −h'(r) p̂_r).
    assert!(out.u_safe.dot(&(thr.0 - uav.0)) < 0.0);
    let e = simulate(
        SafetyMethod::DISTANCE_CBF,
        uav,
        thr,
        &|_, _, _, _| Vec3::zeros(),
        12.0,
    );
    assert!(e.max_correction > 1.0 && e.saturated_ticks > 0);
}

/// Two UAVs, each running the filter against the other (no threats), u_nom = 0; `hear`: they
/// hear each other (else each flies blind to the other).
fn two_uavs(
    method: SafetyMethod,
    a: (Vec3, Vec3),
    b: (Vec3, Vec3),
    seconds: f64,
    hear: bool,
) -> f64 {
    let p = Params::default();
    let (mut pa, mut va) = a;
    let (mut pb, mut vb) = b;
    let mut min_d = (pa - pb).norm();
    for _ in 0..(seconds / DT).round() as usize {
        let (to_a, to_b) = if hear {
            (vec![(pb, vb)], vec![(pa, va)])
        } else {
            (vec![], vec![])
        };
        let ua = filter(method, &pa, &va, &Vec3::zeros(), &[], &to_a, &p).u;
        let ub = filter(method, &pb, &vb, &Vec3::zeros(), &[], &to_b, &p).u;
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
        // The UAV–UAV layer is the same in every method, `none` included.
        for m in hawk_agent::safety::methods::builtin() {
            let with = two_uavs(m, a, b, 15.0, true);
            assert!(with >= d_safe, "{m} {a:?} {b:?}: min distance {with}");
        }
        let without = two_uavs(SafetyMethod::PROPOSED, a, b, 15.0, false);
        assert!(
            without < d_safe,
            "{a:?} {b:?}: the case must be a conflict ({without})"
        );
    }
}

#[test]
fn threat_and_peer_constraints_hold_together() {
    // The peer correction alone would push us one way, the threat's another; the joint QP
    // satisfies both.
    let p = Params {
        a_uav_max: 1e6,
        ..Params::default()
    };
    let own_vel = Vec3::new(300.0, 0.0, 0.0);
    let thr_p = Vec3::new(2500.0, 30.0, 0.0);
    let thr_v = Vec3::new(-300.0, 0.0, 0.0);
    let peer = (Vec3::new(1500.0, -10.0, 0.0), Vec3::new(-300.0, 0.0, 0.0));
    let out = filter(
        SafetyMethod::PROPOSED,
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
        p.D_s_thr,
        p.kappa,
        p.a_thr_max,
        Worst::Boundary,
    );
    assert!(out.active && !out.saturated);
    assert!(
        con.psi(&out.u) >= -1e-6 * con.c.abs(),
        "{}",
        con.psi(&out.u)
    );
    let peer_track = PeerTrack {
        id: 100,
        pos: peer.0,
        vel: peer.1,
    };
    let pc = hawk_agent::safety::uav_conflict::peer_constraint(
        &Vec3::zeros(),
        &own_vel,
        &peer_track,
        p.D_safe_uav,
        p.kappa,
    );
    assert!(pc.psi(&Vec3::zeros()) < 0.0, "the peer must be a conflict");
    assert!(pc.psi(&out.u) >= -1e-6 * pc.c.abs(), "{}", pc.psi(&out.u));
    assert_eq!(out.peer, Some(100));
    let peer_only = filter(
        SafetyMethod::PROPOSED,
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
    let (con, _) = vo_cbf::threat_constraint(
        p_r,
        v_r,
        p.d,
        p.D_s_thr,
        p.kappa,
        p.a_thr_max,
        Worst::Boundary,
    );
    con.a.norm_squared() > 1e-24
}

// ---------------------------------------------------------------------------------------
// The exact QP, the horizon term, the adaptive distance CBF, like-for-like methods.
// ---------------------------------------------------------------------------------------

/// Dykstra's alternating projections onto {ψ₁ ≥ 0} ∩ {ψ₂ ≥ 0} ∩ ball: an independent (slow,
/// iterative) solver of the same projection.
fn dykstra(u0: &Vec3, cons: &[constraint::Constraint], a_max: f64) -> Vec3 {
    let proj_half = |x: &Vec3, c: &constraint::Constraint| {
        let psi = c.psi(x);
        if psi >= 0.0 {
            *x
        } else {
            x - c.a * (psi / c.a.norm_squared())
        }
    };
    let proj_ball = |x: &Vec3| {
        let n = x.norm();
        if n <= a_max {
            *x
        } else {
            x * (a_max / n)
        }
    };
    let mut x = *u0;
    let m = cons.len() + 1;
    let mut incr = vec![Vec3::zeros(); m];
    for _ in 0..20_000 {
        for k in 0..m {
            let y = x + incr[k];
            let p = if k < cons.len() {
                proj_half(&y, &cons[k])
            } else {
                proj_ball(&y)
            };
            incr[k] = y - p;
            x = p;
        }
    }
    x
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn qp_is_the_projection_on_both_half_spaces_and_the_ball(
        u0 in prop::array::uniform3(-60.0..60.0f64),
        a1 in prop::array::uniform3(-1.0..1.0f64),
        a2 in prop::array::uniform3(-1.0..1.0f64),
        c1 in -40.0..20.0f64,
        c2 in -40.0..20.0f64,
    ) {
        let u0 = Vec3::from(u0);
        let k1 = constraint::Constraint { a: Vec3::from(a1), c: c1 };
        let k2 = constraint::Constraint { a: Vec3::from(a2), c: c2 };
        prop_assume!(k1.a.norm() > 0.05 && k2.a.norm() > 0.05);
        let a_max = 30.0;
        match qp::solve(&u0, [Some(&k1), Some(&k2)], a_max) {
            Some(s) => {
                prop_assert!(s.u.norm() <= a_max * (1.0 + 1e-9));
                prop_assert!(k1.psi(&s.u) >= -1e-7 && k2.psi(&s.u) >= -1e-7, "{s:?}");
                // Dykstra converges to the same projection where the set has an interior.
                let d = dykstra(&u0, &[k1, k2], a_max);
                let feasible_d = d.norm() <= a_max + 1e-6 && k1.psi(&d) >= -1e-6 && k2.psi(&d) >= -1e-6;
                if feasible_d {
                    prop_assert!((s.u - u0).norm() <= (d - u0).norm() + 1e-4, "qp {:?} dykstra {d:?}", s.u);
                }
            }
            None => {
                // Empty: no point of a fine sampling of the ball satisfies both.
                let mut rng = ChaCha8Rng::seed_from_u64(5);
                for _ in 0..20_000 {
                    let x = rand_vec(&mut rng, a_max);
                    prop_assert!(!(x.norm() <= a_max && k1.psi(&x) >= 0.0 && k2.psi(&x) >= 0.0), "feasible {x:?}");
                }
            }
        }
    }

    #[test]
    fn horizon_constraint_lies_between_the_ablation_and_the_paper(
        (p_r, v_r) in geometry(),
        v_own in vec3(),
        u in vec3(),
    ) {
        let p = Params::default();
        let (ch, _, w) = horizon::threat_constraint(&p_r, &v_r, &v_own, p.d, p.D_s_thr, p.kappa, p.a_thr_max, p.V_thr_max, p.T_h, horizon::READING);
        let (c1, _) = vo_cbf::threat_constraint(&p_r, &v_r, p.d, p.D_s_thr, p.kappa, p.a_thr_max, horizon::READING);
        let (c0, _) = vo_cbf::threat_constraint(&p_r, &v_r, p.d, p.D_s_thr, p.kappa, p.a_thr_max, Worst::None);
        prop_assert!((0.0..=1.0).contains(&w));
        prop_assert_eq!(ch.a, c0.a);
        let tol = 1e-9 * (c0.c.abs() + c1.c.abs() + 1.0);
        prop_assert!(ch.psi(&u) <= c0.psi(&u) + tol && ch.psi(&u) >= c1.psi(&u) - tol);
    }

    #[test]
    fn every_method_flies_the_same_without_threats(
        own_vel in vec3(),
        u_nom in prop::array::uniform3(-17.0..17.0f64),
        peer in geometry(),
    ) {
        let p = Params::default();
        let u_nom = Vec3::from(u_nom);
        let peers = [(peer.0, own_vel + peer.1)];
        let reference = filter(SafetyMethod::NONE, &Vec3::zeros(), &own_vel, &u_nom, &[], &peers, &p);
        for m in hawk_agent::safety::methods::builtin() {
            let out = filter(m, &Vec3::zeros(), &own_vel, &u_nom, &[], &peers, &p);
            prop_assert_eq!(out.u, reference.u, "{}", m);
            prop_assert_eq!(out.peer, reference.peer);
        }
    }
}

#[test]
fn adaptive_distance_cbf_matches_finite_differences() {
    // ψ = ḧ + 2κḣ + κ²h along the double integrator with v̇_r = −u_i, against differences of
    // h(r(t)) with h = r² − ρ(r)², ρ = D_s (r/D_s)^d.
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let (ds, kappa) = (40.0, 0.25);
    for _ in 0..500 {
        let d = rng.random_range(0.0..1.0);
        let p0 = rand_vec(&mut rng, 4000.0);
        let v0 = rand_vec(&mut rng, 600.0);
        let u = rand_vec(&mut rng, 30.0);
        if p0.norm() < 100.0 {
            continue;
        }
        let hf = |t: f64| {
            let pr = p0 + v0 * t - u * (0.5 * t * t);
            let r = pr.norm();
            let rho = vo_cbf::danger_radius(r, d, ds);
            r * r - rho * rho
        };
        let e = 1e-3;
        let h = hf(0.0);
        let h1 = (hf(e) - hf(-e)) / (2.0 * e);
        let h2 = (hf(e) - 2.0 * h + hf(-e)) / (e * e);
        let (con, hh) = distance_cbf::constraint(&p0, &v0, d, ds, kappa);
        assert!((hh - h).abs() <= 1e-9 * h.abs().max(1.0));
        let psi = h2 + 2.0 * kappa * h1 + kappa * kappa * h;
        let scale = h2.abs() + 2.0 * kappa * h1.abs() + kappa * kappa * h.abs() + 1.0;
        assert!(
            (con.psi(&u) - psi).abs() < 1e-4 * scale,
            "d {d}: analytic {} numeric {psi}",
            con.psi(&u)
        );
    }
}

#[test]
fn horizon_ignores_a_slow_chaser_and_keeps_a_head_on_threat() {
    let p = Params::default();
    let own_vel = Vec3::new(330.0, 0.0, 0.0);
    // A threat 3 km behind, chasing at nearly our speed: the robust reading of the worst-case
    // term makes us dodge; the horizon variant acts like the ablation (the chaser cannot
    // arrive within 10 s), and so does the printed reading (ρ·a_thr,max is small there).
    let chaser = track(1, Vec3::new(-3000.0, 60.0, 0.0), Vec3::new(320.0, 0.0, 0.0));
    let u_nom = Vec3::new(0.0, 3.0, 0.0);
    let run = |m| {
        filter(
            m,
            &Vec3::zeros(),
            &own_vel,
            &u_nom,
            std::slice::from_ref(&chaser),
            &[],
            &p,
        )
    };
    let robust = run(SafetyMethod::VO_CBF_ROBUST);
    assert!(
        robust.threat_active && robust.u_safe.norm() > 1.0,
        "{robust:?}"
    );
    let paper = run(SafetyMethod::PROPOSED);
    assert!(!paper.threat_active && paper.u == u_nom, "{paper:?}");
    let hz = run(SafetyMethod::VO_CBF_HORIZON);
    let ablation = run(SafetyMethod::VO_CBF_NOTHREAT);
    assert_eq!(hz.threat_weight, 0.0);
    assert_eq!(hz.u, ablation.u);
    assert_eq!(hz.u, u_nom, "{hz:?}");
    // Head-on 3 km ahead: within the horizon, the paper's constraint exactly.
    let head_on = track(2, Vec3::new(3000.0, 30.0, 0.0), Vec3::new(-250.0, 0.0, 0.0));
    let run = |m| {
        filter(
            m,
            &Vec3::zeros(),
            &own_vel,
            &u_nom,
            std::slice::from_ref(&head_on),
            &[],
            &p,
        )
    };
    let hz = run(SafetyMethod::VO_CBF_HORIZON);
    assert_eq!(hz.threat_weight, 1.0);
    let gated = match horizon::READING {
        Worst::Boundary => SafetyMethod::PROPOSED,
        _ => SafetyMethod::VO_CBF_ROBUST,
    };
    assert_eq!(hz.u, run(gated).u);
    assert!(hz.threat_active);
}

#[test]
fn peer_rules_differ_on_a_conflict_after_arrival() {
    // A peer converging with us, closest approach in 20 s, while we arrive in 5 s: only the
    // old rule (lowest ψ over every peer heard) steers for it.
    let own_vel = Vec3::new(300.0, 0.0, 0.0);
    let peers = [PeerTrack {
        id: 7,
        pos: Vec3::new(0.0, 3000.0, 0.0),
        vel: Vec3::new(300.0, -150.0, 0.0),
    }];
    let run = |rule, t_go| {
        let p = Params {
            peer_rule: rule,
            ..Params::default()
        };
        hawk_agent::safety::filter(
            SafetyMethod::PROPOSED,
            &SafetyInput {
                own_pos: &Vec3::zeros(),
                own_vel: &own_vel,
                u_nom: &Vec3::zeros(),
                threats: &[],
                peers: &peers,
                t_go,
            },
            &p,
        )
    };
    let t = hawk_agent::safety::uav_conflict::t_cpa(&Vec3::zeros(), &own_vel, &peers[0]);
    assert!((t - 20.0).abs() < 1e-9, "{t}");
    let old = run(PeerRule::LowestPsi, 5.0);
    assert_eq!(old.peer, Some(7));
    assert!(old.peer_active && old.u.norm() > 0.0, "{old:?}");
    let new = run(PeerRule::Horizon, 5.0);
    assert_eq!(new.peer, None);
    assert_eq!(new.u, Vec3::zeros());
    // Before arrival the same conflict counts.
    let later = run(PeerRule::Horizon, 30.0);
    assert_eq!(later.peer, Some(7));
    assert!(later.peer_active);
    // And at arrival: two UAVs on one target meet when they get there (t_cpa ≈ t_go).
    let at_arrival = run(PeerRule::Horizon, 19.5);
    assert_eq!(at_arrival.peer, Some(7));
    let after = run(PeerRule::Horizon, 20.0 - 1.0 - 1e-6);
    assert_eq!(after.peer, None);
}

// ---------------------------------------------------------------------------------------
// The two readings of the worst-case threat term, and the multi-threat layer.
// ---------------------------------------------------------------------------------------

/// ψ's constant part under `worst`, less L_f h + κh: minus the worst-case term.
fn worst_term(p_r: &Vec3, v_r: &Vec3, worst: Worst) -> f64 {
    let (con, cbf) = vo_cbf::threat_constraint(p_r, v_r, 0.5, 50.0, 0.25, 20.0, worst);
    let lf = vo_cbf::lie(&cbf, v_r).lf;
    lf + 0.25 * cbf.h - con.c
}

#[test]
fn both_readings_price_the_boundary_at_rho_times_a_thr() {
    // r = 1 km, D_s = 50 m, d = 0.5: ρ = √(r·D_s) = 223.607 m; v_r on the cone's edge
    // (angle θ to −p_r with sin θ = ρ/r), so h = 0 and ‖L_g h^th‖ = ρ.
    let r = 1000.0;
    let rho = (r * 50.0_f64).sqrt();
    let th = (rho / r).asin();
    let p_r = Vec3::new(r, 0.0, 0.0);
    let v_r = Vec3::new(-th.cos(), th.sin(), 0.0) * 300.0;
    let cbf = vo_cbf::eval(&p_r, &v_r, 0.5, 50.0);
    assert!(cbf.h.abs() < 1e-9, "h = {}", cbf.h);
    // 20 m/s² · 223.607 m, by hand.
    for worst in [Worst::Boundary, Worst::Everywhere] {
        let w = worst_term(&p_r, &v_r, worst);
        assert!((w - 4472.136).abs() < 1e-3, "{worst:?}: {w}");
    }
    assert_eq!(worst_term(&p_r, &v_r, Worst::None), 0.0);
}

#[test]
fn inside_the_safe_set_the_printed_term_is_rho_and_the_robust_one_larger() {
    // r = 4 km, v_r across the line of sight: h = s‖v_r‖ > 0. ρ = √(4000·50) = 447.214 m,
    // s = √(r² − ρ²) = 3974.921 m, ‖L_g h^th‖ = ‖s v̂_r + p_r‖ = √(s² + r²) = 5639.149 m.
    let p_r = Vec3::new(4000.0, 0.0, 0.0);
    let v_r = Vec3::new(0.0, 60.0, 0.0);
    assert!(vo_cbf::eval(&p_r, &v_r, 0.5, 50.0).h > 0.0);
    let boundary = worst_term(&p_r, &v_r, Worst::Boundary);
    let everywhere = worst_term(&p_r, &v_r, Worst::Everywhere);
    assert!((boundary - 8944.272).abs() < 1e-3, "{boundary}");
    assert!((everywhere - 112_782.977).abs() < 1e-2, "{everywhere}");
    // The robust reading asks for a dodge of this slow crossing threat, the printed one not.
    let (cb, _) = vo_cbf::threat_constraint(&p_r, &v_r, 0.5, 50.0, 0.25, 20.0, Worst::Boundary);
    let (ce, _) = vo_cbf::threat_constraint(&p_r, &v_r, 0.5, 50.0, 0.25, 20.0, Worst::Everywhere);
    assert!(cb.psi(&Vec3::zeros()) > 0.0 && ce.psi(&Vec3::zeros()) < 0.0);
}

proptest! {
    #[test]
    fn the_printed_term_never_exceeds_the_robust_one((p_r, v_r) in geometry()) {
        let b = worst_term(&p_r, &v_r, Worst::Boundary);
        let e = worst_term(&p_r, &v_r, Worst::Everywhere);
        let cbf = vo_cbf::eval(&p_r, &v_r, 0.5, 50.0);
        prop_assert!(b.is_finite() && e.is_finite());
        // ‖L_g h^th‖² = s² + r² + 2s p_rᵀv̂_r ≥ r² − s² = ρ² exactly when h ≥ 0 (equality on
        // the cone's edge); inside the cone it falls to r − s < ρ, where the printed term is
        // the larger one.
        if !cbf.inside && cbf.h >= 0.0 {
            prop_assert!(b <= e + 1e-9 * (e.abs() + 1.0), "{b} > {e}");
        }
    }
}

#[test]
fn multi_constrains_a_far_fast_threat_the_nearest_rule_hides() {
    // Threat 0: 300 m behind, slow, the nearest. Threat 1: 2.5 km ahead, 40 m off the line,
    // closing at 600 m/s: the paper's (56) constrains threat 0 only and flies on into threat 1.
    let p = Params::default();
    let own_vel = Vec3::new(300.0, 0.0, 0.0);
    let behind = track(0, Vec3::new(-300.0, 0.0, 0.0), Vec3::new(200.0, 0.0, 0.0));
    let ahead = track(1, Vec3::new(2500.0, 40.0, 0.0), Vec3::new(-300.0, 0.0, 0.0));
    let threats = [behind, ahead];
    let run = |m| {
        filter(
            m,
            &Vec3::zeros(),
            &own_vel,
            &Vec3::zeros(),
            &threats,
            &[],
            &p,
        )
    };
    let paper = run(SafetyMethod::PROPOSED);
    let multi = run(SafetyMethod::VO_CBF_MULTI);
    assert_eq!(paper.threat, Some(0));
    assert_eq!(multi.threat, Some(0));
    let (c_ahead, _) = vo_cbf::threat_constraint(
        &Vec3::new(2500.0, 40.0, 0.0),
        &Vec3::new(-600.0, 0.0, 0.0),
        p.d,
        p.D_s_thr,
        p.kappa,
        p.a_thr_max,
        Worst::Boundary,
    );
    assert!(
        c_ahead.psi(&paper.u) < 0.0,
        "the nearest rule ignores the threat ahead"
    );
    assert!(multi.threat_active);
    let tol = 1e-9 * (c_ahead.c.abs() + 1.0);
    assert!(
        c_ahead.psi(&multi.u) >= -tol || multi.saturated,
        "{multi:?}"
    );
}
