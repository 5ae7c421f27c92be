//! The aggregate table of a campaign: one row per (value, method), printed and as JSON.
//!
//! Definitions:
//! - success rate: runs in which every UAV arrived and none was killed or collided, with a 95%
//!   Wilson score interval over the runs;
//! - survival: UAVs neither killed by a threat nor collided, over all UAVs of all runs (UAVs
//!   still flying at the time limit survived);
//! - arrival spread (last − first arrival): median and p90 over the *successful* runs only.
//!   Spread measures the time synchronisation of a completed encirclement; the spread among
//!   the survivors of a failed run measures something else and would flatter a method that
//!   loses the late UAVs;
//! - minimum threat distance: each run's closest UAV–threat approach, median over runs;
//! - mean sim time: mean of the runs' end times (s);
//! - failure causes ([`FailureCause`]): for each cause, the runs with at least one UAV of
//!   that cause, and the UAVs of that cause over all runs. A run can have several causes, so
//!   the runs of the causes add up to the failed runs or more;
//! - churn: anchor changes and target switches per run (summed over its UAVs), mean over
//!   all runs (see [`super::churn`]);
//! - paired test: every method against `proposed` on the same seeds, McNemar's exact
//!   two-sided p-value over the seeds where exactly one of the two succeeded ([`Paired`]).
//!   The outcomes of a seed are paired (every method meets the same UAVs, targets and
//!   threats), so this is the comparison; overlapping Wilson intervals understate it.
//!
//! Wall-clock times never enter the table, so the same runs give the same table.

use super::plan::Plan;
use super::record::RunRecord;
use super::stats::{mcnemar_exact, mean, median, quantile, wilson, Z95};
use hawk_model::SafetyMethod;
use hawk_world::referee::FailureCause;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One failure cause over a method's runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CauseCount {
    /// Runs with at least one UAV of this cause.
    pub runs: u64,
    /// UAVs of this cause, over all runs.
    pub uavs: u64,
}

/// The failure causes of a method's runs; in the JSON an object keyed by cause name.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ByCause {
    /// `killed`: UAVs killed by a threat.
    pub killed: CauseCount,
    /// `collided`: UAVs that collided with another UAV.
    pub collided: CauseCount,
    /// `missed`: UAVs alive but never arrived (still flying at the end, or lost).
    pub missed: CauseCount,
    /// `duplicate`: UAVs that arrived at a target another UAV also arrived at.
    pub duplicate: CauseCount,
}

impl ByCause {
    /// The count of cause `c`.
    pub fn get(&self, c: FailureCause) -> CauseCount {
        match c {
            FailureCause::Killed => self.killed,
            FailureCause::Collided => self.collided,
            FailureCause::Missed => self.missed,
            FailureCause::Duplicate => self.duplicate,
        }
    }

    fn get_mut(&mut self, c: FailureCause) -> &mut CauseCount {
        match c {
            FailureCause::Killed => &mut self.killed,
            FailureCause::Collided => &mut self.collided,
            FailureCause::Missed => &mut self.missed,
            FailureCause::Duplicate => &mut self.duplicate,
        }
    }

    /// Counts the causes of `records`.
    pub fn of<'a>(records: impl IntoIterator<Item = &'a RunRecord>) -> ByCause {
        let mut out = ByCause::default();
        for r in records {
            let f = r.failures();
            for c in FailureCause::ALL {
                let n = u64::from(f.count(c));
                let slot = out.get_mut(c);
                slot.runs += u64::from(n > 0);
                slot.uavs += n;
            }
        }
        out
    }
}

/// Aggregate of one method's runs at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodStats {
    /// The method's name (`--methods`).
    pub method: String,
    /// Runs aggregated.
    pub runs: u64,
    /// Runs whose mission succeeded.
    pub successes: u64,
    /// `successes / runs`; `null` without runs.
    pub success_rate: Option<f64>,
    /// 95% Wilson interval of the success rate, `[lo, hi]`.
    pub success_ci95: [f64; 2],
    /// UAVs over all runs.
    pub uavs: u64,
    /// UAVs neither killed nor collided (arrived, flying or lost), over all runs.
    pub uavs_survived: u64,
    /// `uavs_survived / uavs`; `null` without UAVs.
    pub survival_rate: Option<f64>,
    /// Successful runs the spread statistics are over.
    pub spread_runs: u64,
    /// Median arrival spread (last − first arrival) of the successful runs (s).
    pub arrival_spread_median_s: Option<f64>,
    /// Its 90th percentile (s).
    pub arrival_spread_p90_s: Option<f64>,
    /// Median over the runs of the closest any UAV came to any threat (m); `null` without
    /// threats.
    pub min_threat_distance_median_m: Option<f64>,
    /// Mean sim time at the end of the runs (s).
    pub mean_sim_time_s: Option<f64>,
    /// Runs that failed (`runs − successes`).
    pub failed_runs: u64,
    /// Why they failed, runs and UAVs per cause.
    pub failures: ByCause,
    /// Anchor changes per run, summed over its UAVs: mean over the runs.
    pub mean_anchor_changes: Option<f64>,
    /// Target switches per run, summed over its UAVs: mean over the runs.
    pub mean_target_switches: Option<f64>,
    /// McNemar's exact test of this method's successes against `proposed`'s on the same
    /// seeds; absent for `proposed` itself and when the campaign does not run it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paired: Option<Paired>,
}

/// One method's outcomes against another's, paired by seed ([`mcnemar_exact`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    /// The method compared against.
    pub against: String,
    /// Seeds both methods finished.
    pub pairs: u64,
    /// Seeds on which only this method succeeded.
    pub only_this: u64,
    /// Seeds on which only the other succeeded.
    pub only_other: u64,
    /// McNemar's exact two-sided p-value.
    pub p: f64,
}

/// `records` (of one method) against `other`'s, seed by seed.
pub fn paired(against: &str, records: &[&RunRecord], other: &[&RunRecord]) -> Paired {
    let theirs: std::collections::BTreeMap<u64, bool> =
        other.iter().map(|r| (r.seed, r.success)).collect();
    let (mut pairs, mut only_this, mut only_other) = (0, 0, 0);
    for r in records {
        if let Some(&s) = theirs.get(&r.seed) {
            pairs += 1;
            only_this += u64::from(r.success && !s);
            only_other += u64::from(!r.success && s);
        }
    }
    Paired {
        against: against.to_string(),
        pairs,
        only_this,
        only_other,
        p: mcnemar_exact(only_this, only_other),
    }
}

/// The table rows of one point (a compare has one point, with `value = None`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointStats {
    /// The swept value as given; absent in a compare.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<String>,
    /// One entry per method, in `--methods` order.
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
    let anchors: Vec<f64> = records.iter().map(|r| r.anchor_changes as f64).collect();
    let targets: Vec<f64> = records.iter().map(|r| r.target_switches as f64).collect();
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
        failed_runs: runs - successes,
        failures: ByCause::of(records.iter().copied()),
        mean_anchor_changes: mean(&anchors),
        mean_target_switches: mean(&targets),
        paired: None,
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
            methods: {
                let rows_of = |mi: usize| -> Vec<&RunRecord> {
                    keyed
                        .iter()
                        .filter(|(j, _)| j.point == pi && j.method == mi)
                        .map(|(_, r)| *r)
                        .collect()
                };
                let base = plan
                    .methods
                    .iter()
                    .position(|&m| m == SafetyMethod::PROPOSED)
                    .map(|bi| (bi, rows_of(bi)));
                plan.methods
                    .iter()
                    .enumerate()
                    .map(|(mi, m)| {
                        let rows = rows_of(mi);
                        let mut stats = aggregate(m.name(), &rows);
                        if let Some((bi, base_rows)) = &base {
                            if *bi != mi {
                                stats.paired =
                                    Some(paired(SafetyMethod::PROPOSED.name(), &rows, base_rows));
                            }
                        }
                        stats
                    })
                    .collect()
            },
        })
        .collect()
}

fn num(x: Option<f64>, prec: usize) -> String {
    x.map(|v| format!("{v:.prec$}"))
        .unwrap_or_else(|| "–".into())
}

/// The table as CSV, one row per (value, method): what [`render`] prints, for pandas. The
/// `value` column only in a sweep; empty cells where a number is undefined (no runs, no
/// pairing).
pub fn table_csv(points: &[PointStats], sweep: bool) -> String {
    let mut head: Vec<String> = Vec::new();
    if sweep {
        head.push("value".into());
    }
    head.extend(
        [
            "method",
            "runs",
            "successes",
            "success_rate",
            "success_ci95_lo",
            "success_ci95_hi",
            "survival_rate",
            "min_threat_distance_median_m",
        ]
        .map(String::from),
    );
    for c in FailureCause::ALL {
        head.push(format!("{}_runs", c.name()));
        head.push(format!("{}_uavs", c.name()));
    }
    head.extend(["paired_against", "only_this", "only_other", "mcnemar_p"].map(String::from));
    let opt = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    let mut out = head.join(",") + "\n";
    for p in points {
        for m in &p.methods {
            let mut row: Vec<String> = Vec::new();
            if sweep {
                row.push(super::record::quote(p.value.as_deref().unwrap_or("")));
            }
            row.extend([
                m.method.clone(),
                m.runs.to_string(),
                m.successes.to_string(),
                opt(m.success_rate),
                m.success_ci95[0].to_string(),
                m.success_ci95[1].to_string(),
                opt(m.survival_rate),
                opt(m.min_threat_distance_median_m),
            ]);
            for c in FailureCause::ALL {
                let n = m.failures.get(c);
                row.push(n.runs.to_string());
                row.push(n.uavs.to_string());
            }
            match &m.paired {
                Some(q) => row.extend([
                    q.against.clone(),
                    q.only_this.to_string(),
                    q.only_other.to_string(),
                    q.p.to_string(),
                ]),
                None => row.extend([String::new(), String::new(), String::new(), String::new()]),
            }
            out += &(row.join(",") + "\n");
        }
    }
    out
}

/// A p-value in a table cell: three significant digits, or `< 1e-6`.
pub fn p_value(p: f64) -> String {
    if p < 1e-6 {
        "< 1e-6".into()
    } else if p >= 0.01 {
        format!("{p:.3}")
    } else {
        format!("{p:.2e}")
    }
}

/// `cells` as aligned columns under `head` and a rule: the first column left-aligned, the
/// others right-aligned; each line ends in a newline.
fn grid(head: &[&str], rows: &[Vec<String>]) -> String {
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
        l.trim_end().to_string() + "\n"
    };
    let mut out = line(&head.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    out += &line(&widths.iter().map(|&w| "-".repeat(w)).collect::<Vec<_>>());
    for r in rows {
        out += &line(r);
    }
    out
}

/// What the failure-cause cells of [`render`] mean (printed under the second table).
pub const CAUSES_NOTE: &str = "causes: runs with at least one such UAV (UAVs over all runs); a run may have several. churn: per run, summed over its UAVs.";

/// The table as text, one block per point: the outcome table, then the failure causes and
/// the churn.
pub fn render(kind_key: Option<&str>, points: &[PointStats]) -> String {
    let head = [
        "method",
        "runs",
        "success [95% CI]",
        "survival",
        "spread med/p90 (s)",
        "min thr dist med (m)",
        "mean sim t (s)",
        "vs proposed: +/− (McNemar p)",
    ];
    let mut causes_head = vec!["method", "failed"];
    causes_head.extend(FailureCause::ALL.iter().map(|c| c.name()));
    causes_head.extend(["anchor changes", "target switches"]);
    let mut out = String::new();
    for p in points {
        if let (Some(k), Some(v)) = (kind_key, &p.value) {
            let _ = writeln!(out, "{k} = {v}");
        }
        let rows: Vec<Vec<String>> = p
            .methods
            .iter()
            .map(|m| {
                vec![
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
                    m.paired
                        .as_ref()
                        .map(|q| format!("+{} / −{} ({})", q.only_this, q.only_other, p_value(q.p)))
                        .unwrap_or_else(|| "–".into()),
                ]
            })
            .collect();
        out += &grid(&head, &rows);
        out.push('\n');
        let rows: Vec<Vec<String>> = p
            .methods
            .iter()
            .map(|m| {
                let mut row = vec![m.method.clone(), m.failed_runs.to_string()];
                row.extend(FailureCause::ALL.iter().map(|&c| {
                    let n = m.failures.get(c);
                    format!("{} ({})", n.runs, n.uavs)
                }));
                row.push(num(m.mean_anchor_changes, 2));
                row.push(num(m.mean_target_switches, 2));
                row
            })
            .collect();
        out += &grid(&causes_head, &rows);
        let _ = writeln!(out, "{CAUSES_NOTE}");
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use hawk_model::SafetyMethod;

    fn record(seed: u64, killed: u32, missed: u32, duplicate: u32, churn: (u64, u64)) -> RunRecord {
        let (n_killed, n_flying) = (killed, missed);
        let n_arrived = 4 - killed - missed;
        let success = killed + missed + duplicate == 0;
        RunRecord {
            value: None,
            method: SafetyMethod::PROPOSED,
            seed,
            success,
            n_arrived,
            n_killed,
            n_collided: 0,
            n_missed: missed,
            n_duplicate: duplicate,
            n_flying,
            n_lost: 0,
            anchor_changes: churn.0,
            target_switches: churn.1,
            arrival_spread_s: (n_arrived > 0).then_some(1.0),
            min_threat_distance_m: Some(50.0),
            end_time_s: 100.0,
            wall_s: 0.0,
        }
    }

    #[test]
    fn causes_count_runs_and_uavs_separately() {
        let rs = [
            record(1, 0, 0, 0, (0, 1)),
            record(2, 2, 1, 0, (2, 3)),
            record(3, 1, 0, 2, (1, 0)),
            record(4, 0, 3, 0, (5, 8)),
        ];
        let m = aggregate("proposed", &rs.iter().collect::<Vec<_>>());
        assert_eq!((m.runs, m.successes, m.failed_runs), (4, 1, 3));
        let k = m.failures.get(FailureCause::Killed);
        let mi = m.failures.get(FailureCause::Missed);
        let d = m.failures.get(FailureCause::Duplicate);
        assert_eq!((k.runs, k.uavs), (2, 3));
        assert_eq!((mi.runs, mi.uavs), (2, 4));
        assert_eq!((d.runs, d.uavs), (1, 2));
        assert_eq!(m.failures.collided, CauseCount::default());
        assert_eq!(m.mean_anchor_changes, Some(2.0));
        assert_eq!(m.mean_target_switches, Some(3.0));
        // Survival counts the missed UAVs as survivors: 16 UAVs, 3 killed.
        assert_eq!((m.uavs, m.uavs_survived), (16, 13));

        let text = render(
            None,
            &[PointStats {
                value: None,
                methods: vec![m.clone()],
            }],
        );
        let line = text
            .lines()
            .find(|l| l.starts_with("proposed") && l.contains("2 (3)"))
            .unwrap_or_else(|| panic!("no cause row in\n{text}"));
        let cells: Vec<&str> = line.split("  ").filter(|c| !c.trim().is_empty()).collect();
        let cells: Vec<&str> = cells.iter().map(|c| c.trim()).collect();
        assert_eq!(
            cells,
            ["proposed", "3", "2 (3)", "0 (0)", "2 (4)", "1 (2)", "2.00", "3.00"],
            "{text}"
        );

        // The JSON's names of the causes, and the same stats read back.
        let json = serde_json::to_string(&m).unwrap();
        assert!(
            json.contains(r#""failed_runs":3,"failures":{"killed":{"runs":2,"uavs":3},"collided":{"runs":0,"uavs":0},"missed":{"runs":2,"uavs":4},"duplicate":{"runs":1,"uavs":2}}"#),
            "{json}"
        );
        assert_eq!(serde_json::from_str::<MethodStats>(&json).unwrap(), m);
    }
}
