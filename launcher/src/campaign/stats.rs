//! Small statistics for campaign tables: the Wilson score interval and order statistics.

/// z of a two-sided 95% normal interval (Φ⁻¹(0.975)).
pub const Z95: f64 = 1.959_963_984_540_054;

/// Wilson score interval of a binomial proportion: `successes` out of `n`, at normal quantile
/// `z` (use [`Z95`] for 95%). Returns `(lo, hi)` within [0, 1].
///
/// Chosen over the normal ("Wald") interval because campaign rates sit near 0 and 1, where
/// Wald collapses to zero width; Wilson stays inside [0, 1] and keeps its coverage. With no
/// trials nothing is known: `(0, 1)`. `successes > n` is clamped to `n`.
pub fn wilson(successes: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = successes.min(n) as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z / denom * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The `q`-quantile (0 ≤ q ≤ 1) of `values`, by linear interpolation between order
/// statistics (Hyndman & Fan type 7, the default of R and NumPy). Non-finite values are
/// ignored; `None` when nothing is left.
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() || !q.is_finite() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let h = (v.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    Some(v[lo] + (h - lo as f64) * (v[hi] - v[lo]))
}

/// Median (the 0.5 [`quantile`]).
pub fn median(values: &[f64]) -> Option<f64> {
    quantile(values, 0.5)
}

/// Arithmetic mean of the finite values; `None` when there are none.
pub fn mean(values: &[f64]) -> Option<f64> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}
