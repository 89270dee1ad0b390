//! **Owns** every decision the results state and the numbers behind them: an outcome (or rows
//! read back) in, typed verdicts, intervals, aggregates, ranks and comparisons out, on `stats`.
//! **Must not** format or write: no Markdown, CSV, file or printed float; never uses `report`.
//!
//! The decisions: holds, refuted or undecided per claim, replicate and pool; the binding row of
//! a comparison; which methods a pool keeps. A verdict carries *why* as a typed reason, and the
//! report puts it in words.
//!
//! - [`curves`]: per (architecture, method, step) the CIs of return and λ; meta's curve pooled
//!   over the replicates; a validation candidate's interval.
//! - [`summary`]: the numbers of `summary.md` (per method, and meta − best fixed λ paired).
//! - [`replicates`]: every replicate × architecture × method, and each pooled over the
//!   replicates on the crossed design.
//! - [`claims`] and [`decide`]: the claims' verdicts (per replicate, pooled) and where each
//!   interval stands against its bound.
//! - [`aggregates`]: rliable's aggregates of the test scores with their bootstrap intervals,
//!   P(meta > method) and the aggregate claims; [`pooled`] the same across experiments.
//! - [`importance`]: the ranks of the chosen model's importances.
//! - [`compare`] and [`stability`]: results directories side by side, and how stable the
//!   verdicts are across master seeds.
//!
//! **Invariant: one direction.** `analysis` uses `stats`, `outcome` and the experiment's
//! vocabulary; the report uses `analysis`, never the reverse (`tests/architecture_rooms.rs`).

pub mod aggregates;
pub mod claims;
pub mod compare;
pub mod curves;
pub mod decide;
pub mod error;
pub mod importance;
pub mod pooled;
pub mod replicates;
pub mod stability;
pub mod summary;

pub use claims::{ArchVerdict, ClaimVerdict, PooledVerdict, ReplicateVerdict};
pub use error::AnalysisError;
