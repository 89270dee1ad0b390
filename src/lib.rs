//! trmeta: a declarative experiment-spec compiler and reproducibility harness for
//! *Trust Region Meta Learning for Policy Optimization*.
//!
//! See `ARCHITECTURE.md` for the rooms, their invariants and the one flow. Lower rooms
//! (`rng`, `batch`, `env`, `policy`, `rollout`, `trpo`, `metafeatures`, `fqi`, `stats`) know
//! nothing of specs, stages or files.

pub mod analysis;
pub mod app;
pub mod batch;
pub mod dirset;
pub mod engine;
pub mod env;
pub mod experiment;
pub mod fqi;
pub mod golden;
pub mod json_f64;
pub mod metafeatures;
pub mod numeric;
pub mod outcome;
pub mod plan;
pub mod policy;
pub mod report;
pub mod rng;
pub mod rollout;
pub mod seed;
pub mod session;
pub mod spec;
pub mod stages;
pub mod stats;
pub mod store;
pub mod trpo;
