//! The pooled interval of a crossed design: replicates × test runs, one value per cell.
//!
//! **Why a crossed design.** Every replicate of an experiment has its own meta-dataset, FQI
//! fit, validation and model, and every replicate meets the *same* test runs (run j of every
//! replicate and of every baseline shares its task, initial policy and rollout noise: common
//! random numbers). A value `y_rj` (meta's score, or meta − a baseline) of replicate r on run
//! j therefore carries a replicate effect, a run effect and their interaction:
//!
//! ```text
//! y_rj = μ + a_r + b_j + e_rj,   a_r ~ (0, σ²_rep), b_j ~ (0, σ²_run), e_rj ~ (0, σ²_res)
//! ```
//!
//! and the grand mean ȳ over R replicates and n runs has
//! `Var(ȳ) = σ²_rep/R + σ²_run/n + σ²_res/(R n)`. The target is μ: the expectation over the
//! meta-learning's randomness *and* the task distribution, not over the 30 tasks drawn. A
//! t-interval over the R replicate means sees only `σ²_rep/R + σ²_res/(R n)` and misses
//! `σ²_run/n` (a test set that favours one side shifts every replicate alike), so it cannot be
//! wider than the tasks allow; this interval includes it.
//!
//! **Method** (two-way random-effects ANOVA without replication; Searle, Casella & McCulloch,
//! *Variance Components*, 1992, §4.6; Satterthwaite, *Biometrics Bulletin* 2, 1946). The
//! mean squares of rows (replicates), columns (runs) and the residual,
//!
//! ```text
//! MS_rep = n Σ_r (ȳ_r· − ȳ)² / (R−1)           E = σ²_res + n σ²_rep
//! MS_run = R Σ_j (ȳ_·j − ȳ)² / (n−1)           E = σ²_res + R σ²_run
//! MS_res = Σ_rj (y_rj − ȳ_r· − ȳ_·j + ȳ)² / ((R−1)(n−1))    E = σ²_res
//! ```
//!
//! give the components σ̂²_rep = (MS_rep − MS_res)/n, σ̂²_run = (MS_run − MS_res)/R,
//! σ̂²_res = MS_res, **each truncated at zero** (a negative estimate is read as no such
//! effect). The variance of the grand mean, V̂ = σ̂²_rep/R + σ̂²_run/n + σ̂²_res/(R n), is
//! then a linear combination Σ c_i MS_i of the mean squares (without truncation
//! `(MS_rep + MS_run − MS_res)/(R n)`; a truncated component drops its mean square and the
//! residual's coefficient moves accordingly), and its Satterthwaite degrees of freedom are
//! `ν = V̂² / Σ (c_i MS_i)²/ν_i`. The interval is `ȳ ± t_{(1+level)/2, ν} √V̂`; the p-value is
//! that of `ȳ/√V̂` on ν degrees of freedom. The test suite's calibration test
//! (`tests/report_crossed_calibration.rs`) measures its coverage on synthetic designs with
//! known components.
//!
//! **Degenerate designs.** With one replicate the replicate effect cannot be seen: callers use
//! the replicate's own paired test (the design is the n runs). With one run (R ≥ 2) the run
//! effect cannot be seen: the interval is the t-interval over the R values, df R − 1. When
//! V̂ = 0 (every cell alike up to the additive effects being 0) the half-width is 0 and the
//! test is decided by the sign of ȳ, as [`super::student::paired`] does.
//!
//! **Power.** [`CrossedCi::half_width_at`] projects the half-width to another design (R′
//! replicates, n′ runs) from the estimated components, with the Satterthwaite ν of the
//! expected mean squares there; [`runs_to_decide`] finds the fewest runs that would bring the
//! half-width under a given gap.
//!
//! Every function is pure and sequential (fixed summation order, `libm`-free arithmetic and
//! [`super::student`]' t distribution): the same values give the same bits on every CPU.

use super::student::{t_quantile, t_two_sided_p, Paired, StatsError};

/// The pooled interval of a crossed design (R ≥ 2 replicates × n ≥ 1 runs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossedCi {
    /// Replicates (rows) and runs (columns) of the design.
    pub replicates: usize,
    pub runs: usize,
    /// The grand mean: the mean of the replicate means (each summed over runs in order).
    pub mean: f64,
    /// Estimated variance components, truncated at zero (σ²_run is 0 with one run).
    pub var_replicate: f64,
    pub var_run: f64,
    pub var_residual: f64,
    /// √V̂, the standard error of the grand mean.
    pub se: f64,
    /// Satterthwaite degrees of freedom (R − 1 with one run).
    pub df: f64,
    /// `t_{(1+level)/2, df} · se` (0 when se = 0).
    pub half_width: f64,
    /// `mean / se`: ±∞ when se = 0 and mean ≠ 0, 0 when both are 0.
    pub t: f64,
    /// Two-sided p-value of `t` on `df`.
    pub p_value: f64,
    /// The level the half-width is at.
    pub level: f64,
}

impl CrossedCi {
    /// One replicate's paired test as a design of one replicate: the replicate effect is not
    /// seen (0), the run and residual variance are one (the differences' s², as the run
    /// component), df n − 1: [`CrossedCi::half_width_at`] then projects the paired t-interval
    /// to other run counts.
    pub fn one_replicate(p: &Paired, level: f64) -> CrossedCi {
        let n = p.n as f64;
        CrossedCi {
            replicates: 1,
            runs: p.n,
            mean: p.mean_diff,
            var_replicate: 0.0,
            var_run: p.std_dev * p.std_dev,
            var_residual: 0.0,
            se: p.std_dev / n.sqrt(),
            df: n - 1.0,
            half_width: p.half_width,
            t: p.t,
            p_value: p.p_value,
            level,
        }
    }

    /// Lower end, `mean − half_width`.
    pub fn lo(&self) -> f64 {
        self.mean - self.half_width
    }
    /// Upper end, `mean + half_width`.
    pub fn hi(&self) -> f64 {
        self.mean + self.half_width
    }

    /// The variance of the grand mean the components imply for `replicates` × `runs`.
    pub fn variance_at(&self, replicates: usize, runs: usize) -> f64 {
        let (r, n) = (replicates as f64, runs as f64);
        self.var_replicate / r + self.var_run / n + self.var_residual / (r * n)
    }

    /// The half-width the components imply for a design of `replicates` × `runs` (both ≥ 1),
    /// with the Satterthwaite ν of that design's expected mean squares.
    pub fn half_width_at(&self, replicates: usize, runs: usize) -> Result<f64, StatsError> {
        let (r, n) = (replicates.max(1) as f64, runs.max(1) as f64);
        let ms_rep = self.var_residual + n * self.var_replicate;
        let ms_run = self.var_residual + r * self.var_run;
        let ms_res = self.var_residual;
        let c = coefficients(self.var_replicate > 0.0, self.var_run > 0.0);
        let (v, df) = combine(
            [ms_rep, ms_run, ms_res],
            c,
            [r - 1.0, n - 1.0, (r - 1.0) * (n - 1.0)],
            r * n,
        );
        if v <= 0.0 {
            return Ok(0.0);
        }
        Ok(t_quantile(0.5 * (1.0 + self.level), df)? * v.sqrt())
    }
}

/// Which mean squares V̂ combines, by which components survived truncation: the coefficients
/// of (MS_rep, MS_run, MS_res) in `R n · V̂`.
fn coefficients(rep: bool, run: bool) -> [f64; 3] {
    let (a, b) = (f64::from(u8::from(rep)), f64::from(u8::from(run)));
    [a, b, 1.0 - a - b]
}

/// `V̂ = Σ c_i MS_i / cells` and its Satterthwaite ν (terms with a zero coefficient or zero
/// degrees of freedom left out).
fn combine(ms: [f64; 3], c: [f64; 3], dfs: [f64; 3], cells: f64) -> (f64, f64) {
    let mut v = 0.0;
    let mut denom = 0.0;
    for i in 0..3 {
        if c[i] == 0.0 || dfs[i] <= 0.0 {
            continue;
        }
        let term = c[i] * ms[i] / cells;
        v += term;
        denom += term * term / dfs[i];
    }
    let df = if denom > 0.0 {
        v * v / denom
    } else {
        f64::INFINITY
    };
    (v, df)
}

/// The pooled interval at `level` of the design `rows` (one row per replicate, every row the
/// same runs in the same order). Needs R ≥ 2 rows of n ≥ 1 finite values each.
pub fn crossed(rows: &[Vec<f64>], level: f64) -> Result<CrossedCi, StatsError> {
    if !(level > 0.0 && level < 1.0) {
        return Err(StatsError::Level(level));
    }
    let r = rows.len();
    let n = rows.first().map_or(0, Vec::len);
    if r < 2 || n == 0 {
        return Err(StatsError::Empty);
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != n {
            return Err(StatsError::LengthMismatch { a: n, b: row.len() });
        }
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err(StatsError::NonFinite {
                index: i * n + j,
                value: row[j],
            });
        }
    }
    let (rf, nf) = (r as f64, n as f64);
    let row_means: Vec<f64> = rows
        .iter()
        .map(|row| row.iter().sum::<f64>() / nf)
        .collect();
    let mean = row_means.iter().sum::<f64>() / rf;
    let col_means: Vec<f64> = (0..n)
        .map(|j| rows.iter().map(|row| row[j]).sum::<f64>() / rf)
        .collect();
    let ss_rep: f64 = row_means
        .iter()
        .map(|m| (m - mean) * (m - mean))
        .sum::<f64>()
        * nf;
    let ss_run: f64 = col_means
        .iter()
        .map(|m| (m - mean) * (m - mean))
        .sum::<f64>()
        * rf;
    let mut ss_res = 0.0;
    for (row, rm) in rows.iter().zip(&row_means) {
        for (y, cm) in row.iter().zip(&col_means) {
            let e = y - rm - cm + mean;
            ss_res += e * e;
        }
    }
    let (df_rep, df_run, df_res) = (rf - 1.0, nf - 1.0, (rf - 1.0) * (nf - 1.0));
    let ms_rep = ss_rep / df_rep;
    let (var_replicate, var_run, var_residual, v, df) = if n == 1 {
        // One run: the R values are all there is; the run effect is not separable.
        (ms_rep, 0.0, 0.0, ms_rep / rf, df_rep)
    } else {
        let ms_run = ss_run / df_run;
        let ms_res = ss_res / df_res;
        let var_rep = ((ms_rep - ms_res) / nf).max(0.0);
        let var_run = ((ms_run - ms_res) / rf).max(0.0);
        let c = coefficients(var_rep > 0.0, var_run > 0.0);
        let (v, df) = combine(
            [ms_rep, ms_run, ms_res],
            c,
            [df_rep, df_run, df_res],
            rf * nf,
        );
        (var_rep, var_run, ms_res, v, df)
    };
    let se = v.max(0.0).sqrt();
    let (half_width, t, p_value) = if se == 0.0 {
        if mean == 0.0 {
            (0.0, 0.0, 1.0)
        } else {
            (0.0, mean.signum() * f64::INFINITY, 0.0)
        }
    } else {
        let t = mean / se;
        (
            t_quantile(0.5 * (1.0 + level), df)? * se,
            t,
            t_two_sided_p(t, df)?,
        )
    };
    Ok(CrossedCi {
        replicates: r,
        runs: n,
        mean,
        var_replicate,
        var_run,
        var_residual,
        se,
        df,
        half_width,
        t,
        p_value,
        level,
    })
}

/// The most runs [`runs_to_decide`] looks at: beyond it a verdict is called out of reach.
pub const MAX_RUNS: usize = 1_000_000;

/// The fewest test runs n′ (at `replicates` replicates) whose projected half-width is below
/// `gap` (the distance of the estimate from the claim's bound), or `None` when even
/// [`MAX_RUNS`] runs do not bring it there — the replicate variance alone is too large, and
/// more replicates are needed ([`replicates_to_decide`]).
pub fn runs_to_decide(
    ci: &CrossedCi,
    replicates: usize,
    gap: f64,
) -> Result<Option<usize>, StatsError> {
    smallest(|n| ci.half_width_at(replicates, n), 2, MAX_RUNS, gap)
}

/// The fewest replicates R′ (at `runs` runs) whose projected half-width is below `gap`, or
/// `None` beyond [`MAX_RUNS`].
pub fn replicates_to_decide(
    ci: &CrossedCi,
    runs: usize,
    gap: f64,
) -> Result<Option<usize>, StatsError> {
    smallest(|r| ci.half_width_at(r, runs), 2, MAX_RUNS, gap)
}

/// The smallest factor k ≥ 2 by which scaling both the replicates and the runs (R k × n k)
/// brings the projected half-width below `gap` — for a gap that neither more runs nor more
/// replicates alone can close — or `None` beyond [`MAX_RUNS`] runs.
pub fn scale_to_decide(ci: &CrossedCi, gap: f64) -> Result<Option<usize>, StatsError> {
    let (r, n) = (ci.replicates.max(1), ci.runs.max(1));
    smallest(|k| ci.half_width_at(r * k, n * k), 2, MAX_RUNS / n, gap)
}

/// The smallest k in [lo, hi] with `half(k) < gap`, for a `half` that decreases in k, by
/// doubling then bisection.
fn smallest(
    half: impl Fn(usize) -> Result<f64, StatsError>,
    lo: usize,
    hi: usize,
    gap: f64,
) -> Result<Option<usize>, StatsError> {
    if gap.is_nan() || gap <= 0.0 {
        return Ok(None);
    }
    if half(lo)? < gap {
        return Ok(Some(lo));
    }
    let (mut bad, mut good) = (lo, lo);
    loop {
        if good >= hi {
            if half(hi)? < gap {
                good = hi;
                break;
            }
            return Ok(None);
        }
        good = (good * 2).min(hi);
        if half(good)? < gap {
            break;
        }
        bad = good;
    }
    while good - bad > 1 {
        let mid = bad + (good - bad) / 2;
        if half(mid)? < gap {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Ok(Some(good))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_two_by_three() {
        // y = [[1, 2, 6], [3, 5, 7]]: row means 3, 5; column means 2, 3.5, 6.5; grand 4.
        // SS_rep = 3·(1 + 1) = 6, SS_run = 2·(4 + 0.25 + 6.25) = 21, SS_res = 28 + ... :
        // total SS = 9+4+4+1+1+9 = 28, so SS_res = 28 − 6 − 21 = 1.
        let rows = vec![vec![1.0, 2.0, 6.0], vec![3.0, 5.0, 7.0]];
        let c = crossed(&rows, 0.9).unwrap();
        assert_eq!(c.mean, 4.0);
        // MS_rep = 6, MS_run = 10.5, MS_res = 0.5: both components positive.
        assert!((c.var_replicate - (6.0 - 0.5) / 3.0).abs() < 1e-12);
        assert!((c.var_run - (10.5 - 0.5) / 2.0).abs() < 1e-12);
        assert!((c.var_residual - 0.5).abs() < 1e-12);
        let v = (6.0 + 10.5 - 0.5) / 6.0;
        assert!((c.se - f64::sqrt(v)).abs() < 1e-12);
        // ν = V² / [(6/6)²/1 + (10.5/6)²/2 + (0.5/6)²/2].
        let df = v * v / (1.0 + (10.5f64 / 6.0).powi(2) / 2.0 + (0.5f64 / 6.0).powi(2) / 2.0);
        assert!((c.df - df).abs() < 1e-12, "{} vs {df}", c.df);
        let t = t_quantile(0.95, df).unwrap();
        assert!((c.half_width - t * v.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn one_run_is_the_t_interval_over_replicates() {
        let rows = vec![vec![1.0], vec![2.0], vec![4.0]];
        let c = crossed(&rows, 0.9).unwrap();
        let m = super::super::student::mean_ci(&[1.0, 2.0, 4.0], 0.9).unwrap();
        assert!((c.half_width - m.half_width).abs() < 1e-12);
        assert_eq!(c.df, 2.0);
    }

    #[test]
    fn constant_rows_have_zero_width_and_a_decided_sign() {
        let c = crossed(&[vec![0.5, 0.5], vec![0.5, 0.5]], 0.9).unwrap();
        assert_eq!((c.half_width, c.p_value), (0.0, 0.0));
        assert_eq!(c.t, f64::INFINITY);
    }

    #[test]
    fn bad_designs_are_errors() {
        assert!(crossed(&[vec![1.0, 2.0]], 0.9).is_err());
        assert!(crossed(&[vec![1.0, 2.0], vec![1.0]], 0.9).is_err());
        assert!(crossed(&[vec![1.0, f64::NEG_INFINITY], vec![1.0, 2.0]], 0.9).is_err());
        assert!(crossed(&[vec![1.0, 2.0], vec![1.0, 3.0]], 1.0).is_err());
    }

    #[test]
    fn more_runs_never_widen_and_runs_to_decide_is_the_first_that_fits() {
        let rows = vec![
            vec![0.3, -0.2, 1.1, 0.4, 0.0],
            vec![0.1, -0.5, 0.9, 0.8, 0.2],
            vec![0.6, 0.1, 1.4, 0.3, -0.1],
        ];
        let c = crossed(&rows, 0.9).unwrap();
        let gap = 0.5 * c.half_width;
        let n = runs_to_decide(&c, 3, gap).unwrap();
        if let Some(n) = n {
            assert!(c.half_width_at(3, n).unwrap() < gap);
            assert!(c.half_width_at(3, n - 1).unwrap() >= gap || n == 2);
        } else {
            // Out of reach only when the replicate share alone exceeds the gap.
            assert!(c.half_width_at(3, MAX_RUNS).unwrap() >= gap);
        }
        assert!(c.half_width_at(3, 50).unwrap() <= c.half_width_at(3, 10).unwrap());
    }
}
