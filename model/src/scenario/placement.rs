//! Threat placement on the nominal path (`init.threat_region.placement = "nominal-path"`).
//!
//! A threat matters to a UAV that does not dodge only when it starts within ~45 m of that
//! UAV's *flown* path (the threat law closes only ~15% of a head-on offset,
//! docs/reference-figures.md), and every UAV flies to its own allocated target, not to the group's
//! centre. So this rule puts each threat on the path its UAV actually flies when nothing is in its
//! way — its *nominal* flight: the same scenario and seed with no threats and no faults — and times
//! it to be there when the UAV is. Flying that flight is the launcher's job (it needs the engine);
//! this module is the pure rule from the recorded flight to the threats' initial states.
//!
//! The rule, for threat k guarding UAV k mod N, from the seed's threat stream (the stream and
//! the order of draws of the centre-line rule: distance, offset radius, offset angle, speed).
//! P is the point `distance` of flown arc length before the UAV's nominal arrival
//! (interpolated between the flight's samples); the offset has radius `off_line`·√u (uniform
//! over the disc) at a uniform angle, in the plane perpendicular to the threat's line of
//! flight. The threat flies straight at the drawn speed, head-on along the UAV's path, and
//! passes the UAV's nominal position, off it by the offset, at the moment the UAV is there.
//! Which point P is, is `distance_of`:
//! - **`start`**: the threat starts at P + offset. It meets the UAV at the time t_m when the
//!   UAV's nominal position M = pos(t_m) is exactly speed·t_m from P (the UAV is still short
//!   of P then; [`meeting`]), flying along M − P, so it is at M + offset at t_m.
//! - **`meet`**: P is where they meet: t_m is the time the UAV passes P, the threat flies
//!   along −t̂ (t̂ the UAV's unit velocity at P) and starts at P + offset + speed·t̂·t_m.
//!
//! The two rules differ in where the pair closes. Under `start` a threat drawn 3–7 km before
//! arrival meets its UAV some 10 km out, before the converging swarm is within the threat's
//! detection range D_det,thr of the other UAVs, whose attraction in the sum of (9) pulls a threat
//! off the UAV it was placed against; under `meet` it meets it 3–7 km out, inside that range.
//!
//! Arc length rather than straight-line distance from the arrival point: it grows
//! monotonically along the path, so a distance names exactly one point even where the path
//! bends (the turn toward the allocated target), while a sphere around the arrival point can
//! cut a bending path several times; it is the time before arrival times the speed, which is
//! what the encounter's timing depends on; and "the path is shorter than the distance" is a
//! plain comparison. On the near-straight final approach of the paper's scenarios the two
//! measures differ by well under 1%.
//!
//! The rule looks at the no-threat flight only, never at a safety method, so every method of
//! a seed meets the same threats.

use rand::Rng;
use thiserror::Error;

use super::error::ScenarioError;
use super::generate::{perpendicular_basis, stream, threat_stream, uniform};
use super::schema::{DistanceOf, Placement, Scenario, ThreatInit, ThreatRegion};
use crate::frame::{arr, unit_or_none, Vec3};
use crate::{SafetyMethod, ThreatState};

/// One tick of a UAV's nominal flight: the sim time and its state then.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSample {
    /// Sim time (s), on the run's clock (the flight starts at 0).
    pub t: f64,
    /// Position (m, z-down).
    pub pos: Vec3,
    /// Velocity (m/s, z-down).
    pub vel: Vec3,
}

/// One UAV's recorded nominal flight.
///
/// `samples` are in increasing time from the UAV's start; the path is cut at `arrival`,
/// interpolating between the samples around it, so they should reach at least that far (when
/// they end earlier, the path ends at the last sample).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NominalFlight {
    /// The UAV's state at every recorded tick, in increasing time.
    pub samples: Vec<PathSample>,
    /// When the UAV arrived at its target (s), or `None` when it never did.
    pub arrival: Option<f64>,
}

/// Why threats cannot be placed on the nominal paths. Displayed as `key: reason`; a
/// scenario's error ([`Scenario::with_nominal_threats`]) names the file, the key and the reason.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{}: {}", self.key(), self.reason())]
pub enum PlacementError {
    /// There are threats but no UAV whose path they could guard.
    NoUavs {
        /// The scenario's threat count.
        n_threats: usize,
    },
    /// The guarded UAV never arrived in its nominal flight: there is no arrival to measure the
    /// distance back from.
    NoArrival {
        /// The threat to place.
        threat: usize,
        /// The UAV it guards (threat mod N_uav).
        uav: usize,
    },
    /// The guarded UAV's flight has no recorded state at all.
    NoSamples {
        /// The threat to place.
        threat: usize,
        /// The UAV it guards (threat mod N_uav).
        uav: usize,
    },
    /// The guarded UAV flew less than the drawn distance before arriving.
    PathTooShort {
        /// The threat to place.
        threat: usize,
        /// The UAV it guards (threat mod N_uav).
        uav: usize,
        /// Arc length (m) the UAV flew before its nominal arrival.
        length: f64,
        /// The drawn distance (m) of flown path before arrival at which the threat should start
        /// or meet it.
        distance: f64,
    },
}

impl PlacementError {
    /// The dotted key of the scenario the error is about.
    pub fn key(&self) -> &'static str {
        match self {
            PlacementError::PathTooShort { .. } => "init.threat_region.distance",
            _ => "init.threat_region.placement",
        }
    }

    /// What is wrong, without the key.
    pub fn reason(&self) -> String {
        match *self {
            PlacementError::NoUavs { n_threats } => format!(
                "placement = \"nominal-path\" puts each of the {n_threats} threats on a UAV's path, but there are no UAVs"
            ),
            PlacementError::NoArrival { threat, uav } => format!(
                "threat {threat} guards UAV {uav}, which never arrived at a target in its no-threat flight, so placement = \"nominal-path\" has no arrival to measure the distance back from (lengthen `duration`, or use placement = \"centre-line\")"
            ),
            PlacementError::NoSamples { threat, uav } => format!(
                "threat {threat} guards UAV {uav}, whose no-threat flight has no recorded state"
            ),
            PlacementError::PathTooShort {
                threat,
                uav,
                length,
                distance,
            } => format!(
                "threat {threat} guards UAV {uav}, which flies only {length:.1} m before it arrives in its no-threat flight, less than the drawn distance of {distance:.1} m: the threat would have to meet it before it started (shorten `distance`, or start the UAVs farther out)"
            ),
        }
    }
}

/// A point of the flight between two samples, `f` ∈ [0, 1] of the way from `a` to `b`.
fn lerp(a: &PathSample, b: &PathSample, f: f64) -> PathSample {
    PathSample {
        t: a.t + (b.t - a.t) * f,
        pos: a.pos + (b.pos - a.pos) * f,
        vel: a.vel + (b.vel - a.vel) * f,
    }
}

/// The flight cut at its arrival: every sample before `arrival`, then the state at `arrival`
/// (interpolated), so the path ends where the UAV met its target.
fn to_arrival(samples: &[PathSample], arrival: f64) -> Vec<PathSample> {
    let after = samples.partition_point(|s| s.t < arrival);
    let mut path = samples[..after].to_vec();
    match (after, samples.get(after)) {
        (0, Some(first)) => path.push(*first),
        (_, Some(next)) => {
            let prev = samples[after - 1];
            let span = next.t - prev.t;
            let f = if span > 0.0 {
                (arrival - prev.t) / span
            } else {
                0.0
            };
            path.push(lerp(&prev, next, f));
        }
        (_, None) => {}
    }
    path
}

/// The point `distance` of arc length before the end of `path`, or the path's length when it
/// is shorter than that. `path` is not empty.
fn before_end(path: &[PathSample], distance: f64) -> Result<PathSample, f64> {
    let mut along = Vec::with_capacity(path.len());
    let mut total = 0.0;
    along.push(0.0);
    for w in path.windows(2) {
        total += (w[1].pos - w[0].pos).norm();
        along.push(total);
    }
    if distance > total {
        return Err(total);
    }
    let goal = total - distance;
    // The first sample at or past the goal; the meet point lies on the segment ending there.
    let j = along.partition_point(|&s| s < goal);
    if j == 0 {
        return Ok(path[0]);
    }
    let span = along[j] - along[j - 1];
    let f = if span > 0.0 {
        (goal - along[j - 1]) / span
    } else {
        0.0
    };
    Ok(lerp(&path[j - 1], &path[j], f))
}

/// The threats of `region` for `seed`, placed on the nominal flights (`flights[i]` is UAV i's):
/// see the module's rule. Pure: the same inputs give the same bits.
pub fn place_on_nominal_paths(
    region: &ThreatRegion,
    n_threats: usize,
    flights: &[NominalFlight],
    seed: u64,
) -> Result<Vec<ThreatState>, PlacementError> {
    if n_threats == 0 {
        return Ok(Vec::new());
    }
    if flights.is_empty() {
        return Err(PlacementError::NoUavs { n_threats });
    }
    let mut rng = stream(seed, threat_stream(region.stream));
    (0..n_threats)
        .map(|k| {
            let uav = k % flights.len();
            let flight = &flights[uav];
            // The draws come first, in the centre-line rule's order.
            let distance = uniform(&mut rng, region.distance);
            let radius = region.off_line * rng.random::<f64>().sqrt();
            let angle = std::f64::consts::TAU * rng.random::<f64>();
            let speed = uniform(&mut rng, region.speed);
            let arrival = flight
                .arrival
                .ok_or(PlacementError::NoArrival { threat: k, uav })?;
            let path = to_arrival(&flight.samples, arrival);
            if path.is_empty() {
                return Err(PlacementError::NoSamples { threat: k, uav });
            }
            let point =
                before_end(&path, distance).map_err(|length| PlacementError::PathTooShort {
                    threat: k,
                    uav,
                    length,
                    distance,
                })?;
            Ok(match region.distance_of {
                DistanceOf::Meet => head_on(&point, &path, radius, angle, speed),
                DistanceOf::Start => from_start(&point, &path, radius, angle, speed),
            })
        })
        .collect()
}

/// The time t_m at which a threat leaving `start.pos` at t = 0, flying straight at `speed`,
/// can meet the UAV on its path, and the UAV's state then: the first root of
/// f(t) = ‖pos(t) − start‖ − speed·t, pos(t) the path interpolated between its samples, at or
/// before the time the UAV passes the start. f(0) ≥ 0 and f = −speed·t ≤ 0 there, so a root
/// exists; the first sample with f ≤ 0 brackets it, and bisection on that segment finds it
/// to round-off (f is continuous along a segment).
fn meeting(path: &[PathSample], start: &PathSample, speed: f64) -> PathSample {
    let f = |s: &PathSample| (s.pos - start.pos).norm() - speed * s.t;
    let j = path
        .iter()
        .position(|s| s.t >= start.t || f(s) <= 0.0)
        .unwrap_or(path.len() - 1);
    if j == 0 {
        return path[0];
    }
    let (a, b) = (&path[j - 1], &path[j]);
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if f(&lerp(a, b, mid)) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lerp(a, b, hi)
}

/// The threat that starts at `start.pos` + the offset and flies straight at `speed` to pass
/// the UAV's nominal position, off it by the offset, when the UAV is there ([`meeting`]).
fn from_start(
    start: &PathSample,
    path: &[PathSample],
    radius: f64,
    angle: f64,
    speed: f64,
) -> ThreatState {
    let meet = meeting(path, start, speed);
    // Head-on along the path; the fall-backs (the UAV's own direction there, then the chord of
    // the path, then +x) only guard against a degenerate recording or a zero speed.
    let along = unit_or_none(&(start.pos - meet.pos), 1e-9)
        .or_else(|| unit_or_none(&start.vel, 1e-9))
        .or_else(|| unit_or_none(&(path[path.len() - 1].pos - path[0].pos), 1e-9))
        .unwrap_or_else(Vec3::x);
    let (e1, e2) = perpendicular_basis(&along);
    let offset = (e1 * angle.cos() + e2 * angle.sin()) * radius;
    ThreatState {
        pos: start.pos + offset,
        vel: capped(-along * speed, speed),
    }
}

/// `vel`, shrunk by ulps until its norm is at most `speed`: rounding may leave ‖vel‖ a hair
/// above the draw, and an explicit threat faster than V_thr,max is rejected when the scenario
/// is loaded again.
fn capped(mut vel: Vec3, speed: f64) -> Vec3 {
    while vel.norm() > speed {
        vel *= 1.0 - f64::EPSILON;
    }
    vel
}

/// The threat that flies straight head-on through `meet.pos` + the offset at `meet.t`.
fn head_on(
    meet: &PathSample,
    path: &[PathSample],
    radius: f64,
    angle: f64,
    speed: f64,
) -> ThreatState {
    // The UAV's direction at P; a UAV has at least V_uav_min, so the fall-backs (the chord of
    // the whole path, then +x) only guard against a degenerate recording.
    let along = unit_or_none(&meet.vel, 1e-9)
        .or_else(|| unit_or_none(&(path[path.len() - 1].pos - path[0].pos), 1e-9))
        .unwrap_or_else(Vec3::x);
    let (e1, e2) = perpendicular_basis(&along);
    let offset = (e1 * angle.cos() + e2 * angle.sin()) * radius;
    ThreatState {
        pos: meet.pos + offset + along * (speed * meet.t),
        vel: capped(-along * speed, speed),
    }
}

impl Scenario {
    /// Whether the threats are to be placed on the nominal paths and are not yet: generated
    /// threats (`n_threats` > 0, no `[[init.threat]]`) with placement `nominal-path`. Such a
    /// scenario cannot be played before [`Scenario::with_nominal_threats`].
    pub fn needs_pilot(&self) -> bool {
        self.n_threats > 0
            && self.init.threat.is_none()
            && self.init.threat_region.placement == Placement::NominalPath
    }

    /// The scenario of the nominal ("pilot") flight: this one with no threats, no faults and
    /// no safety layer — with nothing to avoid but each other, every safety method flies the
    /// same, and faults would make the path depend on lost messages rather than the geometry.
    /// Targets and UAVs come from their own seed streams, so they start exactly as in the
    /// scenario itself.
    pub fn nominal_pilot(&self) -> Scenario {
        let mut pilot = self.clone();
        pilot.n_threats = 0;
        pilot.init.threat = None;
        pilot.faults = Default::default();
        pilot.safety = SafetyMethod::NONE;
        pilot
    }

    /// This scenario with its threats placed on the nominal `flights` of `seed` (UAV i's at
    /// index i) as explicit `[[init.threat]]` states, and `seed` as its seed: the explicit
    /// states hold for that seed only, and the file says which one. Validated, since it is
    /// written out and loaded again. Errors name the origin and the `init.threat_region` key.
    pub fn with_nominal_threats(
        &self,
        seed: u64,
        flights: &[NominalFlight],
    ) -> Result<Scenario, ScenarioError> {
        let threats =
            place_on_nominal_paths(&self.init.threat_region, self.n_threats, flights, seed)
                .map_err(|e| {
                    ScenarioError::invalid(
                        &self.origin,
                        e.key(),
                        format!("{} (seed {seed})", e.reason()),
                    )
                })?;
        let mut out = self.clone();
        out.seed = seed;
        out.init.threat = Some(
            threats
                .iter()
                .map(|t| ThreatInit {
                    pos: arr(&t.pos),
                    vel: arr(&t.vel),
                })
                .collect(),
        );
        out.validate()?;
        Ok(out)
    }
}
