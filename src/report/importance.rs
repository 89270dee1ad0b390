//! `importance.csv` and the summary's section on what replicate 0's chosen FQI model relies
//! on: per input (each Table 1 metafeature the model sees, then log10 λ) its impurity
//! importance (scikit-learn's `feature_importances_`, normalised to sum 1) and its
//! permutation importance (the increase of the model's mean squared error on the validation
//! sessions' transitions when the input is shuffled), each with its rank (1 = most relied on;
//! [`crate::analysis::importance::ranks`]).

use std::fmt::Write as _;

use crate::analysis::importance::ranks;
use crate::outcome::Outcome;

use super::error::ReportError;
use super::fmt::{fmt_sig, DIGITS};
use super::svg::BarChart;
use super::table::{parse_csv, Cell, Table};
use super::tables::push;

/// The columns of `importance.csv`.
pub const IMPORTANCE_COLUMNS: [&str; 7] = [
    "environment",
    "input",
    "impurity",
    "impurity_rank",
    "permutation",
    "permutation_rank",
    "model",
];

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
                Cell::from(o.env.as_str()),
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

/// The importance figure's file in a results directory.
pub const IMPORTANCE_FIGURE: &str = "figures/importance.svg";

/// The bar chart of `figures/importance.svg`: per input, in order of impurity rank, its
/// share of the impurity importance and its share of the positive permutation importances
/// (so both kinds read on one 0–1 axis).
pub fn importance_chart(
    env: &str,
    model: &str,
    inputs: &[String],
    impurity: &[f64],
    permutation: &[f64],
) -> BarChart {
    let ri = ranks(impurity);
    let mut order: Vec<usize> = (0..inputs.len()).collect();
    order.sort_by_key(|&i| ri[i]);
    let positive: f64 = permutation.iter().filter(|v| **v > 0.0).sum();
    let share = |v: f64| {
        if positive > 0.0 {
            v.max(0.0) / positive
        } else {
            0.0
        }
    };
    BarChart {
        title: format!("{env}: what {model} relies on"),
        x_label: "share of the importance (impurity; positive permutation increases)".into(),
        categories: order.iter().map(|&i| inputs[i].clone()).collect(),
        series: vec![
            (
                "impurity".into(),
                order.iter().map(|&i| impurity[i]).collect(),
                0,
            ),
            (
                "permutation".into(),
                order.iter().map(|&i| share(permutation[i])).collect(),
                1,
            ),
        ],
    }
}

/// The figure of an outcome's importances (`None` without them).
pub fn importance_figure(o: &Outcome) -> Result<Option<(String, String)>, ReportError> {
    let Some(m) = &o.importance else {
        return Ok(None);
    };
    let chart = importance_chart(&o.env, &m.model, &m.inputs, &m.impurity, &m.permutation);
    let svg = chart.to_svg().map_err(|source| ReportError::Plot {
        file: IMPORTANCE_FIGURE.into(),
        source,
    })?;
    Ok(Some((IMPORTANCE_FIGURE.into(), svg)))
}

/// The same figure from an `importance.csv` text alone (`trmeta figures` on a results or
/// golden directory); `None` for a table without rows.
pub fn importance_figure_from_csv(text: &str) -> Result<Option<String>, String> {
    let records = parse_csv(text).map_err(|e| format!("importance.csv: {e}"))?;
    let Some((header, rows)) = records.split_first() else {
        return Ok(None);
    };
    if rows.is_empty() {
        return Ok(None);
    }
    let col = |name: &str| {
        header
            .column(name)
            .map_err(|e| format!("importance.csv: {e}"))
    };
    let (ce, ci, cm, cp, cmodel) = (
        col("environment")?,
        col("input")?,
        col("impurity")?,
        col("permutation")?,
        col("model")?,
    );
    let num = |r: &super::table::Record, c: usize| -> Result<f64, String> {
        r.number(c)
            .map(|x| x.unwrap_or(f64::NAN))
            .map_err(|e| format!("importance.csv: {e}"))
    };
    let mut inputs = Vec::new();
    let (mut imp, mut perm) = (Vec::new(), Vec::new());
    for r in rows {
        inputs.push(r.fields.get(ci).cloned().unwrap_or_default());
        imp.push(num(r, cm)?);
        perm.push(num(r, cp)?);
    }
    let model = rows[0].fields.get(cmodel).cloned().unwrap_or_default();
    let env = rows[0].fields.get(ce).cloned().unwrap_or_default();
    importance_chart(&env, &model, &inputs, &imp, &perm)
        .to_svg()
        .map(Some)
        .map_err(|e| e.to_string())
}
