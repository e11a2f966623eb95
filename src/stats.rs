//! Order statistics of lists of values (corner errors, residuals, epipolar errors, timings): one definition of
//! the median and percentiles for the whole crate.
//!
//! - **Definition.** [`percentile`] interpolates linearly between order statistics: with the `n` values sorted
//!   as `x[0] <= ... <= x[n-1]`, the `q`-quantile is read at position `h = q (n - 1)`:
//!   `x[floor h] + (h - floor h) (x[floor h + 1] - x[floor h])` (Hyndman and Fan's definition 7, the default of
//!   numpy's `percentile` and R's `quantile`). `q = 0` is the minimum, `q = 1` the maximum, and [`median`] is
//!   `percentile(values, 0.5)`: the middle value, or the mean of the two middle values for an even count.
//! - **Empty input** gives `None`, as does a `q` outside `[0, 1]` (or NaN).
//! - **NaN is refused**: a list that contains a NaN gives `None` (a statistic that silently describes fewer
//!   values than it was given hides the failure that produced the NaN; filter them first if that is what you
//!   mean). Infinities are ordered as usual.

/// A copy of the values, or `None` when the list is empty or contains a NaN.
fn checked(values: &[f64]) -> Option<Vec<f64>> {
    (!values.is_empty() && !values.iter().any(|x| x.is_nan())).then(|| values.to_vec())
}

/// The values sorted, or `None` when the list is empty or contains a NaN.
fn sorted(values: &[f64]) -> Option<Vec<f64>> {
    let mut v = checked(values)?;
    v.sort_by(f64::total_cmp);
    Some(v)
}

/// The `q`-quantile of sorted values (not empty, `q` in `[0, 1]`).
fn quantile_of_sorted(v: &[f64], q: f64) -> f64 {
    let h = q * (v.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    let t = h - lo as f64;
    if t == 0.0 {
        // Exactly on an order statistic: no arithmetic with the neighbour (which may be infinite).
        v[lo]
    } else {
        v[lo] + t * (v[hi] - v[lo])
    }
}

/// The median: the middle value, or the mean of the two middle values for an even count. `None` when the list
/// is empty or contains a NaN.
pub fn median(values: &[f64]) -> Option<f64> {
    percentile(values, 0.5)
}

/// The `q`-quantile (`q` in `[0, 1]`; `0.95` for the 95th percentile), interpolated linearly between order
/// statistics at position `q (n - 1)` (see the [module documentation](self)). `None` when the list is empty,
/// contains a NaN, or `q` is outside `[0, 1]`.
pub fn percentile(values: &[f64], q: f64) -> Option<f64> {
    if !(0.0..=1.0).contains(&q) {
        return None;
    }
    // The two order statistics by selection (linear time) rather than a sort: the same values.
    let mut v = checked(values)?;
    let h = q * (v.len() - 1) as f64;
    let lo = h.floor() as usize;
    let (_, &mut x_lo, above) = v.select_nth_unstable_by(lo, f64::total_cmp);
    let t = h - lo as f64;
    if t == 0.0 {
        // Exactly on an order statistic: no arithmetic with the neighbour (which may be infinite).
        return Some(x_lo);
    }
    let x_hi = above.iter().copied().min_by(f64::total_cmp).unwrap_or(x_lo);
    Some(x_lo + t * (x_hi - x_lo))
}

/// The median and the 95th percentile ([`percentile`] at `0.95`) with one sort. `None` when the list is empty or
/// contains a NaN.
pub fn median_p95(values: &[f64]) -> Option<(f64, f64)> {
    sorted(values).map(|v| (quantile_of_sorted(&v, 0.5), quantile_of_sorted(&v, 0.95)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_input_gives_none() {
        assert_eq!(median(&[]), None);
        assert_eq!(percentile(&[], 0.5), None);
        assert_eq!(median_p95(&[]), None);
    }

    #[test]
    fn nan_is_refused() {
        let v = [1.0, f64::NAN, 3.0];
        assert_eq!(median(&v), None);
        assert_eq!(percentile(&v, 0.0), None);
        assert_eq!(median_p95(&v), None);
    }

    #[test]
    fn q_outside_the_unit_interval_is_refused() {
        let v = [1.0, 2.0];
        assert_eq!(percentile(&v, -0.01), None);
        assert_eq!(percentile(&v, 1.01), None);
        assert_eq!(percentile(&v, f64::NAN), None);
    }

    #[test]
    fn median_of_odd_and_even_counts_ignores_input_order() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[7.0]), Some(7.0));
        assert_eq!(median(&[-1.0, -1.0]), Some(-1.0));
    }

    #[test]
    fn percentile_interpolates_between_order_statistics() {
        // Sorted 10, 20, 30, 40, 50: position q * 4.
        let v = [50.0, 10.0, 40.0, 20.0, 30.0];
        assert_eq!(percentile(&v, 0.0), Some(10.0));
        assert_eq!(percentile(&v, 1.0), Some(50.0));
        assert_eq!(percentile(&v, 0.25), Some(20.0));
        assert_eq!(percentile(&v, 0.5), Some(30.0));
        // Position 3.8: 40 + 0.8 * 10.
        assert!((percentile(&v, 0.95).unwrap() - 48.0).abs() < 1e-12);
        // Position 0.5: halfway between 10 and 20.
        assert!((percentile(&v, 0.125).unwrap() - 15.0).abs() < 1e-12);
        // One value: every quantile is that value.
        assert_eq!(percentile(&[2.5], 0.95), Some(2.5));
    }

    #[test]
    fn percentile_is_numpys_linear_definition() {
        // numpy.percentile(range(1, 21), 95) = 19.05 (position 0.95 * 19 = 18.05 between 19 and 20).
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert!((percentile(&v, 0.95).unwrap() - 19.05).abs() < 1e-12);
        assert_eq!(median_p95(&v), Some((10.5, percentile(&v, 0.95).unwrap())));
    }

    #[test]
    fn infinities_are_ordered() {
        let v = [1.0, f64::INFINITY, 2.0];
        assert_eq!(median(&v), Some(2.0));
        assert_eq!(percentile(&v, 1.0), Some(f64::INFINITY));
        assert_eq!(percentile(&[f64::NEG_INFINITY, 0.0, 1.0], 0.5), Some(0.0));
    }

    #[test]
    fn median_p95_agrees_with_the_separate_functions() {
        let v = [0.3, 0.1, 0.9, 0.4, 0.2, 0.8, 0.5];
        let (m, p) = median_p95(&v).unwrap();
        assert_eq!(Some(m), median(&v));
        assert_eq!(Some(p), percentile(&v, 0.95));
    }
}
