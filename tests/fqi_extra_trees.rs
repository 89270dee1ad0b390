//! Extra Trees regressor: accuracy against scikit-learn's reference point on Friedman #1,
//! thread-count invariance, and the structural semantics (min_samples_split, constant
//! features, interpolation, leaves) checked by routing the training set through fitted trees.

use trmeta::fqi::{ExtraTrees, ExtraTreesConfig, FitError, Node, Tree};
use trmeta::rng::Rng;

/// Friedman #1 (Friedman 1991; scikit-learn `make_friedman1`): 10 features U(0, 1), only the
/// first five matter; y = 10 sin(π x0 x1) + 20 (x2 − 0.5)² + 10 x3 + 5 x4 + noise·N(0, 1).
fn friedman1(n: usize, noise: f64, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let d = 10;
    let mut x = Vec::with_capacity(n * d);
    let mut y = Vec::with_capacity(n);
    for _ in 0..n {
        let row: Vec<f64> = (0..d).map(|_| rng.uniform01()).collect();
        let f = 10.0 * libm::sin(std::f64::consts::PI * row[0] * row[1])
            + 20.0 * (row[2] - 0.5) * (row[2] - 0.5)
            + 10.0 * row[3]
            + 5.0 * row[4];
        y.push(f + noise * rng.normal());
        x.extend(row);
    }
    (x, y)
}

fn uniform_data(n: usize, d: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Rng::new(seed);
    let x: Vec<f64> = (0..n * d).map(|_| rng.uniform01()).collect();
    let y: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    (x, y)
}

fn r2(y: &[f64], pred: &[f64]) -> f64 {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let ss_tot: f64 = y.iter().map(|v| (v - mean) * (v - mean)).sum();
    let ss_res: f64 = y.iter().zip(pred).map(|(v, p)| (v - p) * (v - p)).sum();
    1.0 - ss_res / ss_tot
}

fn config(trees: usize, min_split: f64, max_features: usize) -> ExtraTreesConfig {
    ExtraTreesConfig {
        trees,
        min_split,
        max_features,
    }
}

/// Number of training samples that reach each node of `tree`.
fn node_counts(tree: &Tree, x: &[f64], d: usize) -> Vec<usize> {
    let mut counts = vec![0; tree.node_count()];
    for row in x.chunks_exact(d) {
        for k in tree.path(row) {
            counts[k] += 1;
        }
    }
    counts
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|p| p.to_bits()).collect()
}

#[test]
fn friedman1_test_r2_reaches_scikit_learn_level() {
    let mut rng = Rng::new(20061);
    let (x, y) = friedman1(2000, 1.0, &mut rng);
    let (x_test, y_test) = friedman1(1000, 1.0, &mut rng);
    let (x_clean, y_clean) = friedman1(1000, 0.0, &mut rng);
    let forest = config(100, 0.0, 0).fit(&x, 10, &y, 7).unwrap();
    let noisy = r2(&y_test, &forest.predict(&x_test));
    let clean = r2(&y_clean, &forest.predict(&x_clean));
    eprintln!("Friedman #1 test R²: noisy {noisy:.4}, noiseless {clean:.4}");
    // scikit-learn ExtraTreesRegressor(n_estimators=100) reaches about 0.88 on the noisy set.
    assert!(noisy >= 0.85, "noisy test R² {noisy}");
    assert!(clean >= noisy, "noiseless R² {clean} below noisy {noisy}");
}

#[test]
fn fit_and_predictions_are_bit_identical_for_one_and_two_threads() {
    let mut rng = Rng::new(3);
    let (x, y) = friedman1(600, 1.0, &mut rng);
    let (x_test, _) = friedman1(700, 1.0, &mut rng);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let forest = config(16, 0.0, 3).fit(&x, 10, &y, 99).unwrap();
            let pred = forest.predict(&x_test);
            (forest, pred)
        })
    };
    let (f1, p1) = run(1);
    let (f2, p2) = run(2);
    assert_eq!(f1, f2);
    assert_eq!(bits(&p1), bits(&p2));
}

#[test]
fn forest_is_the_tree_order_average_and_predict_one_agrees_with_predict() {
    let (x, y) = uniform_data(300, 4, 5);
    let forest = config(7, 0.01, 0).fit(&x, 4, &y, 1).unwrap();
    let batch = forest.predict(&x);
    for (row, &p) in x.chunks_exact(4).zip(&batch) {
        let mut sum = 0.0;
        for tree in forest.trees() {
            sum += tree.predict_row(row);
        }
        assert_eq!((sum / 7.0).to_bits(), p.to_bits());
        assert_eq!(forest.predict_one(row).to_bits(), p.to_bits());
    }
}

#[test]
fn same_seed_same_forest_other_seed_other_forest() {
    let (x, y) = uniform_data(200, 3, 8);
    let cfg = config(5, 0.0, 0);
    assert_eq!(
        cfg.fit(&x, 3, &y, 1).unwrap(),
        cfg.fit(&x, 3, &y, 1).unwrap()
    );
    assert_ne!(
        cfg.fit(&x, 3, &y, 1).unwrap(),
        cfg.fit(&x, 3, &y, 2).unwrap()
    );
    // Trees of one forest differ from each other (each has its own stream).
    let forest = cfg.fit(&x, 3, &y, 1).unwrap();
    assert_ne!(forest.trees()[0], forest.trees()[1]);
}

#[test]
fn min_samples_split_is_max_two_and_ceil_psi_n() {
    let psi = |p: f64| config(1, p, 0);
    assert_eq!(psi(0.0).min_samples_split(1000), 2);
    assert_eq!(psi(1e-4).min_samples_split(1000), 2); // ⌈0.1⌉ = 1 → 2
    assert_eq!(psi(1e-3).min_samples_split(15_000), 15);
    assert_eq!(psi(0.45).min_samples_split(10), 5); // ⌈4.5⌉
    assert_eq!(psi(0.5).min_samples_split(10), 5);
    assert_eq!(psi(0.51).min_samples_split(10), 6);
    assert_eq!(psi(1.0).min_samples_split(10), 10);
}

#[test]
fn nodes_split_only_with_enough_samples_and_leaves_are_justified() {
    let (n, d) = (400, 5);
    let (x, y) = uniform_data(n, d, 11);
    let cfg = config(6, 0.05, 2);
    let mss = cfg.min_samples_split(n);
    assert_eq!(mss, 20);
    let forest = cfg.fit(&x, d, &y, 4).unwrap();
    for tree in forest.trees() {
        let counts = node_counts(tree, &x, d);
        assert_eq!(counts[0], n);
        for k in 0..tree.node_count() {
            match tree.node(k) {
                Node::Split { left, right, .. } => {
                    assert!(
                        counts[k] >= mss,
                        "internal node {k} has {} samples",
                        counts[k]
                    );
                    assert!(
                        counts[left] >= 1 && counts[right] >= 1,
                        "empty child at {k}"
                    );
                    assert_eq!(counts[left] + counts[right], counts[k]);
                }
                // Targets are continuous and features distinct: a leaf is small.
                Node::Leaf { .. } => assert!(counts[k] < mss, "leaf {k}: {}", counts[k]),
            }
        }
    }
}

#[test]
fn leaf_value_is_the_mean_of_its_training_targets() {
    let (n, d) = (300, 3);
    let (x, y) = uniform_data(n, d, 12);
    let forest = config(1, 0.1, 0).fit(&x, d, &y, 3).unwrap();
    let tree = &forest.trees()[0];
    let mut sums = vec![(0.0, 0usize); tree.node_count()];
    for (row, &t) in x.chunks_exact(d).zip(&y) {
        let leaf = *tree.path(row).last().unwrap();
        sums[leaf].0 += t;
        sums[leaf].1 += 1;
    }
    for (k, &(s, c)) in sums.iter().enumerate() {
        if let Node::Leaf { value } = tree.node(k) {
            assert!(c > 0, "leaf {k} receives no training sample");
            assert!(
                (value - s / c as f64).abs() < 1e-12,
                "leaf {k}: {value} vs {}",
                s / c as f64
            );
        }
    }
}

#[test]
fn psi_half_on_ten_samples_gives_a_shallow_tree() {
    // min_samples_split = 5 on n = 10: the deepest chain peels one sample per level,
    // 10 → 9 → 8 → 7 → 6 → 5 → {4, 1}, i.e. depth ≤ 6; every internal node has ≥ 5 samples.
    for seed in 0..50 {
        let (x, y) = uniform_data(10, 2, 100 + seed);
        let forest = config(3, 0.5, 0).fit(&x, 2, &y, seed).unwrap();
        for tree in forest.trees() {
            assert!(tree.depth() <= 6, "depth {}", tree.depth());
            let counts = node_counts(tree, &x, 2);
            for (k, &count) in counts.iter().enumerate() {
                if let Node::Split { .. } = tree.node(k) {
                    assert!(count >= 5, "internal node {k} has {count} samples");
                }
            }
        }
    }
}

#[test]
fn single_tree_with_tiny_psi_interpolates_its_training_set() {
    let (x, y) = uniform_data(500, 4, 21);
    let forest = config(1, 1e-9, 0).fit(&x, 4, &y, 5).unwrap();
    let pred = forest.predict(&x);
    assert_eq!(bits(&pred), bits(&y));
    // Also with one candidate feature per node.
    let forest = config(1, 0.0, 1).fit(&x, 4, &y, 6).unwrap();
    assert_eq!(bits(&forest.predict(&x)), bits(&y));
}

#[test]
fn constant_features_are_never_split_on() {
    let (n, d) = (300, 5);
    let mut rng = Rng::new(31);
    let mut x = Vec::with_capacity(n * d);
    for _ in 0..n {
        x.push(3.0); // exactly constant
        x.push(rng.uniform01());
        x.push(0.25 + 1e-8 * rng.uniform01()); // spread ≤ 1e-7: constant for the splitter
        x.push(rng.uniform01());
        x.push(-1.0);
    }
    let y: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    for max_features in [0, 1, 2] {
        let forest = config(10, 0.0, max_features).fit(&x, d, &y, 2).unwrap();
        for tree in forest.trees() {
            for k in 0..tree.node_count() {
                if let Node::Split { feature, .. } = tree.node(k) {
                    assert!(
                        feature == 1 || feature == 3,
                        "split on constant feature {feature}"
                    );
                }
            }
        }
        // max_features = 1 keeps drawing past constant features (scikit-learn): the tree still
        // separates every training sample through features 1 and 3.
        let single = config(1, 0.0, max_features).fit(&x, d, &y, 9).unwrap();
        assert_eq!(bits(&single.predict(&x)), bits(&y));
    }
}

#[test]
fn all_features_constant_or_constant_targets_give_a_single_leaf() {
    let x = vec![1.0, 2.0, 1.0, 2.0, 1.0, 2.0];
    let forest = config(3, 0.0, 0).fit(&x, 2, &[1.0, 2.0, 6.0], 0).unwrap();
    for tree in forest.trees() {
        assert_eq!(tree.node(0), Node::Leaf { value: 3.0 });
    }
    let (x, _) = uniform_data(50, 3, 1);
    let forest = config(3, 0.0, 0).fit(&x, 3, &[0.1; 50], 0).unwrap();
    for tree in forest.trees() {
        assert_eq!(tree.node_count(), 1);
        assert_eq!(tree.node(0), Node::Leaf { value: 0.1 });
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let cfg = config(4, 0.0, 0);
    let x = vec![0.0, 1.0, 2.0, 3.0];
    let y = vec![1.0, 2.0];
    assert!(cfg.fit(&x, 2, &y, 0).is_ok());
    let mut nan_x = x.clone();
    nan_x[3] = f64::NAN;
    let err = cfg.fit(&nan_x, 2, &y, 0).unwrap_err();
    assert!(matches!(err, FitError::NonFinite(_)), "{err}");
    assert!(err.to_string().contains("row 1, feature 1"), "{err}");
    assert!(matches!(
        cfg.fit(&x, 2, &[1.0, f64::INFINITY], 0),
        Err(FitError::NonFinite(_))
    ));
    assert!(matches!(cfg.fit(&[], 2, &[], 0), Err(FitError::Empty(_))));
    assert!(matches!(cfg.fit(&x, 3, &y, 0), Err(FitError::Shape(_))));
    assert!(matches!(cfg.fit(&x, 0, &y, 0), Err(FitError::Shape(_))));
    assert!(matches!(
        config(0, 0.0, 0).fit(&x, 2, &y, 0),
        Err(FitError::Config(_))
    ));
    assert!(matches!(
        config(1, 1.5, 0).fit(&x, 2, &y, 0),
        Err(FitError::Config(_))
    ));
    assert!(matches!(
        config(1, f64::NAN, 0).fit(&x, 2, &y, 0),
        Err(FitError::Config(_))
    ));
    assert!(matches!(
        config(1, 0.0, 3).fit(&x, 2, &y, 0),
        Err(FitError::Config(_))
    ));
    let forest = cfg.fit(&x, 2, &y, 0).unwrap();
    assert!(matches!(
        forest.try_predict(&[1.0]),
        Err(FitError::Shape(_))
    ));
    assert!(matches!(
        forest.try_predict(&[1.0, f64::NAN]),
        Err(FitError::NonFinite(_))
    ));
}

#[test]
fn serde_round_trip_gives_bit_identical_predictions() {
    let mut rng = Rng::new(41);
    let (x, y) = friedman1(300, 1.0, &mut rng);
    let forest = config(5, 0.01, 0).fit(&x, 10, &y, 3).unwrap();
    let json = serde_json::to_string(&forest).unwrap();
    let back: ExtraTrees = serde_json::from_str(&json).unwrap();
    assert_eq!(back, forest);
    assert_eq!(bits(&back.predict(&x)), bits(&forest.predict(&x)));
    let cfg: ExtraTreesConfig =
        serde_json::from_str(r#"{"trees":50,"min_split":0.001,"max_features":0}"#).unwrap();
    assert_eq!(cfg, config(50, 1e-3, 0));
}

#[test]
fn corrupt_serialised_forest_is_rejected() {
    // A root pointing at children past the end, a feature out of range, a cycle.
    for bad in [
        r#"{"n_features":2,"trees":[{"feature":[0],"left":[1],"value":[0.5]}]}"#,
        r#"{"n_features":2,"trees":[{"feature":[5,4294967295,4294967295],"left":[1,0,0],"value":[0.5,1,2]}]}"#,
        r#"{"n_features":2,"trees":[{"feature":[0,0,4294967295],"left":[1,0,0],"value":[0.5,1,2]}]}"#,
        r#"{"n_features":2,"trees":[]}"#,
        r#"{"n_features":2,"trees":[{"feature":[4294967295],"left":[0,0],"value":[1]}]}"#,
    ] {
        assert!(serde_json::from_str::<ExtraTrees>(bad).is_err(), "{bad}");
    }
    let ok = r#"{"n_features":2,"trees":[{"feature":[1,4294967295,4294967295],"left":[1,0,0],"value":[0.5,1,2]}]}"#;
    let forest: ExtraTrees = serde_json::from_str(ok).unwrap();
    assert_eq!(forest.predict(&[0.0, 0.4, 0.0, 0.6]), vec![1.0, 2.0]);
}

/// The sum of squared deviations from their mean of `ys`, two-pass.
fn sse_of(ys: &[f64]) -> f64 {
    if ys.is_empty() {
        return 0.0;
    }
    let m = ys.iter().sum::<f64>() / ys.len() as f64;
    ys.iter().map(|y| (y - m) * (y - m)).sum()
}

/// One tree's impurity decreases per feature from the definition, recursively from the
/// public node API: a node's samples are its parent's filtered by `x[f] ≤ threshold` (left)
/// or `>` (right); each split adds its SSE less its children's to its feature.
fn decreases_by_definition(tree: &Tree, x: &[f64], d: usize, y: &[f64]) -> Vec<f64> {
    fn walk(t: &Tree, k: usize, rows: Vec<usize>, x: &[f64], d: usize, y: &[f64], out: &mut [f64]) {
        if let Node::Split {
            feature,
            threshold,
            left,
            right,
        } = t.node(k)
        {
            let (l, r): (Vec<usize>, Vec<usize>) =
                rows.iter().partition(|&&i| x[i * d + feature] <= threshold);
            let ys = |idx: &[usize]| idx.iter().map(|&i| y[i]).collect::<Vec<_>>();
            out[feature] += sse_of(&ys(&rows)) - sse_of(&ys(&l)) - sse_of(&ys(&r));
            walk(t, left, l, x, d, y, out);
            walk(t, right, r, x, d, y, out);
        }
    }
    let mut out = vec![0.0; d];
    walk(tree, 0, (0..y.len()).collect(), x, d, y, &mut out);
    out
}

/// scikit-learn's impurity importances from the definition: each tree's decreases
/// normalised, averaged over trees, normalised.
fn importances_by_definition(forest: &ExtraTrees, x: &[f64], d: usize, y: &[f64]) -> Vec<f64> {
    let mut forest_imp = vec![0.0; d];
    for tree in forest.trees() {
        let imp = decreases_by_definition(tree, x, d, y);
        let t: f64 = imp.iter().sum();
        if t > 0.0 {
            for (f, v) in forest_imp.iter_mut().zip(&imp) {
                *f += v / t;
            }
        }
    }
    let n = forest.trees().len() as f64;
    let mean: Vec<f64> = forest_imp.iter().map(|v| v / n).collect();
    let t: f64 = mean.iter().sum();
    mean.iter().map(|v| v / t).collect()
}

#[test]
fn impurity_importances_follow_scikit_learns_definition() {
    // y depends on feature 0 strongly, on feature 1 weakly, not at all on feature 2.
    let (n, d) = (300, 3);
    let mut rng = Rng::new(42);
    let x: Vec<f64> = (0..n * d).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let y: Vec<f64> = (0..n)
        .map(|i| 3.0 * x[i * d] + 0.3 * x[i * d + 1] + 0.01 * rng.normal())
        .collect();
    let forest = config(20, 0.02, 0).fit(&x, d, &y, 7).expect("fit");
    // Routing the training set again reproduces growth: every leaf holds the mean of the
    // training targets that reach it.
    for tree in forest.trees() {
        let mut at: Vec<Vec<f64>> = vec![Vec::new(); tree.node_count()];
        for i in 0..n {
            let path = tree.path(&x[i * d..(i + 1) * d]);
            at[*path.last().expect("a leaf")].push(y[i]);
        }
        for (k, ys) in at.iter().enumerate() {
            if let Node::Leaf { value } = tree.node(k) {
                let mean = ys.iter().sum::<f64>() / ys.len() as f64;
                assert!(
                    (value - mean).abs() <= 1e-12 * mean.abs().max(1.0),
                    "leaf {k}"
                );
            }
        }
    }
    let got = forest.impurity_importances(&x, &y).expect("importances");
    let want = importances_by_definition(&forest, &x, d, &y);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-12, "{got:?} vs {want:?}");
    }
    assert!((got.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // Var(3·x0) = 3, Var(0.3·x1) = 0.03 of the signal: feature 0 carries nearly all of it.
    assert!(got[0] > 0.9 && got[1] > got[2], "{got:?}");
    // Bad shapes are errors, not panics.
    assert!(forest.impurity_importances(&x[..10], &y).is_err());
}

#[test]
fn impurity_importances_of_a_hand_sized_case() {
    // Two points per side of x0 = 0 with y = 0 or 10, x1 constant: x1 has no range, so every
    // split of every tree is on x0 (wherever its random threshold falls) and all of the
    // decrease — in total the root's SSE, 4 values {0, 0, 10, 10} around 5: 100, since the
    // leaves (ψ = 0) end pure — goes to feature 0.
    let x = vec![-1.0, 5.0, -0.5, 5.0, 0.5, 5.0, 1.0, 5.0];
    let y = vec![0.0, 0.0, 10.0, 10.0];
    let forest = config(5, 0.0, 0).fit(&x, 2, &y, 3).expect("fit");
    let imp = forest.impurity_importances(&x, &y).expect("importances");
    assert_eq!(imp, vec![1.0, 0.0]);
    // Every tree's unnormalised decreases sum to the root's SSE (pure leaves).
    for tree in forest.trees() {
        assert_eq!(decreases_by_definition(tree, &x, 2, &y), vec![100.0, 0.0]);
    }
    let by_def = importances_by_definition(&forest, &x, 2, &y);
    assert_eq!(by_def, vec![1.0, 0.0]);
}
