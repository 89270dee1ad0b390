//! Task distributions (`env.task`, `env.validation_task`, `env.test_task`): parameter names
//! and spellings, well-formed distributions, and every value a distribution can draw allowed
//! by the environment's [`Param`], the one definition the environment checks a built task
//! with (`src/env/params.rs`).

use std::collections::BTreeMap;

use super::checker::{p, with, Checker};
use super::Problem;
use crate::env::params::Param;
use crate::env::EnvDef;
use crate::spec::error::unknown_name_notes;
use crate::spec::types::{EnvSpec, ParamDist, TaskParam};

/// The vector spellings of an environment's task parameters: `v` for each run of
/// parameters `v1`, `v2`, … (Elikoeidis' `c` = `c1`..`c4`), with its flat names.
fn vectors(scalars: &[&str]) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    for s in scalars {
        let Some(v) = s.strip_suffix('1') else {
            continue;
        };
        if v.is_empty() || scalars.contains(&v) || v.ends_with(|c: char| c.is_ascii_digit()) {
            continue;
        }
        let flat: Vec<String> = (1..)
            .map(|i| format!("{v}{i}"))
            .take_while(|n| scalars.contains(&n.as_str()))
            .collect();
        out.push((v.to_string(), flat));
    }
    out
}

impl Checker {
    /// `[env]`'s environment (a kind, a model, or both with the same name) and its three task
    /// tables.
    pub(super) fn env_tasks(&mut self, env: &EnvSpec) {
        match env.def() {
            Some(def) => {
                self.task(&def, "task", &env.task);
                if let Some(t) = &env.validation_task {
                    self.task(&def, "validation_task", t);
                }
                if let Some(t) = &env.test_task {
                    self.task(&def, "test_task", t);
                }
            }
            None => self.err(
                p(&["env"]),
                "names no environment",
                "`kind = \"minigolf\"` (built in) or `model = \"envs/minigolf.toml\"` (a model file)",
            ),
        }
        if let (Some(kind), Some(l)) = (env.kind, &env.loaded) {
            if l.model.name != kind.as_str() {
                self.err(
                    p(&["env", "model"]),
                    format!(
                        "the model's name is `{}`, but `env.kind` is `{}`",
                        l.model.name,
                        kind.as_str()
                    ),
                    "a model named as `kind`, or no `kind`",
                );
            }
        }
    }

    /// A task parameter's distribution: well-formed (finite, min < max, 0 < min for
    /// log_uniform, a non-empty choice), and its whole support allowed by the environment's
    /// [`Param`] (one definition, the one the environment checks a built task with).
    fn dist(&mut self, path: Vec<String>, d: &ParamDist, env: &str, param: &Param) {
        let outside = format!("a distribution whose every value {env} allows");
        match d {
            ParamDist::Const(v) => {
                if self.finite(path.clone(), *v) && !param.allows(*v) {
                    let expected = format!("a value {env} allows");
                    self.err(path, format!("{}, found {v}", param.rule()), &expected);
                }
            }
            ParamDist::Uniform(a, b) | ParamDist::LogUniform(a, b) => {
                let which = if matches!(d, ParamDist::Uniform(..)) {
                    "uniform"
                } else {
                    "log_uniform"
                };
                let at = with(&path, which);
                if !(a.is_finite() && b.is_finite()) {
                    self.err(
                        at,
                        format!("bounds must be finite, found [{a}, {b}]"),
                        "finite bounds",
                    );
                } else if a >= b {
                    self.err(
                        at,
                        format!("min must be < max, found [{a}, {b}]"),
                        "`[min, max]` with min < max",
                    );
                } else if which == "log_uniform" && *a <= 0.0 {
                    self.err(
                        at,
                        format!("log_uniform needs 0 < min, found [{a}, {b}]"),
                        "positive bounds",
                    );
                } else if let Some(bad) = param.first_disallowed(*a, *b) {
                    let message = format!("{}, but {which} [{a}, {b}] reaches {bad}", param.rule());
                    self.err(at, message, &outside);
                }
            }
            ParamDist::Choice(vs) => {
                let at = with(&path, "choice");
                if vs.is_empty() {
                    self.err(at, "empty choice", "at least one value");
                    return;
                }
                for (i, v) in vs.iter().enumerate() {
                    if self.finite(with(&at, i), *v) && !param.allows(*v) {
                        let message = format!("{}, but the choice holds {v}", param.rule());
                        self.err(with(&at, i), message, &outside);
                    }
                }
            }
        }
    }

    /// One task table `env.<table_name>`: every name known to the environment (with the
    /// nearest one otherwise), vector parameters of the right length, each flat parameter
    /// given once, each distribution checked by [`Checker::dist`].
    pub(super) fn task(
        &mut self,
        def: &EnvDef,
        table_name: &str,
        task: &BTreeMap<String, TaskParam>,
    ) {
        let env = def.name();
        let params = def.params();
        let scalars: Vec<&str> = params.iter().map(|p| p.name).collect();
        let vectors = vectors(&scalars);
        let mut all: Vec<&str> = scalars.clone();
        all.extend(vectors.iter().map(|(v, _)| v.as_str()));
        let mut given: BTreeMap<String, String> = BTreeMap::new();
        for (name, param) in task {
            let path = p(&["env", table_name, name]);
            let vector = vectors.iter().find(|(v, _)| v == name);
            if vector.is_none() && !scalars.contains(&name.as_str()) {
                let notes = unknown_name_notes(name, &all);
                self.problems.push(Problem {
                    path,
                    at_key: true,
                    message: format!("unknown task parameter `{name}` for `{env}`"),
                    notes,
                });
                continue;
            }
            match (param, vector) {
                (TaskParam::Scalar(d), None) => {
                    if let Some(param) = params.iter().find(|p| p.name == name) {
                        self.dist(path.clone(), d, env, param);
                    }
                    if let Some(prev) = given.insert(name.clone(), name.clone()) {
                        self.err(
                            path,
                            format!("`{name}` is given twice (also by `{prev}`)"),
                            "each parameter once",
                        );
                    }
                }
                (TaskParam::Vector(ds), Some((vname, flat))) => {
                    if ds.len() != flat.len() {
                        self.err(
                            path.clone(),
                            format!("`{vname}` needs {} entries, found {}", flat.len(), ds.len()),
                            &format!("{} entries ({})", flat.len(), flat.join(", ")),
                        );
                    }
                    for (i, (d, f)) in ds.iter().zip(flat.iter()).enumerate() {
                        if let Some(param) = params.iter().find(|p| p.name == f) {
                            self.dist(with(&path, i), d, env, param);
                        }
                        if let Some(prev) = given.insert(f.to_string(), name.clone()) {
                            self.err(
                                path.clone(),
                                format!("`{f}` is given twice (also by `{prev}`)"),
                                "each parameter once",
                            );
                        }
                    }
                }
                (TaskParam::Vector(_), None) => {
                    self.err(
                        path,
                        format!("`{name}` is a scalar parameter, found a list"),
                        "a number or a distribution table",
                    );
                }
                (TaskParam::Scalar(_), Some((vname, flat))) => {
                    self.err(
                        path,
                        format!("`{vname}` is a vector parameter, found a single value"),
                        &format!("a list of {} entries ({})", flat.len(), flat.join(", ")),
                    );
                }
            }
        }
    }
}
