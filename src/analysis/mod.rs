//! From an [`crate::outcome::Outcome`] (or tables read back) to typed results: the claims'
//! verdicts per replicate and pooled, their decisions, the aggregate claims, the replicate
//! summaries, the curves' statistics, the importances' ranks and the comparison of several
//! results directories.
//!
//! **Owns** every decision the results state (holds, refuted, undecided; the binding row of a
//! comparison; which methods a pool keeps) and the numbers behind them, each computed with
//! [`crate::stats`]. **Must not** format or write: no Markdown, no CSV, no file, no float
//! printed — a verdict carries *why* as a typed reason, and the report puts it in words.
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
