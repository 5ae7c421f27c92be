//! Small statistics for campaign tables: the Wilson score interval, McNemar's exact test and
//! order statistics.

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

/// McNemar's exact test of paired successes: `b` pairs where only the first method
/// succeeded, `c` where only the second did (pairs where both or neither did carry no
/// information about the difference). Under the null the discordant pairs split as
/// Bin(b + c, ½); the two-sided p-value is min(1, 2·P[X ≤ min(b, c)]). 1 without discordant
/// pairs.
///
/// Exact rather than the χ² approximation, because campaign tables have few discordant pairs
/// (the approximation needs b + c ≳ 25). The binomial terms are summed in log space, so any
/// n stays finite.
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    let ln2 = std::f64::consts::LN_2;
    // ln C(n, i) − n ln 2, built up from i = 0.
    let mut ln_term = -(n as f64) * ln2;
    let mut tail = ln_term.exp();
    for i in 0..k {
        ln_term += ((n - i) as f64).ln() - ((i + 1) as f64).ln();
        tail += ln_term.exp();
    }
    (2.0 * tail).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mcnemar_matches_tables_computed_by_hand() {
        // b = 1, c = 5: n = 6, P[X ≤ 1] = (1 + 6)/64, p = 14/64.
        assert!((mcnemar_exact(1, 5) - 14.0 / 64.0).abs() < 1e-15);
        assert_eq!(mcnemar_exact(5, 1), mcnemar_exact(1, 5));
        // b = 0, c = 10: p = 2/1024.
        assert!((mcnemar_exact(0, 10) - 2.0 / 1024.0).abs() < 1e-15);
        // b = 2, c = 12: n = 14, P[X ≤ 2] = (1 + 14 + 91)/16384, p = 212/16384.
        assert!((mcnemar_exact(2, 12) - 212.0 / 16384.0).abs() < 1e-15);
        // Balanced or empty: no evidence of a difference.
        assert_eq!(mcnemar_exact(3, 3), 1.0);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        // Large n stays finite and tiny: 0 against 2000.
        let p = mcnemar_exact(0, 2000);
        assert!(p.is_finite() && (0.0..1e-300).contains(&p), "{p}");
    }

    #[test]
    fn wilson_stays_in_the_unit_interval() {
        assert_eq!(wilson(0, 0, Z95), (0.0, 1.0));
        let (lo, hi) = wilson(99, 100, Z95);
        assert!((lo - 0.9455).abs() < 1e-3 && hi <= 1.0 && hi > 0.99);
    }
}
