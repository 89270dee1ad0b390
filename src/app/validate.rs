//! `trmeta validate`: a spec checked under every resolution it has (no profile, each
//! `[profiles.NAME]`, each `[sweeps.NAME]`), or under the one `--profile`/`--set` given, each
//! within the memory bound of a spec ([`within_bound`]).
//!
//! **One error once.** An error of the base spec shows in every resolution with the same text;
//! it is reported once, followed by one line naming every resolution it affects. An error that
//! only a profile or a sweep point causes has its own text and its own report.

use std::path::Path;

use super::{sweep, within_bound, AppError};
use crate::experiment;
use crate::spec;

/// What validating one spec found.
#[derive(Debug, Default)]
pub struct Validation {
    /// `ok <resolution>` lines, in order.
    pub oks: Vec<String>,
    /// Each distinct error (its rendered text) with the resolutions it affects, in order.
    pub errors: Vec<(String, Vec<String>)>,
}

impl Validation {
    fn add(&mut self, label: String, result: Result<String, AppError>) {
        match result {
            Ok(ok) => self.oks.push(format!("ok {label}{ok}")),
            Err(e) => {
                let text = e.to_string();
                match self.errors.iter_mut().find(|(t, _)| *t == text) {
                    Some((_, labels)) => labels.push(label),
                    None => self.errors.push((text, vec![label])),
                }
            }
        }
    }

    /// The report on stderr: each error once, with the resolutions an error shared by several
    /// affects on one line after it.
    pub fn render_errors(&self) -> String {
        let mut out = String::new();
        for (text, labels) in &self.errors {
            out.push_str(text);
            if labels.len() > 1 {
                out.push_str(&format!(
                    "  = this error affects {} resolutions: {}\n",
                    labels.len(),
                    labels.join(", ")
                ));
            }
        }
        out
    }
}

/// Validates the spec at `path`: under `profile` and `sets` when given, otherwise under every
/// resolution it has.
pub fn validate(path: &Path, profile: Option<&str>, sets: &[String]) -> Validation {
    let file = path.display().to_string();
    let mut v = Validation::default();
    let lowered = |s: Result<spec::Spec, spec::SpecError>| -> Result<String, AppError> {
        within_bound(&experiment::lower(&s?), &file).map(|_| String::new())
    };
    if profile.is_some() || !sets.is_empty() {
        let mut label = file.clone();
        if let Some(p) = profile {
            label.push_str(&format!(" --profile {p}"));
        }
        for s in sets {
            label.push_str(&format!(" --set {s}"));
        }
        v.add(label, lowered(spec::load(path, profile, sets)));
        return v;
    }
    let all = match spec::load_all_profiles(path) {
        Ok(all) => all,
        Err(e) => {
            v.add(file, Err(AppError::Spec(e)));
            return v;
        }
    };
    for (profile, r) in all {
        let label = match &profile {
            Some(p) => format!("{file} --profile {p}"),
            None => file.clone(),
        };
        v.add(label, lowered(r));
    }
    // Every named sweep, each point a whole spec (under no profile).
    for name in spec::sweep_names(path).unwrap_or_default() {
        let r = spec::load_sweep(path, None, &[], std::slice::from_ref(&name))
            .map_err(AppError::Spec)
            .and_then(|s| {
                for (p, x) in s.points.iter().zip(sweep::experiments(&s)) {
                    within_bound(&x, &sweep::point_origin(&s, p))?;
                }
                Ok(format!(" ({} points)", s.points.len()))
            });
        v.add(format!("{file} --sweep {name}"), r);
    }
    v
}
