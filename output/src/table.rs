//! The outcome table printed at the end of `hawk run`.

use std::fmt::Write as _;

/// One UAV's outcome as the table shows it (the lead maps the run summary onto this).
#[derive(Debug, Clone, PartialEq)]
pub struct UavOutcomeRow {
    /// The UAV's id.
    pub id: u32,
    /// Free text, e.g. `arrived`, `killed`, `flying`.
    pub status: String,
    /// Won anchor index, or −1 for none.
    pub anchor: i32,
    /// Selected target id, or −1 for none.
    pub target: i32,
    /// Time of arrival at the target (s), if it arrived.
    pub arrival_time_s: Option<f64>,
    /// Closest approach to any threat (m); not finite when no threat was ever present.
    pub min_threat_distance_m: f64,
    /// Closest approach to any other UAV (m); not finite when it flew alone.
    pub min_uav_distance_m: f64,
}

const HEADERS: [&str; 7] = [
    "id",
    "status",
    "anchor",
    "target",
    "arrival (s)",
    "min threat dist (m)",
    "min UAV dist (m)",
];

/// Text columns are left-aligned, numbers right-aligned.
const LEFT: [bool; 7] = [false, true, false, false, false, false, false];

fn id_cell(v: i32) -> String {
    if v < 0 {
        "-".into()
    } else {
        v.to_string()
    }
}

fn num_cell(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => "-".into(),
    }
}

/// An aligned plain-text table: one line per UAV, then the arrival spread (latest minus
/// earliest arrival, `-` when fewer than one arrived) and whether the run succeeded.
pub fn outcome_table(
    rows: &[UavOutcomeRow],
    arrival_spread_s: Option<f64>,
    success: bool,
) -> String {
    let cells: Vec<[String; 7]> = rows
        .iter()
        .map(|r| {
            [
                r.id.to_string(),
                r.status.clone(),
                id_cell(r.anchor),
                id_cell(r.target),
                num_cell(r.arrival_time_s, 2),
                num_cell(Some(r.min_threat_distance_m), 1),
                num_cell(Some(r.min_uav_distance_m), 1),
            ]
        })
        .collect();
    let mut width = HEADERS.map(|h| h.chars().count());
    for row in &cells {
        for (w, c) in width.iter_mut().zip(row) {
            *w = (*w).max(c.chars().count());
        }
    }

    let mut out = String::new();
    let mut line = |cols: &[String; 7]| {
        let mut l = String::new();
        for (i, c) in cols.iter().enumerate() {
            if i > 0 {
                l.push_str("  ");
            }
            let pad = width[i].saturating_sub(c.chars().count());
            if LEFT[i] {
                l.push_str(c);
                l.extend(std::iter::repeat_n(' ', pad));
            } else {
                l.extend(std::iter::repeat_n(' ', pad));
                l.push_str(c);
            }
        }
        out.push_str(l.trim_end());
        out.push('\n');
    };
    line(&HEADERS.map(String::from));
    line(&width.map(|w| "-".repeat(w)));
    for row in &cells {
        line(row);
    }
    let _ = writeln!(
        out,
        "arrival spread: {} s    success: {}",
        num_cell(arrival_spread_s, 3),
        if success { "yes" } else { "no" }
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(id: u32, status: &str, arrival: Option<f64>) -> UavOutcomeRow {
        UavOutcomeRow {
            id,
            status: status.into(),
            anchor: id as i32 - 1,
            target: 7,
            arrival_time_s: arrival,
            min_threat_distance_m: 123.456,
            min_uav_distance_m: f64::INFINITY,
        }
    }

    #[test]
    fn columns_line_up_and_missing_values_show_dash() {
        let t = outcome_table(
            &[row(0, "killed", None), row(12, "arrived", Some(61.237))],
            Some(0.25),
            false,
        );
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 5, "{t}");
        // Right-aligned numeric columns end at the same character position.
        let end_of = |l: &str, pat: &str| l.find(pat).map(|i| i + pat.len());
        assert_eq!(end_of(lines[0], "arrival (s)"), end_of(lines[3], "61.24"));
        let cells: Vec<&str> = lines[2].split_whitespace().collect();
        assert_eq!(cells, ["0", "killed", "-", "7", "-", "123.5", "-"], "{t}");
        assert!(lines[3].contains("123.5"));
        assert!(lines[4].contains("0.250 s") && lines[4].ends_with("success: no"));
    }

    #[test]
    fn empty_table_still_has_header_and_summary() {
        let t = outcome_table(&[], None, true);
        assert!(t.starts_with("id"));
        assert!(t.trim_end().ends_with("success: yes"));
        assert!(t.contains("arrival spread: - s"));
    }
}
