//! Student-t confidence intervals and paired t-tests, from the regularized incomplete beta
//! function.
//!
//! The t distribution with ν degrees of freedom has upper tail
//! `P(T > t) = ½ · I_{ν/(ν+t²)}(ν/2, ½)` for `t ≥ 0` (Abramowitz & Stegun 26.7.1 with
//! 26.5.27), so the CDF, the quantile and the two-sided p-value all come from one function,
//! [`inc_beta`], evaluated with the continued fraction of Numerical Recipes (3rd ed., §6.4,
//! `betacf`) by the modified Lentz method. The quantile inverts the tail by bisection down to
//! adjacent doubles, so it is as accurate as the tail itself (≈1e-14 relative for the
//! degrees of freedom of any experiment).
//!
//! Everything uses `libm` and a fixed evaluation order, so results are bit-identical on every
//! CPU. Bad input (empty samples, non-finite values, a level outside (0, 1)) is an error,
//! never a silent NaN.

use std::fmt;

/// Errors of the statistics functions.
#[derive(Clone, Debug, PartialEq)]
pub enum StatsError {
    /// No values at all.
    Empty,
    /// `values[index]` is NaN or infinite.
    NonFinite { index: usize, value: f64 },
    /// A confidence level or probability outside the open interval (0, 1).
    Level(f64),
    /// Degrees of freedom that are not positive (or NaN).
    DegreesOfFreedom(f64),
    /// Paired samples of different lengths.
    LengthMismatch { a: usize, b: usize },
}

impl fmt::Display for StatsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StatsError::Empty => write!(f, "no values to compute a confidence interval from"),
            StatsError::NonFinite { index, value } => {
                write!(f, "value #{index} is {value}, not a finite number")
            }
            StatsError::Level(l) => write!(f, "level {l} is not inside (0, 1)"),
            StatsError::DegreesOfFreedom(df) => {
                write!(f, "degrees of freedom {df} must be positive")
            }
            StatsError::LengthMismatch { a, b } => {
                write!(f, "paired samples differ in length ({a} vs {b})")
            }
        }
    }
}

impl std::error::Error for StatsError {}

/// Beyond this many degrees of freedom the t distribution is replaced by the normal: the
/// quantiles differ by ≈ z(1+z²)/(4ν) < 1e-10 relative, and the continued fraction would
/// need ~√ν iterations.
const NORMAL_DF: f64 = 1e10;

/// Relative convergence threshold of the continued fraction (a few ulps).
const CF_EPS: f64 = 1e-16;
/// Guard against division by zero in Lentz's method (NR's FPMIN).
const CF_TINY: f64 = 1e-300;
/// The continued fraction needs O(√max(a, b)) terms; ν ≤ 1e10 gives a ≤ 5e9, √ ≈ 7e4.
const CF_MAX_ITER: usize = 200_000;

/// The regularized incomplete beta function `I_x(a, b)` for `a, b > 0`, `0 ≤ x ≤ 1`.
///
/// Returns NaN for arguments outside that domain.
pub fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    inc_beta_xy(a, b, x, 1.0 - x)
}

/// `I_x(a, b)` with `y = 1 − x` supplied by the caller, who can often compute it without
/// cancellation (e.g. `t²/(ν+t²)`).
fn inc_beta_xy(a: f64, b: f64, x: f64, y: f64) -> f64 {
    if a.is_nan() || b.is_nan() || x.is_nan() || a <= 0.0 || b <= 0.0 || !(0.0..=1.0).contains(&x) {
        return f64::NAN;
    }
    if x == 0.0 {
        return 0.0;
    }
    if y == 0.0 {
        return 1.0;
    }
    let ln_x = if x > 0.5 {
        libm::log1p(-y)
    } else {
        libm::log(x)
    };
    let ln_y = if y > 0.5 {
        libm::log1p(-x)
    } else {
        libm::log(y)
    };
    // Front factor x^a y^b / B(a, b), in logs.
    let front = libm::exp(a * ln_x + b * ln_y - ln_beta(a, b));
    // NR: the fraction converges fast for x < (a+1)/(a+b+2); otherwise use the symmetry
    // I_x(a, b) = 1 − I_{1−x}(b, a).
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, y) / b
    }
}

/// Continued fraction for `I_x(a, b)` (Numerical Recipes `betacf`, modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    let qab = a + b;
    let qap = a + 1.0;
    let qam = a - 1.0;
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < CF_TINY {
        d = CF_TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=CF_MAX_ITER {
        let m = m as f64;
        let m2 = 2.0 * m;
        // Even step.
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < CF_TINY {
            d = CF_TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < CF_TINY {
            c = CF_TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        // Odd step.
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < CF_TINY {
            d = CF_TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < CF_TINY {
            c = CF_TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() <= CF_EPS {
            break;
        }
    }
    h
}

/// `ln B(a, b)`. For a large argument, `lnΓ(a) − lnΓ(a+b)` is taken from Stirling's series
/// as a difference of small terms (the idea of TOMS 708's `algdiv`); `lgamma(a) −
/// lgamma(a+b)` would cancel and lose ~log10(a·ln a) digits.
fn ln_beta(a: f64, b: f64) -> f64 {
    let (small, large) = if a < b { (a, b) } else { (b, a) };
    if large < 10.0 {
        return libm::lgamma(small) + libm::lgamma(large) - libm::lgamma(small + large);
    }
    // lnΓ(L) − lnΓ(L+s) = −s·ln L − (L+s−½)·ln(1+s/L) + s + corr(L) − corr(L+s)
    let diff = -small * libm::log(large) - (large + small - 0.5) * libm::log1p(small / large)
        + small
        + stirling_corr(large)
        - stirling_corr(large + small);
    libm::lgamma(small) + diff
}

/// `lnΓ(x) − [(x−½)ln x − x + ½ln 2π]` for `x ≥ 10`: the Stirling series
/// `1/(12x) − 1/(360x³) + 1/(1260x⁵) − 1/(1680x⁷) + 1/(1188x⁹)` (A&S 6.1.41); the next
/// term is below 2e-14 at x = 10.
fn stirling_corr(x: f64) -> f64 {
    let r = 1.0 / x;
    let r2 = r * r;
    r * (1.0 / 12.0 - r2 * (1.0 / 360.0 - r2 * (1.0 / 1260.0 - r2 * (1.0 / 1680.0 - r2 / 1188.0))))
}

/// `P(T > t)` for `t ≥ 0`.
fn upper_tail(t: f64, df: f64) -> f64 {
    if df > NORMAL_DF {
        return 0.5 * libm::erfc(t / std::f64::consts::SQRT_2);
    }
    let t2 = t * t;
    if t2.is_infinite() {
        return 0.0;
    }
    let x = df / (df + t2);
    let y = t2 / (df + t2);
    0.5 * inc_beta_xy(0.5 * df, 0.5, x, y)
}

fn check_df(df: f64) -> Result<(), StatsError> {
    if df.is_nan() || df <= 0.0 {
        Err(StatsError::DegreesOfFreedom(df))
    } else {
        Ok(())
    }
}

/// The CDF `P(T ≤ t)` of Student's t with `df` degrees of freedom (`df = ∞` is the normal).
pub fn t_cdf(t: f64, df: f64) -> Result<f64, StatsError> {
    check_df(df)?;
    if t.is_nan() {
        return Err(StatsError::NonFinite { index: 0, value: t });
    }
    Ok(if t >= 0.0 {
        1.0 - upper_tail(t, df)
    } else {
        upper_tail(-t, df)
    })
}

/// The two-sided p-value `P(|T| ≥ |t|)`. A NaN `t` is an error.
pub fn t_two_sided_p(t: f64, df: f64) -> Result<f64, StatsError> {
    check_df(df)?;
    if t.is_nan() {
        return Err(StatsError::NonFinite { index: 0, value: t });
    }
    Ok((2.0 * upper_tail(t.abs(), df)).min(1.0))
}

/// The quantile (inverse CDF) of Student's t: the `t` with `P(T ≤ t) = p`, for `0 < p < 1`
/// and `df > 0` (`df = f64::INFINITY` gives the normal quantile).
pub fn t_quantile(p: f64, df: f64) -> Result<f64, StatsError> {
    check_df(df)?;
    if !(p > 0.0 && p < 1.0) {
        return Err(StatsError::Level(p));
    }
    if p == 0.5 {
        return Ok(0.0);
    }
    // Symmetry; 1 − p is exact for p ≥ ½ (Sterbenz), so the target tail is exact too.
    let (q, sign) = if p > 0.5 { (1.0 - p, 1.0) } else { (p, -1.0) };
    // Bracket the root of upper_tail(t) = q, which decreases in t.
    let mut lo = 0.0f64;
    let mut hi = 1.0f64;
    while upper_tail(hi, df) > q {
        lo = hi;
        hi *= 2.0;
        if hi.is_infinite() {
            return Ok(sign * f64::MAX);
        }
    }
    // Bisect until the bracket is two adjacent doubles.
    for _ in 0..2200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if upper_tail(mid, df) > q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // The end whose tail is closer to q.
    let t = if (upper_tail(lo, df) - q).abs() <= (upper_tail(hi, df) - q).abs() {
        lo
    } else {
        hi
    };
    Ok(sign * t)
}

/// A confidence interval of a mean: `mean ± half_width`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ci {
    /// Number of values.
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (denominator n − 1); 0 when n = 1.
    pub std_dev: f64,
    /// `t_{(1+level)/2, n−1} · s / √n`. **0 when n = 1** (no spread can be estimated; `n`
    /// says so).
    pub half_width: f64,
}

impl Ci {
    /// Lower end, `mean − half_width`.
    pub fn lo(&self) -> f64 {
        self.mean - self.half_width
    }
    /// Upper end, `mean + half_width`.
    pub fn hi(&self) -> f64 {
        self.mean + self.half_width
    }
}

fn check_level(level: f64) -> Result<(), StatsError> {
    if level > 0.0 && level < 1.0 {
        Ok(())
    } else {
        Err(StatsError::Level(level))
    }
}

fn check_finite(values: &[f64]) -> Result<(), StatsError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StatsError::NonFinite {
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Mean and sample standard deviation (denominator n − 1; 0 with fewer than two values) in a
/// fixed order (two passes, for accuracy).
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
    (mean, (ss / (n - 1.0)).sqrt())
}

/// The two-sided Student-t confidence interval of the mean of `values` at `level` (e.g.
/// 0.90): half-width `t_{(1+level)/2, n−1} · s/√n`. With one value the half-width is 0.
pub fn mean_ci(values: &[f64], level: f64) -> Result<Ci, StatsError> {
    check_level(level)?;
    if values.is_empty() {
        return Err(StatsError::Empty);
    }
    check_finite(values)?;
    let n = values.len();
    let (mean, std_dev) = mean_sd(values);
    let half_width = if n < 2 {
        0.0
    } else {
        t_quantile(0.5 * (1.0 + level), (n - 1) as f64)? * std_dev / (n as f64).sqrt()
    };
    Ok(Ci {
        n,
        mean,
        std_dev,
        half_width,
    })
}

/// A paired comparison of two methods on the same runs: the CI of the mean of `a − b` and
/// the paired t-test of "mean difference = 0".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paired {
    /// Number of pairs.
    pub n: usize,
    /// Mean of `a_i − b_i`.
    pub mean_diff: f64,
    /// Sample standard deviation of the differences (0 when n = 1).
    pub std_dev: f64,
    /// CI half-width of `mean_diff` at the requested level (0 when n = 1).
    pub half_width: f64,
    /// `mean_diff / (s/√n)`. When every difference is equal (s = 0): 0 if they are all 0,
    /// ±∞ otherwise. NaN when n = 1 (no test is possible).
    pub t: f64,
    /// Two-sided p-value of `t` with n − 1 degrees of freedom: 1 for t = 0, 0 for t = ±∞,
    /// NaN when n = 1.
    pub p_value: f64,
}

/// Paired difference `a − b` (e.g. meta-model minus best fixed λ over the same runs).
pub fn paired(a: &[f64], b: &[f64], level: f64) -> Result<Paired, StatsError> {
    check_level(level)?;
    if a.len() != b.len() {
        return Err(StatsError::LengthMismatch {
            a: a.len(),
            b: b.len(),
        });
    }
    if a.is_empty() {
        return Err(StatsError::Empty);
    }
    check_finite(a)?;
    check_finite(b)?;
    let diffs: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    check_finite(&diffs)?;
    let n = diffs.len();
    let (mean_diff, std_dev) = mean_sd(&diffs);
    if n < 2 {
        return Ok(Paired {
            n,
            mean_diff,
            std_dev,
            half_width: 0.0,
            t: f64::NAN,
            p_value: f64::NAN,
        });
    }
    let df = (n - 1) as f64;
    let se = std_dev / (n as f64).sqrt();
    let half_width = t_quantile(0.5 * (1.0 + level), df)? * se;
    let (t, p_value) = if se == 0.0 {
        if mean_diff == 0.0 {
            (0.0, 1.0)
        } else {
            (mean_diff.signum() * f64::INFINITY, 0.0)
        }
    } else {
        let t = mean_diff / se;
        (t, t_two_sided_p(t, df)?)
    };
    Ok(Paired {
        n,
        mean_diff,
        std_dev,
        half_width,
        t,
        p_value,
    })
}
