//! One TRPO update: MLP(3,64) policy, 10 000 samples of a cartpole-shaped batch (obs 4,
//! action 1; 50 trajectories × 200 steps), 10 conjugate-gradient iterations, linear baseline.
//! Target (issue 3): ≤ 450 ms, the numpy + OpenBLAS time of the same update.
//!
//! `cargo bench --bench trpo`
//!
//! Wall-clock medians are inflated on a shared, oversubscribed machine, so before criterion
//! runs the bench also prints the process CPU time per update (from /proc/self/stat, Linux;
//! with `RAYON_NUM_THREADS=1` it is the single-thread time).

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
    };
    let (updated, report) = step(&policy, &batch, 0.01, &cfg);
    assert!(report.accepted, "{report:?}");
    // The same on every CPU and thread count (compare a native run with one under
    // `qemu-x86_64 -cpu Nehalem`).
    eprintln!(
        "result digest: {:016x} (kl {:e})",
        digest(updated.params()),
        report.kl
    );
    let reps = 5;
    if let Some(start) = cpu_seconds() {
        for _ in 0..reps {
            black_box(step(&policy, &batch, 0.01, &cfg));
        }
        if let Some(end) = cpu_seconds() {
            eprintln!(
                "CPU ms per update (all threads): {:.0} (halvings {})",
                (end - start) * 1e3 / reps as f64,
                report.halvings
            );
        }
    }
    let mut group = c.benchmark_group("trpo");
    group.sample_size(10);
    group.bench_function("update_mlp3x64_10k_samples_10cg", |b| {
        b.iter(|| step(&policy, &batch, 0.01, &cfg))
    });
    group.finish();
}

criterion_group!(benches, trpo_update);
criterion_main!(benches);
