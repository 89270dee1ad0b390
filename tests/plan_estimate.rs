//! The plan's time estimate: the policy size it costs matches the policy room's, and the
//! estimate follows the work (more jobs, more time, only in their stage; threads divide the
//! wall time, not the CPU time).

#[path = "tiny/mod.rs"]
mod common;

use trmeta::env::{Env, EnvKind};
use trmeta::plan::estimate::{counts, policy_params, stage_times, StageTime, KSG_PHI_FACTOR};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;

#[test]
fn policy_size_is_the_policy_rooms() {
    for kind in EnvKind::ALL {
        let env = Env::default_task(kind);
        for hidden in [vec![], vec![16], vec![64, 64, 64], vec![3, 5]] {
            let arch = Architecture {
                hidden,
                activation: Activation::Tanh,
            };
            let act = env.act_dim();
            let p = Policy::init(
                &arch,
                &env.obs_scale(),
                act,
                &vec![0.0; act],
                &vec![1.0; act],
                &mut Rng::new(1),
            );
            assert_eq!(
                policy_params(&arch, env.obs_dim(), act),
                p.num_params(),
                "{kind:?} {}",
                arch.label()
            );
        }
    }
}

/// The stage times of the tiny spec with `sets`, on `threads` cores.
fn times(sets: &[&str], threads: usize) -> [StageTime; 4] {
    stage_times(&counts(&common::tiny_experiment(sets)), threads)
}

#[test]
fn the_estimate_follows_the_work() {
    let base = times(&[], 1);
    // Twice the test runs: twice the test time, nothing else moves.
    let more = times(&["test.runs=4"], 1);
    assert!((more[3].cpu_s / base[3].cpu_s - 2.0).abs() < 1e-9);
    for s in 0..3 {
        assert_eq!(more[s], base[s]);
    }
    // More trees: only training grows.
    let trees = times(&["fqi.trees=6"], 1);
    assert!(trees[1].cpu_s > base[1].cpu_s);
    assert_eq!((trees[0], trees[2], trees[3]), (base[0], base[2], base[3]));
    // Two threads halve the wall time, not the CPU time.
    let two = times(&[], 2);
    for (a, b) in two.iter().zip(&base) {
        assert_eq!(a.cpu_s, b.cpu_s);
        assert!((a.wall_s * 2.0 - b.wall_s).abs() <= 1e-12 * b.wall_s);
    }
    assert!(base.iter().all(|t| t.cpu_s > 0.0 && t.cpu_s.is_finite()));
}

/// The `ksg` estimator costs its measured factor on the metafeatures only: the stages that
/// compute φ (collect, validate, test: every session records or reads it) grow, training does
/// not, and by less than the whole factor (the rollouts and updates cost the same).
#[test]
fn the_ksg_estimator_costs_more_metafeature_time_only() {
    let knn = times(&[], 1);
    let ksg = times(&["meta.estimator=\"ksg\""], 1);
    assert_eq!(ksg[1], knn[1]);
    for s in [0, 2, 3] {
        let r = ksg[s].cpu_s / knn[s].cpu_s;
        assert!(r > 1.0 && r < KSG_PHI_FACTOR, "stage {s}: {r}");
    }
}
