//! Aggregate statistics over a score matrix (strata × runs: one row per task or
//! architecture, its runs the columns), as Agarwal et al. (NeurIPS 2021, "Deep RL at the
//! Edge of the Statistical Precipice") define them and their `rliable` library computes them:
//!
//! - **mean** of all scores, and **median**: the median over strata of the per-stratum mean
//!   scores (rliable's `aggregate_median`; with one stratum, the mean);
//! - **interquartile mean** (IQM): the mean of the middle 50% of all scores, trimming
//!   ⌊0.25·n⌋ from each end of the sorted scores (scipy's `trim_mean(x, 0.25)`);
//! - **optimality gap** at γ: γ − mean(min(x, γ)), how far scores fall short of γ;
//! - **probability of improvement** P(X > Y): per stratum the Mann–Whitney statistic
//!   (1/(n·m)) Σᵢ Σⱼ S(xᵢ, yⱼ) with S = 1 if xᵢ > yⱼ, ½ if equal, 0 otherwise, averaged
//!   over strata;
//! - **stratified bootstrap** intervals: each replicate resamples every stratum's runs with
//!   replacement (its own count, independently per stratum and, for two matrices, per
//!   matrix), recomputes the statistic, and the interval is the percentile interval of the
//!   replicates at the level (numpy's linear-interpolation percentile, as `arch`'s
//!   `percentile` method uses);
//! - **performance profile**: the fraction of all scores above τ, for each τ.
//!
//! Every function is pure and sequential: the same inputs and seed give the same bits.
//! `analysis::aggregates` applies them to an experiment's test scores.

use crate::rng::Rng;

/// Scores sorted ascending by IEEE total order (NaNs last).
fn sorted(xs: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = xs.into_iter().collect();
    v.sort_by(f64::total_cmp);
    v
}

/// The left-to-right mean (NaN when empty).
fn mean_of(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// All scores of a matrix, row by row.
fn flat(m: &[Vec<f64>]) -> impl Iterator<Item = f64> + '_ {
    m.iter().flat_map(|r| r.iter().copied())
}

/// The mean of every score.
pub fn mean(m: &[Vec<f64>]) -> f64 {
    mean_of(&flat(m).collect::<Vec<_>>())
}

/// rliable's median: the median over strata of each stratum's mean score (the mean of the
/// two middle ones for an even count of strata; one stratum: its mean). A stratum without
/// scores has no mean (NaN, sorted last).
pub fn median(m: &[Vec<f64>]) -> f64 {
    let v = sorted(m.iter().map(|r| mean_of(r)));
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The interquartile mean of every score: ⌊n/4⌋ trimmed from each end, then the mean of
/// the rest in ascending order.
pub fn interquartile_mean(m: &[Vec<f64>]) -> f64 {
    let v = sorted(flat(m));
    let cut = v.len() / 4;
    mean_of(&v[cut..v.len() - cut])
}

/// γ − mean(min(x, γ)) over every score.
pub fn optimality_gap(m: &[Vec<f64>], gamma: f64) -> f64 {
    let clipped: Vec<f64> = flat(m).map(|x| x.min(gamma)).collect();
    gamma - mean_of(&clipped)
}

/// P(X > Y): the mean over strata of each stratum's Mann–Whitney U / (n·m), ties counting
/// ½. `x` and `y` have the same strata (rows), each with its own runs. Counted on the sorted
/// `y` (for each xᵢ, the yⱼ below it and the yⱼ equal to it), which gives the same value as
/// the sum over pairs: every count is an exact integer.
pub fn probability_of_improvement(x: &[Vec<f64>], y: &[Vec<f64>]) -> f64 {
    let per: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(xs, ys)| {
            let ys = sorted(ys.iter().copied());
            let (mut below, mut equal) = (0usize, 0usize);
            for &a in xs {
                let lo = ys.partition_point(|&b| b < a);
                let hi = ys.partition_point(|&b| b <= a);
                below += lo;
                equal += hi - lo;
            }
            (below as f64 + 0.5 * equal as f64) / (xs.len() * ys.len()) as f64
        })
        .collect();
    mean_of(&per)
}

/// The fraction of every score above τ, for each τ of `taus`.
pub fn performance_profile(m: &[Vec<f64>], taus: &[f64]) -> Vec<f64> {
    let all: Vec<f64> = flat(m).collect();
    taus.iter()
        .map(|&t| all.iter().filter(|&&x| x > t).count() as f64 / all.len() as f64)
        .collect()
}

/// numpy's `percentile(v, q)` with linear interpolation, `v` sorted ascending, q in [0, 100].
pub fn percentile_sorted(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = q / 100.0 * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let frac = pos - lo as f64;
    v[lo] + (v[hi] - v[lo]) * frac
}

/// One stratified resample of `m`: every row's runs drawn with replacement, as many as it has.
fn resample(m: &[Vec<f64>], rng: &mut Rng) -> Vec<Vec<f64>> {
    m.iter()
        .map(|row| (0..row.len()).map(|_| row[rng.below(row.len())]).collect())
        .collect()
}

/// The percentile intervals at `level` of the statistics `stat` computes (a vector, the
/// same length every time) over `reps` stratified bootstrap resamples of the matrices `ms`
/// (each resampled independently, in order, from one stream seeded by `seed`): one `(lo,
/// hi)` per statistic. Several statistics of one resample share it, as an interval of each
/// computed alone with the same seed would.
pub fn stratified_bootstrap(
    ms: &[&[Vec<f64>]],
    stat: impl Fn(&[Vec<Vec<f64>>]) -> Vec<f64>,
    reps: usize,
    level: f64,
    seed: u64,
) -> Vec<(f64, f64)> {
    let mut rng = Rng::new(seed);
    let mut columns: Vec<Vec<f64>> = Vec::new();
    for _ in 0..reps {
        let sample: Vec<Vec<Vec<f64>>> = ms.iter().map(|m| resample(m, &mut rng)).collect();
        let values = stat(&sample);
        if columns.is_empty() {
            columns = vec![Vec::with_capacity(reps); values.len()];
        }
        for (c, v) in columns.iter_mut().zip(values) {
            c.push(v);
        }
    }
    let tail = (1.0 - level) / 2.0 * 100.0;
    columns
        .into_iter()
        .map(|mut c| {
            c.sort_by(f64::total_cmp);
            (
                percentile_sorted(&c, tail),
                percentile_sorted(&c, 100.0 - tail),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: &[&[f64]]) -> Vec<Vec<f64>> {
        rows.iter().map(|r| r.to_vec()).collect()
    }

    #[test]
    fn point_estimates_by_hand() {
        // 1..=8 in two strata: IQM trims 2 from each end: mean(3, 4, 5, 6) = 4.5.
        let a = m(&[&[8.0, 1.0, 5.0, 3.0], &[2.0, 7.0, 4.0, 6.0]]);
        assert_eq!(interquartile_mean(&a), 4.5);
        // The strata's means 4.25 and 4.75: their median 4.5.
        assert_eq!(median(&a), 4.5);
        assert_eq!(mean(&a), 4.5);
        // 1..=10: ⌊10/4⌋ = 2 trimmed each end, mean(3..=8) = 5.5; an outlier does not move it.
        let b = m(&[&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 1e9]]);
        assert_eq!(interquartile_mean(&b), 5.5);
        // One stratum: the median over strata is its mean, which the outlier does move.
        assert_eq!(median(&b), mean(&b));
        // Optimality gap at γ = 1: 1 − mean(0.5, 1, 0.8) = 1 − 2.3/3.
        let c = m(&[&[0.5, 1.2], &[0.8]]);
        assert!((optimality_gap(&c, 1.0) - (1.0 - 2.3 / 3.0)).abs() < 1e-15);
        // Profile: fractions above τ.
        assert_eq!(
            performance_profile(&c, &[0.0, 0.6, 1.0, 2.0]),
            vec![1.0, 2.0 / 3.0, 1.0 / 3.0, 0.0]
        );
    }

    #[test]
    fn probability_of_improvement_by_hand() {
        // Stratum 1: x = {1, 2}, y = {1, 0}: (1,1) ½, (1,0) 1, (2,1) 1, (2,0) 1 → 3.5/4.
        // Stratum 2: x = {0}, y = {1, 2}: 0. Mean over strata: 0.4375.
        let x = m(&[&[1.0, 2.0], &[0.0]]);
        let y = m(&[&[1.0, 0.0], &[1.0, 2.0]]);
        assert_eq!(probability_of_improvement(&x, &y), (0.875 + 0.0) / 2.0);
        assert_eq!(probability_of_improvement(&x, &x), 0.5);
    }

    #[test]
    fn percentiles_interpolate_like_numpy() {
        // numpy.percentile([1, 2, 3, 4], [0, 25, 50, 2.5, 100]) = 1, 1.75, 2.5, 1.075, 4.
        let v = [1.0, 2.0, 3.0, 4.0];
        for (q, want) in [
            (0.0, 1.0),
            (25.0, 1.75),
            (50.0, 2.5),
            (2.5, 1.075),
            (100.0, 4.0),
        ] {
            assert!((percentile_sorted(&v, q) - want).abs() < 1e-12, "{q}");
        }
    }

    #[test]
    fn the_bootstrap_follows_the_resampling_distribution() {
        // One stratum {0, 1}: the resampled mean is 0, ½, 1 with probabilities ¼, ½, ¼, so
        // the 95% percentile interval is [0, 1] and the 40% one [0.5, 0.5] (its 30th and 70th
        // percentiles are ½, each about 7 standard errors of the sample counts away from a
        // jump); a constant stratum gives a point.
        let s = m(&[&[0.0, 1.0]]);
        let mean0 = |ms: &[Vec<Vec<f64>>]| vec![mean(&ms[0])];
        let one = |v: Vec<(f64, f64)>| v[0];
        assert_eq!(
            one(stratified_bootstrap(&[&s], mean0, 4000, 0.95, 7)),
            (0.0, 1.0)
        );
        assert_eq!(
            one(stratified_bootstrap(&[&s], mean0, 4000, 0.4, 7)),
            (0.5, 0.5)
        );
        let c = m(&[&[3.0, 3.0, 3.0], &[3.0]]);
        assert_eq!(
            one(stratified_bootstrap(&[&c], mean0, 100, 0.9, 1)),
            (3.0, 3.0)
        );
        // Strata are resampled within themselves: two strata {0, 0} and {1, 1} always give
        // a mean of ½, never a mixture that moves it.
        let st = m(&[&[0.0, 0.0], &[1.0, 1.0]]);
        assert_eq!(
            one(stratified_bootstrap(&[&st], mean0, 500, 0.99, 3)),
            (0.5, 0.5)
        );
        // The same seed, the same bits; another seed, another sample path.
        let wide = m(&[&[0.1, 0.7, 0.3, 0.9, 0.5], &[1.0, 0.2, 0.8]]);
        let iqm0 = |ms: &[Vec<Vec<f64>>]| vec![interquartile_mean(&ms[0])];
        let a = one(stratified_bootstrap(&[&wide], iqm0, 2000, 0.9, 11));
        assert_eq!(a, one(stratified_bootstrap(&[&wide], iqm0, 2000, 0.9, 11)));
        assert!(
            a.0 < interquartile_mean(&wide) && interquartile_mean(&wide) < a.1,
            "{a:?}"
        );
        // Two matrices (probability of improvement) are resampled independently.
        let x = m(&[&[1.0, 2.0, 3.0]]);
        let y = m(&[&[0.0, 0.5, 4.0]]);
        let poi = |ms: &[Vec<Vec<f64>>]| vec![probability_of_improvement(&ms[0], &ms[1])];
        let (lo, hi) = one(stratified_bootstrap(&[&x, &y], poi, 2000, 0.9, 5));
        let point = probability_of_improvement(&x, &y);
        assert!(lo < point && point < hi && (0.0..=1.0).contains(&lo) && hi <= 1.0);
    }
}
