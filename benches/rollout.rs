//! Rollout throughput (issue 3): 64 Cartpole episodes × up to 200 steps with an MLP(3,64) tanh
//! policy, stepped in lockstep so the policy mean is one batched forward pass per step.
//! Target ≤ 25 ms.
//!
//! Two cases: the initial policy as a session sees it (episodes end when the pole falls), and
//! the worst case where every episode runs all 200 steps (12 800 samples): there the MLP mean
//! is still computed for every alive row, plus a linear balancing term that keeps the pole up.
//! A third case without the MLP isolates the rollout's own cost (sampling, stepping, storing).
//!
//! Wall-clock medians are inflated on a shared, oversubscribed machine, so before criterion
//! runs the bench also prints the process CPU time per rollout (from /proc/self/stat, Linux).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use trmeta::env::{Env, EnvKind};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::rollout::{rollout, rollout_with_mean};

/// Process CPU time (user + system) in seconds, from /proc/self/stat; `None` off Linux.
/// Assumes the usual 100 clock ticks per second (`getconf CLK_TCK`).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Mean CPU milliseconds of `reps` calls of `f`.
fn cpu_ms_per_call(reps: usize, mut f: impl FnMut() -> usize) -> Option<f64> {
    let start = cpu_seconds()?;
    for _ in 0..reps {
        black_box(f());
    }
    Some((cpu_seconds()? - start) * 1e3 / reps as f64)
}

/// FNV-1a over the bits of `values`: a short fingerprint of a result.
fn digest(values: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for byte in v.to_bits().to_le_bytes() {
            h = (h ^ byte as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// A linear balancing controller (no network): a = x + 2ẋ + 20θ + 4θ̇.
fn balance(o: &[f64]) -> f64 {
    o[0] + 2.0 * o[1] + 20.0 * o[2] + 4.0 * o[3]
}

/// The worst-case mean: the MLP output plus a linear balancing controller.
fn balancing_mean<'a>(
    policy: &'a Policy,
    mlp_out: &'a mut [f64],
) -> impl FnMut(&[f64], &mut [f64]) + 'a {
    move |obs: &[f64], out: &mut [f64]| {
        let k = out.len();
        policy.mean(obs, &mut mlp_out[..k]);
        for (j, a) in out.iter_mut().enumerate() {
            let o = &obs[j * 4..(j + 1) * 4];
            *a = mlp_out[j] + balance(o);
        }
    }
}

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
    // The same on every CPU (compare a native run with one under `qemu-x86_64 -cpu Nehalem`).
    let batch = rollout(&env, &policy, 64, 200, 0.99, &mut Rng::new(7));
    eprintln!(
        "result digest (initial policy): {:016x}",
        digest(&[&batch.obs[..], &batch.actions, &batch.rewards].concat())
    );
    let linear_mean = |obs: &[f64], out: &mut [f64]| {
        for (j, a) in out.iter_mut().enumerate() {
            *a = balance(&obs[j * 4..(j + 1) * 4]);
        }
    };
    let cpu = [
        cpu_ms_per_call(100, || {
            rollout(&env, &policy, 64, 200, 0.99, &mut Rng::new(7)).len()
        }),
        cpu_ms_per_call(30, || {
            let mean = balancing_mean(&policy, &mut mlp_out);
            rollout_with_mean(&env, mean, &[-3.0], 64, 200, 0.99, &mut Rng::new(7)).len()
        }),
        cpu_ms_per_call(100, || {
            rollout_with_mean(&env, linear_mean, &[-3.0], 64, 200, 0.99, &mut Rng::new(7)).len()
        }),
    ];
    eprintln!(
        "CPU ms per rollout: initial policy {:?}, full episodes {:?}, full episodes without MLP {:?}",
        cpu[0], cpu[1], cpu[2]
    );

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
