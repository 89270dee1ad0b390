//! Lowering: a validated [`Spec`] → an [`Experiment`]. The one place that reads the spec's
//! types; infallible, because validation already refused everything that cannot run.

use crate::env::{ParamDist, TaskDist};
use crate::metafeatures::{Estimator, MetafeatureConfig};
use crate::spec::{self, Spec};
use crate::trpo::{Algorithm, Baseline};

use super::*;

/// Lowers a resolved, validated spec.
pub fn lower(spec: &Spec) -> Experiment {
    // Validation refused a spec that names no environment; the default kind is unreachable.
    let env = spec
        .env
        .def()
        .unwrap_or(crate::env::EnvDef::Builtin(crate::env::EnvKind::Elikoeidis));
    let dist = |flat: Vec<(String, spec::ParamDist)>| TaskDist {
        env: env.clone(),
        params: flat.into_iter().map(|(n, d)| (n, param_dist(&d))).collect(),
    };
    // Validation guarantees every excluded name is a metafeature and some remain.
    let inputs: Vec<usize> = (0..crate::metafeatures::COUNT)
        .filter(|&i| {
            !spec
                .fqi
                .exclude_features
                .iter()
                .any(|n| n == crate::metafeatures::NAMES[i])
        })
        .collect();
    let mut methods = vec![Method::Meta];
    methods.extend(spec.test.fixed.iter().map(|&l| Method::Fixed(l)));
    if spec.test.random {
        methods.push(Method::Random);
    }
    methods.extend(spec.test.schedule.iter().map(|s| Method::Schedule {
        lambda0: s.lambda0,
        kappa: s.kappa,
    }));
    Experiment {
        name: spec.name.clone(),
        seed: spec.seed,
        replicates: spec.replicates,
        spec_toml: spec.canonical_toml(),
        env_model: spec.env.loaded.as_ref().map(|l| l.path.clone()),
        env: env.clone(),
        tasks: Tasks {
            train: dist(spec.env.training_task()),
            validation: dist(spec.env.validation_task()),
            test: dist(spec.env.test_task()),
        },
        session: SessionSettings {
            trajectories: spec.inner.trajectories,
            horizon: spec.env.horizon,
            gamma: spec.env.gamma,
            trpo: trpo_config(&spec.inner),
            metafeatures: MetafeatureConfig {
                estimator: match spec.meta.estimator {
                    spec::EstimatorName::Knn => Estimator::Knn,
                    spec::EstimatorName::Ksg => Estimator::Ksg,
                },
                k: spec.meta.knn_k,
                sample_cap: spec.meta.sample_cap,
                // Not a spec field: a numerical guard of the estimators (their default).
                ..MetafeatureConfig::default()
            },
            init_mean: spec.policy.init_mean,
            init_std: spec.policy.init_std,
        },
        architectures: Architectures {
            train: spec
                .policy
                .train
                .iter()
                .map(|w| WeightedArchitecture {
                    architecture: w.architecture().to_architecture(),
                    weight: w.weight,
                })
                .collect(),
            validation: spec
                .policy
                .validation_architectures()
                .iter()
                .map(|a| a.to_architecture())
                .collect(),
            test: spec
                .policy
                .test
                .iter()
                .map(|a| TestArchitecture {
                    architecture: a.to_architecture(),
                    seen_in_training: spec.policy.seen_in_training(a),
                })
                .collect(),
        },
        lambda: LambdaRange {
            min: spec.meta.lambda_min(),
            max: spec.meta.lambda_max(),
            log: spec.meta.log_sampling(),
        },
        grid: spec.meta.lambda_grid(),
        dataset: DatasetSettings {
            sessions: spec.dataset.sessions,
            steps: spec.dataset.steps,
        },
        fqi: FqiSettings {
            candidates: spec
                .fqi
                .grid()
                .into_iter()
                .map(|(horizon, min_split)| FqiCandidate { horizon, min_split })
                .collect(),
            trees: spec.fqi.trees,
            max_features: spec.fqi.max_features.resolve(inputs.len() + 1),
            inputs,
            discount: spec.meta.discount,
        },
        validation: ValidationSettings {
            tasks: spec.validation.tasks,
            runs: spec.validation.runs,
            steps: spec.validation.steps,
            criterion: criterion(spec.validation.criterion),
        },
        test: TestSettings {
            runs: spec.test.runs,
            steps: spec.test.steps,
            fixed: spec.test.fixed.clone(),
            methods,
            ci_level: spec.test.ci_level,
        },
        claims: spec.claims.iter().map(claim).collect(),
        aggregates: aggregates(&spec.aggregates, spec.test.fixed.len()),
    }
}

fn aggregates(a: &spec::AggregatesSpec, fixed: usize) -> AggregateSettings {
    let normalisation = match a.normalise {
        Some(spec::Normalise::FixedRange) => Normalisation::FixedRange,
        Some(spec::Normalise::Raw) => Normalisation::Raw,
        None if fixed >= 2 => Normalisation::FixedRange,
        None => Normalisation::Raw,
    };
    AggregateSettings {
        normalisation,
        metric: criterion(a.metric),
        reps: a.reps,
        level: a.level,
        gamma: a.gamma.or(match normalisation {
            Normalisation::FixedRange => Some(1.0),
            Normalisation::Raw => None,
        }),
        claims: a
            .claims
            .iter()
            .map(|c| AggregateClaim {
                baseline: match c.baseline {
                    spec::AggregateBaseline::BestFixed => BaselineKind::BestFixed,
                    spec::AggregateBaseline::Random => BaselineKind::Random,
                    spec::AggregateBaseline::BestSchedule => BaselineKind::BestSchedule,
                },
                architectures: selector(&c.architectures),
                above: c.above,
                required: c.required,
                note: c.note.clone(),
            })
            .collect(),
    }
}

fn selector(s: &spec::ArchitectureSelector) -> Selector {
    match s {
        spec::ArchitectureSelector::All => Selector::All,
        spec::ArchitectureSelector::Seen => Selector::Seen,
        spec::ArchitectureSelector::Unseen => Selector::Unseen,
        spec::ArchitectureSelector::Labels(ls) => Selector::Labels(ls.clone()),
    }
}

fn trpo_config(inner: &spec::InnerSpec) -> TrpoConfig {
    TrpoConfig {
        algorithm: match inner.algorithm {
            spec::AlgorithmName::Trpo => Algorithm::Trpo,
            spec::AlgorithmName::Xtrpo => Algorithm::Xtrpo,
        },
        cg_iterations: inner.cg_iterations,
        cg_damping: inner.cg_damping,
        cg_tolerance: inner.cg_tolerance,
        line_search_steps: inner.line_search_steps,
        gae_lambda: inner.gae_lambda,
        baseline: match inner.baseline {
            spec::BaselineName::None => Baseline::None,
            spec::BaselineName::Linear => Baseline::Linear,
        },
        fisher_subsample: inner.fisher_subsample,
    }
}

fn param_dist(d: &spec::ParamDist) -> ParamDist {
    match d {
        spec::ParamDist::Const(v) => ParamDist::Const(*v),
        spec::ParamDist::Uniform(a, b) => ParamDist::Uniform(*a, *b),
        spec::ParamDist::LogUniform(a, b) => ParamDist::LogUniform(*a, *b),
        spec::ParamDist::Choice(vs) => ParamDist::Choice(vs.clone()),
    }
}

fn criterion(c: spec::CriterionName) -> Criterion {
    match c {
        spec::CriterionName::MeanReturn => Criterion::MeanReturn,
        spec::CriterionName::FinalReturn => Criterion::FinalReturn,
    }
}

fn claim(c: &spec::ClaimSpec) -> Claim {
    Claim {
        kind: match c.kind {
            spec::ClaimKind::MetaGeBestFixed => ClaimKind::MetaGeBestFixed,
            spec::ClaimKind::MetaGeRandom => ClaimKind::MetaGeRandom,
            spec::ClaimKind::MetaGeBestSchedule => ClaimKind::MetaGeBestSchedule,
            spec::ClaimKind::MetaBeatsBestFixed => ClaimKind::MetaBeatsBestFixed,
            spec::ClaimKind::MetaBeatsRandom => ClaimKind::MetaBeatsRandom,
            spec::ClaimKind::MetaBeatsBestSchedule => ClaimKind::MetaBeatsBestSchedule,
        },
        architectures: selector(&c.architectures),
        metric: criterion(c.metric),
        delta: c.delta.map(|d| match d {
            spec::Delta::Absolute(x) => Delta::Absolute(x),
            spec::Delta::Relative(r) => Delta::Relative(r),
        }),
        best_by: match c.best_by {
            spec::BestBy::Validation => BestBy::Validation,
            spec::BestBy::Test => BestBy::Test,
        },
        holds_if: match c.holds_if {
            spec::HoldsIf::Pooled => HoldsIf::Pooled,
            spec::HoldsIf::Replicates => HoldsIf::Replicates,
            spec::HoldsIf::Both => HoldsIf::Both,
        },
        replicate_fraction: c.replicate_fraction,
        required: c.required,
        note: c.note.clone(),
    }
}
