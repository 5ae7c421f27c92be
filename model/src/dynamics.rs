//! Fixed-wing 3-DOF point-mass model, eqs. (1)–(5), in the z-down inertial frame.
//!
//! Guidance works on the virtual control u of the double integrator (2) (u = v̇, the net
//! kinematic acceleration); the aircraft is flown through the real loads (n_x, n_f, μ) of (1).
//! (3) maps loads to u and (4)–(5) invert it exactly.
//!
//! Errata applied (docs/errata.md, (1)–(4)):
//! - (3): the constant vector is g·\[0,0,1\]ᵀ (the paper drops the factor g). Differentiating the
//!   first three rows of (1) gives exactly this, so gravity enters only through (3)–(5); u = 0
//!   is straight, unaccelerated flight (n_x = sin γ, n_f = cos γ, μ = 0).
//! - (4): μ = atan2(Γ2, −Γ3); the printed arctan(Γ2/−Γ3) loses the quadrant (inverted flight,
//!   pull-down manoeuvres).
//! - (1) divides by V and by V cos γ: a stall speed bounds V from below and γ is kept inside
//!   ±[`GAMMA_MAX`] (see [`step`]).

use crate::frame::Vec3;
use crate::params::Params;
use crate::state::{Attitude, Loads, UavState};

/// Largest |γ| the integrator lets the aircraft reach (85°).
///
/// χ̇ in (1) is proportional to 1/cos γ: at vertical flight the heading is undefined and the
/// turn rate unbounded. A fixed-wing guidance model has no business there, so [`step`] keeps
/// |γ| ≤ 85°, where cos γ ≥ 0.087 and even a full 30 m/s² lateral command at stall speed turns
/// at ≲ 3 rad/s — smooth for RK4 at the 0.01 s step of the paper.
pub const GAMMA_MAX: f64 = 85.0 * std::f64::consts::PI / 180.0;

/// Speed below which (1)'s turn rates are evaluated as if flying at this speed (m/s).
///
/// Only reachable through [`state_derivative`] with a hand-made state or a stall speed
/// configured below it; it keeps χ̇ and γ̇ finite at V = 0.
pub const V_FLOOR: f64 = 1.0;

/// The rotation of (3)/(5): columns are the velocity direction e_v, the horizontal right
/// e_y = [−sin χ, cos χ, 0] and e_z = e_v × e_y rotated into the vertical plane
/// ([sin γ cos χ, sin γ sin χ, cos γ], "down" of the wind frame), from the state's attitude.
fn wind_axes(a: &Attitude) -> [Vec3; 3] {
    let (sc, cc) = (a.sin_chi, a.cos_chi);
    let (sg, cg) = (a.sin_gamma, a.cos_gamma);
    [
        Vec3::new(cg * cc, cg * sc, -sg),
        Vec3::new(-sc, cc, 0.0),
        Vec3::new(sg * cc, sg * sc, cg),
    ]
}

/// Eq. (3): the inertial acceleration u produced by the loads `l` at state `s`,
/// u = g·R·[n_x, n_f sin μ, −n_f cos μ]ᵀ + g·\[0,0,1\]ᵀ.
///
/// Erratum: the printed (3) adds \[0,0,1\]ᵀ without the factor g; g·\[0,0,1\]ᵀ is what
/// differentiating (1) gives (docs/errata.md, (2)–(3)).
pub fn accel_from_loads(s: &UavState, l: &Loads, g: f64) -> Vec3 {
    let [ev, ey, ez] = wind_axes(&s.attitude());
    let (sm, cm) = l.mu.sin_cos();
    g * (l.n_x * ev + l.n_f * sm * ey - l.n_f * cm * ez) + Vec3::new(0.0, 0.0, g)
}

/// Eqs. (4)–(5): the loads that produce acceleration `u` at state `s` (exact inverse of (3)).
///
/// Γ = Rᵀ(u − g·\[0,0,1\]ᵀ)/g, n_x = Γ1, n_f = √(Γ2² + Γ3²) ≥ 0, μ = atan2(Γ2, −Γ3) ∈ (−π, π].
/// With u = 0: n_x = sin γ, n_f = cos γ, μ = 0.
///
/// Erratum (4): atan2 instead of arctan(Γ2/−Γ3), which loses the quadrant and divides by zero
/// when Γ3 = 0. When n_f = 0 the bank angle is meaningless and μ = 0 is returned (instead of
/// atan2(±0, ±0), whose value depends on the signs of zeros).
///
/// Loads are in units of g, so they do not exist without gravity: for g not positive and
/// finite this returns zero loads rather than infinities (scenario validation rejects such g).
pub fn loads_from_accel(s: &UavState, u: &Vec3, g: f64) -> Loads {
    if !(g.is_finite() && g > 0.0) {
        return Loads::default();
    }
    loads_at(&s.attitude(), u, g)
}

/// Eqs. (4)–(5), [`loads_from_accel`] at a state whose [`UavState::attitude`] is `a`: the
/// loads read nothing else of the state, so a caller that holds its attitude spares the
/// sines and cosines.
pub fn loads_at(a: &Attitude, u: &Vec3, g: f64) -> Loads {
    if !(g.is_finite() && g > 0.0) {
        return Loads::default();
    }
    let [ev, ey, ez] = wind_axes(a);
    let a = (u - Vec3::new(0.0, 0.0, g)) / g;
    let (g1, g2, g3) = (ev.dot(&a), ey.dot(&a), ez.dot(&a));
    let n_f = g2.hypot(g3);
    let mu = if n_f > 0.0 { g2.atan2(-g3) } else { 0.0 };
    Loads { n_x: g1, n_f, mu }
}

/// Eq. (1): the state derivative [ẋ, ẏ, ż, V̇, χ̇, γ̇] under loads `l`.
///
/// The singular denominators of (1) are handled explicitly: V is floored at [`V_FLOOR`] and
/// |cos γ| at cos([`GAMMA_MAX`]) (sign kept) in χ̇ and γ̇. Inside the envelope [`step`] keeps
/// the aircraft in, neither floor is active and this is (1) verbatim.
pub fn state_derivative(s: &UavState, l: &Loads, g: f64) -> [f64; 6] {
    derivative_at(s, &s.attitude(), l.mu.sin_cos(), l, g)
}

/// Eq. (1) as [`state_derivative`], given the state's attitude `a` and (sin μ, cos μ) of the
/// loads: a step holds the loads, and so μ, over its four stages.
fn derivative_at(s: &UavState, a: &Attitude, (sm, cm): (f64, f64), l: &Loads, g: f64) -> [f64; 6] {
    let v = s.velocity_at(a);
    let (sg, cg) = (a.sin_gamma, a.cos_gamma);
    let speed = s.speed.max(V_FLOOR);
    let cg_min = GAMMA_MAX.cos();
    let cg_div = if cg.abs() >= cg_min {
        cg
    } else if cg < 0.0 {
        -cg_min
    } else {
        cg_min
    };
    [
        v.x,
        v.y,
        v.z,
        g * (l.n_x - sg),
        g * l.n_f * sm / (speed * cg_div),
        g * (l.n_f * cm - cg) / speed,
    ]
}

/// ‖u‖ ≤ `a_max` with the direction kept (the bound a_uav,max on the virtual control).
///
/// Total on finite input, even where ‖u‖ overflows: the norm is computed on u scaled by its
/// largest component. A NaN component gives zero (no direction can be trusted); an infinite
/// component gives `a_max` along the signs of the infinite components. A negative or NaN
/// `a_max` is treated as 0.
pub fn saturate_accel(u: &Vec3, a_max: f64) -> Vec3 {
    let a_max = if a_max > 0.0 { a_max } else { 0.0 };
    if u.iter().any(|c| c.is_nan()) {
        return Vec3::zeros();
    }
    if u.iter().any(|c| c.is_infinite()) {
        let dir = u.map(|c| if c.is_infinite() { c.signum() } else { 0.0 });
        return dir.normalize() * a_max;
    }
    let m = u.amax();
    if m == 0.0 {
        return Vec3::zeros();
    }
    let w = u / m;
    let wn = w.norm();
    // m·‖w‖ may overflow to +inf, which still compares correctly.
    if m * wn <= a_max {
        *u
    } else {
        w * (a_max / wn)
    }
}

/// Wraps an angle into (−π, π]. Non-finite input gives 0.
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    if !a.is_finite() {
        return 0.0;
    }
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        PI
    } else {
        w
    }
}

/// `x` limited to [lo, hi] without panicking when lo > hi (then `hi` wins).
fn bound(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

/// The state vector [x, y, z, V, χ, γ] of (1).
fn to_vec(s: &UavState) -> [f64; 6] {
    [s.pos.x, s.pos.y, s.pos.z, s.speed, s.chi, s.gamma]
}

fn from_vec(y: &[f64; 6]) -> UavState {
    UavState {
        pos: Vec3::new(y[0], y[1], y[2]),
        speed: y[3],
        chi: y[4],
        gamma: y[5],
    }
}

/// (1) with the envelope limits: V̇ ≤ 0 at/above `v_max`, V̇ ≥ 0 at/below `v_min`,
/// γ̇ ≤ 0 at/above +[`GAMMA_MAX`], γ̇ ≥ 0 at/below −[`GAMMA_MAX`].
/// `a` is the attitude of `y`, `mu` the sine and cosine of `l.mu`.
fn bounded_derivative(
    y: &[f64; 6],
    a: &Attitude,
    mu: (f64, f64),
    l: &Loads,
    g: f64,
    v_min: f64,
    v_max: f64,
) -> [f64; 6] {
    let mut d = derivative_at(&from_vec(y), a, mu, l, g);
    if (y[3] >= v_max && d[3] > 0.0) || (y[3] <= v_min && d[3] < 0.0) {
        d[3] = 0.0;
    }
    if (y[5] >= GAMMA_MAX && d[5] > 0.0) || (y[5] <= -GAMMA_MAX && d[5] < 0.0) {
        d[5] = 0.0;
    }
    d
}

fn axpy(y: &[f64; 6], h: f64, k: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|i| y[i] + h * k[i])
}

/// One integration step of the UAV over `dt` under the commanded virtual control `u_cmd`.
///
/// Order of operations:
/// 1. Start state normalised: V into [V_uav_min, V_uav_max], γ into ±[`GAMMA_MAX`].
/// 2. ‖u_cmd‖ saturated to a_uav_max ([`saturate_accel`]).
/// 3. Loads from (5)/(4) at the normalised start state ([`loads_from_accel`]); they are held
///    constant over the step, as a flight controller would hold its load command.
/// 4. (1) integrated with classic RK4 over `dt`, each stage with the envelope limits: no thrust
///    past V_uav_max (V̇ clipped to ≤ 0 at/above it), no deceleration below the stall speed
///    V_uav_min (V̇ ≥ 0 at/below it, an *extension*: the paper has no lower bound but (1)
///    divides by V), and no pitching beyond ±[`GAMMA_MAX`] (γ̇ clipped likewise; (1) divides
///    by cos γ).
/// 5. Final clamp of V into [V_uav_min, V_uav_max] and of γ into ±[`GAMMA_MAX`] (RK4 may
///    overshoot a bound within a step), and χ wrapped into (−π, π].
///
/// Because the loads are held, the realised acceleration over a step is u_cmd only to first
/// order in dt (the wind axes rotate during the step); the velocity vector is held exactly when
/// u_cmd = 0. A `dt` that is not positive and finite returns `s` unchanged.
pub fn step(s: &UavState, u_cmd: &Vec3, dt: f64, p: &Params) -> UavState {
    step_from(s, None, u_cmd, dt, p)
}

/// [`step`] from a state whose [`UavState::attitude`] `a` the caller already took; `flown`,
/// if given, is a command u and its loads `loads_at(a, u, p.g)`, which the step takes as its
/// own when it flies that very u from that attitude.
pub fn step_at(
    s: &UavState,
    a: &Attitude,
    flown: Option<(&Vec3, &Loads)>,
    u_cmd: &Vec3,
    dt: f64,
    p: &Params,
) -> UavState {
    step_from(s, Some((a, flown)), u_cmd, dt, p)
}

/// What the caller of [`step_at`] already took of the start state.
type Known<'a> = (&'a Attitude, Option<(&'a Vec3, &'a Loads)>);

fn step_from(s: &UavState, known: Option<Known>, u_cmd: &Vec3, dt: f64, p: &Params) -> UavState {
    if !(dt.is_finite() && dt > 0.0) {
        return *s;
    }
    let (v_min, v_max) = (p.V_uav_min, p.V_uav_max);
    let start = UavState {
        speed: bound(s.speed, v_min, v_max),
        gamma: bound(s.gamma, -GAMMA_MAX, GAMMA_MAX),
        ..*s
    };
    // The start state has s's χ, and its γ unless that was outside the envelope: then, and
    // only then, its attitude is not s's.
    let known = known.filter(|_| start.gamma.to_bits() == s.gamma.to_bits());
    let a0 = known.map_or_else(|| start.attitude(), |(a, _)| *a);
    let u = saturate_accel(u_cmd, p.a_uav_max);
    let loads = match known.and_then(|(_, flown)| flown) {
        Some((v, l)) if v.map(f64::to_bits) == u.map(f64::to_bits) => *l,
        _ => loads_at(&a0, &u, p.g),
    };
    let mu = loads.mu.sin_cos();

    let y0 = to_vec(&start);
    let f = |y: &[f64; 6], a: &Attitude| bounded_derivative(y, a, mu, &loads, p.g, v_min, v_max);
    // y0 is the start state itself: the first stage takes its attitude as it is.
    let k1 = f(&y0, &a0);
    let stage = |h: f64, k: &[f64; 6]| {
        let y = axpy(&y0, h, k);
        f(&y, &from_vec(&y).attitude())
    };
    let k2 = stage(dt / 2.0, &k1);
    let k3 = stage(dt / 2.0, &k2);
    let k4 = stage(dt, &k3);
    rk4_end(&y0, [&k1, &k2, &k3, &k4], dt, v_min, v_max)
}

/// The RK4 combination of the four stages from `y0`, brought back into the envelope.
fn rk4_end(y0: &[f64; 6], k: [&[f64; 6]; 4], dt: f64, v_min: f64, v_max: f64) -> UavState {
    let [k1, k2, k3, k4] = k;
    let y1: [f64; 6] =
        std::array::from_fn(|i| y0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    let mut next = from_vec(&y1);
    next.speed = bound(next.speed, v_min, v_max);
    next.gamma = bound(next.gamma, -GAMMA_MAX, GAMMA_MAX);
    next.chi = wrap_angle(next.chi);
    next
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn state(speed: f64, chi: f64, gamma: f64) -> UavState {
        UavState {
            pos: Vec3::new(100.0, -200.0, -3000.0),
            speed,
            chi,
            gamma,
        }
    }

    #[test]
    fn zero_accel_gives_level_trim_loads() {
        for &gamma in &[-0.7, 0.0, 0.3, 1.2] {
            let l = loads_from_accel(&state(250.0, 0.4, gamma), &Vec3::zeros(), 9.8);
            assert!((l.n_x - gamma.sin()).abs() < 1e-12);
            assert!((l.n_f - gamma.cos()).abs() < 1e-12);
            assert!(l.mu.abs() < 1e-12);
        }
    }

    #[test]
    fn accel_from_loads_matches_differentiated_kinematics() {
        // u must equal d/dt of the velocity of (1): check by finite differences of the
        // velocity along the state derivative.
        let s = state(230.0, 1.1, 0.25);
        let l = Loads {
            n_x: 0.8,
            n_f: 2.3,
            mu: -0.6,
        };
        let d = state_derivative(&s, &l, 9.8);
        let h = 1e-6;
        let ahead = UavState {
            speed: s.speed + h * d[3],
            chi: s.chi + h * d[4],
            gamma: s.gamma + h * d[5],
            ..s
        };
        let behind = UavState {
            speed: s.speed - h * d[3],
            chi: s.chi - h * d[4],
            gamma: s.gamma - h * d[5],
            ..s
        };
        let fd = (ahead.velocity() - behind.velocity()) / (2.0 * h);
        let u = accel_from_loads(&s, &l, 9.8);
        assert!((fd - u).norm() < 1e-5, "fd {fd:?} vs u {u:?}");
    }

    #[test]
    fn bank_quadrant_is_kept() {
        // Accelerating toward the ground faster than gravity needs negative lift, i.e. an
        // inverted bank |μ| > 90°, which the plain arctan of (4) cannot give.
        let s = state(200.0, 0.0, 0.0);
        let u = Vec3::new(0.0, 5.0, 25.0); // strong push toward the ground, a little right
        let l = loads_from_accel(&s, &u, 9.8);
        assert!(l.mu.abs() > PI / 2.0, "mu = {}", l.mu);
        assert!((accel_from_loads(&s, &l, 9.8) - u).norm() < 1e-9);
    }

    #[test]
    fn no_gravity_gives_no_loads_not_nan() {
        let l = loads_from_accel(&state(200.0, 0.0, 0.0), &Vec3::new(1.0, 2.0, 3.0), 0.0);
        assert_eq!(l, Loads::default());
    }

    #[test]
    fn saturate_edge_cases() {
        assert_eq!(
            saturate_accel(&Vec3::new(f64::NAN, 1.0, 0.0), 30.0),
            Vec3::zeros()
        );
        let inf = saturate_accel(&Vec3::new(f64::INFINITY, 0.0, f64::NEG_INFINITY), 30.0);
        assert!((inf.norm() - 30.0).abs() < 1e-12 && inf.x > 0.0 && inf.z < 0.0);
        let huge = saturate_accel(&Vec3::new(1e308, 1e308, -1e308), 30.0);
        assert!((huge.norm() - 30.0).abs() < 1e-9);
        assert!((huge.x - huge.y).abs() < 1e-12 && (huge.x + huge.z).abs() < 1e-12);
        let small = Vec3::new(1.0, -2.0, 3.0);
        assert_eq!(saturate_accel(&small, 30.0), small);
        assert_eq!(saturate_accel(&small, -1.0), Vec3::zeros());
    }

    #[test]
    fn wrap_angle_range() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-7.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-9);
        assert_eq!(wrap_angle(f64::NAN), 0.0);
    }

    #[test]
    fn derivative_is_finite_at_singular_states() {
        let l = Loads {
            n_x: 1.0,
            n_f: 3.0,
            mu: 0.5,
        };
        for s in [
            state(0.0, 0.0, PI / 2.0),
            state(0.0, 0.0, -PI / 2.0),
            state(-5.0, 2.0, 0.0),
        ] {
            assert!(state_derivative(&s, &l, 9.8).iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn step_keeps_gamma_inside_envelope() {
        let p = Params::default();
        let mut s = state(200.0, 0.0, 1.4);
        for _ in 0..2000 {
            s = step(&s, &Vec3::new(0.0, 0.0, -30.0), 0.01, &p);
            assert!(s.gamma.abs() <= GAMMA_MAX);
            assert!(s.chi.is_finite() && s.pos.iter().all(|c| c.is_finite()));
        }
    }

    /// The integration as (1) reads without shared sines and cosines: every stage from
    /// [`state_derivative`] of its own state, the loads from the start state.
    fn step_reference(s: &UavState, u_cmd: &Vec3, dt: f64, p: &Params) -> UavState {
        let (v_min, v_max) = (p.V_uav_min, p.V_uav_max);
        let start = UavState {
            speed: bound(s.speed, v_min, v_max),
            gamma: bound(s.gamma, -GAMMA_MAX, GAMMA_MAX),
            ..*s
        };
        let loads = loads_from_accel(&start, &saturate_accel(u_cmd, p.a_uav_max), p.g);
        let f = |y: &[f64; 6]| {
            let mut d = state_derivative(&from_vec(y), &loads, p.g);
            if (y[3] >= v_max && d[3] > 0.0) || (y[3] <= v_min && d[3] < 0.0) {
                d[3] = 0.0;
            }
            if (y[5] >= GAMMA_MAX && d[5] > 0.0) || (y[5] <= -GAMMA_MAX && d[5] < 0.0) {
                d[5] = 0.0;
            }
            d
        };
        let y0 = to_vec(&start);
        let k1 = f(&y0);
        let k2 = f(&axpy(&y0, dt / 2.0, &k1));
        let k3 = f(&axpy(&y0, dt / 2.0, &k2));
        let k4 = f(&axpy(&y0, dt, &k3));
        rk4_end(&y0, [&k1, &k2, &k3, &k4], dt, v_min, v_max)
    }

    fn bits(s: &UavState) -> [u64; 6] {
        to_vec(s).map(f64::to_bits)
    }

    #[test]
    fn shared_sines_and_cosines_change_no_bit() {
        let p = Params::default();
        let speeds = [0.0, 120.0, 250.0, 399.9, 600.0];
        // γ inside the envelope, on its edges, beyond them (the start state is clamped) and
        // the signed zeros.
        let gammas = [-1.55, -GAMMA_MAX, -0.3, -0.0, 0.0, 0.2, GAMMA_MAX, 1.5];
        let chis = [-PI, -2.0, 0.0, 0.7, 3.1];
        let commands = [
            Vec3::zeros(),
            Vec3::new(3.0, -20.0, 7.0),
            Vec3::new(0.0, 0.0, -60.0),
            Vec3::new(-25.0, 4.0, 9.0),
        ];
        for &speed in &speeds {
            for &gamma in &gammas {
                for &chi in &chis {
                    let s = state(speed, chi, gamma);
                    let a = s.attitude();
                    assert_eq!(s.velocity_at(&a), s.velocity());
                    for u in &commands {
                        let want = step_reference(&s, u, 0.01, &p);
                        assert_eq!(bits(&step(&s, u, 0.01, &p)), bits(&want), "{s:?} {u:?}");
                        assert_eq!(bits(&step_at(&s, &a, None, u, 0.01, &p)), bits(&want));
                        let l = loads_from_accel(&s, u, p.g);
                        let at = loads_at(&a, u, p.g);
                        let flown = Some((u, &at));
                        assert_eq!(bits(&step_at(&s, &a, flown, u, 0.01, &p)), bits(&want));
                        // Loads of another command are not taken.
                        let other = u + Vec3::new(0.0, 1e-3, 0.0);
                        let flown = Some((&other, &at));
                        assert_eq!(bits(&step_at(&s, &a, flown, u, 0.01, &p)), bits(&want));
                        assert_eq!(
                            [l.n_x, l.n_f, l.mu].map(f64::to_bits),
                            [at.n_x, at.n_f, at.mu].map(f64::to_bits)
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn step_ignores_bad_dt() {
        let s = state(200.0, 0.3, 0.1);
        let p = Params::default();
        assert_eq!(step(&s, &Vec3::new(5.0, 0.0, 0.0), 0.0, &p), s);
        assert_eq!(step(&s, &Vec3::new(5.0, 0.0, 0.0), f64::NAN, &p), s);
    }
}
