//! Validation: reject whatever would make the model undefined, and say why.

use super::error::ScenarioError;
use super::faults::MAX_DELAY_TICKS;
use super::generate::try_generate_uavs;
use super::schema::{
    DistanceOf, Placement, Range, Scenario, MAX_RECORDING_BYTES, MAX_TARGETS, MAX_THREATS,
    MAX_TICKS, MAX_UAVS,
};

type Res = Result<(), ScenarioError>;

/// Checks on one scenario, all naming `origin`.
struct Check<'a> {
    origin: &'a str,
}

impl Check<'_> {
    fn err(&self, key: &str, reason: impl Into<String>) -> ScenarioError {
        ScenarioError::invalid(self.origin, key, reason)
    }

    fn positive(&self, key: &str, v: f64, why: &str) -> Res {
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be > 0 (got {v}): {why}")))
        }
    }

    fn non_negative(&self, key: &str, v: f64, why: &str) -> Res {
        if v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be ≥ 0 (got {v}): {why}")))
        }
    }

    fn probability(&self, key: &str, v: f64) -> Res {
        if (0.0..=1.0).contains(&v) {
            Ok(())
        } else {
            Err(self.err(key, format!("must be a probability in [0, 1] (got {v})")))
        }
    }

    /// `[min, max]` with min ≤ max, inside `[lo, hi]`.
    fn range(&self, key: &str, r: Range, lo: f64, hi: f64, why: &str) -> Res {
        let [a, b] = r;
        if a > b {
            return Err(self.err(key, format!("inverted range [{a}, {b}]: min must be ≤ max")));
        }
        if a < lo || b > hi {
            return Err(self.err(
                key,
                format!("range [{a}, {b}] must lie within [{lo}, {hi}]: {why}"),
            ));
        }
        Ok(())
    }

    fn count(&self, key: &str, n: usize, min: usize, max: usize) -> Res {
        if n < min {
            return Err(self.err(key, format!("must be at least {min} (got {n})")));
        }
        if n > max {
            return Err(self.err(key, format!("{n} is too large to fit (at most {max})")));
        }
        Ok(())
    }

    fn list_len<T>(&self, key: &str, list: &Option<Vec<T>>, count_key: &str, n: usize) -> Res {
        match list {
            Some(l) if l.len() != n => Err(self.err(
                key,
                format!(
                    "the list has {} entries but {count_key} = {n}: an explicit list must match the count",
                    l.len()
                ),
            )),
            _ => Ok(()),
        }
    }
}

/// Finds the first non-finite float anywhere in `v` (so a new table is covered for free).
fn first_non_finite(v: &toml::Value, path: &mut String) -> bool {
    match v {
        toml::Value::Float(f) => !f.is_finite(),
        toml::Value::Table(t) => t.iter().any(|(k, child)| {
            let len = path.len();
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(k);
            let found = first_non_finite(child, path);
            if !found {
                path.truncate(len);
            }
            found
        }),
        toml::Value::Array(a) => a.iter().enumerate().any(|(i, child)| {
            let len = path.len();
            path.push_str(&format!("[{i}]"));
            let found = first_non_finite(child, path);
            if !found {
                path.truncate(len);
            }
            found
        }),
        _ => false,
    }
}

impl Scenario {
    /// Bytes of rows the run records over `duration` seconds (see
    /// [`MAX_RECORDING_BYTES`]); f64 so that absurd counts cannot overflow.
    pub fn recording_bytes(&self, duration: f64) -> f64 {
        let ticks = (duration / self.dt).ceil() + 1.0;
        let agent = std::mem::size_of::<crate::msg::Telemetry>() as f64;
        let object = std::mem::size_of::<crate::msg::WorldRow>() as f64;
        ticks * (self.n_uavs as f64 * agent + (self.n_targets + self.n_threats) as f64 * object)
    }

    /// Rejects a run over `duration` seconds whose recording exceeds [`MAX_RECORDING_BYTES`];
    /// `via` says where the duration came from when it is not the file's (e.g. a flag).
    pub fn check_memory_budget(&self, duration: f64, via: &str) -> Result<(), ScenarioError> {
        let c = Check {
            origin: &self.origin,
        };
        self.check_memory(&c, duration, via)
    }

    fn check_memory(&self, c: &Check<'_>, duration: f64, via: &str) -> Res {
        let bytes = self.recording_bytes(duration);
        if bytes <= MAX_RECORDING_BYTES {
            return Ok(());
        }
        let gib = |b: f64| b / (1024.0 * 1024.0 * 1024.0);
        Err(c.err(
            "n_uavs",
            format!(
                "the run's recording is too large: n_uavs = {}, n_targets = {} and n_threats = {} over duration = {duration} s{via} at dt = {} s ({:.0} ticks) record {:.1} GiB of rows (about twice that as CSV), over the {:.0} GiB budget of one run: lower the counts or the duration, or raise dt",
                self.n_uavs,
                self.n_targets,
                self.n_threats,
                self.dt,
                (duration / self.dt).ceil(),
                gib(bytes),
                gib(MAX_RECORDING_BYTES)
            ),
        ))
    }

    /// Rejects what would make the model undefined: non-finite numbers anywhere, non-positive
    /// dt / duration / ranges / radii / gains that divide, empty swarms, inverted `[min, max]`
    /// regions, regions outside the vehicles' performance limits, counts too large to fit, and
    /// explicit lists that do not match the counts. Generated UAVs must be able to start with a
    /// connected comm graph (when `require_connected`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let c = Check {
            origin: &self.origin,
        };
        if let Ok(v) = toml::Value::try_from(self) {
            let mut path = String::new();
            if first_non_finite(&v, &mut path) {
                return Err(c.err(&path, "must be a finite number (not nan or inf)"));
            }
        }

        // --- run ---
        c.positive("dt", self.dt, "the time step")?;
        c.positive("duration", self.duration, "the simulated time")?;
        if self.duration / self.dt > MAX_TICKS {
            return Err(c.err(
                "duration",
                format!(
                    "duration / dt = {:e} ticks is too large to fit (at most {MAX_TICKS:e})",
                    self.duration / self.dt
                ),
            ));
        }
        c.count("n_uavs", self.n_uavs, 1, MAX_UAVS)?;
        c.count("n_targets", self.n_targets, 1, MAX_TARGETS)?;
        c.count("n_threats", self.n_threats, 0, MAX_THREATS)?;
        self.check_memory(&c, self.duration, "")?;

        self.validate_params(&c)?;

        // --- outcome ---
        let o = &self.outcome;
        c.positive(
            "outcome.kill_radius",
            o.kill_radius,
            "a kill needs a sphere",
        )?;
        c.positive(
            "outcome.capture_radius",
            o.capture_radius,
            "a capture needs a sphere",
        )?;
        c.positive(
            "outcome.collision_radius",
            o.collision_radius,
            "a collision needs a sphere",
        )?;
        let step = self.params.V_uav_max * self.dt;
        if step >= 2.0 * o.capture_radius {
            return Err(c.err(
                "outcome.capture_radius",
                format!(
                    "{} m is too small for dt = {} s: a UAV at V_uav_max moves {step} m a tick and could step over the capture sphere (need V_uav_max·dt < 2·capture_radius)",
                    o.capture_radius, self.dt
                ),
            ));
        }

        self.validate_faults(&c)?;
        self.validate_init(&c)
    }

    fn validate_faults(&self, c: &Check<'_>) -> Res {
        let f = &self.faults;
        c.probability("faults.drop_probability", f.drop_probability)?;
        if let Some(ge) = &f.gilbert_elliott {
            let key = "faults.gilbert_elliott";
            c.probability(&format!("{key}.p_good_to_bad"), ge.p_good_to_bad)?;
            c.probability(&format!("{key}.p_bad_to_good"), ge.p_bad_to_good)?;
            c.probability(&format!("{key}.loss_good"), ge.loss_good)?;
            c.probability(&format!("{key}.loss_bad"), ge.loss_bad)?;
            if ge.p_bad_to_good == 0.0 && ge.p_good_to_bad > 0.0 {
                return Err(c.err(
                    &format!("{key}.p_bad_to_good"),
                    "must be > 0 when p_good_to_bad > 0: a chain with no way back from the bad state ends every link in it for good",
                ));
            }
        }
        let (lo, hi) = f.delay_ticks.bounds();
        if lo > hi {
            return Err(c.err(
                "faults.delay_ticks",
                format!("inverted range [{lo}, {hi}]: min must be ≤ max"),
            ));
        }
        if hi > MAX_DELAY_TICKS {
            return Err(c.err(
                "faults.delay_ticks",
                format!("{hi} ticks is too large (at most {MAX_DELAY_TICKS}): every transport keeps max_delay + 2 messages per sender"),
            ));
        }
        let agent = |key: &str, a: u32| -> Res {
            if (a as usize) < self.n_uavs {
                Ok(())
            } else {
                Err(c.err(
                    key,
                    format!(
                        "agent {a} does not exist (n_uavs = {}, ids 0..{})",
                        self.n_uavs, self.n_uavs
                    ),
                ))
            }
        };
        for (i, k) in f.kill.iter().enumerate() {
            agent(&format!("faults.kill[{i}].agent"), k.agent)?;
            c.non_negative(&format!("faults.kill[{i}].at_s"), k.at_s, "a sim time")?;
            if f.kill[..i].iter().any(|e| e.agent == k.agent) {
                return Err(c.err(
                    &format!("faults.kill[{i}].agent"),
                    format!("agent {} is killed twice", k.agent),
                ));
            }
        }
        for (i, s) in f.stall.iter().enumerate() {
            agent(&format!("faults.stall[{i}].agent"), s.agent)?;
            c.non_negative(&format!("faults.stall[{i}].from_s"), s.from_s, "a sim time")?;
            c.positive(
                &format!("faults.stall[{i}].duration_s"),
                s.duration_s,
                "a stall lasts some time",
            )?;
        }
        Ok(())
    }

    fn validate_params(&self, c: &Check<'_>) -> Res {
        let p = &self.params;
        c.positive(
            "params.V_uav_min",
            p.V_uav_min,
            "(1) divides by the speed V",
        )?;
        if p.V_uav_min >= p.V_uav_max {
            return Err(c.err(
                "params.V_uav_min",
                format!(
                    "V_uav_min = {} must be < V_uav_max = {}",
                    p.V_uav_min, p.V_uav_max
                ),
            ));
        }
        c.positive(
            "params.a_uav_max",
            p.a_uav_max,
            "the bound on ‖u‖ must leave some control",
        )?;
        c.positive("params.D_com", p.D_com, "a communication range (6)")?;
        c.positive("params.D_det_uav", p.D_det_uav, "a detection range")?;
        c.positive(
            "params.D_safe_uav",
            p.D_safe_uav,
            "the danger radius (47) divides by D_s",
        )?;
        c.non_negative(
            "params.D_bound",
            p.D_bound,
            "a boundary-layer thickness (22)",
        )?;
        c.positive("params.D_nei", p.D_nei, "a neighbourhood radius (26)–(28)")?;
        c.positive("params.K_bid", p.K_bid, "the score constant of (23)")?;
        c.non_negative("params.k_pn", p.k_pn, "a gain of (39)")?;
        c.non_negative("params.k_pp", p.k_pp, "a gain of (39)")?;
        c.positive("params.kappa", p.kappa, "the class-K gain of the CBF (57)")?;
        if !(0.0..=1.0).contains(&p.d) {
            return Err(c.err(
                "params.d",
                format!("d = {} must be in [0, 1]: for d > 1 the danger radius ρ = D_s·(‖p_r‖/D_s)^d of (47) exceeds the distance itself and the collision cone is undefined everywhere", p.d),
            ));
        }
        c.positive(
            "params.tau",
            p.tau,
            "the time constant of the low-pass filter (44) divides",
        )?;
        c.positive("params.V_thr_max", p.V_thr_max, "a threat speed bound")?;
        c.non_negative("params.a_thr_max", p.a_thr_max, "an acceleration bound")?;
        c.positive("params.D_det_thr", p.D_det_thr, "a detection range (10)")?;
        c.positive(
            "params.D_avoid_thr",
            p.D_avoid_thr,
            "an avoidance range (11)–(12)",
        )?;
        c.non_negative("params.K_ap", p.K_ap, "a gain of (10)")?;
        c.non_negative("params.K_av", p.K_av, "a gain of (10)")?;
        c.non_negative("params.K_sp", p.K_sp, "a gain of (12)")?;
        c.non_negative("params.V_tg", p.V_tg, "a speed")?;
        if p.V_tg >= p.V_uav_min {
            return Err(c.err(
                "params.V_tg",
                format!("V_tg = {} must be < V_uav_min = {}: otherwise a UAV may never close on its target and t_go (40) is undefined", p.V_tg, p.V_uav_min),
            ));
        }
        c.positive("params.g", p.g, "the loads (5) divide by g")?;
        c.positive(
            "params.D_apf",
            p.D_apf,
            "the APF gain is set by the range where its repulsion reaches a_uav_max",
        )?;
        c.positive("params.R_apf", p.R_apf, "the APF's influence radius")?;
        if p.D_apf >= p.R_apf {
            return Err(c.err(
                "params.D_apf",
                format!("D_apf = {} must be < R_apf = {}: R_apf is the APF's influence radius and its repulsion is 0 there", p.D_apf, p.R_apf),
            ));
        }
        c.positive(
            "params.D_s_thr",
            p.D_s_thr,
            "the danger range of the threat constraints (47)",
        )?;
        c.positive(
            "params.kappa_dcbf",
            p.kappa_dcbf,
            "the class-K gain of the distance CBF",
        )?;
        c.positive("params.T_h", p.T_h, "the horizon of vo-cbf-horizon")
    }

    fn validate_init(&self, c: &Check<'_>) -> Res {
        let p = &self.params;
        let init = &self.init;
        c.list_len("init.uav", &init.uav, "n_uavs", self.n_uavs)?;
        c.list_len("init.target", &init.target, "n_targets", self.n_targets)?;
        c.list_len("init.threat", &init.threat, "n_threats", self.n_threats)?;

        if init.target.is_none() {
            let t = &init.target_region;
            c.positive("init.target_region.radius", t.radius, "the disc of targets")?;
            c.range(
                "init.target_region.altitude_offset",
                t.altitude_offset,
                f64::NEG_INFINITY,
                f64::INFINITY,
                "",
            )?;
        }
        if let Some(list) = &init.uav {
            for (i, u) in list.iter().enumerate() {
                if u.speed < p.V_uav_min || u.speed > p.V_uav_max {
                    return Err(c.err(
                        &format!("init.uav[{i}].speed"),
                        format!(
                            "{} m/s is outside [V_uav_min, V_uav_max] = [{}, {}]",
                            u.speed, p.V_uav_min, p.V_uav_max
                        ),
                    ));
                }
            }
        } else {
            let u = &init.uav_region;
            c.range(
                "init.uav_region.distance",
                u.distance,
                f64::MIN_POSITIVE,
                f64::INFINITY,
                "a distance from the target centre must be > 0",
            )?;
            c.non_negative(
                "init.uav_region.bearing_spacing_deg",
                u.bearing_spacing_deg,
                "an angle step",
            )?;
            c.non_negative(
                "init.uav_region.bearing_jitter_deg",
                u.bearing_jitter_deg,
                "a ± jitter",
            )?;
            c.range(
                "init.uav_region.altitude",
                u.altitude,
                0.0,
                f64::INFINITY,
                "a UAV must start above the ground (altitude ≥ 0)",
            )?;
            c.range(
                "init.uav_region.speed",
                u.speed,
                p.V_uav_min,
                p.V_uav_max,
                "initial speeds must respect [V_uav_min, V_uav_max]",
            )?;
            c.non_negative(
                "init.uav_region.heading_jitter_deg",
                u.heading_jitter_deg,
                "a ± jitter",
            )?;
            if u.max_draws == 0 {
                return Err(c.err("init.uav_region.max_draws", "must be at least 1"));
            }
        }
        if let Some(list) = &init.threat {
            for (i, t) in list.iter().enumerate() {
                let v = crate::frame::v3(t.vel).norm();
                if v > p.V_thr_max {
                    return Err(c.err(
                        &format!("init.threat[{i}].vel"),
                        format!("speed {v} m/s exceeds V_thr_max = {}", p.V_thr_max),
                    ));
                }
            }
        } else if self.n_threats > 0 {
            let t = &init.threat_region;
            c.range(
                "init.threat_region.distance",
                t.distance,
                0.0,
                f64::INFINITY,
                "a distance must be ≥ 0",
            )?;
            c.non_negative(
                "init.threat_region.off_line",
                t.off_line,
                "a distance off the corridor",
            )?;
            c.range(
                "init.threat_region.speed",
                t.speed,
                0.0,
                p.V_thr_max,
                "initial threat speeds must be within [0, V_thr_max]",
            )?;
            if t.distance_of == DistanceOf::Meet && t.placement != Placement::NominalPath {
                return Err(c.err(
                    "init.threat_region.distance_of",
                    "distance_of = \"meet\" needs placement = \"nominal-path\": the centre-line rule has no flown path to meet the UAV on, and puts the threat's start `distance` back from the intercept point",
                ));
            }
            if init.uav.is_none() && t.distance[1] >= init.uav_region.distance[0] {
                return Err(c.err(
                    "init.threat_region.distance",
                    format!(
                        "threats up to {} m out would start beyond the nearest UAVs ({} m): they must stand between the UAVs and the targets",
                        t.distance[1], init.uav_region.distance[0]
                    ),
                ));
            }
        }

        if init.uav.is_none() && init.uav_region.require_connected {
            if let Err(draws) = try_generate_uavs(self, self.seed) {
                return Err(c.err(
                    "init.uav_region",
                    format!(
                        "no connected comm graph (D_com = {} m) in {draws} draws with seed {}: bring the UAVs closer (distance, bearing_spacing_deg), raise params.D_com, or set require_connected = false",
                        p.D_com, self.seed
                    ),
                ));
            }
        }
        Ok(())
    }
}
