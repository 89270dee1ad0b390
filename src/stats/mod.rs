//! **Owns** every interval and p-value formula: the t distribution, mean and paired CIs, the
//! crossed design, rliable's aggregates and the stratified bootstrap, as pure numerics on slices.
//! **Must not** know of experiments, outcomes, methods, claims or files; uses only `rng`.
//!
//! Each formula is one function: [`mean_ci`] (a mean), [`paired`] (a paired difference, with
//! its t-test), [`crossed()`] (replicates × runs), their versions over the finite values
//! ([`finite`]), and the bootstrap percentile intervals of the aggregates
//! ([`aggregates::stratified_bootstrap`]).
//!
//! - [`student`]: the t distribution (CDF, quantile, two-sided p-value) from the regularized
//!   incomplete beta function; [`Ci`], [`Paired`], [`StatsError`].
//! - [`crossed`]: the two-way random-effects design replicate × run, Satterthwaite df, and the
//!   design that would bring its half-width under a gap.
//! - [`finite`]: the same intervals over the finite values of a sample (the one place the
//!   curves, summary, claims and replicates reach for).
//! - [`aggregates`]: mean, median, IQM, optimality gap, P(X > Y), the performance profile and
//!   the stratified bootstrap, as rliable defines them.
//!
//! Every function is sequential with a fixed evaluation order and uses `libm`: the same
//! inputs give the same bits on every CPU.

pub mod aggregates;
pub mod crossed;
pub mod finite;
pub mod student;

pub use crossed::{crossed, CrossedCi};
pub use finite::{ci_of_finite, crossed_finite, differences, finite_part, paired_finite};
pub use student::{mean_ci, paired, t_cdf, t_quantile, t_two_sided_p, Ci, Paired, StatsError};
