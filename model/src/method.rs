//! The safety layer a scenario runs: the paper's method or one of its baselines.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which lower-layer safety filter the agents run (paper §3.3 and §4.2's comparison).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SafetyMethod {
    /// The paper's velocity-obstacle CBF with the threat's worst-case acceleration as its
    /// printed (54) prices it, ρ·a_thr,max: the worst case on the boundary h = 0 (47)–(58).
    #[default]
    Proposed,
    /// No safety layer: u = u_nom.
    None,
    /// Artificial potential field avoidance (baseline).
    Apf,
    /// Traditional distance CBF h = ‖p_r‖² − ρ², threat behaviour ignored (baseline).
    DistanceCbf,
    /// Ablation: the VO-CBF without the threat-acceleration term.
    VoCbfNothreat,
    /// The other reading of (48)'s worst case: a_thr,max‖L_g h^th‖ subtracted at every state,
    /// not only on the boundary (equal to `proposed` at h = 0, larger inside the safe set).
    VoCbfRobust,
    /// Beyond the paper: the VO-CBF whose threat-acceleration term counts a threat only while
    /// it could reach the danger zone within the horizon T_h.
    VoCbfHorizon,
    /// Beyond the paper: `vo-cbf-horizon`'s constraint against the nearest threat and every
    /// other threat that can reach the danger zone within T_h, in one exact QP, kept by
    /// imminence.
    VoCbfMulti,
}

impl SafetyMethod {
    /// Every method, the paper's first. [`FromStr`] accepts exactly their
    /// [`name`](SafetyMethod::name)s.
    pub const ALL: [SafetyMethod; 8] = [
        SafetyMethod::Proposed,
        SafetyMethod::None,
        SafetyMethod::Apf,
        SafetyMethod::DistanceCbf,
        SafetyMethod::VoCbfNothreat,
        SafetyMethod::VoCbfRobust,
        SafetyMethod::VoCbfHorizon,
        SafetyMethod::VoCbfMulti,
    ];

    /// The method's name in a scenario's `safety` key and for `--safety` (kebab-case, as
    /// serialised).
    pub fn name(self) -> &'static str {
        match self {
            SafetyMethod::Proposed => "proposed",
            SafetyMethod::None => "none",
            SafetyMethod::Apf => "apf",
            SafetyMethod::DistanceCbf => "distance-cbf",
            SafetyMethod::VoCbfNothreat => "vo-cbf-nothreat",
            SafetyMethod::VoCbfRobust => "vo-cbf-robust",
            SafetyMethod::VoCbfHorizon => "vo-cbf-horizon",
            SafetyMethod::VoCbfMulti => "vo-cbf-multi",
        }
    }
}

impl fmt::Display for SafetyMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SafetyMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SafetyMethod::ALL
            .iter()
            .copied()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = SafetyMethod::ALL.iter().map(|m| m.name()).collect();
                format!(
                    "unknown safety method `{s}` (expected one of: {})",
                    names.join(", ")
                )
            })
    }
}
