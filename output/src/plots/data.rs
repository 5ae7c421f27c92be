//! The run regrouped for plotting: one time-ordered, thinned series per UAV and per object.

use std::collections::BTreeMap;

use hawk_model::msg::{ObjectKind, Telemetry, WorldRow};

/// One UAV's rows, sorted by tick (all of them: each figure thins what it draws).
pub(super) struct UavSeries<'a> {
    pub id: u32,
    pub rows: Vec<&'a Telemetry>,
}

/// One target's or threat's rows, sorted by tick.
pub(super) struct ObjectSeries<'a> {
    pub rows: Vec<&'a WorldRow>,
}

pub(super) struct RunData<'a> {
    pub uavs: Vec<UavSeries<'a>>,
    pub threats: Vec<ObjectSeries<'a>>,
    pub targets: Vec<ObjectSeries<'a>>,
    /// Time axis covering every row (never empty, never degenerate).
    pub t_range: (f64, f64),
    /// Longest series a figure may draw.
    pub max_points: usize,
}

impl<'a> RunData<'a> {
    pub fn new(agents: &'a [Telemetry], world: &'a [WorldRow], max_points: usize) -> Self {
        let mut by_uav: BTreeMap<u32, Vec<&Telemetry>> = BTreeMap::new();
        for r in agents {
            by_uav.entry(r.id).or_default().push(r);
        }
        let uavs = by_uav
            .into_iter()
            .map(|(id, mut rows)| {
                rows.sort_by_key(|r| r.tick);
                UavSeries { id, rows }
            })
            .collect();

        let mut by_obj: BTreeMap<(bool, u32), Vec<&WorldRow>> = BTreeMap::new();
        for r in world {
            by_obj
                .entry((r.kind == ObjectKind::Threat, r.id))
                .or_default()
                .push(r);
        }
        let (mut threats, mut targets) = (Vec::new(), Vec::new());
        for ((is_threat, _), mut rows) in by_obj {
            rows.sort_by_key(|r| r.tick);
            let s = ObjectSeries { rows };
            if is_threat {
                threats.push(s);
            } else {
                targets.push(s);
            }
        }

        let t_range = span(
            agents.iter().map(|r| r.t).chain(world.iter().map(|r| r.t)),
            0.0,
        );
        RunData {
            uavs,
            threats,
            targets,
            t_range,
            max_points: max_points.max(8),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.uavs.is_empty() && self.threats.is_empty() && self.targets.is_empty()
    }
}

/// Keeps every k-th element (and always the last) so that at most about `max` remain.
pub(super) fn thin<T>(v: Vec<T>, max: usize) -> Vec<T> {
    let max = max.max(2);
    if v.len() <= max {
        return v;
    }
    let stride = (v.len() - 1).div_ceil(max - 1);
    let last = v.len() - 1;
    v.into_iter()
        .enumerate()
        .filter(|(i, _)| i % stride == 0 || *i == last)
        .map(|(_, x)| x)
        .collect()
}

/// Thins a time series to at most 4 points per time bucket — the first, the lowest, the
/// highest and the last (the "M4" scheme) — so a line drawn at one bucket per few pixels
/// looks like the full series: unlike keeping every k-th sample, a one-tick spike survives.
pub(super) fn envelope(pts: &[(f64, f64)], t_range: (f64, f64), buckets: usize) -> Vec<(f64, f64)> {
    let buckets = buckets.max(1);
    if pts.len() <= 4 * buckets {
        return pts.to_vec();
    }
    let (t0, t1) = t_range;
    let width = (t1 - t0).max(f64::MIN_POSITIVE);
    let bucket_of = |t: f64| {
        let b = ((t - t0) / width * buckets as f64).floor();
        if b.is_finite() {
            b.clamp(0.0, (buckets - 1) as f64) as usize
        } else {
            0
        }
    };
    let mut out = Vec::with_capacity(4 * buckets);
    let mut start = 0;
    while start < pts.len() {
        let b = bucket_of(pts[start].0);
        let mut end = start + 1;
        while end < pts.len() && bucket_of(pts[end].0) == b {
            end += 1;
        }
        let run = &pts[start..end];
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in run.iter().enumerate() {
            if p.1 < run[lo].1 {
                lo = i;
            }
            if p.1 > run[hi].1 {
                hi = i;
            }
        }
        let mut keep = [0, lo.min(hi), lo.max(hi), run.len() - 1];
        keep.sort_unstable();
        let mut last = None;
        for i in keep {
            if last != Some(i) {
                out.push(run[i]);
                last = Some(i);
            }
        }
        start = end;
    }
    out
}

/// The range of the finite values, widened by `pad` (a fraction of its width) on each side.
/// Empty input gives (0, 1); a single value gets a unit-wide window so an axis can be drawn.
pub(super) fn span(xs: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = xs
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    if lo > hi {
        return (0.0, 1.0);
    }
    let w = hi - lo;
    if w <= 1e-12 * lo.abs().max(1.0) {
        let h = (0.05 * lo.abs()).max(0.5);
        return (lo - h, hi + h);
    }
    (lo - pad * w, hi + pad * w)
}

/// Adds 2π jumps so a heading that crosses ±π is drawn as one continuous curve.
pub(super) fn unwrap_angles(xs: impl Iterator<Item = f64>) -> Vec<f64> {
    use std::f64::consts::{PI, TAU};
    let mut out: Vec<f64> = Vec::new();
    for x in xs {
        let y = match out.last() {
            Some(&prev) if x.is_finite() && prev.is_finite() => {
                let d = (x - prev + PI).rem_euclid(TAU) - PI;
                prev + d
            }
            _ => x,
        };
        out.push(y);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thin_keeps_ends_and_bounds_length() {
        let v: Vec<usize> = (0..10_001).collect();
        let t = thin(v, 2000);
        assert!(t.len() <= 2001, "{}", t.len());
        assert_eq!(t.first(), Some(&0));
        assert_eq!(t.last(), Some(&10_000));
        let short: Vec<usize> = (0..5).collect();
        assert_eq!(thin(short.clone(), 2000), short);
    }

    #[test]
    fn envelope_keeps_a_one_sample_spike() {
        let mut pts: Vec<(f64, f64)> = (0..100_000).map(|i| (i as f64 * 0.01, 0.0)).collect();
        pts[54_321].1 = 30.0;
        pts[12_345].1 = -5.0;
        let e = envelope(&pts, (0.0, 1000.0), 500);
        assert!(e.len() <= 2000, "{}", e.len());
        assert!(e.contains(&pts[54_321]) && e.contains(&pts[12_345]));
        assert_eq!(e.first(), pts.first());
        assert_eq!(e.last(), pts.last());
        assert!(e.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn span_handles_degenerate_input() {
        assert_eq!(span(std::iter::empty(), 0.1), (0.0, 1.0));
        let (lo, hi) = span([3.0, 3.0, f64::NAN].into_iter(), 0.1);
        assert!(lo < 3.0 && hi > 3.0);
        assert_eq!(span([1.0, 2.0].into_iter(), 0.0), (1.0, 2.0));
    }

    #[test]
    fn unwrap_removes_jumps() {
        let u = unwrap_angles([3.0, -3.0, -2.9].into_iter());
        assert!((u[1] - (-3.0 + std::f64::consts::TAU)).abs() < 1e-12);
        assert!((u[2] - u[1] - 0.1).abs() < 1e-12);
    }
}
