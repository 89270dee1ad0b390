//! The aggregate statistics (`src/stats/aggregates.rs`) against their published definitions
//! (Agarwal et al. 2021, rliable), computed here by hand or re-derived step by step: the IQM
//! of a fixed matrix, the stratified bootstrap by its documented resampling scheme, and the
//! probability of improvement as the pairwise Mann–Whitney sum.

use trmeta::rng::Rng;
use trmeta::stats::aggregates::{
    interquartile_mean, mean, median, optimality_gap, percentile_sorted, performance_profile,
    probability_of_improvement, stratified_bootstrap,
};

mod cli_common;
use cli_common::improvement_by_pairs;

fn m(rows: &[&[f64]]) -> Vec<Vec<f64>> {
    rows.iter().map(|r| r.to_vec()).collect()
}

#[test]
fn a_fixed_matrix_by_hand() {
    // Two strata of four runs: sorted 0.1 0.2 0.3 0.4 0.5 0.6 0.8 0.9; ⌊8/4⌋ = 2 trimmed from
    // each end leaves 0.3 0.4 0.5 0.6 (scipy.stats.trim_mean(x, 0.25) = 0.45).
    let a = m(&[&[0.1, 0.4, 0.9, 0.3], &[0.8, 0.2, 0.6, 0.5]]);
    assert_eq!(interquartile_mean(&a), (0.3 + 0.4 + 0.5 + 0.6) / 4.0);
    // rliable's median: of the strata's means 0.425 and 0.525.
    let means = [(0.1 + 0.4 + 0.9 + 0.3) / 4.0, (0.8 + 0.2 + 0.6 + 0.5) / 4.0];
    assert_eq!(median(&a), (means[0] + means[1]) / 2.0);
    let all = [0.1, 0.4, 0.9, 0.3, 0.8, 0.2, 0.6, 0.5];
    assert_eq!(mean(&a), all.iter().sum::<f64>() / 8.0);
    // Optimality gap at γ = 0.5: 0.5 − mean(0.1, 0.4, 0.5, 0.3, 0.5, 0.2, 0.5, 0.5).
    let clipped = [0.1, 0.4, 0.5, 0.3, 0.5, 0.2, 0.5, 0.5];
    assert_eq!(
        optimality_gap(&a, 0.5),
        0.5 - clipped.iter().sum::<f64>() / 8.0
    );
    // Fraction above τ: 8/8 above 0, 5/8 above 0.35 (0.4 0.9 0.8 0.6 0.5), 0 above 0.9.
    assert_eq!(
        performance_profile(&a, &[0.0, 0.35, 0.9]),
        vec![1.0, 5.0 / 8.0, 0.0]
    );
    // A diverged run (−∞) is the worst score: the IQM trims it, the mean does not.
    let d = m(&[&[f64::NEG_INFINITY, 1.0, 2.0, 3.0]]);
    assert_eq!(interquartile_mean(&d), 1.5);
    assert_eq!(mean(&d), f64::NEG_INFINITY);
}

#[test]
fn every_point_estimate_on_a_three_stratum_matrix_by_hand() {
    // Three strata of 3, 2 and 4 runs (rliable's tasks), and a baseline with 1, 2 and 1.
    let x = m(&[&[0.2, 0.4, 0.9], &[0.1, 0.3], &[0.6, 1.0, 0.8, 1.2]]);
    let y = m(&[&[0.4], &[0.3, 0.0], &[0.8]]);
    // Mean of all nine scores: 5.5 / 9.
    assert!((mean(&x) - 5.5 / 9.0).abs() < 1e-15);
    // Median over strata of the strata's means 0.5, 0.2, 0.9: 0.5 (the median of all nine
    // scores would be 0.6).
    assert!((median(&x) - 0.5).abs() < 1e-15, "{}", median(&x));
    // IQM: sorted 0.1 0.2 | 0.3 0.4 0.6 0.8 0.9 | 1.0 1.2, ⌊9/4⌋ = 2 trimmed each end: 3.0 / 5.
    assert!((interquartile_mean(&x) - 0.6).abs() < 1e-15);
    // Optimality gap at γ = 1: 1 − mean(0.2, 0.4, 0.9, 0.1, 0.3, 0.6, 1, 0.8, 1) = 1 − 5.3 / 9.
    assert!((optimality_gap(&x, 1.0) - (1.0 - 5.3 / 9.0)).abs() < 1e-15);
    // P(X > Y) per stratum: {0.2, 0.4, 0.9} vs 0.4: 0 + ½ + 1 of 3; {0.1, 0.3} vs {0.3, 0}:
    // (0 + 1) + (½ + 1) of 4; {0.6, 1, 0.8, 1.2} vs 0.8: 0 + 1 + ½ + 1 of 4. Their mean:
    assert_eq!(
        probability_of_improvement(&x, &y),
        (1.5 / 3.0 + 2.5 / 4.0 + 2.5 / 4.0) / 3.0
    );
}

#[test]
fn probability_of_improvement_by_hand_and_as_the_pairwise_sum() {
    // Stratum 1: x = {3, 1}, y = {1, 2, 0}: 3 beats all three, 1 ties 1 (½), loses to 2,
    // beats 0: 4.5 / 6. Stratum 2: x = {2}, y = {2, 5}: ½ / 2. Mean over strata: ½.
    let x = m(&[&[3.0, 1.0], &[2.0]]);
    let y = m(&[&[1.0, 2.0, 0.0], &[2.0, 5.0]]);
    assert_eq!(probability_of_improvement(&x, &y), (0.75 + 0.25) / 2.0);
    // The counting form equals the double sum over pairs, bit for bit, on matrices with many
    // ties and −∞.
    let mut rng = Rng::new(3);
    for _ in 0..50 {
        let draw = |rng: &mut Rng, n: usize| -> Vec<f64> {
            (0..n)
                .map(|_| match rng.below(7) {
                    0 => f64::NEG_INFINITY,
                    k => (k % 4) as f64 * 0.5,
                })
                .collect()
        };
        let strata = 1 + rng.below(3);
        let x: Vec<Vec<f64>> = (0..strata)
            .map(|_| {
                let n = 1 + rng.below(9);
                draw(&mut rng, n)
            })
            .collect();
        let y: Vec<Vec<f64>> = (0..strata)
            .map(|_| {
                let n = 1 + rng.below(9);
                draw(&mut rng, n)
            })
            .collect();
        let want = improvement_by_pairs(&x, &y);
        assert_eq!(probability_of_improvement(&x, &y), want);
    }
}

/// numpy.percentile(v, q) (linear interpolation) on sorted `v`, written out again.
fn numpy_percentile(v: &[f64], q: f64) -> f64 {
    let pos = q / 100.0 * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

#[test]
fn the_bootstrap_follows_its_documented_resampling_scheme() {
    // The scheme: one stream Rng::new(seed); per resample, per matrix in order, per stratum
    // in order, as many draws `below(len)` as the stratum has runs; the statistic of each
    // resample; the percentile interval (numpy's linear interpolation) of the sorted values.
    let x = m(&[&[0.2, 0.9, 0.4], &[0.7, 0.1]]);
    let y = m(&[&[0.5, 0.3], &[0.6, 0.8, 0.0, 0.4]]);
    let (reps, level, seed) = (301, 0.9, 42);
    let stat = |s: &[Vec<Vec<f64>>]| {
        vec![
            interquartile_mean(&s[0]),
            probability_of_improvement(&s[0], &s[1]),
        ]
    };
    let got = stratified_bootstrap(&[&x, &y], stat, reps, level, seed);

    let mut rng = Rng::new(seed);
    let (mut iqms, mut pois) = (Vec::new(), Vec::new());
    for _ in 0..reps {
        let mut draw = |mat: &[Vec<f64>]| -> Vec<Vec<f64>> {
            mat.iter()
                .map(|row| (0..row.len()).map(|_| row[rng.below(row.len())]).collect())
                .collect()
        };
        let (rx, ry) = (draw(&x), draw(&y));
        iqms.push(interquartile_mean(&rx));
        pois.push(probability_of_improvement(&rx, &ry));
    }
    for (values, (lo, hi)) in [iqms, pois].iter_mut().zip(&got) {
        values.sort_by(f64::total_cmp);
        assert_eq!(numpy_percentile(values, 5.0), *lo);
        assert_eq!(numpy_percentile(values, 95.0), *hi);
        assert_eq!(percentile_sorted(values, 5.0), *lo);
    }
    // Strata are resampled within themselves: {0, 0} and {1, 1} always average ½.
    let st = m(&[&[0.0, 0.0], &[1.0, 1.0]]);
    assert_eq!(
        stratified_bootstrap(&[&st], |s| vec![mean(&s[0])], 200, 0.99, 9),
        vec![(0.5, 0.5)]
    );
}
