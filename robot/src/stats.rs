//! Order statistics of measured samples (timings, latencies), defined once for the stack: every
//! benchmark, loop summary and referee reports its p50 / p99 / max with this rule.
//!
//! Rule: the sample at index round((n − 1)·p) of the ascending order (p = 0 → the minimum,
//! p = 1 → the maximum, p = 0.5 → the middle sample, the upper one of an even count).
//! No allocation: the slice is sorted in place.
//!
//! ```
//! let mut x = [5.0, 1.0, 4.0, 2.0, 3.0];
//! assert_eq!(robot::stats::percentile(&mut x, 0.5), Some(3.0));
//! assert_eq!(robot::stats::percentile_sorted(&x, 1.0), Some(5.0));
//! assert_eq!(robot::stats::median(&mut []), None);
//! ```

/// Sort `x` ascending in place (NaN last, IEEE total order).
pub fn sort(x: &mut [f64]) {
    x.sort_unstable_by(f64::total_cmp);
}

/// The `p`-quantile (`p` in [0, 1], clamped) of an already ascending slice; `None` if empty.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let p = if p.is_nan() { 0.5 } else { p.clamp(0.0, 1.0) };
    Some(sorted[(((n - 1) as f64) * p).round() as usize])
}

/// Sort `x` in place and return its `p`-quantile; `None` if empty.
pub fn percentile(x: &mut [f64], p: f64) -> Option<f64> {
    sort(x);
    percentile_sorted(x, p)
}

/// Sort `x` in place and return its median (see the module's rule); `None` if empty.
pub fn median(x: &mut [f64]) -> Option<f64> {
    percentile(x, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_follow_the_rounded_index_rule() {
        let mut x: Vec<f64> = (0..101).rev().map(f64::from).collect();
        assert_eq!(percentile(&mut x, 0.0), Some(0.0));
        assert_eq!(percentile_sorted(&x, 0.5), Some(50.0));
        assert_eq!(percentile_sorted(&x, 0.99), Some(99.0));
        assert_eq!(percentile_sorted(&x, 1.0), Some(100.0));
        // Even count: round((4 − 1)·0.5) = round(1.5) = 2, the upper middle.
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(3.0));
        // Out-of-range p is clamped, never an out-of-bounds index.
        assert_eq!(percentile_sorted(&x, 7.0), Some(100.0));
        assert_eq!(percentile_sorted(&x, -1.0), Some(0.0));
        assert_eq!(percentile_sorted(&[], 0.5), None);
    }

    #[test]
    fn nan_sorts_last_instead_of_panicking() {
        let mut x = [2.0, f64::NAN, 1.0];
        assert_eq!(percentile(&mut x, 0.0), Some(1.0));
        assert!(percentile_sorted(&x, 1.0).unwrap().is_nan());
    }
}
