//! The methods of the spec types that the stages read: a task table flattens to named
//! scalar distributions in a fixed order, draws stay in their support, q's weights are
//! followed, `max_features` resolves against the feature count, schedules decay.

use std::collections::BTreeMap;

use trmeta::rng::Rng;
use trmeta::spec::*;

#[test]
fn flatten_expands_vector_parameters_and_sorts_by_name() {
    let mut task = BTreeMap::new();
    task.insert(
        "action_max".to_string(),
        TaskParam::Scalar(ParamDist::Const(10.0)),
    );
    let c = vec![
        ParamDist::Const(0.5),
        ParamDist::Uniform(2.0, 4.0),
        ParamDist::Const(0.5),
        ParamDist::Const(1.0),
    ];
    task.insert("c".to_string(), TaskParam::Vector(c));
    let flat = flatten_task(EnvKindName::Elikoeidis, &task);
    let names: Vec<&str> = flat.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["action_max", "c1", "c2", "c3", "c4"]);
    assert_eq!(flat[2].1, ParamDist::Uniform(2.0, 4.0));
}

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
    let arch = |w: f64| WeightedArchitecture {
        hidden: vec![],
        activation: ActivationName::Tanh,
        weight: w,
    };
    let policy = PolicySpec {
        init_mean: 0.0,
        init_std: 1.0,
        train: vec![arch(1.0), arch(3.0)],
        validation: None,
        test: vec![],
    };
    assert_eq!(policy.training_weights(), vec![0.25, 0.75]);
    let mut rng = Rng::new(11);
    let n = 20_000;
    let ones = (0..n)
        .filter(|_| policy.sample_training_index(&mut rng) == 1)
        .count();
    // Binomial(20000, 0.75): sd ≈ 61, so ±400 is > 6 sd.
    assert!((ones as i64 - 15_000).abs() < 400, "{ones}");
}

#[test]
fn max_features_resolves_against_the_feature_count() {
    assert_eq!(MaxFeatures::All.resolve(21), 21);
    assert_eq!(MaxFeatures::Sqrt.resolve(21), 5);
    assert_eq!(MaxFeatures::Sqrt.resolve(16), 4);
    assert_eq!(MaxFeatures::Count(30).resolve(21), 21);
}

#[test]
fn schedule_decays_geometrically() {
    let s = ScheduleSpec {
        lambda0: 1.0,
        kappa: 0.5,
    };
    assert_eq!((s.lambda_at(0), s.lambda_at(3)), (1.0, 0.125));
    assert_eq!(s.method_name(), "schedule:1x0.5");
}
