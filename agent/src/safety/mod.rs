//! Lower layer: the safety filter (paper §3.3) and the baselines of §4.2.
