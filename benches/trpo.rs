//! One TRPO update: MLP(3,64) policy, 10 000 samples of a cartpole-shaped batch (obs 4,
//! action 1; 50 trajectories × 200 steps), 10 conjugate-gradient iterations, linear baseline.
//! Targets (issue 10): ≤ 250 ms on one thread, ≤ 135 ms on two.
//!
//! `RAYON_NUM_THREADS=1 cargo bench --bench trpo` (and `=2`)
//!
//! Before criterion runs, the bench prints the thread count, the result's digest from every
//! compiled copy of the kernels (baseline, AVX2, AVX-512: they must agree, and agree with a
//! run under `qemu-x86_64 -cpu Nehalem`), and the median wall-clock and mean process CPU time
//! per update (CPU time from /proc/self/stat, Linux): wall-clock medians are inflated on a
//! shared, oversubscribed machine.

mod common;

use common::{digest, median_wall_and_cpu_ms, on_every_copy};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use trmeta::batch::Batch;
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::trpo::{step, Algorithm, Baseline, TrpoConfig};

/// A synthetic cartpole-shaped batch of `policy`: random states, the policy's own Gaussian
/// actions, reward −(a − tanh(θ + θ̇))² so that the gradient is informative.
fn synthetic_batch(policy: &Policy, trajectories: usize, horizon: usize) -> Batch {
    let mut rng = Rng::new(2024);
    let (d_s, n) = (4, trajectories * horizon);
    let obs: Vec<f64> = (0..n * d_s).map(|_| 0.05 * rng.normal()).collect();
    let means = policy.means(&obs);
    let sigma = libm::exp(policy.log_std()[0]);
    let actions: Vec<f64> = means.iter().map(|m| m + sigma * rng.normal()).collect();
    let rewards: Vec<f64> = (0..n)
        .map(|s| {
            let target = libm::tanh(20.0 * (obs[s * d_s + 2] + obs[s * d_s + 3]));
            -(actions[s] - target) * (actions[s] - target)
        })
        .collect();
    let mut next_obs = obs[d_s..].to_vec();
    next_obs.extend_from_slice(&obs[..d_s]);
    Batch {
        obs_dim: d_s,
        act_dim: 1,
        horizon,
        gamma: 0.99,
        obs,
        actions,
        next_obs,
        rewards,
        timesteps: (0..n).map(|i| i % horizon).collect(),
        terminal: vec![false; n],
        traj_starts: (0..=trajectories).map(|i| i * horizon).collect(),
        returns: vec![0.0; trajectories],
    }
}

fn trpo_update(c: &mut Criterion) {
    let arch = Architecture {
        hidden: vec![64, 64, 64],
        activation: Activation::Tanh,
    };
    let scale = [2.4, 3.0, 0.21, 3.0];
    let policy = Policy::init(&arch, &scale, 1, &[0.0], &[1.0], &mut Rng::new(7));
    let batch = synthetic_batch(&policy, 50, 200);
    let cfg = TrpoConfig {
        algorithm: Algorithm::Xtrpo,
        cg_iterations: 10,
        cg_damping: 0.1,
        cg_tolerance: 0.0, // always run the 10 iterations
        line_search_steps: 10,
        gae_lambda: 0.97,
        baseline: Baseline::Linear,
        fisher_subsample: 1,
    };
    let (_, report) = step(&policy, &batch, 0.01, &cfg);
    assert!(report.accepted, "{report:?}");
    let threads = rayon::current_num_threads();
    eprintln!("threads: {threads} (RAYON_NUM_THREADS)");
    // The same on every CPU, kernel copy and thread count.
    let digests = on_every_copy(threads, || {
        let (updated, report) = step(&policy, &batch, 0.01, &cfg);
        (digest(updated.params()), report.kl)
    });
    for (simd, (digest, kl)) in &digests {
        eprintln!("result digest ({}): {digest:016x} (kl {kl:e})", simd.name());
    }
    assert!(
        digests.windows(2).all(|w| w[0].1 == w[1].1),
        "the kernel copies disagree"
    );
    let (wall, cpu) = median_wall_and_cpu_ms(9, || {
        black_box(step(&policy, &batch, 0.01, &cfg));
    });
    eprintln!(
        "per update, {threads} thread(s): median wall {wall:.0} ms, mean CPU {} ms (halvings {})",
        cpu.map_or("?".to_string(), |c| format!("{c:.0}")),
        report.halvings
    );
    let mut group = c.benchmark_group("trpo");
    group.sample_size(10);
    group.bench_function("update_mlp3x64_10k_samples_10cg", |b| {
        b.iter(|| step(&policy, &batch, 0.01, &cfg))
    });
    // `inner.fisher_subsample = 5`: the conjugate gradient's products on every fifth sample.
    let sub = TrpoConfig {
        fisher_subsample: 5,
        ..cfg.clone()
    };
    group.bench_function("update_mlp3x64_10k_samples_10cg_fisher_subsample_5", |b| {
        b.iter(|| step(&policy, &batch, 0.01, &sub))
    });
    group.finish();
}

criterion_group!(benches, trpo_update);
criterion_main!(benches);
