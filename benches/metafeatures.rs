//! The metafeatures' hot path (issue 4 targets):
//! - k-NN entropy, n = 5000, d = 8, k = 4, tree build included: ≤ 35 ms (scipy cKDTree 73 ms);
//! - the full 20-feature vector of a Cartpole-shaped pair of batches, 12 800 samples each
//!   (obs 4, act 1): ≤ 150 ms.
//!
//! - issue 30's target: the `ksg` vector at ≤ 1.5× the `knn` one, both on one thread, at
//!   n = 1000 and 5000 samples per batch of a linear-Gaussian system with d_s = 3, d_a = 2
//!   (so the (s, a, s') joint has d = 8), no sample cap. Measured (CPU time, idle 2-core AMD
//!   EPYC with AVX-512, December 2026; before → after the rank counts and the four-lane leaf
//!   scans, both binaries back to back): n = 1000 knn 9.3 → 8.0 ms, ksg 16.2 → 11.9 ms
//!   (1.74× → 1.49×); n = 5000 knn 74.5 → 64.4 ms, ksg 157.9 → 103.9 ms (2.12× → 1.61×,
//!   still over: the normalised joint `ksg` searches is genuinely 8-dimensional, the raw one
//!   `knn` searches nearly degenerate). Repeated runs move these by up to 10%.
//! - the `ksg` marginal counts alone, by ranks and by a max-norm tree (the same counts):
//!   2.0 against 8.2 ms at n = 5000, d_x = 5.
//!
//! Each runs on rayon's global pool and on a one-thread pool. On a shared machine wall time
//! overstates the work, so the one-thread cases also print their CPU time per call, read from
//! the pool thread's `/proc/thread-self/schedstat` (Linux; skipped elsewhere).
//! `cargo bench --bench metafeatures`

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use trmeta::batch::Batch;
use trmeta::metafeatures::boxcount::BoxCounter;
use trmeta::metafeatures::estimators::entropy;
use trmeta::metafeatures::kdtree::{KdTree, Metric};
use trmeta::metafeatures::{compute, Estimator, MetafeatureConfig};
use trmeta::rng::Rng;

/// Cartpole (Barto, Sutton & Anderson 1983; the gym constants): Euler steps of τ = 0.02 s,
/// g = 9.8, pole mass 0.1, half-length 0.5, cart mass 1, force 10 N; the episode ends when
/// |x| > 2.4 or |θ| > 12°. Written out here so the bench does not depend on the env room.
fn cartpole_step(s: &[f64; 4], a: f64) -> ([f64; 4], bool) {
    let (g, m, l, big_m, tau) = (9.8, 0.1, 0.5, 1.0, 0.02);
    let force = 10.0 * a.clamp(-1.0, 1.0);
    let (x, x_dot, th, th_dot) = (s[0], s[1], s[2], s[3]);
    let (sin, cos) = (libm::sin(th), libm::cos(th));
    let temp = (force + m * l * th_dot * th_dot * sin) / (m + big_m);
    let th_acc = (g * sin - cos * temp) / (l * (4.0 / 3.0 - m * cos * cos / (m + big_m)));
    let x_acc = temp - m * l * th_acc * cos / (m + big_m);
    let next = [
        x + tau * x_dot,
        x_dot + tau * x_acc,
        th + tau * th_dot,
        th_dot + tau * th_acc,
    ];
    let done = next[0].abs() > 2.4 || next[2].abs() > 12f64.to_radians();
    (next, done)
}

/// `n` samples of a noisy linear policy a = K s + σ z (raw, unclipped actions), in episodes
/// of at most 200 steps: the shape of one Cartpole batch of N = 64 trajectories.
fn cartpole_batch(rng: &mut Rng, n: usize, gain: [f64; 4], sigma: f64) -> Batch {
    let mut b = Batch {
        obs_dim: 4,
        act_dim: 1,
        horizon: 200,
        gamma: 0.99,
        traj_starts: vec![0],
        ..Batch::default()
    };
    let mut s = [0.0; 4];
    let mut t = 0;
    let mut ret = 0.0;
    for x in s.iter_mut() {
        *x = rng.uniform(-0.05, 0.05);
    }
    while b.rewards.len() < n {
        let a = gain.iter().zip(&s).map(|(k, x)| k * x).sum::<f64>() + sigma * rng.normal();
        let (next, done) = cartpole_step(&s, a);
        b.obs.extend_from_slice(&s);
        b.actions.push(a);
        b.next_obs.extend_from_slice(&next);
        b.rewards.push(1.0);
        b.timesteps.push(t);
        b.terminal.push(done);
        ret += libm::pow(b.gamma, t as f64);
        t += 1;
        s = next;
        if done || t == 200 || b.rewards.len() == n {
            b.traj_starts.push(b.rewards.len());
            b.returns.push(ret);
            ret = 0.0;
            t = 0;
            for x in s.iter_mut() {
                *x = rng.uniform(-0.05, 0.05);
            }
        }
    }
    b
}

/// Nanoseconds the calling thread has run on a CPU (first field of its schedstat).
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Median over 5 rounds of the CPU time per call of `f` on the one-thread pool.
fn print_cpu_ms<R>(name: &str, pool: &rayon::ThreadPool, calls: usize, f: impl Fn() -> R + Sync) {
    let mut rounds: Vec<f64> = Vec::new();
    for _ in 0..5 {
        let spent = pool.install(|| {
            let t0 = thread_cpu_ns()?;
            for _ in 0..calls {
                black_box(f());
            }
            Some(thread_cpu_ns()? - t0)
        });
        match spent {
            Some(ns) => rounds.push(ns as f64 / calls as f64 / 1e6),
            None => return,
        }
    }
    rounds.sort_by(f64::total_cmp);
    println!(
        "{name}: CPU time {:.1} ms per call (median of 5 rounds)",
        rounds[2]
    );
}

/// n samples of s ~ N(0, I₃), a = W s + 0.5 ε (d_a = 2), s' = 0.9 s + B a + 0.1 η: a batch
/// whose (s, a, s') joint has d = 8.
fn gaussian_batch(rng: &mut Rng, n: usize, shift: f64) -> Batch {
    let (ds, da) = (3, 2);
    let mut b = Batch {
        obs_dim: ds,
        act_dim: da,
        horizon: n,
        gamma: 1.0,
        traj_starts: vec![0, n],
        returns: vec![0.0],
        rewards: vec![0.0; n],
        timesteps: (0..n).collect(),
        terminal: vec![false; n],
        ..Batch::default()
    };
    for _ in 0..n {
        let s: Vec<f64> = (0..ds).map(|_| shift + rng.normal()).collect();
        let a: Vec<f64> = (0..da)
            .map(|i| 0.4 * s[i] - 0.3 * s[(i + 1) % ds] + 0.5 * rng.normal())
            .collect();
        for j in 0..ds {
            b.next_obs
                .push(0.9 * s[j] + 0.2 * a[j % da] + 0.1 * rng.normal());
        }
        b.obs.extend(s);
        b.actions.extend(a);
    }
    b
}

fn benches(c: &mut Criterion) {
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");

    let mut rng = Rng::new(2026);
    let d = 8;
    let x: Vec<f64> = (0..5000 * d).map(|_| rng.normal()).collect();
    let knn_entropy = || entropy(&KdTree::build(black_box(&x), d), 4, 1e-10);
    c.bench_function("knn_entropy_n5000_d8_k4", |b| b.iter(knn_entropy));
    c.bench_function("knn_entropy_n5000_d8_k4_1thread", |b| {
        b.iter(|| one_thread.install(knn_entropy))
    });
    print_cpu_ms(
        "knn_entropy_n5000_d8_k4_1thread",
        &one_thread,
        10,
        knn_entropy,
    );

    let b_prev = cartpole_batch(&mut rng, 12_800, [0.5, 1.0, 10.0, 2.0], 0.6);
    let b_t = cartpole_batch(&mut rng, 12_800, [0.6, 1.1, 11.0, 2.2], 0.5);
    let cfg = MetafeatureConfig::default();
    let full = || compute(black_box(&b_t), Some(black_box(&b_prev)), &cfg);
    c.bench_function("metafeatures_cartpole_12800x2", |b| b.iter(full));
    c.bench_function("metafeatures_cartpole_12800x2_1thread", |b| {
        b.iter(|| one_thread.install(full))
    });
    print_cpu_ms(
        "metafeatures_cartpole_12800x2_1thread",
        &one_thread,
        3,
        full,
    );

    // Both families at the paper specs' sample cap of 1 000 on the Cartpole-shaped pair: the
    // ratio `plan/estimate.rs` charges a `ksg` spec's metafeatures.
    for (label, estimator) in [("knn", Estimator::Knn), ("ksg", Estimator::Ksg)] {
        let cfg = MetafeatureConfig {
            estimator,
            sample_cap: 1000,
            ..MetafeatureConfig::default()
        };
        let vector = || compute(black_box(&b_t), Some(black_box(&b_prev)), &cfg);
        let name = format!("metafeatures_{label}_cartpole_cap1000_1thread");
        c.bench_function(&name, |b| b.iter(|| one_thread.install(vector)));
        print_cpu_ms(&name, &one_thread, 10, vector);
    }

    for n in [1000, 5000] {
        let b_prev = gaussian_batch(&mut rng, n, 0.0);
        let b_t = gaussian_batch(&mut rng, n, 0.1);
        for (label, estimator) in [("knn", Estimator::Knn), ("ksg", Estimator::Ksg)] {
            let cfg = MetafeatureConfig {
                estimator,
                ..MetafeatureConfig::default()
            };
            let vector = || compute(black_box(&b_t), Some(black_box(&b_prev)), &cfg);
            let name = format!("metafeatures_{label}_d8_n{n}_1thread");
            c.bench_function(&name, |b| b.iter(|| one_thread.install(vector)));
            print_cpu_ms(&name, &one_thread, if n == 1000 { 10 } else { 3 }, vector);
        }
    }

    // The `ksg` marginal counts alone, both ways (the same counts): 5 000 points of an 8-d
    // standard normal, radii their own max-norm 4th-neighbour distances there, counted in
    // the first 5 coordinates (the s'|s,a conditioning space of the pair above).
    let (n, d, dx) = (5000, 8, 5);
    let joint: Vec<f64> = (0..n * d).map(|_| rng.normal()).collect();
    let x: Vec<f64> = joint.chunks(d).flat_map(|p| p[..dx].to_vec()).collect();
    let radii = KdTree::build_with(&joint, d, Metric::Max).map_kth_self(4, |e| e);
    for (label, counter) in [
        ("ranks", BoxCounter::by_ranks(&x, dx)),
        ("tree", BoxCounter::by_tree(&x, dx)),
    ] {
        let count = || counter.count_within(black_box(&x), &radii);
        let name = format!("ksg_counts_{label}_n5000_dx5_1thread");
        c.bench_function(&name, |b| b.iter(|| one_thread.install(count)));
        print_cpu_ms(&name, &one_thread, 10, count);
    }
}

criterion_group! {
    name = metafeatures;
    config = Criterion::default().sample_size(20);
    targets = benches
}
criterion_main!(metafeatures);
