//! Student-t quantiles, p-values and confidence intervals against published and hand values.

use trmeta::stats::student::inc_beta;
use trmeta::stats::{mean_ci, paired, t_cdf, t_quantile, t_two_sided_p, StatsError};

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn t_quantiles_match_published_tables_to_1e_10() {
    // Reference values computed with mpmath at 40 digits (betainc + findroot); they agree
    // with printed t tables to the tables' precision.
    let cases = [
        (0.95, 29.0, 1.6991270265334972),
        (0.975, 10.0, 2.2281388519862742),
        (0.95, 1.0, 6.313751514675037),
        (0.995, 1.0, 63.656741162871524),
        (0.975, 2.0, 4.302652729749462),
        (0.95, 4.0, 2.131846786326649),
        (0.9, 9.0, 1.3830287383966325),
        (0.999, 3.0, 10.214531852407383),
        (0.975, 1000.0, 1.962339080826408),
        (0.75, 5.0, 0.7266868438004227),
    ];
    for (p, df, expected) in cases {
        let t = t_quantile(p, df).unwrap();
        assert!(
            close(t, expected, 1e-10),
            "t_{{{p},{df}}} = {t}, expected {expected}"
        );
        // Symmetry.
        assert_eq!(t_quantile(1.0 - p, df).unwrap(), -t);
    }
}

#[test]
fn t_quantile_at_huge_df_is_the_normal_quantile() {
    // z_{0.995} = 2.5758293035489008 (mpmath; A&S table 26.5 to its precision).
    let z = t_quantile(0.995, f64::INFINITY).unwrap();
    assert!(close(z, 2.5758293035489004, 1e-12), "{z}");
    let t = t_quantile(0.995, 1e7).unwrap();
    assert!(close(t, 2.5758297952037487, 1e-10), "{t}"); // mpmath, df = 1e7
    assert!(t > z, "t quantile exceeds the normal one");
    assert_eq!(t_quantile(0.5, 7.0).unwrap(), 0.0);
}

#[test]
fn t_quantile_inverts_the_cdf() {
    for df in [1.0, 2.0, 3.5, 7.0, 29.0, 120.0, 5000.0] {
        for p in [0.001, 0.05, 0.3, 0.6, 0.9, 0.95, 0.975, 0.9999] {
            let t = t_quantile(p, df).unwrap();
            let back = t_cdf(t, df).unwrap();
            assert!(close(back, p, 1e-12), "df {df} p {p}: cdf(q) = {back}");
        }
    }
}

#[test]
fn closed_form_cdfs_for_one_and_two_degrees_of_freedom() {
    // df = 1 is Cauchy: F(t) = ½ + atan(t)/π; df = 2: F(t) = ½ + t / (2 √(2 + t²)).
    for t in [-30.0, -2.0, -0.3, 0.0, 0.7, 1.0, 4.0, 100.0] {
        let cauchy = 0.5 + libm::atan(t) / std::f64::consts::PI;
        assert!(close(t_cdf(t, 1.0).unwrap(), cauchy, 1e-13), "df 1, t {t}");
        let two = 0.5 + t / (2.0 * (2.0 + t * t).sqrt());
        assert!(close(t_cdf(t, 2.0).unwrap(), two, 1e-13), "df 2, t {t}");
    }
}

#[test]
fn two_sided_p_values_match_known_values() {
    // mpmath (40 digits): 2·P(T > 2 | 10) = 0.073388034770740366;
    // 2·P(T > 1.6991270265334972 | 29) = 0.1 + 1e-16.
    let p = t_two_sided_p(2.0, 10.0).unwrap();
    assert!(close(p, 0.07338803477074037, 1e-10), "{p}");
    assert_eq!(t_two_sided_p(-2.0, 10.0).unwrap(), p);
    let p = t_two_sided_p(1.6991270265334972, 29.0).unwrap();
    assert!(close(p, 0.1, 1e-10), "{p}");
    assert_eq!(t_two_sided_p(0.0, 5.0).unwrap(), 1.0);
    assert_eq!(t_two_sided_p(f64::INFINITY, 5.0).unwrap(), 0.0);
}

#[test]
fn incomplete_beta_matches_closed_forms() {
    // I_x(a, 1) = x^a; I_x(1, b) = 1 − (1−x)^b; I_x(a, b) + I_{1−x}(b, a) = 1.
    for x in [0.01, 0.2, 0.5, 0.77, 0.999] {
        for a in [0.5, 1.0, 3.0, 12.5, 40.0] {
            assert!(
                close(inc_beta(a, 1.0, x), libm::pow(x, a), 1e-13),
                "a {a} x {x}"
            );
            assert!(
                close(inc_beta(1.0, a, x), 1.0 - libm::pow(1.0 - x, a), 1e-13),
                "b {a} x {x}"
            );
            let s = inc_beta(a, 2.5, x) + inc_beta(2.5, a, 1.0 - x);
            assert!((s - 1.0).abs() < 1e-14, "symmetry a {a} x {x}: {s}");
        }
    }
    assert!(inc_beta(-1.0, 1.0, 0.5).is_nan());
    assert!(inc_beta(1.0, 1.0, 1.5).is_nan());
}

#[test]
fn bad_arguments_are_errors() {
    assert_eq!(t_quantile(1.0, 5.0), Err(StatsError::Level(1.0)));
    assert_eq!(t_quantile(0.0, 5.0), Err(StatsError::Level(0.0)));
    assert!(t_quantile(f64::NAN, 5.0).is_err());
    assert_eq!(t_quantile(0.9, 0.0), Err(StatsError::DegreesOfFreedom(0.0)));
    assert!(t_two_sided_p(f64::NAN, 5.0).is_err());
    assert_eq!(mean_ci(&[], 0.9), Err(StatsError::Empty));
    assert_eq!(mean_ci(&[1.0], 1.5), Err(StatsError::Level(1.5)));
    assert!(matches!(
        mean_ci(&[1.0, f64::NAN], 0.9),
        Err(StatsError::NonFinite { index: 1, .. })
    ));
    assert_eq!(
        paired(&[1.0], &[1.0, 2.0], 0.9),
        Err(StatsError::LengthMismatch { a: 1, b: 2 })
    );
    assert!(paired(&[1.0, f64::INFINITY], &[1.0, 2.0], 0.9).is_err());
}

#[test]
fn ci_half_width_matches_a_hand_computation() {
    // 30 values 1..=30: mean 15.5, s² = n(n+1)/12 = 77.5, s/√n = √(77.5/30);
    // 90% CI: t_{0.95,29} = 1.6991270265334972.
    let values: Vec<f64> = (1..=30).map(f64::from).collect();
    let ci = mean_ci(&values, 0.90).unwrap();
    assert_eq!(ci.n, 30);
    assert_eq!(ci.mean, 15.5);
    assert!(close(ci.std_dev, 77.5f64.sqrt(), 1e-14));
    let expected = 1.6991270265334972 * (77.5f64 / 30.0).sqrt();
    assert!(close(ci.half_width, expected, 1e-12), "{}", ci.half_width);
    assert!(close(ci.half_width, 2.730964607075576, 1e-12));
    assert_eq!(ci.lo(), ci.mean - ci.half_width);
    assert_eq!(ci.hi(), ci.mean + ci.half_width);

    // Three values 1, 2, 6: mean 3, s² = (4 + 1 + 9)/2 = 7; 95% with t_{0.975,2}.
    let ci = mean_ci(&[1.0, 2.0, 6.0], 0.95).unwrap();
    let expected = 6.572410607728427; // 4.3026527297494618 × √(7/3)
    assert!(close(ci.half_width, expected, 1e-12));
}

#[test]
fn single_value_ci_has_zero_half_width_and_records_n() {
    let ci = mean_ci(&[4.25], 0.9).unwrap();
    assert_eq!(
        (ci.n, ci.mean, ci.half_width, ci.std_dev),
        (1, 4.25, 0.0, 0.0)
    );
}

#[test]
fn paired_difference_is_the_one_sample_test_of_differences() {
    // a − b = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11] − 4 → mean 2, s² = 11, se = 1, t = 2, df 10.
    let b: Vec<f64> = (0..11).map(|i| 10.0 + i as f64).collect();
    let a: Vec<f64> = b
        .iter()
        .enumerate()
        .map(|(i, x)| x + i as f64 + 1.0 - 4.0)
        .collect();
    let p = paired(&a, &b, 0.95).unwrap();
    assert_eq!(p.n, 11);
    assert!(close(p.mean_diff, 2.0, 1e-14));
    assert!(close(p.std_dev, 11f64.sqrt(), 1e-14));
    assert!(close(p.t, 2.0, 1e-14));
    assert!(close(p.p_value, 0.07338803477074037, 1e-9), "{}", p.p_value);
    assert!(close(p.half_width, 2.2281388519862742, 1e-12));
    // The same as the CI of the differences.
    let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
    let ci = mean_ci(&d, 0.95).unwrap();
    assert_eq!(ci.half_width, p.half_width);
}

#[test]
fn paired_degenerate_cases_are_defined() {
    let same = paired(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0], 0.9).unwrap();
    assert_eq!((same.t, same.p_value, same.half_width), (0.0, 1.0, 0.0));
    let shifted = paired(&[2.0, 3.0, 4.0], &[1.0, 2.0, 3.0], 0.9).unwrap();
    assert_eq!((shifted.t, shifted.p_value), (f64::INFINITY, 0.0));
    let one = paired(&[2.0], &[1.0], 0.9).unwrap();
    assert_eq!((one.n, one.mean_diff, one.half_width), (1, 1.0, 0.0));
    assert!(one.t.is_nan() && one.p_value.is_nan());
}
