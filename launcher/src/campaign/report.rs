//! The aggregate table of a campaign: one row per (value, method), printed and as JSON.
//!
//! Definitions (the issue leaves them open):
//! - success rate: runs in which every UAV arrived and none was killed or collided, with a 95%
//!   Wilson score interval over the runs;
//! - survival: UAVs neither killed by a threat nor collided, over all UAVs of all runs (UAVs
//!   still flying at the time limit survived);
//! - arrival spread (last − first arrival): median and p90 over the *successful* runs only.
//!   Spread measures the time synchronisation of a completed encirclement; the spread among
//!   the survivors of a failed run measures something else and would flatter a method that
//!   loses the late UAVs;
//! - minimum threat distance: each run's closest UAV–threat approach, median over runs;
//! - mean sim time: mean of the runs' end times (s).
//!
//! Wall-clock times never enter the table, so the same runs give the same table.

use super::plan::Plan;
use super::record::RunRecord;
use super::stats::{mean, median, quantile, wilson, Z95};
use serde::Serialize;
use std::fmt::Write as _;

/// Aggregate of one method's runs at one point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodStats {
    pub method: String,
    pub runs: u64,
    pub successes: u64,
    pub success_rate: Option<f64>,
    /// 95% Wilson interval of the success rate, `[lo, hi]`.
    pub success_ci95: [f64; 2],
    pub uavs: u64,
    pub uavs_survived: u64,
    pub survival_rate: Option<f64>,
    /// Successful runs the spread statistics are over.
    pub spread_runs: u64,
    pub arrival_spread_median_s: Option<f64>,
    pub arrival_spread_p90_s: Option<f64>,
    pub min_threat_distance_median_m: Option<f64>,
    pub mean_sim_time_s: Option<f64>,
}

/// The table rows of one point (a compare has one point, with `value = None`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointStats {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<String>,
    pub methods: Vec<MethodStats>,
}

/// Aggregates `records` (any order) of one method.
pub fn aggregate(method: &str, records: &[&RunRecord]) -> MethodStats {
    let runs = records.len() as u64;
    let successes = records.iter().filter(|r| r.success).count() as u64;
    let uavs: u64 = records.iter().map(|r| u64::from(r.n_uavs())).sum();
    let survived: u64 = records.iter().map(|r| u64::from(r.n_survived())).sum();
    let spreads: Vec<f64> = records
        .iter()
        .filter(|r| r.success)
        .filter_map(|r| r.arrival_spread_s)
        .collect();
    let threat: Vec<f64> = records
        .iter()
        .filter_map(|r| r.min_threat_distance_m)
        .collect();
    let times: Vec<f64> = records.iter().map(|r| r.end_time_s).collect();
    let (lo, hi) = wilson(successes, runs, Z95);
    let ratio = |a: u64, b: u64| (b > 0).then(|| a as f64 / b as f64);
    MethodStats {
        method: method.to_string(),
        runs,
        successes,
        success_rate: ratio(successes, runs),
        success_ci95: [lo, hi],
        uavs,
        uavs_survived: survived,
        survival_rate: ratio(survived, uavs),
        spread_runs: spreads.len() as u64,
        arrival_spread_median_s: median(&spreads),
        arrival_spread_p90_s: quantile(&spreads, 0.9),
        min_threat_distance_median_m: median(&threat),
        mean_sim_time_s: mean(&times),
    }
}

/// The table of `records` (only those that belong to `plan`), point by point, methods in
/// the plan's order. Rows are put in canonical order first, so the result does not depend on
/// the order runs finished in.
pub fn table(plan: &Plan, records: &[RunRecord]) -> Vec<PointStats> {
    let mut keyed: Vec<_> = records
        .iter()
        .filter_map(|r| {
            plan.job_of(r.value.as_deref(), r.method, r.seed)
                .map(|j| (j, r))
        })
        .collect();
    keyed.sort_by_key(|(j, _)| *j);
    plan.points
        .iter()
        .enumerate()
        .map(|(pi, p)| PointStats {
            value: p.value.clone(),
            methods: plan
                .methods
                .iter()
                .enumerate()
                .map(|(mi, m)| {
                    let rows: Vec<&RunRecord> = keyed
                        .iter()
                        .filter(|(j, _)| j.point == pi && j.method == mi)
                        .map(|(_, r)| *r)
                        .collect();
                    aggregate(m.name(), &rows)
                })
                .collect(),
        })
        .collect()
}

fn num(x: Option<f64>, prec: usize) -> String {
    x.map(|v| format!("{v:.prec$}"))
        .unwrap_or_else(|| "–".into())
}

/// The table as text, one block per point.
pub fn render(kind_key: Option<&str>, points: &[PointStats]) -> String {
    let head = [
        "method",
        "runs",
        "success [95% CI]",
        "survival",
        "spread med/p90 (s)",
        "min thr dist med (m)",
        "mean sim t (s)",
    ];
    let mut out = String::new();
    for p in points {
        if let (Some(k), Some(v)) = (kind_key, &p.value) {
            let _ = writeln!(out, "{k} = {v}");
        }
        let rows: Vec<[String; 7]> = p
            .methods
            .iter()
            .map(|m| {
                [
                    m.method.clone(),
                    m.runs.to_string(),
                    format!(
                        "{} [{:.2}, {:.2}]",
                        num(m.success_rate, 2),
                        m.success_ci95[0],
                        m.success_ci95[1]
                    ),
                    m.survival_rate
                        .map(|s| format!("{:.1}%", 100.0 * s))
                        .unwrap_or_else(|| "–".into()),
                    format!(
                        "{} / {}",
                        num(m.arrival_spread_median_s, 2),
                        num(m.arrival_spread_p90_s, 2)
                    ),
                    num(m.min_threat_distance_median_m, 1),
                    num(m.mean_sim_time_s, 1),
                ]
            })
            .collect();
        let width = |c: usize| {
            rows.iter()
                .map(|r| r[c].chars().count())
                .chain([head[c].chars().count()])
                .max()
                .unwrap_or(0)
        };
        let widths: Vec<usize> = (0..head.len()).map(width).collect();
        let line = |cells: &[String]| {
            let mut l = String::new();
            for (c, cell) in cells.iter().enumerate() {
                let pad = widths[c] - cell.chars().count();
                if c == 0 {
                    let _ = write!(l, "{cell}{}", " ".repeat(pad));
                } else {
                    let _ = write!(l, "  {}{cell}", " ".repeat(pad));
                }
            }
            l.trim_end().to_string()
        };
        let heads: Vec<String> = head.iter().map(|s| s.to_string()).collect();
        let _ = writeln!(out, "{}", line(&heads));
        let rule: Vec<String> = widths.iter().map(|&w| "-".repeat(w)).collect();
        let _ = writeln!(out, "{}", line(&rule));
        for r in &rows {
            let _ = writeln!(out, "{}", line(r));
        }
        out.push('\n');
    }
    out
}
