//! The hot loops of the stages as the sessions run them (issue 10):
//!
//! - one Cartpole session step with an MLP(3,64) policy at full 200-step episodes: the
//!   rollout of 64 trajectories (a linear balancing term keeps the pole up, as in the rollout
//!   bench, so every episode runs all 200 steps: 12 800 samples) and one xTRPO update on that
//!   batch (10 CG iterations), without metafeatures — a fixed-λ test step of Fig. 3;
//! - the same step with the metafeatures φ_t the meta-model reads (sample cap 1000);
//! - one whole Minigolf session of 15 steps with an MLP(1,16), 64 trajectories × 20 putts,
//!   with metafeatures at every step — a meta session of Fig. 2, less the FQI argmax — and
//!   the same session without them, as a fixed-λ baseline runs it.
//!
//! `RAYON_NUM_THREADS=1 cargo bench --bench session` (and `=2`). Before criterion runs, the
//! bench prints the thread count, a digest of each result (the same on every CPU, kernel copy
//! and thread count) and the median wall and mean CPU time per call.

mod common;

use common::{balancing_mean, digest, median_wall_and_cpu_ms, on_every_copy};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use trmeta::batch::Batch;
use trmeta::env::{Env, EnvKind};
use trmeta::metafeatures::{self, MetafeatureConfig};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::rollout::rollout_with_mean;
use trmeta::session::{self, Fixed, Greedy, SessionConfig};
use trmeta::trpo::{self, Algorithm, Baseline, TrpoConfig};

fn trpo_config() -> TrpoConfig {
    TrpoConfig {
        algorithm: Algorithm::Xtrpo,
        cg_iterations: 10,
        cg_damping: 0.1,
        cg_tolerance: 1e-10,
        line_search_steps: 10,
        gae_lambda: 0.97,
        baseline: Baseline::Linear,
        fisher_subsample: 1,
    }
}

/// 64 full 200-step episodes: the policy mean plus the rollout bench's balancing controller.
fn balanced_batch(env: &Env, policy: &Policy, seed: u64) -> Batch {
    let mut mlp_out = vec![0.0; 64];
    let mean = balancing_mean(policy, &mut mlp_out);
    rollout_with_mean(env, mean, &[-3.0], 64, 200, 0.99, &mut Rng::new(seed))
}

fn report(what: &str, threads: usize, reps: usize, mut f: impl FnMut() -> u64) {
    let d = f();
    let (wall, cpu) = median_wall_and_cpu_ms(reps, || {
        black_box(f());
    });
    eprintln!(
        "{what}, {threads} thread(s): digest {d:016x}, median wall {wall:.1} ms, mean CPU {} ms",
        cpu.map_or("?".to_string(), |c| format!("{c:.1}"))
    );
}

fn bench_sessions(c: &mut Criterion) {
    let threads = rayon::current_num_threads();
    eprintln!("threads: {threads} (RAYON_NUM_THREADS)");

    // Cartpole, MLP(3,64), full episodes.
    let cartpole = Env::default_task(EnvKind::Cartpole);
    let arch = Architecture {
        hidden: vec![64, 64, 64],
        activation: Activation::Tanh,
    };
    let policy = Policy::init(
        &arch,
        &cartpole.obs_scale(),
        1,
        &[0.0],
        &[1.0],
        &mut Rng::new(1),
    );
    let cfg = trpo_config();
    let phi_cfg = MetafeatureConfig {
        k: 4,
        sample_cap: 1000,
        ..MetafeatureConfig::default()
    };
    let first = balanced_batch(&cartpole, &policy, 7);
    assert_eq!(first.len(), 64 * 200, "full episodes");
    let step = |with_phi: bool| {
        let batch = balanced_batch(&cartpole, &policy, 8);
        let phi = with_phi.then(|| metafeatures::compute(&batch, Some(&first), &phi_cfg));
        let (next, _) = trpo::step(&policy, &batch, 0.01, &cfg);
        let mut bits = next.params().to_vec();
        if let Some(phi) = phi {
            bits.extend_from_slice(&phi);
        }
        digest(&bits)
    };
    // The same bits from every compiled copy of the kernels.
    let digests = on_every_copy(threads, || step(true));
    for (simd, d) in &digests {
        eprintln!("cartpole step digest ({}): {d:016x}", simd.name());
    }
    assert!(
        digests.windows(2).all(|w| w[0].1 == w[1].1),
        "the kernel copies disagree"
    );
    report(
        "cartpole session step mlp(3,64) 64x200 (rollout + update)",
        threads,
        5,
        || step(false),
    );
    report(
        "cartpole session step mlp(3,64) 64x200 (rollout + metafeatures + update)",
        threads,
        5,
        || step(true),
    );

    // φ alone on the full-episode batch (the joint of p(s'|s,a) is 9-dimensional here).
    let batch = balanced_batch(&cartpole, &policy, 8);
    report(
        "cartpole metafeatures 64x200 at sample cap 1000",
        threads,
        5,
        || digest(&metafeatures::compute(&batch, Some(&first), &phi_cfg)),
    );

    // Minigolf, MLP(1,16), a whole 15-step session that reads φ at every step.
    let minigolf = Env::new(
        EnvKind::Minigolf,
        &[("putter_length", 0.85), ("friction", 0.13)],
    )
    .expect("a valid task");
    let small = Architecture {
        hidden: vec![16],
        activation: Activation::Tanh,
    };
    let golfer = Policy::init(
        &small,
        &minigolf.obs_scale(),
        1,
        &[2.5],
        &[1.0],
        &mut Rng::new(3),
    );
    let session_cfg = SessionConfig {
        steps: 15,
        trajectories: 64,
        horizon: 20,
        gamma: 1.0,
        trpo: TrpoConfig {
            gae_lambda: 1.0,
            ..trpo_config()
        },
        metafeatures: phi_cfg.clone(),
        record_features: false,
    };
    let session = || {
        // A greedy chooser reads φ_t, so the session computes it at every step.
        let mut chooser = Greedy(|phi: &metafeatures::Features| 0.01 + 0.0 * phi[0]);
        let log = session::run(&minigolf, golfer.clone(), &session_cfg, &mut chooser, 11);
        assert!(log.stopped.is_none(), "{:?}", log.stopped);
        digest(&log.curve())
    };
    report(
        "minigolf session mlp(1,16) 15 steps 64x20 with metafeatures",
        threads,
        5,
        session,
    );
    // The same session as a fixed-λ baseline runs it: no metafeatures at all.
    let fixed_session = || {
        let log = session::run(
            &minigolf,
            golfer.clone(),
            &session_cfg,
            &mut Fixed(0.01),
            11,
        );
        digest(&log.curve())
    };
    report(
        "minigolf session mlp(1,16) 15 steps 64x20 without metafeatures",
        threads,
        5,
        fixed_session,
    );

    let mut group = c.benchmark_group("session");
    group.sample_size(10);
    group.bench_function("cartpole_step_mlp3x64_full_episodes", |b| {
        b.iter(|| step(false))
    });
    group.bench_function("cartpole_step_mlp3x64_full_episodes_with_phi", |b| {
        b.iter(|| step(true))
    });
    group.bench_function("minigolf_session_mlp1x16_15_steps_with_phi", |b| {
        b.iter(session)
    });
    group.bench_function("minigolf_session_mlp1x16_15_steps_without_phi", |b| {
        b.iter(fixed_session)
    });
    group.finish();
}

criterion_group!(benches, bench_sessions);
criterion_main!(benches);
