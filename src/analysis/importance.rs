//! What the meta-model relies on, ranked: the importances of replicate 0's chosen model
//! (impurity and permutation, computed in [`crate::fqi::importance`] and carried by the
//! outcome) ordered by how much the model relies on each input.

/// 1-based ranks by decreasing value, ties to the earlier input (NaN last).
pub fn ranks(values: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| {
        let key = |i: usize| {
            if values[i].is_nan() {
                f64::NEG_INFINITY
            } else {
                values[i]
            }
        };
        key(b).total_cmp(&key(a)).then(a.cmp(&b))
    });
    let mut r = vec![0; values.len()];
    for (rank, &i) in order.iter().enumerate() {
        r[i] = rank + 1;
    }
    r
}
