//! One definition of what a task may be: spec validation refuses a task parameter exactly when
//! the environment would refuse to build the task, for every environment and parameter, and a
//! distribution is accepted only when its whole support is.

use std::path::Path;

use trmeta::env::{Env, EnvKind};
use trmeta::rng::Rng;
use trmeta::spec::{load, Spec};

fn spec_with_task(kind: EnvKind, task: &str) -> Result<Spec, String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("specs")
        .join(format!("{}.toml", kind.name()));
    let sets = [format!("env.task={{ {task} }}")];
    load(&path, Some("smoke"), &sets).map_err(|e| e.to_string())
}

/// Values around every bound the three environments use (0, ±1, the ball radius, 10).
const PROBES: [f64; 14] = [
    -2.0, -1.0, -0.5, 0.0, 1e-3, 0.02, 0.02135, 0.03, 0.5, 1.0, 3.0, 10.0, 10.5, 1e6,
];

#[test]
fn spec_and_environment_agree_on_every_constant_task_parameter() {
    for kind in EnvKind::ALL {
        for name in kind.param_names() {
            for v in PROBES {
                let by_env = Env::new(kind, &[(name, v)]);
                let by_spec = spec_with_task(kind, &format!("{name} = {v:?}"));
                assert_eq!(
                    by_spec.is_ok(),
                    by_env.is_ok(),
                    "{} {name} = {v}: spec {by_spec:?}, env {by_env:?}",
                    kind.name()
                );
            }
        }
    }
}

#[test]
fn elikoeidis_c2_below_minus_one_is_a_task_for_both() {
    // The two rooms used to disagree here: the spec refused every c2 ≤ 0.
    assert!(Env::new(EnvKind::Elikoeidis, &[("c2", -2.0)]).is_ok());
    spec_with_task(EnvKind::Elikoeidis, "c2 = -2.0").unwrap();
    spec_with_task(EnvKind::Elikoeidis, "c2 = { uniform = [-3.0, -1.5] }").unwrap();
}

#[test]
fn a_distribution_is_accepted_only_when_its_whole_support_is() {
    let cases: [(EnvKind, &str, bool); 8] = [
        (EnvKind::Elikoeidis, "c2 = { uniform = [0.5, 4.0] }", true),
        (EnvKind::Elikoeidis, "c2 = { uniform = [-2.0, 3.0] }", false),
        (EnvKind::Elikoeidis, "c4 = { choice = [0.0, 2.0] }", true),
        (EnvKind::Elikoeidis, "c4 = { choice = [1.0, -0.1] }", false),
        (
            EnvKind::Minigolf,
            "hole_size = { log_uniform = [0.03, 0.2] }",
            true,
        ),
        (
            EnvKind::Minigolf,
            "hole_size = { uniform = [0.01, 0.2] }",
            false,
        ),
        (
            EnvKind::Minigolf,
            "noise_scale = { uniform = [0.0, 11.0] }",
            false,
        ),
        (
            EnvKind::Cartpole,
            "force_mag = { uniform = [0.0, 20.0] }",
            true,
        ),
    ];
    for (kind, task, ok) in cases {
        let r = spec_with_task(kind, task);
        assert_eq!(r.is_ok(), ok, "{} {task}: {r:?}", kind.name());
        let Ok(spec) = r else { continue };
        // Every draw of an accepted distribution builds a task.
        let dist = trmeta::experiment::lower(&spec).tasks.train;
        let mut rng = Rng::new(5);
        for _ in 0..200 {
            dist.draw(&mut rng)
                .unwrap_or_else(|e| panic!("{task}: {e}"));
        }
    }
}
