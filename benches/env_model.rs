//! The paper's environments as model files (`specs/envs/*.toml`, interpreted) against their
//! Rust twins, in the rollouts the sessions run: 64 trajectories of the initial policy
//! (Cartpole 200-step episodes, Minigolf 20), Cartpole with a linear policy (where the
//! environment's share of the time is largest) and with MLP(3,64), Minigolf linear.
//!
//! `cargo bench --bench env_model` (one thread). Before criterion runs, the bench checks that
//! each model's batch is bit-identical to its twin's and prints the median wall-clock and mean
//! CPU time of each rollout and the model / Rust ratio of the medians (issue 26's decision:
//! the model files replace the Rust environments only at ≤ 1.2× on MLP(3,64) and ≤ 2× on the
//! linear rollouts).
//!
//! Measured (December 2026, this 2-core AMD EPYC with AVX2, shared with other work, 1 thread;
//! criterion's estimates, then the printed medians of 61 runs): Cartpole linear Rust 347 µs,
//! model 1 188 µs (3.4×; medians 3.4×); Cartpole MLP(3,64) Rust 4.14 ms, model 4.93 ms (1.19×;
//! medians 1.29×); Minigolf linear Rust 44.7 µs, model 163 µs (3.6×; medians 3.3×). The linear
//! rollouts miss the 2× bound, so the Rust environments stay the fast path and the model files
//! their bit-identical, tested twins.

#[allow(dead_code)] // what the benches share; this one needs part of it
mod common;

use std::sync::Arc;

use common::{digest, median_wall_and_cpu_ms};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use trmeta::env::model::Model;
use trmeta::env::{Env, EnvDef, EnvKind};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::rollout::rollout;

fn model(kind: EnvKind) -> Arc<Model> {
    let path = format!(
        "{}/specs/envs/{}.toml",
        env!("CARGO_MANIFEST_DIR"),
        kind.name()
    );
    let text = std::fs::read_to_string(&path).expect("model file");
    Arc::new(Model::compile(&text).unwrap_or_else(|e| panic!("{path}: {e:?}")))
}

struct Case {
    name: &'static str,
    rust: Env,
    model: Env,
    policy: Policy,
    horizon: usize,
}

fn cases() -> Vec<Case> {
    let linear = Architecture {
        hidden: vec![],
        activation: Activation::Tanh,
    };
    let mlp = Architecture {
        hidden: vec![64, 64, 64],
        activation: Activation::Tanh,
    };
    let mut out = Vec::new();
    for (name, kind, arch, mean, std, horizon) in [
        ("cartpole linear", EnvKind::Cartpole, &linear, 0.0, 1.0, 200),
        ("cartpole mlp(3,64)", EnvKind::Cartpole, &mlp, 0.0, 1.0, 200),
        ("minigolf linear", EnvKind::Minigolf, &linear, 2.5, 1.0, 20),
    ] {
        let rust = Env::default_task(kind);
        let model = Env::of(&EnvDef::Model(model(kind)), &[]).expect("default task");
        let policy = Policy::init(
            arch,
            &rust.obs_scale(),
            1,
            &[mean],
            &[std],
            &mut Rng::new(1),
        );
        out.push(Case {
            name,
            rust,
            model,
            policy,
            horizon,
        });
    }
    out
}

fn run(env: &Env, c: &Case) -> trmeta::batch::Batch {
    rollout(env, &c.policy, 64, c.horizon, 0.99, &mut Rng::new(7))
}

fn bench_env_model(cr: &mut Criterion) {
    let cases = cases();
    for c in &cases {
        let (a, b) = (run(&c.rust, c), run(&c.model, c));
        let bits = |x: &trmeta::batch::Batch| {
            digest(&[&x.obs[..], &x.actions, &x.rewards, &x.next_obs].concat())
        };
        assert_eq!(bits(&a), bits(&b), "{}: the model's batch differs", c.name);
        assert_eq!(a.terminal, b.terminal, "{}", c.name);
        let (rust, rust_cpu) = median_wall_and_cpu_ms(61, || {
            black_box(run(&c.rust, c).len());
        });
        let (model, model_cpu) = median_wall_and_cpu_ms(61, || {
            black_box(run(&c.model, c).len());
        });
        let ms = |v: Option<f64>| v.map_or("?".to_string(), |v| format!("{v:.3}"));
        eprintln!(
            "{} ({} samples), 1 thread: Rust median {rust:.3} ms (CPU {}), model median {model:.3} ms (CPU {}), model / Rust {:.2}×",
            c.name,
            a.len(),
            ms(rust_cpu),
            ms(model_cpu),
            model / rust
        );
    }
    for c in &cases {
        cr.bench_function(&format!("rollout {} rust", c.name), |b| {
            b.iter(|| black_box(run(&c.rust, c).len()))
        });
        cr.bench_function(&format!("rollout {} model", c.name), |b| {
            b.iter(|| black_box(run(&c.model, c).len()))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench_env_model
}
criterion_main!(benches);
