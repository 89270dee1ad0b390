//! `trmeta rollout`: one policy on one task, its returns as the inspection CSV; and the
//! parsers of its `--task` and `--architecture` arguments.

use crate::coords;
use crate::env::Env;
use crate::experiment::Experiment;
use crate::rng::Rng;
use crate::rollout;
use crate::seed;
use crate::spec::{self, ArchitectureSpec, MAX_HIDDEN_LAYERS, MAX_HIDDEN_WIDTH};
use crate::stages;

use super::AppError;

/// Parses `name=value,…` task overrides against the environment's parameter names; an unknown
/// name is a usage error with the nearest known name.
pub fn parse_task(text: &str, known: &[&str]) -> Result<Vec<(String, f64)>, AppError> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = part.split_once('=').ok_or_else(|| {
            AppError::Usage(format!("--task: expected NAME=VALUE, found `{part}`"))
        })?;
        let name = name.trim();
        if !known.contains(&name) {
            let mut m = format!(
                "--task: unknown task parameter `{name}` (known: {})",
                known.join(", ")
            );
            if let Some(n) = spec::nearest(name, known) {
                m.push_str(&format!("; did you mean `{n}`?"));
            }
            return Err(AppError::Usage(m));
        }
        let v: f64 = value.trim().parse().map_err(|_| {
            AppError::Usage(format!("--task: `{name}` needs a number, found `{value}`"))
        })?;
        if !v.is_finite() {
            return Err(AppError::Usage(format!(
                "--task: `{name}` must be finite, found `{value}`"
            )));
        }
        if out.iter().any(|(n, _)| n == name) {
            return Err(AppError::Usage(format!("--task: `{name}` given twice")));
        }
        out.push((name.to_string(), v));
    }
    Ok(out)
}

/// Parses an architecture in spec syntax, `{ hidden = [16], activation = "tanh" }`.
pub fn parse_architecture(text: &str) -> Result<ArchitectureSpec, AppError> {
    #[derive(serde::Deserialize)]
    struct Wrap {
        a: ArchitectureSpec,
    }
    let w: Wrap = toml::from_str(&format!("a = {text}")).map_err(|e| {
        AppError::Usage(format!(
            "--architecture: expected an inline table such as `{{ hidden = [16] }}`: {}",
            e.message()
        ))
    })?;
    // The spec's own bounds: a typo should not allocate gigabytes.
    if w.a.hidden.len() > MAX_HIDDEN_LAYERS {
        return Err(AppError::Usage(format!(
            "--architecture: at most {MAX_HIDDEN_LAYERS} hidden layers, found {}",
            w.a.hidden.len()
        )));
    }
    if let Some(h) =
        w.a.hidden
            .iter()
            .find(|h| **h == 0 || **h > MAX_HIDDEN_WIDTH)
    {
        return Err(AppError::Usage(format!(
            "--architecture: hidden-layer width must be in 1..={MAX_HIDDEN_WIDTH}, found {h}"
        )));
    }
    Ok(w.a)
}

/// The most episodes `trmeta rollout` rolls out: an inspection command, not a stage; 10 000
/// episodes of a 200-step Cartpole are 2 million rows of CSV.
const MAX_ROLLOUT_EPISODES: usize = 10_000;

/// `trmeta rollout`: one task drawn from the training distribution (stream
/// `derive(spec seed, [command=rollout, seed=S])`, then `[stream=task|policy|rollout]`) with
/// `task` overrides, a fresh policy of `architecture` (default: the first training one),
/// `episodes` trajectories; returns the inspection CSV.
pub fn rollout_csv(
    x: &Experiment,
    task: Option<&str>,
    architecture: Option<&str>,
    episodes: usize,
    seed: u64,
) -> Result<String, AppError> {
    if episodes == 0 || episodes > MAX_ROLLOUT_EPISODES {
        return Err(AppError::Usage(format!(
            "--episodes must be in 1..={MAX_ROLLOUT_EPISODES}, found {episodes}"
        )));
    }
    let overrides = match task {
        Some(t) => parse_task(t, &x.env.param_names())?,
        None => Vec::new(),
    };
    let arch = match architecture {
        Some(a) => parse_architecture(a)?.to_architecture(),
        None => x
            .architectures
            .train
            .first()
            .map(|w| w.architecture.clone())
            .ok_or_else(|| AppError::Usage("the spec has no training architecture".into()))?,
    };
    let base = seed::derive(x.seed, &coords![("command", "rollout"), ("seed", seed)]);
    let mut values = x
        .tasks
        .train
        .sample(&mut Rng::new(seed::stream(base, "task")));
    for (name, v) in overrides {
        match values.iter_mut().find(|(n, _)| *n == name) {
            Some(slot) => slot.1 = v,
            None => values.push((name, v)),
        }
    }
    let params: Vec<(&str, f64)> = values.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let env = Env::of(&x.env, &params).map_err(AppError::Usage)?;
    let policy = stages::init_policy(&x.session, &env, &arch, seed::stream(base, "policy"));
    let batch = rollout::rollout(
        &env,
        &policy,
        episodes,
        x.session.horizon,
        x.session.gamma,
        &mut Rng::new(seed::stream(base, "rollout")),
    );
    Ok(rollout::inspection_csv(&env, &batch))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_overrides_parse_and_unknown_names_suggest_the_nearest() {
        let known = ["friction", "putter_length"];
        let v = parse_task("friction=0.1, putter_length=0.8", &known).expect("parses");
        assert_eq!(
            v,
            vec![
                ("friction".to_string(), 0.1),
                ("putter_length".to_string(), 0.8)
            ]
        );
        let Err(AppError::Usage(m)) = parse_task("fricton=0.1", &known) else {
            panic!("expected a usage error");
        };
        assert!(m.contains("did you mean `friction`"), "{m}");
        assert!(matches!(
            parse_task("friction=abc", &known),
            Err(AppError::Usage(_))
        ));
        assert!(matches!(
            parse_task("friction=0.1,friction=0.2", &known),
            Err(AppError::Usage(_))
        ));
    }

    #[test]
    fn architectures_parse_in_spec_syntax_and_reject_zero_widths() {
        let a = parse_architecture("{ hidden = [16, 8] }").expect("parses");
        assert_eq!(a.hidden, vec![16, 8]);
        assert!(parse_architecture("{ hidden = [0] }").is_err());
        assert!(parse_architecture("{ hiden = [4] }").is_err());
        assert!(parse_architecture("[16]").is_err());
    }
}
