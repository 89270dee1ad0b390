//! `importance.csv` and the summary's section on what replicate 0's chosen FQI model relies
//! on: per input (each Table 1 metafeature the model sees, then log10 λ) its impurity
//! importance (scikit-learn's `feature_importances_`, normalised to sum 1) and its
//! permutation importance (the increase of the model's mean squared error on the validation
//! sessions' transitions when the input is shuffled), each with its rank (1 = most relied on).

use std::fmt::Write as _;

use crate::outcome::Outcome;

use super::error::ReportError;
use super::fmt::{fmt_sig, DIGITS};
use super::table::{Cell, Table};
use super::tables::push;

/// The columns of `importance.csv`.
pub const IMPORTANCE_COLUMNS: [&str; 6] = [
    "input",
    "impurity",
    "impurity_rank",
    "permutation",
    "permutation_rank",
    "model",
];

/// 1-based ranks by decreasing value, ties to the earlier input (NaN last).
fn ranks(values: &[f64]) -> Vec<usize> {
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

/// `importance.csv`: one row per input of the model (empty without importances).
pub fn importance_table(o: &Outcome) -> Result<Table, ReportError> {
    let mut t = Table::new(&IMPORTANCE_COLUMNS);
    let Some(m) = &o.importance else {
        return Ok(t);
    };
    let (ri, rp) = (ranks(&m.impurity), ranks(&m.permutation));
    for (i, name) in m.inputs.iter().enumerate() {
        push(
            &mut t,
            "importance.csv",
            vec![
                Cell::from(name.as_str()),
                Cell::Float(m.impurity.get(i).copied().unwrap_or(f64::NAN)),
                Cell::from(ri.get(i).copied().unwrap_or(0)),
                Cell::Float(m.permutation.get(i).copied().unwrap_or(f64::NAN)),
                Cell::from(rp.get(i).copied().unwrap_or(0)),
                Cell::from(m.model.as_str()),
            ],
        )?;
    }
    Ok(t)
}

/// The summary's section (empty without importances).
pub fn importance_section(o: &Outcome) -> Result<String, ReportError> {
    let Some(m) = &o.importance else {
        return Ok(String::new());
    };
    let mut s = String::new();
    let _ = writeln!(s, "\n## What the meta-model relies on\n");
    let _ = writeln!(
        s,
        "- model: {} (replicate 0's choice); impurity importances on its {} meta-dataset tuples (the targets of its last FQI iteration), normalised to sum 1",
        m.model, m.train_tuples
    );
    let _ = writeln!(
        s,
        "- permutation importances on the {} transitions of its validation sessions: the increase of its mean squared error ({} with nothing shuffled) when one input is shuffled, mean of {} shuffles",
        m.held_out_tuples,
        fmt_sig(m.base_mse, DIGITS),
        m.repeats
    );
    s.push('\n');
    let mut t = Table::new(&[
        "input",
        "impurity",
        "impurity rank",
        "permutation",
        "permutation rank",
    ]);
    let (ri, rp) = (ranks(&m.impurity), ranks(&m.permutation));
    let mut order: Vec<usize> = (0..m.inputs.len()).collect();
    order.sort_by_key(|&i| ri[i]);
    for i in order {
        push(
            &mut t,
            "summary.md",
            vec![
                Cell::from(m.inputs[i].as_str()),
                Cell::Text(fmt_sig(m.impurity[i], DIGITS)),
                Cell::from(ri[i]),
                Cell::Text(fmt_sig(m.permutation[i], DIGITS)),
                Cell::from(rp[i]),
            ],
        )?;
    }
    s.push_str(&t.to_markdown());
    Ok(s)
}
