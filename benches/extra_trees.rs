//! Extra Trees fit at the shape of the paper's FQI regression set: 15 000 rows × 21 inputs
//! (20 metafeatures + log10 λ), 50 trees, ψ = 1e-3, all features per node.
//!
//! Targets (issue 4): ≤ 0.55 s on one thread, ≤ 0.30 s on two; scikit-learn 1.9.1's
//! `ExtraTreesRegressor` takes 1.67 s (n_jobs=1) and 0.92 s (n_jobs=2) for the same shape.
//!
//! Also: predicting 150 000 rows (15 000 next states × a 10-point λ grid, one FQI iteration's
//! bootstrap) with that forest, one thread (no target; for the FQI stage's budget).
//!
//! Run: `cargo bench --bench extra_trees`.

use criterion::{criterion_group, criterion_main, Criterion};
use trmeta::fqi::ExtraTreesConfig;
use trmeta::rng::Rng;

const N: usize = 15_000;
const D: usize = 21;

/// A smooth nonlinear target on U(0,1)^21 with noise, so trees grow to their natural size.
fn data() -> (Vec<f64>, Vec<f64>) {
    let mut rng = Rng::new(2026);
    let x: Vec<f64> = (0..N * D).map(|_| rng.uniform01()).collect();
    let y: Vec<f64> = x
        .chunks_exact(D)
        .map(|r| {
            10.0 * libm::sin(std::f64::consts::PI * r[0] * r[1])
                + 20.0 * (r[2] - 0.5) * (r[2] - 0.5)
                + 10.0 * r[3]
                + 5.0 * r[4]
                + r[5..].iter().sum::<f64>()
        })
        .map(|f| f + rng.normal())
        .collect();
    (x, y)
}

fn fit(c: &mut Criterion) {
    let (x, y) = data();
    let cfg = ExtraTreesConfig {
        trees: 50,
        min_split: 1e-3,
        max_features: 0,
    };
    let mut group = c.benchmark_group("extra_trees_fit_15000x21_50trees");
    group.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        group.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| pool.install(|| cfg.fit(&x, D, &y, 1).expect("fit")))
        });
    }
    group.finish();
}

fn predict(c: &mut Criterion) {
    let (x, y) = data();
    let cfg = ExtraTreesConfig {
        trees: 50,
        min_split: 1e-3,
        max_features: 0,
    };
    let forest = cfg.fit(&x, D, &y, 1).expect("fit");
    let mut rng = Rng::new(7);
    let rows: Vec<f64> = (0..10 * N * D).map(|_| rng.uniform01()).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut group = c.benchmark_group("extra_trees_predict_150000x21_50trees");
    group.sample_size(10);
    group.bench_function("threads_1", |b| {
        b.iter(|| pool.install(|| forest.predict(&rows)))
    });
    group.finish();
}

criterion_group!(benches, fit, predict);
criterion_main!(benches);
