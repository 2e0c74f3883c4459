//! The summary statistics the suite reports, defined once: the mean, the standard deviation with
//! its divisor named (NumPy's `ddof`), and NumPy's median.

/// The divisor of a variance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Divisor {
    /// `n` (NumPy's `np.std`, `ddof=0`): the spread of these values themselves, e.g. the
    /// episodes of one evaluation.
    Population,
    /// `n − 1` (`ddof=1`): an estimate from a sample, e.g. a score over seeds; 0 for one value.
    Sample,
}

/// The arithmetic mean (NaN for no values).
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// The standard deviation with `divisor` (NaN for no values; 0 for one value).
pub fn std(xs: &[f64], divisor: Divisor) -> f64 {
    let m = mean(xs);
    let n = xs.len() as f64;
    let d = match divisor {
        Divisor::Population => n,
        Divisor::Sample if xs.len() > 1 => n - 1.0,
        Divisor::Sample => return if xs.is_empty() { f64::NAN } else { 0.0 },
    };
    (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / d).sqrt()
}

/// The mean and the standard deviation with `divisor`.
pub fn mean_std(xs: &[f64], divisor: Divisor) -> (f64, f64) {
    (mean(xs), std(xs, divisor))
}

/// NumPy's median: the middle value, or the mean of the two middle ones for an even count (NaN
/// for no values, as `np.median([])`).
pub fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_follow_numpy() {
        let xs = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&xs), 5.0);
        assert_eq!(std(&xs, Divisor::Population), 2.0); // np.std(xs)
        assert!((std(&xs, Divisor::Sample) - 2.138_089_935_299_395).abs() < 1e-12); // np.std(xs, ddof=1)
        assert_eq!(std(&[3.0], Divisor::Sample), 0.0);
        assert_eq!(std(&[3.0], Divisor::Population), 0.0);
        assert!(mean(&[]).is_nan() && std(&[], Divisor::Sample).is_nan() && median(&[]).is_nan());
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(mean_std(&[1.0, 3.0], Divisor::Sample), (2.0, std::f64::consts::SQRT_2));
    }
}
