//! The model file (TOML): its tables as serde reads them, every value with its byte span,
//! and the way from a string value to its expression's place in the file.

use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use super::ModelError;

/// A whole model file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// The environment's name (the tables' `env` column when a spec uses the model).
    pub name: Spanned<String>,
    #[serde(default)]
    pub description: String,
    /// Default episode horizon.
    pub horizon: Spanned<toml::Value>,
    /// Default discount γ, in (0, 1].
    pub gamma: Spanned<toml::Value>,
    /// `name = expression` of numbers known before any task: each may use `pi`, `e` and the
    /// constants above it.
    #[serde(default)]
    pub constants: Vec<Spanned<String>>,
    /// Task parameters, in their fixed order.
    #[serde(default, rename = "param")]
    pub params: Vec<ParamFile>,
    /// State variables, in their fixed order (the order of the initial draws).
    #[serde(rename = "state")]
    pub states: Spanned<Vec<StateFile>>,
    /// Observations; when absent, the state itself with each variable's `scale`.
    #[serde(default, rename = "observation")]
    pub observations: Vec<ObservationFile>,
    pub action: Spanned<ActionFile>,
    pub step: StepFile,
}

/// `[step]`: one transition.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepFile {
    /// `name = expression` in order: `x' = …` assigns state `x`'s next value (unassigned:
    /// unchanged), other names are intermediates.
    #[serde(default)]
    pub assign: Vec<Spanned<String>>,
    /// The reward (after every assignment).
    pub reward: Spanned<String>,
    /// Whether the step ends the episode (a truth value; after every assignment).
    pub done: Spanned<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamFile {
    pub name: Spanned<String>,
    pub default: Spanned<toml::Value>,
    /// Allowed values: a union of disjoint intervals in increasing order, each `> a`,
    /// `>= a`, `< b`, `<= b`, `[a, b]`, `(a, b)`, `[a, b)`, `(a, b]` or `finite` (the
    /// default); the ends are constant expressions.
    #[serde(default)]
    pub allowed: Vec<Spanned<String>>,
    /// Why the values are restricted (shown in errors).
    #[serde(default)]
    pub why: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateFile {
    pub name: Spanned<String>,
    /// The initial value: an expression of the task parameters that may draw.
    pub init: Spanned<String>,
    /// The fixed scale the policy divides the observation by, when observations are the
    /// state.
    #[serde(default)]
    pub scale: Option<Spanned<toml::Value>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationFile {
    pub name: Spanned<String>,
    /// An expression of the state and the task parameters.
    pub value: Spanned<String>,
    pub scale: Spanned<toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionFile {
    /// Action dimension d_a ≥ 1.
    pub dim: Spanned<toml::Value>,
    /// Component names (default `a` for one component, `a1`, `a2`, … for more).
    #[serde(default)]
    pub names: Option<Spanned<Vec<Spanned<String>>>>,
    /// Lower and upper bound of each component: numbers or expressions of the task
    /// parameters. A raw action is clipped to them, NaN to the lower bound.
    pub low: Spanned<Vec<Spanned<toml::Value>>>,
    pub high: Spanned<Vec<Spanned<toml::Value>>>,
}

/// Where the characters of a TOML string value start in the file: after its opening
/// quote(s), and after the newline a multi-line string trims. (Offsets inside a basic string
/// with escapes are approximate.)
pub fn content_start(text: &str, span: &Range<usize>) -> usize {
    let raw = text.get(span.clone()).unwrap_or("");
    let quotes = if raw.starts_with("\"\"\"") || raw.starts_with("'''") {
        3
    } else {
        1
    };
    let mut start = span.start + quotes.min(raw.len());
    let rest = text.get(start..).unwrap_or("");
    if quotes == 3 {
        if rest.starts_with("\r\n") {
            start += 2;
        } else if rest.starts_with('\n') {
            start += 1;
        }
    }
    start
}

/// A number from a TOML integer or float.
pub fn number(v: &Spanned<toml::Value>, what: &str) -> Result<f64, ModelError> {
    match v.get_ref() {
        toml::Value::Float(f) => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(ModelError::at(
            v.span(),
            format!("{what} must be a number, found a {}", other.type_str()),
        )),
    }
}

/// A whole number in [min, max] from a TOML integer.
pub fn count(
    v: &Spanned<toml::Value>,
    what: &str,
    min: i64,
    max: i64,
) -> Result<usize, ModelError> {
    match v.get_ref() {
        toml::Value::Integer(i) if (min..=max).contains(i) => Ok(*i as usize),
        _ => Err(ModelError::at(
            v.span(),
            format!("{what} must be a whole number in [{min}, {max}]"),
        )),
    }
}
