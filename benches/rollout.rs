//! Rollout throughput: 64 Cartpole episodes × up to 200 steps with an MLP(3,64) tanh policy,
//! stepped in lockstep so the policy mean is one batched forward pass per step. Target
//! (issue 10): ≤ 15 ms for the full episodes.
//!
//! `cargo bench --bench rollout` (one thread: a step's forward pass is one chunk)
//!
//! Two cases: the initial policy as a session sees it (episodes end when the pole falls), and
//! the worst case where every episode runs all 200 steps (12 800 samples): there the MLP mean
//! is still computed for every alive row, plus a linear balancing term that keeps the pole up.
//! A third case without the MLP isolates the rollout's own cost (sampling, stepping, storing).
//!
//! Before criterion runs, the bench prints the result's digest from every compiled copy of
//! the kernels (they must agree), and the median wall-clock and mean process CPU time per
//! rollout: wall-clock medians are inflated on a shared, oversubscribed machine.

mod common;

use common::{balance, balancing_mean, digest, median_wall_and_cpu_ms, on_every_copy};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use trmeta::env::{Env, EnvKind};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::rollout::{rollout, rollout_with_mean};

fn bench_rollout(c: &mut Criterion) {
    let env = Env::default_task(EnvKind::Cartpole);
    let arch = Architecture {
        hidden: vec![64, 64, 64],
        activation: Activation::Tanh,
    };
    let policy = Policy::init(&arch, &env.obs_scale(), 1, &[0.0], &[1.0], &mut Rng::new(1));

    let mut mlp_out = vec![0.0; 64];
    let initial = rollout(&env, &policy, 64, 200, 0.99, &mut Rng::new(7)).len();
    let full = rollout_with_mean(
        &env,
        balancing_mean(&policy, &mut mlp_out),
        &[-3.0],
        64,
        200,
        0.99,
        &mut Rng::new(7),
    )
    .len();
    eprintln!("samples per rollout: initial policy {initial}, full episodes {full}");
    // The same on every CPU and kernel copy (compare with a run under
    // `qemu-x86_64 -cpu Nehalem`).
    let digests = on_every_copy(1, || {
        let batch = rollout(&env, &policy, 64, 200, 0.99, &mut Rng::new(7));
        let mut mlp_out = vec![0.0; 64];
        let full = rollout_with_mean(
            &env,
            balancing_mean(&policy, &mut mlp_out),
            &[-3.0],
            64,
            200,
            0.99,
            &mut Rng::new(7),
        );
        (
            digest(&[&batch.obs[..], &batch.actions, &batch.rewards].concat()),
            digest(&[&full.obs[..], &full.actions, &full.rewards].concat()),
        )
    });
    for (simd, (initial, full)) in &digests {
        eprintln!(
            "result digest ({}): initial policy {initial:016x}, full episodes {full:016x}",
            simd.name()
        );
    }
    assert!(
        digests.windows(2).all(|w| w[0].1 == w[1].1),
        "the kernel copies disagree"
    );
    let linear_mean = |obs: &[f64], out: &mut [f64]| {
        for (j, a) in out.iter_mut().enumerate() {
            *a = balance(&obs[j * 4..(j + 1) * 4]);
        }
    };
    let cases = [
        median_wall_and_cpu_ms(101, || {
            black_box(rollout(&env, &policy, 64, 200, 0.99, &mut Rng::new(7)).len());
        }),
        median_wall_and_cpu_ms(31, || {
            let mean = balancing_mean(&policy, &mut mlp_out);
            let b = rollout_with_mean(&env, mean, &[-3.0], 64, 200, 0.99, &mut Rng::new(7));
            black_box(b.len());
        }),
        median_wall_and_cpu_ms(101, || {
            let b = rollout_with_mean(&env, linear_mean, &[-3.0], 64, 200, 0.99, &mut Rng::new(7));
            black_box(b.len());
        }),
    ];
    for (name, (wall, cpu)) in [
        "initial policy",
        "full episodes",
        "full episodes without MLP",
    ]
    .iter()
    .zip(cases)
    {
        eprintln!(
            "per rollout, {name}, 1 thread: median wall {wall:.2} ms, mean CPU {} ms",
            cpu.map_or("?".to_string(), |c| format!("{c:.1}"))
        );
    }

    // As the sessions call it: the initial MLP(3,64) policy, episodes end when the pole falls.
    c.bench_function("rollout cartpole 64x200 mlp(3,64) initial policy", |b| {
        b.iter(|| {
            let batch = rollout(&env, &policy, 64, 200, 0.99, &mut Rng::new(7));
            black_box(batch.len())
        })
    });

    // Worst case: every episode runs the full 200 steps.
    c.bench_function("rollout cartpole 64x200 mlp(3,64) full episodes", |b| {
        b.iter(|| {
            let mean = balancing_mean(&policy, &mut mlp_out);
            let batch = rollout_with_mean(&env, mean, &[-3.0], 64, 200, 0.99, &mut Rng::new(7));
            black_box(batch.len())
        })
    });

    // The rollout's own cost: same full episodes, a linear mean instead of the MLP.
    c.bench_function("rollout cartpole 64x200 full episodes, no MLP", |b| {
        b.iter(|| {
            let batch =
                rollout_with_mean(&env, linear_mean, &[-3.0], 64, 200, 0.99, &mut Rng::new(7));
            black_box(batch.len())
        })
    });
}

criterion_group!(benches, bench_rollout);
criterion_main!(benches);
