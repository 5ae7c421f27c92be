//! The parameters of Table 1, typed, with Table 1's values as defaults.
//!
//! TOML keys are the paper's symbols (e.g. `D_com`, `a_uav_max`, `K_ap`) so a scenario reads
//! like the table. Units: metres, seconds, radians unless the key says `_deg`.
//! Keys marked *extension* are not in the paper; each says why it exists.

use serde::{Deserialize, Serialize};

/// The parameters of the paper's Table 1 (UAV performance, allocation, pursuit, threat and
/// target values) plus hawk's *extensions*, with Table 1's values as [`Default`].
///
/// A scenario's `[params]` table deserialises into it; its keys are the field names, which are
/// the paper's symbols (hence `non_snake_case`). Unknown keys are errors.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    // --- UAV performance ---
    /// Maximum UAV speed V_uav,max (m/s). Table 1: 400.
    pub V_uav_max: f64,
    /// *Extension*: stall speed V_min (m/s). (1) divides by V, so a lower bound is needed
    /// (docs/errata.md, (1)). Default 150.
    pub V_uav_min: f64,
    /// Maximum UAV acceleration a_uav,max (m/s²), bound on ‖u‖. Table 1: 30.
    pub a_uav_max: f64,
    /// Communication range D_com (m), eq. (6) (Table 1's D_com,uav). Table 1: 10000.
    pub D_com: f64,
    /// UAV detection range D_det,uav (m): threats farther away are not observed. Table 1: 4000.
    pub D_det_uav: f64,
    /// UAV safety range D_safe,uav = D_s (m) of the danger zone (47). Table 1: 40.
    pub D_safe_uav: f64,

    // --- allocation ---
    /// Boundary-layer thickness D_bound (m) of the task sphere (22). Table 1: 500.
    pub D_bound: f64,
    /// Radius D_nei (m) that defines a target's neighbours (26)–(28). Table 1: 1600.
    pub D_nei: f64,
    /// Score constant K_B of (23) (Table 1's K_Bid). Table 1: 1.
    pub K_bid: f64,

    // --- pursuit and time sync ---
    /// PN gain constant k_pn of (39). Table 1: 5.
    pub k_pn: f64,
    /// PP gain constant k_pp of (39). Table 1: 5.
    pub k_pp: f64,
    /// CBF class-K gain κ of (57). Table 1: 0.25.
    pub kappa: f64,
    /// Exponent d of the adaptive danger radius ρ = ‖p_r‖^d / D_s^(d−1) (47). Table 1: 0.5.
    pub d: f64,
    /// Time constant τ (s) of the time-sync low-pass filter (44). Table 1: 0.5.
    pub tau: f64,

    // --- threat performance ---
    /// Maximum threat speed V_thr,max (m/s). Table 1: 350.
    pub V_thr_max: f64,
    /// Maximum threat acceleration a_thr,max (m/s²). Table 1: 20.
    pub a_thr_max: f64,
    /// Threat detection range D_det,thr (m), eq. (10). Table 1: 6000.
    pub D_det_thr: f64,
    /// Threat avoidance range D_avoid,thr = D_safe,th (m), eqs. (11)–(12). Table 1: 1000.
    pub D_avoid_thr: f64,
    /// Attack gain K_ap of (10) (Table 1's K_ap,thr), weighting the line of sight in (9).
    /// Table 1: 10.
    pub K_ap: f64,
    /// Attack gain K_av of (10) (Table 1's K_av,thr), weighting the relative velocity in (9).
    /// Table 1: 8.
    pub K_av: f64,
    /// Avoidance gain K_sp of (12) (Table 1's K_sp,thr). Table 1: 5.
    pub K_sp: f64,

    // --- targets ---
    /// Target speed V_tg (m/s). Table 1: 10.
    pub V_tg: f64,
    /// Target path angle γ_tg (degrees). Table 1: 0.
    pub gamma_tg_deg: f64,
    /// Target heading χ_tg (degrees). Table 1: −45.
    pub chi_tg_deg: f64,

    /// Gravity g (m/s²). Eq. (1): 9.8.
    pub g: f64,

    // --- safety-layer extensions (not in the paper) ---
    /// *Extension*: the danger range D_s (m) of the threat constraints (47), apart from the
    /// UAV–UAV one (`D_safe_uav`). The paper has one D_s for both; a threat kills within
    /// `outcome.kill_radius`, and a barrier h ≥ 0 on exactly that radius leaves nothing for the
    /// one tick in which the state is not checked: at V_uav,max + V_thr,max = 750 m/s and
    /// dt = 0.01 s the pair closes 7.5 m a tick. Default 50 = the default kill radius 40 plus
    /// a 10 m margin, more than one tick of the fastest closing speed (docs/errata.md, (47)).
    pub D_s_thr: f64,
    /// *Extension*: the `apf` baseline's gain, as the distance D_apf (m) at which the
    /// repulsion of one threat alone reaches a_uav,max (the paper gives no gain). Default 250;
    /// the reference implementation of docs/reference-figures.md used 100 (`safety::apf`).
    pub D_apf: f64,
    /// *Extension*: the `apf` baseline's influence radius R_apf (m): threats farther away do
    /// not repel (the paper gives none). Its own parameter, so the baseline can be tuned
    /// without touching the threats' own avoidance range D_avoid_thr of (11). Default 1000.
    pub R_apf: f64,
    /// *Extension*: the class-K gain κ of the `distance-cbf` baseline's high-order barrier
    /// (`safety::distance_cbf`), its own so that the baseline can be tuned without changing
    /// the VO-CBF's and the peer layer's `kappa`. Default 0.25 (Table 1's κ).
    pub kappa_dcbf: f64,
    /// *Extension*: horizon T_h (s) of `vo-cbf-horizon`: the worst-case threat term counts a
    /// threat only while it could reach the danger zone within T_h (`safety::horizon`).
    /// Default 10.
    pub T_h: f64,
    /// *Extension*: which peer the UAV–UAV layer enforces (the paper gives no law;
    /// `safety::uav_conflict`). Default `horizon`.
    pub peer_rule: PeerRule,
    /// *Extension*, an experiment knob: once the anchor auction has converged locally and a
    /// target is chosen, keep that target for the rest of the run (no re-selection after
    /// anchor re-openings or hysteresis switches). Default false: the online allocation
    /// re-plans as the paper's "online" suggests (`hawk_agent::decide`). Measured harmful
    /// (RESULTS.md §6): local convergence holds after ~0.02 s, before the auction has settled,
    /// and the frozen choices duplicate.
    pub freeze_selection: bool,
}

/// *Extension*: the peer the UAV–UAV layer enforces, of the peers heard this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PeerRule {
    /// The lowest ψ_peer at the command among every peer heard within D_com: in the
    /// synchronised final approach some conflict is always predicted for around or after
    /// arrival, and it steers.
    LowestPsi,
    /// The nearest peer within D_det,uav, like the nearest threat of (56).
    Nearest,
    /// The lowest ψ_peer among the peers within D_det,uav whose closest approach at constant
    /// velocities comes before the own arrival (0 ≤ t_cpa ≤ t_go + 1 s): a conflict that cannot
    /// happen before arrival does not steer.
    #[default]
    Horizon,
}

impl PeerRule {
    /// The rule's value of the `peer_rule` key (kebab-case, as serialised).
    pub fn name(self) -> &'static str {
        match self {
            PeerRule::LowestPsi => "lowest-psi",
            PeerRule::Nearest => "nearest",
            PeerRule::Horizon => "horizon",
        }
    }
}

impl Default for Params {
    fn default() -> Self {
        Params {
            V_uav_max: 400.0,
            V_uav_min: 150.0,
            a_uav_max: 30.0,
            D_com: 10_000.0,
            D_det_uav: 4_000.0,
            D_safe_uav: 40.0,
            D_bound: 500.0,
            D_nei: 1_600.0,
            K_bid: 1.0,
            k_pn: 5.0,
            k_pp: 5.0,
            kappa: 0.25,
            d: 0.5,
            tau: 0.5,
            V_thr_max: 350.0,
            a_thr_max: 20.0,
            D_det_thr: 6_000.0,
            D_avoid_thr: 1_000.0,
            K_ap: 10.0,
            K_av: 8.0,
            K_sp: 5.0,
            V_tg: 10.0,
            gamma_tg_deg: 0.0,
            chi_tg_deg: -45.0,
            g: crate::frame::G,
            D_s_thr: 50.0,
            D_apf: 250.0,
            R_apf: 1_000.0,
            kappa_dcbf: 0.25,
            T_h: 10.0,
            peer_rule: PeerRule::Horizon,
            freeze_selection: false,
        }
    }
}
