//! Seeded initial states (the geometry of docs/reference-figures.md) and the explicit ones.
//!
//! Each kind draws from its own ChaCha8 stream of the seed (targets 1, UAVs 2, threats 3), so
//! changing one count (e.g. `n_threats` in a sweep) leaves the other kinds' states unchanged.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::schema::{Range, Scenario};
use crate::frame::{unit_or_none, v3, Vec3};
use crate::{TargetState, ThreatState, UavState};

/// The states every vehicle starts a run in.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    /// One state of (1) per UAV, in id order.
    pub uavs: Vec<UavState>,
    /// One state per target, in id order.
    pub targets: Vec<TargetState>,
    /// One state of (7) per threat, in id order.
    pub threats: Vec<ThreatState>,
}

const TARGET_STREAM: u64 = 1;
const UAV_STREAM: u64 = 2;
pub(super) const THREAT_STREAM: u64 = 3;

/// The id of threat stream `k` of `[init.threat_region] stream` (0: [`THREAT_STREAM`]). The
/// ids step by 16 from it, so no threat stream is the targets' or the UAVs'.
pub(super) fn threat_stream(k: u64) -> u64 {
    THREAT_STREAM.wrapping_add(k.wrapping_mul(16))
}

pub(super) fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    rng
}

/// Uniform in `[min, max]` (a point range gives the point; never panics).
pub(super) fn uniform(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    r[0] + (r[1] - r[0]) * rng.random::<f64>()
}

/// Uniform in `[−j, j]`.
fn jitter(rng: &mut ChaCha8Rng, j: f64) -> f64 {
    j * (2.0 * rng.random::<f64>() - 1.0)
}

/// Whether the graph "within `range` of each other" (eq. (6)) over `positions` is connected.
/// An empty or one-node graph is connected.
pub fn comm_connected(positions: &[Vec3], range: f64) -> bool {
    let n = positions.len();
    if n <= 1 {
        return true;
    }
    let mut seen = vec![false; n];
    let mut stack = vec![0usize];
    seen[0] = true;
    let mut reached = 1;
    while let Some(i) = stack.pop() {
        for j in 0..n {
            if !seen[j] && (positions[i] - positions[j]).norm() <= range {
                seen[j] = true;
                reached += 1;
                stack.push(j);
            }
        }
    }
    reached == n
}

/// Predicted intercept point: where a point starting at `c0` and moving at constant `v` can
/// first be met by a vehicle at `p` flying straight at `speed`, i.e. the smallest t ≥ 0 with
/// ‖c0 + v·t − p‖ = speed·t. When the vehicle is not faster than the point (no solution, or
/// non-finite input) it returns `c0`: the corridor then simply aims at the current position.
pub fn predicted_intercept(p: Vec3, speed: f64, c0: Vec3, v: Vec3) -> Vec3 {
    let d = c0 - p;
    let a = v.dot(&v) - speed * speed;
    let b = 2.0 * d.dot(&v);
    let c = d.dot(&d);
    // Also catches a NaN speed.
    if a.is_nan() || a >= 0.0 {
        return c0;
    }
    // a < 0 and c ≥ 0: the roots have opposite signs (or one is 0), the larger is ours.
    let disc = (b * b - 4.0 * a * c).max(0.0);
    let t = (-b - disc.sqrt()) / (2.0 * a);
    let point = c0 + v * t;
    if t.is_finite() && t >= 0.0 && point.iter().all(|x| x.is_finite()) {
        point
    } else {
        c0
    }
}

/// Velocity of a target under `[params]`: V_tg on heading χ_tg, path angle γ_tg.
fn target_velocity(s: &Scenario) -> Vec3 {
    UavState {
        pos: Vec3::zeros(),
        speed: s.params.V_tg,
        chi: s.params.chi_tg_deg.to_radians(),
        gamma: s.params.gamma_tg_deg.to_radians(),
    }
    .velocity()
}

fn targets(s: &Scenario, seed: u64) -> Vec<TargetState> {
    let vel = target_velocity(s);
    if let Some(list) = &s.init.target {
        return list
            .iter()
            .map(|t| TargetState {
                pos: v3(t.pos),
                vel: t.vel.map_or(vel, v3),
            })
            .collect();
    }
    let r = &s.init.target_region;
    let centre = v3(r.centre);
    let mut rng = stream(seed, TARGET_STREAM);
    (0..s.n_targets)
        .map(|_| {
            // √u makes the points uniform over the disc's area, not crowded at its centre.
            let rad = r.radius * rng.random::<f64>().sqrt();
            let th = std::f64::consts::TAU * rng.random::<f64>();
            let up = uniform(&mut rng, r.altitude_offset);
            TargetState {
                pos: centre + Vec3::new(rad * th.cos(), rad * th.sin(), -up),
                vel,
            }
        })
        .collect()
}

fn centre_of(targets: &[TargetState]) -> Vec3 {
    if targets.is_empty() {
        return Vec3::zeros();
    }
    targets.iter().map(|t| t.pos).sum::<Vec3>() / targets.len() as f64
}

fn draw_uavs(s: &Scenario, rng: &mut ChaCha8Rng, centre: Vec3) -> Vec<UavState> {
    let r = &s.init.uav_region;
    let n = s.n_uavs;
    let step = r.bearing_spacing_deg.min(360.0 / n.max(1) as f64);
    let mid = (n as f64 - 1.0) / 2.0;
    (0..n)
        .map(|i| {
            let bearing = (r.bearing_centre_deg
                + (i as f64 - mid) * step
                + jitter(rng, r.bearing_jitter_deg))
            .to_radians();
            let dist = uniform(rng, r.distance);
            let alt = uniform(rng, r.altitude);
            let speed = uniform(rng, r.speed);
            let pos = Vec3::new(
                centre.x + dist * bearing.cos(),
                centre.y + dist * bearing.sin(),
                -alt,
            );
            let to_centre = (centre.y - pos.y).atan2(centre.x - pos.x);
            UavState {
                pos,
                speed,
                chi: to_centre + jitter(rng, r.heading_jitter_deg).to_radians(),
                gamma: 0.0,
            }
        })
        .collect()
}

/// Generated UAVs for `seed`: `Ok` with the first connected draw, or `Err((last draw, draws
/// tried))` when none of `max_draws` was connected (or `require_connected` is off: `Ok` with
/// the first draw). Explicit UAVs are returned as given.
fn uavs(s: &Scenario, seed: u64, centre: Vec3) -> Result<Vec<UavState>, (Vec<UavState>, u32)> {
    if let Some(list) = &s.init.uav {
        return Ok(list
            .iter()
            .map(|u| UavState {
                pos: v3(u.pos),
                speed: u.speed,
                chi: u.chi_deg.to_radians(),
                gamma: u.gamma_deg.to_radians(),
            })
            .collect());
    }
    let r = &s.init.uav_region;
    let mut rng = stream(seed, UAV_STREAM);
    let draws = r.max_draws.max(1);
    let mut last = Vec::new();
    for _ in 0..draws {
        last = draw_uavs(s, &mut rng, centre);
        let pos: Vec<Vec3> = last.iter().map(|u| u.pos).collect();
        if !r.require_connected || comm_connected(&pos, s.params.D_com) {
            return Ok(last);
        }
    }
    Err((last, draws))
}

/// For validation: `Err(draws)` when no connected draw exists for `seed`.
pub(crate) fn try_generate_uavs(s: &Scenario, seed: u64) -> Result<(), u32> {
    let centre = centre_of(&targets(s, seed));
    uavs(s, seed, centre).map(|_| ()).map_err(|(_, n)| n)
}

/// The explicit threats, or the generated ones by [`Placement::CentreLine`]. A
/// [`Placement::NominalPath`] scenario whose threats have not been placed yet
/// ([`Scenario::needs_pilot`]) also gets the centre-line ones here: its rule needs a flight,
/// which this pure function cannot fly, and the engines refuse to play such a scenario.
///
/// [`Placement::CentreLine`]: super::schema::Placement::CentreLine
/// [`Placement::NominalPath`]: super::schema::Placement::NominalPath
fn threats(s: &Scenario, seed: u64, uavs: &[UavState], centre: Vec3) -> Vec<ThreatState> {
    if let Some(list) = &s.init.threat {
        return list
            .iter()
            .map(|t| ThreatState {
                pos: v3(t.pos),
                vel: v3(t.vel),
            })
            .collect();
    }
    if uavs.is_empty() {
        return Vec::new();
    }
    let r = &s.init.threat_region;
    let v_tg = target_velocity(s);
    let mut rng = stream(seed, threat_stream(r.stream));
    (0..s.n_threats)
        .map(|k| {
            let uav = &uavs[k % uavs.len()];
            let anchor = predicted_intercept(uav.pos, uav.speed, centre, v_tg);
            let along = unit_or_none(&(uav.pos - anchor), 1e-9)
                .or_else(|| unit_or_none(&(uav.pos - centre), 1e-9))
                .unwrap_or_else(Vec3::x);
            let (e1, e2) = perpendicular_basis(&along);
            let dist = uniform(&mut rng, r.distance);
            let off = r.off_line * rng.random::<f64>().sqrt();
            let th = std::f64::consts::TAU * rng.random::<f64>();
            let speed = uniform(&mut rng, r.speed);
            let pos = anchor + along * dist + (e1 * th.cos() + e2 * th.sin()) * off;
            let head_on = unit_or_none(&(uav.pos - pos), 1e-9).unwrap_or(along);
            ThreatState {
                pos,
                vel: head_on * speed,
            }
        })
        .collect()
}

/// Two unit vectors completing the unit `u` to an orthonormal basis.
pub(super) fn perpendicular_basis(u: &Vec3) -> (Vec3, Vec3) {
    let helper = if u.z.abs() < 0.9 {
        Vec3::z()
    } else {
        Vec3::x()
    };
    let e1 = u.cross(&helper).normalize();
    let e2 = u.cross(&e1);
    (e1, e2)
}

impl Scenario {
    /// The initial states for `seed` (use [`Scenario::seed`] for the scenario's default run).
    /// Pure: the same scenario and seed give the same bits on every platform.
    ///
    /// Generated UAVs are re-drawn from the seed's stream until the comm graph is connected;
    /// [`Scenario::validate`] proves that this succeeds for the scenario's own seed. For another
    /// seed where all `max_draws` fail, the last draw is returned (never a panic) — the run then
    /// starts disconnected, which the recording shows.
    pub fn initial_state(&self, seed: u64) -> InitialState {
        let targets = targets(self, seed);
        let centre = centre_of(&targets);
        let uavs = uavs(self, seed, centre).unwrap_or_else(|(last, _)| last);
        let threats = threats(self, seed, &uavs, centre);
        InitialState {
            uavs,
            targets,
            threats,
        }
    }

    /// Centre of the initial target group (mean position) for `seed`: the point UAVs aim at
    /// and threat corridors are built from.
    pub fn target_centre(&self, seed: u64) -> Vec3 {
        centre_of(&targets(self, seed))
    }
}
