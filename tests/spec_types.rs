//! The queries of the spec types that validation and the lowering read: a task table
//! flattens to named scalar distributions in a fixed order, `max_features` resolves against
//! the feature count. (Sampling lives in the experiment room: `experiment_lower.rs`.)

use std::collections::BTreeMap;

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
    let flat = flatten_task(&task);
    let names: Vec<&str> = flat.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["action_max", "c1", "c2", "c3", "c4"]);
    assert_eq!(flat[2].1, ParamDist::Uniform(2.0, 4.0));
}

#[test]
fn max_features_resolves_against_the_feature_count() {
    assert_eq!(MaxFeatures::All.resolve(21), 21);
    assert_eq!(MaxFeatures::Sqrt.resolve(21), 5);
    assert_eq!(MaxFeatures::Sqrt.resolve(16), 4);
    assert_eq!(MaxFeatures::Count(30).resolve(21), 21);
}
