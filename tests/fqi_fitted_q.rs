//! Fitted-Q Iteration: recovery of known optimal meta-actions on synthetic meta-MDPs (myopic
//! and long-horizon), the target construction, the exact wiring of iterations (inputs
//! [φ, log10 λ], one seeded forest per iteration), input validation and serialisation.

use trmeta::coords;
use trmeta::fqi::{targets, ExtraTreesConfig, FitError, FqiConfig, FqiModel, Transition};
use trmeta::rng::Rng;
use trmeta::seed::derive;

fn forest() -> ExtraTreesConfig {
    ExtraTreesConfig {
        trees: 40,
        min_split: 0.01,
        max_features: 0,
    }
}

fn fqi(horizon: usize) -> FqiConfig {
    FqiConfig {
        horizon,
        forest: forest(),
        discount: 1.0,
    }
}

fn transition(
    phi: Vec<f64>,
    lambda: f64,
    reward: f64,
    next_phi: Vec<f64>,
    last: bool,
) -> Transition {
    Transition {
        phi,
        lambda,
        reward,
        next_phi,
        last,
    }
}

/// One-step meta-MDP: φ ∈ U(0,1)², reward −(log10 λ − c(φ))² + noise with c = −2 (λ* = 0.01)
/// where φ0 < 0.5 and c = −1 (λ* = 0.1) elsewhere.
fn bandit_data(n: usize, grid: &[f64], rng: &mut Rng) -> Vec<Transition> {
    (0..n)
        .map(|_| {
            let phi = vec![rng.uniform01(), rng.uniform01()];
            let lambda = grid[rng.below(grid.len())];
            let c = if phi[0] < 0.5 { -2.0 } else { -1.0 };
            let e = libm::log10(lambda) - c;
            let next = vec![rng.uniform01(), rng.uniform01()];
            transition(phi, lambda, -e * e + 0.1 * rng.normal(), next, true)
        })
        .collect()
}

#[test]
fn greedy_recovers_the_per_region_optimum_for_horizon_one() {
    let grid = [1.0, 0.001, 0.1, 0.01]; // unsorted on purpose
    let data = bandit_data(2000, &grid, &mut Rng::new(1));
    let model = fqi(1).fit(&data, &grid, 17).unwrap();
    assert_eq!(model.grid(), &[0.001, 0.01, 0.1, 1.0]);
    for &p0 in &[0.05, 0.2, 0.35, 0.65, 0.8, 0.95] {
        for &p1 in &[0.1, 0.5, 0.9] {
            let want = if p0 < 0.5 { 0.01 } else { 0.1 };
            assert_eq!(model.greedy(&[p0, p1]), want, "φ = ({p0}, {p1})");
        }
    }
}

/// Two regions, A (φ0 < 0.5) and B, actions Λ = {0.01, 0.1, 1}:
///   A: 0.01 → reward 0,   next B;  0.1 → 0.2, next A;  1 → 1,   next A;
///   B: 0.01 → reward 0,   next B;  0.1 → 2.5, next B;  1 → 0.5, next B.
/// With γ = 1: V1(A) = 1, V1(B) = 2.5, V2(A) = 2.5, V2(B) = 5, so
///   Q1(A, ·) = (0, 0.2, 1)        → myopic λ* = 1;
///   Q3(A, ·) = (5, 2.7, 3.5)      → long-horizon λ* = 0.01 (give up reward to reach B);
///   Q1(B, ·) = (0, 2.5, 0.5), Q3(B, ·) = (5, 7.5, 5.5) → λ* = 0.1 at every horizon.
fn chain_data(n: usize, rng: &mut Rng) -> Vec<Transition> {
    let grid = [0.01, 0.1, 1.0];
    let region = |rng: &mut Rng, b: bool| {
        let p0 = if b {
            0.5 + 0.5 * rng.uniform01()
        } else {
            0.5 * rng.uniform01()
        };
        vec![p0, rng.uniform01()]
    };
    (0..n)
        .map(|i| {
            let in_b = i % 2 == 1;
            let phi = region(rng, in_b);
            let a = rng.below(3);
            let (reward, next_b) = match (in_b, a) {
                (false, 0) => (0.0, true),
                (false, 1) => (0.2, false),
                (false, _) => (1.0, false),
                (true, 0) => (0.0, true),
                (true, 1) => (2.5, true),
                (true, _) => (0.5, true),
            };
            let next = region(rng, next_b);
            transition(phi, grid[a], reward + 0.05 * rng.normal(), next, false)
        })
        .collect()
}

#[test]
fn long_horizon_greedy_differs_from_myopic_as_constructed() {
    let grid = [0.01, 0.1, 1.0];
    let data = chain_data(3000, &mut Rng::new(2));
    let h1 = fqi(1).fit(&data, &grid, 5).unwrap();
    let h3 = fqi(3).fit(&data, &grid, 5).unwrap();
    for &p1 in &[0.1, 0.5, 0.9] {
        for &a in &[0.1, 0.25, 0.4] {
            assert_eq!(h1.greedy(&[a, p1]), 1.0, "H=1 in A at ({a}, {p1})");
            assert_eq!(h3.greedy(&[a, p1]), 0.01, "H=3 in A at ({a}, {p1})");
        }
        for &b in &[0.6, 0.75, 0.9] {
            assert_eq!(h1.greedy(&[b, p1]), 0.1, "H=1 in B at ({b}, {p1})");
            assert_eq!(h3.greedy(&[b, p1]), 0.1, "H=3 in B at ({b}, {p1})");
        }
    }
    // The values themselves approach the constructed Q3.
    let q = h3.q_values(&[0.25, 0.5]);
    for (got, want) in q.iter().zip([5.0, 2.7, 3.5]) {
        assert!((got - want).abs() < 0.3, "Q3(A) = {q:?}");
    }
}

#[test]
fn targets_bootstrap_except_on_a_sessions_last_tuple() {
    let data = vec![
        transition(vec![0.0], 0.1, 1.0, vec![0.0], false),
        transition(vec![0.0], 0.1, 2.0, vec![0.0], true),
        transition(vec![0.0], 0.1, -3.0, vec![0.0], false),
    ];
    assert_eq!(targets(&data, 0.5, None).unwrap(), vec![1.0, 2.0, -3.0]);
    let next = [10.0, 1000.0, 4.0];
    assert_eq!(
        targets(&data, 0.5, Some(&next)).unwrap(),
        vec![6.0, 2.0, -1.0]
    );
    assert!(matches!(
        targets(&data, 0.5, Some(&next[..2])),
        Err(FitError::Shape(_))
    ));
}

#[test]
fn all_last_data_makes_every_iteration_fit_the_rewards() {
    // With no bootstrap anywhere, Q̂_3 is exactly the forest fitted on the rewards with the
    // iteration-3 stream, on inputs [φ, log10 λ].
    let grid = [0.001, 0.01, 0.1, 1.0];
    let data = bandit_data(500, &grid, &mut Rng::new(3));
    let model = fqi(3).fit(&data, &grid, 23).unwrap();
    let x: Vec<f64> = data
        .iter()
        .flat_map(|t| [t.phi[0], t.phi[1], libm::log10(t.lambda)])
        .collect();
    let y: Vec<f64> = data.iter().map(|t| t.reward).collect();
    let direct = forest()
        .fit(&x, 3, &y, derive(23, &coords![("iteration", 3usize)]))
        .unwrap();
    assert_eq!(model.forest(), &direct);
}

#[test]
fn second_iteration_fits_reward_plus_discounted_max_of_the_first() {
    let grid = [0.01, 0.1, 1.0];
    let mut data = chain_data(400, &mut Rng::new(4));
    for t in data.iter_mut().step_by(5) {
        t.last = true;
    }
    let cfg = FqiConfig {
        horizon: 2,
        forest: forest(),
        discount: 0.7,
    };
    let model = cfg.fit(&data, &grid, 9).unwrap();
    let q1 = fqi(1).fit(&data, &grid, 9).unwrap();
    let x: Vec<f64> = data
        .iter()
        .flat_map(|t| [t.phi[0], t.phi[1], libm::log10(t.lambda)])
        .collect();
    let y: Vec<f64> = data
        .iter()
        .map(|t| {
            if t.last {
                t.reward
            } else {
                let best = q1
                    .q_values(&t.next_phi)
                    .into_iter()
                    .fold(f64::MIN, f64::max);
                t.reward + 0.7 * best
            }
        })
        .collect();
    let direct = forest()
        .fit(&x, 3, &y, derive(9, &coords![("iteration", 2usize)]))
        .unwrap();
    assert_eq!(model.forest(), &direct);
}

#[test]
fn ties_go_to_the_smallest_lambda() {
    let grid = [0.3, 0.03, 3.0];
    let data: Vec<Transition> = (0..50)
        .map(|i| {
            let p = i as f64 / 50.0;
            transition(vec![p], grid[i % 3], 1.0, vec![p], false)
        })
        .collect();
    let model = fqi(2).fit(&data, &grid, 1).unwrap();
    assert_eq!(model.q_values(&[0.5]), vec![2.0, 2.0, 2.0]);
    assert_eq!(model.greedy(&[0.5]), 0.03);
}

#[test]
fn fit_is_bit_identical_for_one_and_two_threads() {
    let grid = [0.01, 0.1, 1.0];
    let data = chain_data(500, &mut Rng::new(6));
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| fqi(3).fit(&data, &grid, 77).unwrap())
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let good = || transition(vec![0.1, 0.2], 0.1, 1.0, vec![0.2, 0.3], false);
    let grid = [0.01, 0.1];
    let fit = |data: &[Transition], grid: &[f64]| fqi(2).fit(data, grid, 0);
    assert!(fit(&[good(), good()], &grid).is_ok());
    assert!(matches!(fit(&[], &grid), Err(FitError::Empty(_))));
    assert!(matches!(fit(&[good()], &[]), Err(FitError::Empty(_))));
    assert!(matches!(
        fit(&[good()], &[0.1, 0.0]),
        Err(FitError::Lambda(_))
    ));
    assert!(matches!(
        fit(&[good()], &[0.1, f64::NAN]),
        Err(FitError::Lambda(_))
    ));
    assert!(matches!(
        fit(&[good()], &[0.1, 0.1]),
        Err(FitError::Lambda(_))
    ));
    let mut t = good();
    t.lambda = -1.0;
    assert!(matches!(fit(&[good(), t], &grid), Err(FitError::Lambda(_))));
    let mut t = good();
    t.phi.push(0.0);
    assert!(matches!(fit(&[good(), t], &grid), Err(FitError::Shape(_))));
    let mut t = good();
    t.next_phi.pop();
    assert!(matches!(
        fit(&[good(), t.clone()], &grid),
        Err(FitError::Shape(_))
    ));
    t.last = true; // a last tuple's successor is never read
    assert!(fit(&[good(), t], &grid).is_ok());
    let mut t = good();
    t.phi[1] = f64::NAN;
    let err = fit(&[good(), t], &grid).unwrap_err();
    assert!(matches!(err, FitError::NonFinite(_)) && err.to_string().contains("transition 1"));
    let mut t = good();
    t.next_phi[0] = f64::INFINITY;
    assert!(matches!(fit(&[t], &grid), Err(FitError::NonFinite(_))));
    let mut t = good();
    t.reward = f64::NAN;
    assert!(matches!(fit(&[t], &grid), Err(FitError::NonFinite(_))));
    let mut cfg = fqi(0);
    assert!(matches!(
        cfg.fit(&[good()], &grid, 0),
        Err(FitError::Config(_))
    ));
    cfg.horizon = 1;
    cfg.discount = f64::NAN;
    assert!(matches!(
        cfg.fit(&[good()], &grid, 0),
        Err(FitError::Config(_))
    ));

    let model = fit(&[good(), good()], &grid).unwrap();
    assert!(matches!(model.try_greedy(&[0.1]), Err(FitError::Shape(_))));
    assert!(matches!(
        model.try_greedy(&[0.1, f64::NAN]),
        Err(FitError::NonFinite(_))
    ));
    assert_eq!(
        model.try_greedy(&[0.1, 0.2]).unwrap(),
        model.greedy(&[0.1, 0.2])
    );
}

#[test]
fn serde_round_trip_gives_bit_identical_q_values() {
    let grid = [0.01, 0.1, 1.0];
    let data = chain_data(300, &mut Rng::new(8));
    let model = fqi(2).fit(&data, &grid, 3).unwrap();
    let json = serde_json::to_string(&model).unwrap();
    let back: FqiModel = serde_json::from_str(&json).unwrap();
    assert_eq!(back, model);
    for t in &data {
        let a: Vec<u64> = model.q_values(&t.phi).iter().map(|v| v.to_bits()).collect();
        let b: Vec<u64> = back.q_values(&t.phi).iter().map(|v| v.to_bits()).collect();
        assert_eq!(a, b);
        assert_eq!(
            model.q(&t.phi, t.lambda).to_bits(),
            back.q(&t.phi, t.lambda).to_bits()
        );
    }
    // A grid that is not ascending is rejected.
    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["grid"] = serde_json::json!([1.0, 0.1, 0.01]);
    assert!(serde_json::from_value::<FqiModel>(value).is_err());
    let cfg: FqiConfig = serde_json::from_str(&serde_json::to_string(&fqi(3)).unwrap()).unwrap();
    assert_eq!(cfg, fqi(3));
}

#[test]
fn the_traced_fit_is_the_fit_with_its_last_iteration_exposed() {
    let grid = [0.01, 0.1, 1.0];
    let data = chain_data(300, &mut Rng::new(4));
    for h in [1, 3] {
        let t = fqi(h).fit_traced(&data, &grid, 9).expect("fit");
        assert_eq!(
            t.model,
            fqi(h).fit(&data, &grid, 9).expect("fit"),
            "H = {h}"
        );
        assert_eq!(t.rows.len(), data.len() * 3);
        match &t.previous {
            None => {
                assert_eq!(h, 1);
                assert_eq!(t.targets, targets(&data, 1.0, None).unwrap());
            }
            // Iteration H's targets bootstrap from Q̂_{H−1}: r + max_λ Q̂_{H−1}(φ', λ).
            Some(prev) => {
                for (i, d) in data.iter().enumerate().take(40) {
                    let next = if d.last {
                        0.0
                    } else {
                        grid.iter()
                            .map(|&l| {
                                let mut row = d.next_phi.clone();
                                row.push(libm::log10(l));
                                prev.predict_one(&row)
                            })
                            .fold(f64::NEG_INFINITY, f64::max)
                    };
                    assert_eq!(t.targets[i], d.reward + next, "tuple {i}");
                }
            }
        }
    }
}

#[test]
fn permutation_importance_follows_its_definition() {
    use trmeta::fqi::importances;
    // φ1 is constant in the training data, so no tree splits on it: shuffling it on held-out
    // data changes no prediction (importance exactly 0, impurity 0); the reward depends on φ0
    // and λ, which carry all of it.
    let grid = [0.001, 0.01, 0.1, 1.0];
    let mut rng = Rng::new(5);
    let mut data = bandit_data(800, &grid, &mut rng);
    for t in &mut data {
        t.phi[1] = 0.5;
    }
    let held = bandit_data(200, &grid, &mut rng);
    let imp = importances(&fqi(1), &data, &grid, 3, &held, 4, 17).expect("importances");
    assert_eq!(imp.impurity.len(), 3);
    assert_eq!(imp.impurity[1], 0.0);
    assert!((imp.impurity.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    assert_eq!(imp.permutation[1], 0.0);
    assert!(
        imp.permutation[0] > 0.0 && imp.permutation[2] > 0.0,
        "{imp:?}"
    );
    // With H = 1 the held-out targets are the rewards: the base error is the model's mean
    // squared error against them, computed here from Q̂(φ, λ).
    let model = fqi(1).fit(&data, &grid, 3).expect("fit");
    let mse = held
        .iter()
        .map(|t| (model.q(&t.phi, t.lambda) - t.reward).powi(2))
        .sum::<f64>()
        / held.len() as f64;
    assert!(
        (imp.base_mse - mse).abs() <= 1e-12 * mse.max(1.0),
        "{} {mse}",
        imp.base_mse
    );
    // The same seeds give the same bits; no held-out data leaves the permutation
    // importances undefined (NaN), not a panic.
    assert_eq!(
        imp,
        importances(&fqi(1), &data, &grid, 3, &held, 4, 17).unwrap()
    );
    let none = importances(&fqi(1), &data, &grid, 3, &[], 4, 17).unwrap();
    assert_eq!(none.impurity, imp.impurity);
    assert!(none.base_mse.is_nan() && none.permutation.iter().all(|v| v.is_nan()));
}
