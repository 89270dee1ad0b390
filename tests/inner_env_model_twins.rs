//! The paper's three environments as model files (`specs/envs/*.toml`) step bit for bit as
//! their Rust twins: over ≥ 10 000 steps each, on random tasks and random raw actions (NaN,
//! ±∞ and far out-of-bounds ones among them), the reset states, next states, rewards,
//! terminations and the number of random draws are identical.

use std::sync::Arc;

use trmeta::env::model::{Model, ModelTask};
use trmeta::env::{Env, EnvKind};
use trmeta::rng::Rng;

fn model(kind: EnvKind) -> Arc<Model> {
    let path = format!(
        "{}/specs/envs/{}.toml",
        env!("CARGO_MANIFEST_DIR"),
        kind.name()
    );
    let text = std::fs::read_to_string(&path).expect("model file");
    Arc::new(Model::compile(&text).unwrap_or_else(|e| panic!("{path}: {e:?}")))
}

/// A random task of `kind`, inside the allowed values and well beyond the paper's ranges.
fn task(kind: EnvKind, rng: &mut Rng) -> Vec<(&'static str, f64)> {
    match kind {
        EnvKind::Elikoeidis => {
            let c2 = if rng.uniform01() < 0.3 {
                rng.uniform(-5.0, -1.01)
            } else {
                rng.uniform(0.2, 6.0)
            };
            vec![
                ("c1", rng.uniform(-2.0, 2.0)),
                ("c2", c2),
                ("c3", rng.uniform(-2.0, 2.0)),
                ("c4", rng.uniform(0.0, 3.0)),
                ("action_max", rng.uniform(0.5, 20.0)),
            ]
        }
        EnvKind::Minigolf => vec![
            ("putter_length", rng.uniform(0.5, 1.2)),
            ("friction", rng.uniform(0.05, 0.25)),
            ("hole_size", rng.uniform(0.03, 0.2)),
            ("noise_scale", rng.uniform(0.0, 3.0)),
        ],
        EnvKind::Cartpole => vec![
            ("pole_mass", rng.uniform(0.02, 0.5)),
            ("pole_length", rng.uniform(0.1, 1.5)),
            ("cart_mass", rng.uniform(0.3, 3.0)),
            ("force_mag", rng.uniform(0.0, 30.0)),
        ],
    }
}

/// A raw action: mostly around the bounds, sometimes NaN, ±∞ or far out.
fn raw_action(rng: &mut Rng) -> f64 {
    match rng.below(20) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => rng.uniform(-1e6, 1e6),
        _ => rng.uniform(-3.0, 12.0),
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn each_model_file_steps_bit_identically_to_its_rust_environment() {
    for kind in EnvKind::ALL {
        let model = model(kind);
        let mut draw = Rng::new(26 + kind as u64);
        let (mut steps, mut episodes) = (0, 0);
        while steps < 12_000 {
            let named = task(kind, &mut draw);
            let env = Env::new(kind, &named).unwrap();
            let twin = ModelTask::new(model.clone(), &named).unwrap();
            assert_eq!(
                twin.action_bounds(),
                env.action_bounds().as_slice(),
                "{kind:?}"
            );
            let seed = draw.next_u64();
            let (mut a, mut b) = (Rng::new(seed), Rng::new(seed));
            let mut s = env.reset(&mut a);
            let mut t = vec![0.0; model.state_dim()];
            twin.reset_into(&mut b, &mut t);
            assert_eq!(bits(&s), bits(&t), "{kind:?} reset");
            for _ in 0..30 {
                let raw = [raw_action(&mut draw)];
                let (next, r, done) = env.step(&s, &raw, &mut a);
                let mut next_t = vec![0.0; t.len()];
                let (r_t, done_t) = twin.step_into(&t, &raw, &mut b, &mut next_t);
                assert_eq!(
                    (bits(&next), r.to_bits(), done),
                    (bits(&next_t), r_t.to_bits(), done_t),
                    "{kind:?} step {steps} from {s:?} under {raw:?} in {named:?}"
                );
                assert_eq!(a.clone().next_u64(), b.clone().next_u64(), "draws");
                steps += 1;
                (s, t) = (next, next_t);
                if done {
                    break;
                }
            }
            episodes += 1;
        }
        assert!(episodes > 100, "{kind:?}: {episodes} episodes");
    }
}

#[test]
fn each_model_file_declares_its_twins_parameters_scales_and_horizon() {
    for kind in EnvKind::ALL {
        let model = model(kind);
        assert_eq!(model.name, kind.name());
        assert_eq!(model.param_view().as_slice(), kind.params());
        let env = Env::default_task(kind);
        assert_eq!(model.obs_scale, env.obs_scale());
        assert_eq!(model.obs_names, kind.obs_names());
        assert_eq!(model.act_dim(), kind.act_dim());
        assert_eq!(model.horizon, kind.default_horizon());
        let text = std::fs::read_to_string(format!(
            "{}/specs/envs/{}.toml",
            env!("CARGO_MANIFEST_DIR"),
            kind.name()
        ))
        .unwrap();
        assert!(text.starts_with("#:schema "), "{kind:?}");
    }
}
