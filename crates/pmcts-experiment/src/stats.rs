//! Statistics across seeds: mean, standard deviation, Student-t intervals, paired tests.
//!
//! Everything here works on the finite values of its input and ignores NaN, so a metric that is
//! undefined for one seed does not poison the summary of the others.

/// Mean, sample standard deviation and 95% confidence half-width of a set of values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// Number of finite values.
    pub count: usize,
    /// Their mean (NaN if there are none).
    pub mean: f64,
    /// Their sample standard deviation, `n - 1` in the denominator (NaN below two values).
    pub std_dev: f64,
    /// Half-width of the 95% Student-t confidence interval of the mean (NaN below two values).
    pub ci95_half_width: f64,
}

impl Spread {
    /// Summarises the finite values of `values`.
    #[must_use]
    pub fn of(values: &[f64]) -> Self {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let count = finite.len();
        if count == 0 {
            return Self {
                count,
                mean: f64::NAN,
                std_dev: f64::NAN,
                ci95_half_width: f64::NAN,
            };
        }
        let mean = finite.iter().sum::<f64>() / count as f64;
        if count < 2 {
            return Self {
                count,
                mean,
                std_dev: f64::NAN,
                ci95_half_width: f64::NAN,
            };
        }
        let sum_sq: f64 = finite.iter().map(|v| (v - mean) * (v - mean)).sum();
        let std_dev = (sum_sq / (count - 1) as f64).sqrt();
        let degrees = (count - 1) as f64;
        let ci95_half_width = student_t_quantile(0.975, degrees) * std_dev / (count as f64).sqrt();
        Self {
            count,
            mean,
            std_dev,
            ci95_half_width,
        }
    }
}

/// A paired comparison of two planners across seeds: differences `b - a`, seed by seed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairedComparison {
    /// Number of seeds where both values are finite.
    pub pairs: usize,
    /// Mean, standard deviation and 95% interval of the differences.
    pub difference: Spread,
    /// Paired t statistic, `mean / (std / sqrt(n))` (NaN below two pairs or with zero spread).
    pub t_statistic: f64,
    /// Two-sided p-value of the paired t test, `n - 1` degrees of freedom (NaN when the t
    /// statistic is).
    pub t_p_value: f64,
    /// Seeds where `b > a`.
    pub b_greater: usize,
    /// Seeds where `b < a`.
    pub b_less: usize,
    /// Two-sided exact p-value of the sign test (ties dropped).
    pub sign_p_value: f64,
}

impl PairedComparison {
    /// Compares `b` against `a`; the slices are indexed by seed and must have the same length
    /// (extra entries of the longer one are ignored).
    #[must_use]
    pub fn of(a: &[f64], b: &[f64]) -> Self {
        let differences: Vec<f64> = a
            .iter()
            .zip(b)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| y - x)
            .collect();
        let difference = Spread::of(&differences);
        let pairs = difference.count;
        let standard_error = difference.std_dev / (pairs as f64).sqrt();
        let (t_statistic, t_p_value) = if pairs >= 2 && standard_error > 0.0 {
            let t = difference.mean / standard_error;
            (t, student_t_two_sided_p(t, (pairs - 1) as f64))
        } else {
            (f64::NAN, f64::NAN)
        };
        let b_greater = differences.iter().filter(|d| **d > 0.0).count();
        let b_less = differences.iter().filter(|d| **d < 0.0).count();
        let sign_p_value = sign_test_p(b_greater, b_less);
        Self {
            pairs,
            difference,
            t_statistic,
            t_p_value,
            b_greater,
            b_less,
            sign_p_value,
        }
    }
}

/// Two-sided exact sign-test p-value for `wins` against `losses` (ties already dropped):
/// `min(1, 2 P[X <= min(wins, losses)])` with `X ~ Binomial(wins + losses, 1/2)`; 1 if no pair.
#[must_use]
pub fn sign_test_p(wins: usize, losses: usize) -> f64 {
    let trials = wins + losses;
    if trials == 0 {
        return 1.0;
    }
    let smaller = wins.min(losses);
    // Sum the binomial probabilities in log space so that large counts do not overflow.
    let log_half_power = trials as f64 * 0.5_f64.ln();
    let tail: f64 = (0..=smaller)
        .map(|k| (ln_choose(trials, k) + log_half_power).exp())
        .sum();
    (2.0 * tail).min(1.0)
}

fn ln_choose(n: usize, k: usize) -> f64 {
    ln_gamma(n as f64 + 1.0) - ln_gamma(k as f64 + 1.0) - ln_gamma((n - k) as f64 + 1.0)
}

/// Two-sided p-value `P[|T| >= |t|]` of Student's t distribution with `degrees` of freedom.
#[must_use]
pub fn student_t_two_sided_p(t: f64, degrees: f64) -> f64 {
    if !t.is_finite() {
        return if t.is_nan() { f64::NAN } else { 0.0 };
    }
    let x = degrees / (degrees + t * t);
    regularized_incomplete_beta(0.5 * degrees, 0.5, x)
}

/// The `probability` quantile of Student's t distribution (`0 < probability < 1`).
#[must_use]
pub fn student_t_quantile(probability: f64, degrees: f64) -> f64 {
    if !(probability > 0.0 && probability < 1.0) || degrees.is_nan() || degrees <= 0.0 {
        return f64::NAN;
    }
    if probability == 0.5 {
        return 0.0;
    }
    let upper_tail = if probability > 0.5 {
        1.0 - probability
    } else {
        probability
    };
    // Find t > 0 with P[T > t] = upper_tail, i.e. two-sided p(t) = 2 upper_tail; p is decreasing.
    let target = 2.0 * upper_tail;
    let (mut low, mut high) = (0.0_f64, 1.0_f64);
    while student_t_two_sided_p(high, degrees) > target {
        high *= 2.0;
    }
    for _ in 0..200 {
        let middle = 0.5 * (low + high);
        if student_t_two_sided_p(middle, degrees) > target {
            low = middle;
        } else {
            high = middle;
        }
        if high - low <= 1e-12 * high {
            break;
        }
    }
    let t = 0.5 * (low + high);
    if probability > 0.5 { t } else { -t }
}

/// The regularised incomplete beta function `I_x(a, b)` (continued fraction, Lentz's method).
fn regularized_incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let log_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = log_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_continued_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_continued_fraction(b, a, 1.0 - x) / b
    }
}

fn beta_continued_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let away_from_zero = |v: f64| if v.abs() < TINY { TINY } else { v };
    // Modified Lentz: one term `coefficient` of the fraction updates `c` and `d` and returns
    // the factor by which it changes the value.
    let (mut c, mut d) = (1.0, 1.0 / away_from_zero(1.0 - (a + b) * x / (a + 1.0)));
    let mut result = d;
    let mut lentz = |coefficient: f64| {
        d = 1.0 / away_from_zero(1.0 + coefficient * d);
        c = away_from_zero(1.0 + coefficient / c);
        d * c
    };
    for m in 1..=500 {
        let m = f64::from(m);
        result *= lentz(m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m)));
        let step = lentz(-(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)));
        result *= step;
        if (step - 1.0).abs() < 1e-15 {
            break;
        }
    }
    result
}

/// `ln Gamma(x)` for `x > 0` (Lanczos approximation, g = 7, n = 9; relative error ~1e-15).
fn ln_gamma(x: f64) -> f64 {
    const COEFFICIENTS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = COEFFICIENTS[0];
    for (offset, coefficient) in COEFFICIENTS.iter().enumerate().skip(1) {
        sum += coefficient / (x + offset as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn ln_gamma_matches_factorials_and_half_integers() {
        for (n, factorial) in [(1_u32, 1.0_f64), (2, 1.0), (5, 24.0), (11, 3_628_800.0)] {
            assert_relative_eq!(ln_gamma(f64::from(n)), factorial.ln(), epsilon = 1e-12);
        }
        assert_relative_eq!(
            ln_gamma(0.5),
            std::f64::consts::PI.sqrt().ln(),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            ln_gamma(0.25),
            3.625_609_908_221_908_f64.ln(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn t_quantiles_match_published_tables() {
        // Two-sided 95% critical values from standard Student-t tables.
        let table = [
            (1.0, 12.706_204_7),
            (2.0, 4.302_652_7),
            (5.0, 2.570_581_8),
            (9.0, 2.262_157_2),
            (19.0, 2.093_024_1),
            (30.0, 2.042_272_5),
            (1e6, 1.959_966_4),
        ];
        for (degrees, expected) in table {
            assert_relative_eq!(student_t_quantile(0.975, degrees), expected, epsilon = 1e-6);
            assert_relative_eq!(
                student_t_quantile(0.025, degrees),
                -expected,
                epsilon = 1e-6
            );
        }
        assert_eq!(student_t_quantile(0.5, 3.0), 0.0);
        assert!(student_t_quantile(1.0, 3.0).is_nan());
        assert!(student_t_quantile(0.9, 0.0).is_nan());
    }

    #[test]
    fn t_p_values_match_published_values() {
        // P[|T| >= t]: t = 1 with 1 degree of freedom is 1/2 exactly (Cauchy); others from scipy.stats.t.sf.
        assert_relative_eq!(student_t_two_sided_p(1.0, 1.0), 0.5, epsilon = 1e-12);
        assert_relative_eq!(
            student_t_two_sided_p(2.0, 10.0),
            0.073_388_0,
            epsilon = 1e-6
        );
        assert_relative_eq!(
            student_t_two_sided_p(-2.0, 10.0),
            0.073_388_0,
            epsilon = 1e-6
        );
        assert_relative_eq!(
            student_t_two_sided_p(3.0, 19.0),
            0.007_361_7,
            epsilon = 1e-6
        );
        assert_relative_eq!(student_t_two_sided_p(0.0, 7.0), 1.0, epsilon = 1e-12);
        assert_eq!(student_t_two_sided_p(f64::INFINITY, 7.0), 0.0);
    }

    #[test]
    fn sign_test_matches_binomial_sums() {
        // n = 10, 9 wins: 2 * (C(10,0) + C(10,1)) / 2^10.
        assert_relative_eq!(sign_test_p(9, 1), 22.0 / 1024.0, epsilon = 1e-12);
        assert_relative_eq!(sign_test_p(1, 9), 22.0 / 1024.0, epsilon = 1e-12);
        // n = 20, 15 wins: 2 * sum_{k<=5} C(20,k) / 2^20 = 2 * 21700 / 1048576.
        assert_relative_eq!(sign_test_p(15, 5), 43_400.0 / 1_048_576.0, epsilon = 1e-12);
        assert_eq!(sign_test_p(5, 5), 1.0);
        assert_eq!(sign_test_p(0, 0), 1.0);
    }

    #[test]
    fn spread_ignores_nan_and_uses_sample_variance() {
        let spread = Spread::of(&[1.0, f64::NAN, 2.0, 3.0, 4.0]);
        assert_eq!(spread.count, 4);
        assert_relative_eq!(spread.mean, 2.5);
        assert_relative_eq!(spread.std_dev, (5.0_f64 / 3.0).sqrt(), epsilon = 1e-12);
        let expected_half_width = 3.182_446_3 * (5.0_f64 / 3.0).sqrt() / 2.0;
        assert_relative_eq!(spread.ci95_half_width, expected_half_width, epsilon = 1e-6);
        let single = Spread::of(&[7.0]);
        assert_eq!(single.mean, 7.0);
        assert!(single.std_dev.is_nan() && single.ci95_half_width.is_nan());
        assert!(Spread::of(&[]).mean.is_nan());
    }

    #[test]
    fn paired_comparison_counts_signs_and_tests_the_mean_difference() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, f64::NAN];
        let b = [1.5, 2.1, 3.9, 3.8, 6.0, 1.0];
        let comparison = PairedComparison::of(&a, &b);
        assert_eq!(comparison.pairs, 5);
        assert_eq!((comparison.b_greater, comparison.b_less), (4, 1));
        let differences = [0.5, 0.1, 0.9, -0.2, 1.0];
        let mean = differences.iter().sum::<f64>() / 5.0;
        assert_relative_eq!(comparison.difference.mean, mean, epsilon = 1e-12);
        let std_dev = (differences
            .iter()
            .map(|d| (d - mean) * (d - mean))
            .sum::<f64>()
            / 4.0)
            .sqrt();
        let t = mean / (std_dev / 5.0_f64.sqrt());
        assert_relative_eq!(comparison.t_statistic, t, epsilon = 1e-12);
        assert_relative_eq!(
            comparison.t_p_value,
            student_t_two_sided_p(t, 4.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(comparison.sign_p_value, sign_test_p(4, 1), epsilon = 1e-12);
        let constant = PairedComparison::of(&[1.0, 2.0], &[2.0, 3.0]);
        assert!(
            constant.t_statistic.is_nan(),
            "zero spread has no t statistic"
        );
    }
}
