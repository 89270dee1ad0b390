//! The values a spec may leave out: one function per default, named by `#[serde(default =
//! ...)]` in the types (and so also the `default` of the JSON Schema).

use super::types::CriterionName;

pub(crate) fn one() -> f64 {
    1.0
}

pub(crate) fn yes() -> bool {
    true
}

pub(crate) fn cg_tolerance() -> f64 {
    1e-10
}

pub(crate) fn ci_level() -> f64 {
    0.90
}

pub(crate) fn metric() -> CriterionName {
    CriterionName::MeanReturn
}
