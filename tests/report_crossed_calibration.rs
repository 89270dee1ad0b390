//! Calibration of the pooled interval of the crossed design (replicates × test runs): on
//! synthetic designs y_rj = a_r + b_j + e_rj with known variance components (true mean 0),
//! how often does the 90% interval of `stats::crossed::crossed` cover 0?
//!
//! The grid: R ∈ {3, 5, 10} replicates, n ∈ {10, 20, 30} runs, and component triples
//! (σ²_rep, σ²_run, σ²_res) with zero and non-zero entries in several ratios; 10 000 seeded
//! trials per case. The coverage table is printed (`cargo test --release --test
//! report_crossed_calibration -- --nocapture`). What must hold:
//!
//! - wherever each component contributes ≥ 15% of Var(ȳ) = σ²_rep/R + σ²_run/n + σ²_res/(Rn),
//!   coverage within [0.88, 0.94];
//! - in every case ≥ 0.87 (where a component is near zero, truncating its negative estimates
//!   at zero over-covers: up to ≈ 0.97 on this grid);
//! - the interval this one replaced, the t-interval over the R replicate means, under-covers
//!   on the run-dominated cases (it cannot see σ²_run): far below 0.9 there.

use rayon::prelude::*;
use trmeta::rng::Rng;
use trmeta::stats::crossed::crossed;
use trmeta::stats::t_quantile;

const TRIALS: usize = 10_000;
const LEVEL: f64 = 0.9;

struct Case {
    r: usize,
    n: usize,
    var: [f64; 3],
}

impl Case {
    /// Each component's share of the variance of the grand mean.
    fn shares(&self) -> [f64; 3] {
        let (r, n) = (self.r as f64, self.n as f64);
        let parts = [self.var[0] / r, self.var[1] / n, self.var[2] / (r * n)];
        let total: f64 = parts.iter().sum();
        parts.map(|p| p / total)
    }
}

/// (coverage of the crossed interval, coverage of the t-interval over replicate means).
fn coverage(case: &Case, seed: u64) -> (f64, f64) {
    let mut rng = Rng::new(seed);
    let sd = case.var.map(f64::sqrt);
    // The old interval's quantile is the same in every trial (df = R − 1).
    let t_old = t_quantile(0.5 * (1.0 + LEVEL), (case.r - 1) as f64).expect("df ≥ 2");
    let (mut hit, mut hit_old) = (0usize, 0usize);
    let mut rows = vec![vec![0.0; case.n]; case.r];
    let mut b = vec![0.0; case.n];
    for _ in 0..TRIALS {
        for bj in b.iter_mut() {
            *bj = sd[1] * rng.normal();
        }
        for row in rows.iter_mut() {
            let a = sd[0] * rng.normal();
            for (y, bj) in row.iter_mut().zip(&b) {
                *y = a + bj + sd[2] * rng.normal();
            }
        }
        let c = crossed(&rows, LEVEL).expect("a valid design");
        if c.lo() <= 0.0 && 0.0 <= c.hi() {
            hit += 1;
        }
        let means: Vec<f64> = rows
            .iter()
            .map(|row| row.iter().sum::<f64>() / case.n as f64)
            .collect();
        let r = case.r as f64;
        let m = means.iter().sum::<f64>() / r;
        let s2 = means.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (r - 1.0);
        if m.abs() <= t_old * (s2 / r).sqrt() {
            hit_old += 1;
        }
    }
    (hit as f64 / TRIALS as f64, hit_old as f64 / TRIALS as f64)
}

#[test]
fn the_crossed_interval_covers_what_it_states_and_the_replicate_t_interval_does_not() {
    // Components: balanced, each one zero, each one dominant, and the run-dominated design of
    // a paper experiment (test-task variance ≫ meta-learning variance).
    let triples: [[f64; 3]; 10] = [
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.1, 0.1, 10.0],
        [0.3, 0.2, 5.0],
        [1.0, 4.0, 20.0],
        [0.02, 1.0, 0.5],
        [0.0, 1.0, 0.01],
    ];
    let mut cases = Vec::new();
    for &r in &[3usize, 5, 10] {
        for &n in &[10usize, 20, 30] {
            for var in triples {
                cases.push(Case { r, n, var });
            }
        }
    }
    println!(
        "{:>3} {:>3} {:>22} {:>20} {:>8} {:>8}",
        "R", "n", "σ²(rep, run, res)", "shares of Var(ȳ)", "crossed", "t over R"
    );
    let mut failures = Vec::new();
    let mut balanced = 0;
    let mut worst_old_run_dominated: f64 = 1.0;
    // Cases in parallel, each from its own seed: the table is the same for any thread count.
    let covered: Vec<(f64, f64)> = cases
        .par_iter()
        .enumerate()
        .map(|(i, case)| coverage(case, 0xC0FFEE + i as u64))
        .collect();
    for (case, &(cov, cov_old)) in cases.iter().zip(&covered) {
        let s = case.shares();
        println!(
            "{:>3} {:>3} {:>22} {:>20} {:>8.4} {:>8.4}",
            case.r,
            case.n,
            format!("{:?}", case.var),
            format!("{:.2} {:.2} {:.2}", s[0], s[1], s[2]),
            cov,
            cov_old
        );
        if s.iter().all(|&x| x >= 0.15) {
            balanced += 1;
            if !(0.88..=0.94).contains(&cov) {
                failures.push(format!(
                    "R={} n={} {:?}: coverage {cov} outside [0.88, 0.94]",
                    case.r, case.n, case.var
                ));
            }
        }
        if cov < 0.87 {
            failures.push(format!(
                "R={} n={} {:?}: coverage {cov} < 0.87",
                case.r, case.n, case.var
            ));
        }
        if s[1] >= 0.8 {
            worst_old_run_dominated = worst_old_run_dominated.min(cov_old);
        }
    }
    assert!(
        balanced >= 5,
        "the grid must hold cases where every component matters"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        worst_old_run_dominated < 0.2,
        "the replicate t-interval should under-cover when the run effect dominates (worst {worst_old_run_dominated})"
    );
}
