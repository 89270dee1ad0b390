//! The lowering of a validated spec into the typed experiment, and the draws the experiment
//! owns: task distributions (constants draw nothing, draws stay in their support) and q's
//! weights.

#[path = "tiny/mod.rs"]
mod common;

use trmeta::env::ParamDist;
use trmeta::experiment::{self, Candidate, FqiCandidate, Method, WeightedArchitecture};
use trmeta::policy::{Activation, Architecture};
use trmeta::rng::Rng;

#[test]
fn constants_draw_nothing_and_distributions_stay_in_range() {
    let mut rng = Rng::new(3);
    let mut same = Rng::new(3);
    assert_eq!(ParamDist::Const(1.5).sample(&mut rng), 1.5);
    // The constant consumed no randomness: both streams still agree.
    assert_eq!(rng.next_u64(), same.next_u64());
    for _ in 0..1000 {
        let u = ParamDist::Uniform(0.7, 1.0).sample(&mut rng);
        let l = ParamDist::LogUniform(1e-3, 10.0).sample(&mut rng);
        let c = ParamDist::Choice(vec![1.0, 2.0]).sample(&mut rng);
        assert!((0.7..=1.0).contains(&u) && (1e-3..=10.0).contains(&l) && (c == 1.0 || c == 2.0));
    }
}

#[test]
fn training_index_follows_the_weights_of_q() {
    let mut x = common::tiny_experiment(&[]);
    let linear = Architecture {
        hidden: vec![],
        activation: Activation::Tanh,
    };
    x.architectures.train = vec![
        WeightedArchitecture {
            architecture: linear.clone(),
            weight: 1.0,
        },
        WeightedArchitecture {
            architecture: linear,
            weight: 3.0,
        },
    ];
    let mut rng = Rng::new(11);
    let n = 20_000;
    let ones = (0..n)
        .filter(|_| x.architectures.sample_train(&mut rng) == 1)
        .count();
    // Binomial(20000, 0.75): sd ≈ 61, so ±400 is > 6 sd.
    assert!((ones as i64 - 15_000).abs() < 400, "{ones}");
}

#[test]
fn lowering_types_the_methods_candidates_and_architectures() {
    let spec = common::tiny(&[]);
    let x = experiment::lower(&spec);
    assert_eq!(x.name, "tiny");
    assert_eq!(x.seed, 7);
    assert_eq!(
        x.test.methods,
        [
            Method::Meta,
            Method::Fixed(0.1),
            Method::Fixed(1.0),
            Method::Random,
            Method::Schedule {
                lambda0: 1.0,
                kappa: 0.5
            }
        ]
    );
    let labels: Vec<String> = x.test.methods.iter().map(Method::label).collect();
    assert_eq!(
        labels,
        ["meta", "fixed:0.1", "fixed:1", "random", "schedule:1x0.5"]
    );
    // The FQI grid: H outer, ψ inner.
    let c = |horizon, min_split| FqiCandidate { horizon, min_split };
    assert_eq!(
        x.fqi.candidates,
        [c(1, 0.1), c(1, 0.3), c(2, 0.1), c(2, 0.3)]
    );
    assert_eq!(x.fqi.candidates[2].label(), "fqi(2,0.1)");
    assert_eq!(
        Candidate::Model {
            index: 2,
            fqi: c(2, 0.1)
        }
        .label(),
        "fqi(2,0.1)"
    );
    assert_eq!(Candidate::Fixed(0.1).label(), "fixed:0.1");
    // Seen in training: the linear test policy is, the unseen MLP(2,3) is not.
    let seen: Vec<(String, bool)> = x
        .architectures
        .test
        .iter()
        .map(|a| (a.architecture.label(), a.seen_in_training))
        .collect();
    assert_eq!(
        seen,
        [
            ("linear".to_string(), true),
            ("mlp(2,3)".to_string(), false)
        ]
    );
    // The λ range and grid are the spec's, the grid exactly as the spec computes it.
    assert_eq!(
        (x.lambda.min, x.lambda.max, x.lambda.log),
        (0.01, 1.0, true)
    );
    assert_eq!(x.grid, spec.meta.lambda_grid());
    assert_eq!(x.session.trajectories, 6);
    assert_eq!(x.session.trpo.cg_iterations, 4);
    assert_eq!(x.session.metafeatures.k, 2);
    assert_eq!(x.session.metafeatures.sample_cap, 60);
}

#[test]
fn a_linear_policy_is_seen_whatever_its_activation_and_an_mlp_only_with_the_same_one() {
    let x = common::tiny_experiment(&[
        "policy.train=[{ hidden = [], activation = \"relu\" }, { hidden = [4] }]",
        "policy.test=[{ hidden = [] }, { hidden = [4], activation = \"relu\" }, { hidden = [4] }]",
    ]);
    let seen: Vec<bool> = x
        .architectures
        .test
        .iter()
        .map(|a| a.seen_in_training)
        .collect();
    assert_eq!(seen, [true, false, true]);
}

#[test]
fn every_spec_and_profile_lowers_to_its_task_distributions() {
    for path in common::spec_files() {
        for (profile, spec) in trmeta::spec::load_all_profiles(&path).expect("readable") {
            let spec = spec.unwrap_or_else(|e| panic!("{}: {}", path.display(), e.message()));
            let x = experiment::lower(&spec);
            let names = |d: &trmeta::env::TaskDist| -> Vec<String> {
                d.params.iter().map(|(n, _)| n.clone()).collect()
            };
            let flat = |t: Vec<(String, trmeta::spec::ParamDist)>| -> Vec<String> {
                t.into_iter().map(|(n, _)| n).collect()
            };
            let at = format!("{} {profile:?}", path.display());
            assert_eq!(
                names(&x.tasks.train),
                flat(spec.env.training_task()),
                "{at}"
            );
            assert_eq!(names(&x.tasks.test), flat(spec.env.test_task()), "{at}");
            // Every task of the distribution builds (validation checked the whole support).
            let mut rng = Rng::new(1);
            for _ in 0..20 {
                x.tasks
                    .test
                    .draw(&mut rng)
                    .unwrap_or_else(|e| panic!("{at}: {e}"));
            }
        }
    }
}

#[test]
fn method_labels_read_back() {
    for m in [
        Method::Meta,
        Method::Random,
        Method::Fixed(0.1),
        Method::Fixed(1e-5),
        Method::Fixed(3.0),
        Method::Schedule {
            lambda0: 0.3,
            kappa: 0.9,
        },
        Method::Schedule {
            lambda0: 10.0,
            kappa: 0.95,
        },
    ] {
        assert_eq!(
            Method::from_label(&m.label()),
            Some(m.clone()),
            "{}",
            m.label()
        );
    }
    for bad in [
        "best_fixed",
        "fixed:",
        "fixed:x",
        "fixed:inf",
        "schedule:1",
        "schedule:ax0.9",
        "Meta",
    ] {
        assert_eq!(Method::from_label(bad), None, "{bad}");
    }
}
