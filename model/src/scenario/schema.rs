//! The scenario schema: one struct per TOML table, all with `deny_unknown_fields`.

use serde::{Deserialize, Serialize};

use super::faults::Faults;
use crate::{Params, SafetyMethod};

/// A closed interval `[min, max]` (TOML: a two-element array). `min == max` pins the value;
/// `min > max` is rejected by validation.
pub type Range = [f64; 2];

/// Largest accepted `n_uavs`: every UAV is an OS process, and beyond this the run cannot fit.
pub const MAX_UAVS: usize = 10_000;
/// Largest accepted `n_targets`.
pub const MAX_TARGETS: usize = 100_000;
/// Largest accepted `n_threats`.
pub const MAX_THREATS: usize = 100_000;
/// Largest accepted number of ticks `duration / dt`.
pub const MAX_TICKS: f64 = 1.0e9;
/// Budget of one run's recording (bytes of rows, 1 TiB). A run streams its telemetry rows
/// (one per UAV per tick) and world rows (one per target and threat per tick) into the run
/// folder as it goes, so its memory is bounded and its size by the disk: `ticks · (n_uavs ·
/// |Telemetry| + (n_targets + n_threats) · |WorldRow|)` bytes of rows, about twice that as
/// CSV text. Validation rejects a scenario above it ([`Scenario::recording_bytes`]) instead
/// of letting the run fill a disk hours in.
pub const MAX_RECORDING_BYTES: f64 = 1024.0 * 1024.0 * 1024.0 * 1024.0;

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Human-readable name of the scenario.
    pub name: String,
    /// Default seed of a run (the CLI may override it); drives every random initial state.
    #[serde(default)]
    pub seed: u64,
    /// Time step dt (s). Default 0.01.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Simulated duration (s).
    pub duration: f64,
    /// Lower-layer safety method, by its name in the agent's method registry (`hawk methods`
    /// lists them; default `proposed`). A run folder's `scenario.toml` holds the method the
    /// run played.
    #[serde(default)]
    pub safety: SafetyMethod,
    /// Number of UAVs (≥ 1).
    pub n_uavs: usize,
    /// Number of targets (≥ 1).
    pub n_targets: usize,
    /// Number of threats (may be 0).
    #[serde(default)]
    pub n_threats: usize,
    /// Table 1 parameters (`[params]`), keys are the paper's symbols.
    #[serde(default)]
    pub params: Params,
    /// The referee's radii (`[outcome]`).
    #[serde(default)]
    pub outcome: Outcome,
    /// Initial states (`[init]`): generated regions and/or explicit lists.
    #[serde(default)]
    pub init: Init,
    /// Injected faults (`[faults]`); none by default.
    #[serde(default, skip_serializing_if = "is_default")]
    pub faults: Faults,
    /// Where the scenario came from (a file path, `<inline>`, ...). Not part of the file; every
    /// error names it.
    #[serde(skip)]
    pub origin: String,
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

fn default_dt() -> f64 {
    0.01
}

/// `[outcome]`: how the referee decides kills, captures and collisions. The world's referee
/// plays these radii as they are (`hawk_world::referee::Outcome` is this type).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Outcome {
    /// A live threat within this distance of a UAV kills it (m). Default 40 = D_safe,uav, the
    /// radius the safety layer (47)–(58) keeps threats out of.
    pub kill_radius: f64,
    /// A UAV within this distance of its target has captured ("arrived at") it (m). Default 20:
    /// at ≤ 400 m/s and dt = 0.01 s a UAV moves ≤ 4 m a tick, so sampling once a tick cannot
    /// skip a 20 m sphere on a pass through its centre. Validation rejects a combination where
    /// one tick's step V_uav,max·dt reaches the sphere's diameter.
    pub capture_radius: f64,
    /// Two UAVs within this distance of each other have collided (m). Default 10.
    pub collision_radius: f64,
}

impl Default for Outcome {
    fn default() -> Self {
        Outcome {
            kill_radius: 40.0,
            capture_radius: 20.0,
            collision_radius: 10.0,
        }
    }
}

/// `[init]`: each kind of vehicle is either generated from the seed inside its region or given
/// explicitly (`[[init.uav]]`, `[[init.target]]`, `[[init.threat]]`); an explicit list must have
/// exactly as many entries as the count. Generation order is targets → UAVs → threats, each
/// using the states already made (UAVs aim at the actual target centre, threats guard the
/// actual UAVs' corridors), so explicit and generated kinds mix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Init {
    /// Region of generated targets (`[init.target_region]`).
    pub target_region: TargetRegion,
    /// Region of generated UAVs (`[init.uav_region]`).
    pub uav_region: UavRegion,
    /// Region of generated threats (`[init.threat_region]`).
    pub threat_region: ThreatRegion,
    /// Explicit UAV states (`[[init.uav]]`); when present, `uav_region` is unused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uav: Option<Vec<UavInit>>,
    /// Explicit target states (`[[init.target]]`); when present, `target_region` is unused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<Vec<TargetInit>>,
    /// Explicit threat states (`[[init.threat]]`); when present, `threat_region` is unused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threat: Option<Vec<ThreatInit>>,
}

/// `[init.target_region]`: targets uniformly in a flat horizontal disc, all moving at V_tg on
/// heading χ_tg with path angle γ_tg (from `[params]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetRegion {
    /// Centre of the disc (m, z-down). Default `[0, 0, -1000]` (1 km up).
    pub centre: [f64; 3],
    /// Disc radius (m). Default 1500.
    pub radius: f64,
    /// Altitude offset from the centre (m), uniform in `[min, max]`. Default `[-200, 200]`.
    pub altitude_offset: Range,
}

impl Default for TargetRegion {
    fn default() -> Self {
        TargetRegion {
            centre: [0.0, 0.0, -1000.0],
            radius: 1500.0,
            altitude_offset: [-200.0, 200.0],
        }
    }
}

/// `[init.uav_region]`: UAVs on an arc around the target centre, level, heading for the
/// targets. Bearings (from +x toward +y, as seen from the target centre) are
/// `bearing_centre_deg + (i − (N−1)/2)·s ± bearing_jitter_deg` with
/// `s = min(bearing_spacing_deg, 360/N)`, so a large swarm wraps the full circle once instead
/// of overlapping itself. The draw is repeated (same seeded stream) until the comm graph of
/// range D_com is connected, at most `max_draws` times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UavRegion {
    /// Horizontal distance from the target centre (m). Default `[18000, 24000]`.
    pub distance: Range,
    /// Bearing of the middle of the arc (deg). Default 180 (UAVs on the −x side).
    pub bearing_centre_deg: f64,
    /// Bearing step between neighbouring UAVs (deg). Default 15.
    pub bearing_spacing_deg: f64,
    /// Uniform bearing jitter ± (deg). Default 3.
    pub bearing_jitter_deg: f64,
    /// Altitude (m, positive up). Default `[1500, 3500]`.
    pub altitude: Range,
    /// Initial speed (m/s); must lie within `[V_uav_min, V_uav_max]`. Default `[300, 380]`.
    pub speed: Range,
    /// Uniform heading error ± (deg) about the bearing to the target centre. Default 10.
    pub heading_jitter_deg: f64,
    /// Require the comm graph (range D_com) to be connected at start. Default true.
    pub require_connected: bool,
    /// How many draws to try for a connected graph before giving up. Default 100.
    pub max_draws: u32,
}

impl Default for UavRegion {
    fn default() -> Self {
        UavRegion {
            distance: [18_000.0, 24_000.0],
            bearing_centre_deg: 180.0,
            bearing_spacing_deg: 15.0,
            bearing_jitter_deg: 3.0,
            altitude: [1500.0, 3500.0],
            speed: [300.0, 380.0],
            heading_jitter_deg: 10.0,
            require_connected: true,
            max_draws: 100,
        }
    }
}

/// `[init.threat_region]`: one threat per UAV corridor (threat k guards UAV k mod N_uav), drawn
/// from the seed's threat stream. Where the corridor runs is [`Placement`]'s choice, and which
/// point of it `distance` names is [`DistanceOf`]'s; every rule draws the same numbers in the
/// same order (distance, offset radius, offset angle, speed), so for one seed and stream they
/// differ only in the geometry the numbers are applied to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThreatRegion {
    /// How far back from the corridor's end (m) lies the point [`DistanceOf`] names — the
    /// threat's start (`distance_of = "start"`) or where it meets its UAV (`"meet"`): from the
    /// predicted intercept point along the line (`centre-line`), or along the flown path before
    /// the UAV's nominal arrival (`nominal-path`). Default `[3000, 7000]`.
    pub distance: Range,
    /// Largest displacement off the corridor (m), uniform over the disc of that radius
    /// perpendicular to it. Default 100.
    pub off_line: f64,
    /// Initial speed (m/s); at most V_thr,max. Default `[150, 250]`.
    pub speed: Range,
    /// Where the corridors run. Default `centre-line`. Left out of the serialised form when it
    /// is the default, so the effective scenario (and a campaign's fingerprint) of every file
    /// written before the key existed is unchanged.
    #[serde(skip_serializing_if = "Placement::is_centre_line")]
    pub placement: Placement,
    /// Which point of the corridor lies `distance` back from its end. Default `start`; `meet`
    /// needs `placement = "nominal-path"` (the centre-line rule has no flown path to meet on).
    /// Left out of the serialised form when it is the default.
    #[serde(skip_serializing_if = "DistanceOf::is_start")]
    pub distance_of: DistanceOf,
    /// Which of the seed's threat streams the threats are drawn from. Default 0; a scenario
    /// whose threats must not repeat another scenario's for the same seed (paper-4.2 against
    /// paper-4.1, which share UAVs and targets) takes a stream of its own. Left out of the
    /// serialised form when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub stream: u64,
}

fn is_zero(x: &u64) -> bool {
    *x == 0
}

impl Default for ThreatRegion {
    fn default() -> Self {
        ThreatRegion {
            distance: [3000.0, 7000.0],
            off_line: 100.0,
            speed: [150.0, 250.0],
            placement: Placement::CentreLine,
            distance_of: DistanceOf::Start,
            stream: 0,
        }
    }
}

/// `init.threat_region.placement`: where the threat of a UAV corridor is put.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// On the straight line from the UAV to its predicted intercept point I — the target
    /// group's centre extrapolated at the targets' velocity to the time the UAV, flying
    /// straight at its initial speed, can reach it — starting `distance` back from I, flying
    /// head-on toward the UAV. Every UAV flies to its own target, ~1.2 km from the centre on
    /// median, so these threats miss the flown paths by ~350 m on median
    /// (docs/reference-figures.md) and rarely matter to a UAV that does not dodge.
    #[default]
    CentreLine,
    /// On each UAV's nominal path — its flight in the same scenario and seed with no threats
    /// and no faults — `distance` of flown arc length before its arrival, flying straight
    /// head-on so that it passes the UAV's nominal position, off it by the drawn offset, at the
    /// moment the UAV is there ([`DistanceOf`] says whether `distance` names the threat's start
    /// or that meeting point). Needs that flight first: the launcher flies it and stores the
    /// result as explicit `[[init.threat]]` states ([`Scenario::with_nominal_threats`]).
    NominalPath,
}

impl Placement {
    fn is_centre_line(&self) -> bool {
        *self == Placement::CentreLine
    }
}

/// `init.threat_region.distance_of`: which point of a threat's corridor lies `distance` back
/// from the corridor's end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DistanceOf {
    /// The threat's start. On the nominal path the threat then flies to meet the UAV farther
    /// out, where the UAV still is when the two close: it meets it before the converging swarm
    /// is inside the threat's detection sphere D_det,thr and pulls it off through the sum of
    /// (9).
    #[default]
    Start,
    /// The point where the threat meets its UAV (`nominal-path` only): the threat starts
    /// farther back, by the distance it flies until then.
    Meet,
}

impl DistanceOf {
    fn is_start(&self) -> bool {
        *self == DistanceOf::Start
    }

    /// The rule's value of the `distance_of` key (kebab-case, as serialised).
    pub fn name(self) -> &'static str {
        match self {
            DistanceOf::Start => "start",
            DistanceOf::Meet => "meet",
        }
    }
}

/// `[[init.uav]]`: one explicit UAV state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavInit {
    /// Position (m, z-down).
    pub pos: [f64; 3],
    /// Speed V (m/s), within `[V_uav_min, V_uav_max]`.
    pub speed: f64,
    /// Heading χ (deg, from +x toward +y).
    pub chi_deg: f64,
    /// Flight-path angle γ (deg, positive climbing). Default 0.
    #[serde(default)]
    pub gamma_deg: f64,
}

/// `[[init.target]]`: one explicit target state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetInit {
    /// Position (m, z-down).
    pub pos: [f64; 3],
    /// Velocity (m/s, z-down). Default: V_tg on heading χ_tg, path angle γ_tg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vel: Option<[f64; 3]>,
}

/// `[[init.threat]]`: one explicit threat state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThreatInit {
    /// Position (m, z-down).
    pub pos: [f64; 3],
    /// Velocity (m/s, z-down); its norm is at most V_thr,max.
    pub vel: [f64; 3],
}
