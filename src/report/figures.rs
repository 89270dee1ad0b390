//! `figures/<arch>-return.svg` and `figures/<arch>-lambda.svg`: per test architecture, the
//! return curves and λ_t per step of meta, the best fixed λ and the other baselines, with CI
//! bands. λ is drawn on a log axis as the geometric mean over runs with the band exp(m ± h)
//! of the t-interval m ± h of ln λ (an arithmetic band would fall below λ_min there); the
//! y labels state the level and the runs ("90% CI, n = 30 runs"). With replicates, meta's
//! curve is the mean over replicates of each replicate's mean (of return, of ln λ) over runs,
//! its band the t-interval over replicates. A method keeps its colour in every panel; the
//! axes leave a margin, so a value at the data's extreme (λ_max) is not hidden by the frame.

use std::collections::BTreeMap;

use crate::experiment::Method;
use crate::outcome::queries::{best_fixed_on_test, best_fixed_on_validation};
use crate::outcome::{Outcome, TestArchitecture, TestMethod};

use crate::analysis::curves::{curve_stats, pooled_meta_curve, StepStats};

use super::error::ReportError;
use super::fmt::{fmt_sig, DIGITS};
use super::svg::{LinePlot, Series};
use super::table::{parse_csv, Cell, Record, Table};
use super::tables::push;

/// `mlp(2,32)` → `mlp-2-32`: lowercase ASCII letters and digits, runs of anything else as
/// one `-`.
pub fn slug(label: &str) -> String {
    let mut s = String::new();
    for c in label.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    let s = s.trim_matches('-').to_string();
    if s.is_empty() {
        "architecture".to_string()
    } else {
        s
    }
}

/// The methods a figure shows, with their legend names: meta, the best fixed λ on
/// validation (and on test when it differs), random, the schedules.
fn figure_methods<'a>(
    outcome: &Outcome,
    arch: &'a TestArchitecture,
) -> Vec<(&'a TestMethod, String)> {
    let best_val = best_fixed_on_validation(&outcome.validation);
    let best_test = best_fixed_on_test(arch, outcome.validation.criterion);
    let mut out = Vec::new();
    for m in &arch.methods {
        let is_val = best_val.as_ref() == Some(&m.method);
        let is_test = best_test.is_some_and(|b| b.method == m.method);
        let label = m.method.label();
        let name = match (is_val, is_test) {
            (true, true) => format!("{label} (best on validation and test)"),
            (true, false) => format!("{label} (best on validation)"),
            (false, true) => format!("{label} (best on test)"),
            _ if m.method.fixed_lambda().is_some() => continue,
            _ => label,
        };
        out.push((m, name));
    }
    out
}

/// `0.9` → `90`, `0.95` → `95`, `0.999` → `99.9`: the level as a percentage, no trailing zeros.
pub(super) fn percent(level: f64) -> String {
    let s = fmt_sig(level * 100.0, DIGITS);
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The runs per method of an architecture's test (every method has the same; the most, if
/// a spec ever differed).
fn arch_runs(arch: &TestArchitecture) -> usize {
    arch.methods.iter().map(|m| m.runs.len()).max().unwrap_or(0)
}

/// Palette indices by role: meta blue, random black, the schedules green, pink and yellow,
/// the fixed λ the rest (ordered so that the middle of a grid, where the best fixed λ usually
/// lies, gets the colours farthest from meta's and the schedules').
const META_COLOUR: usize = 0;
const RANDOM_COLOUR: usize = 7;
const SCHEDULE_COLOURS: [usize; 3] = [2, 3, 6];
const FIXED_COLOURS: [usize; 7] = [1, 4, 8, 10, 5, 9, 11];

/// A method's palette index: by its role and its position among the methods of that role in
/// the experiment's list (the same for every architecture), so that a method has one colour
/// in every panel and meta, random, a schedule and up to seven fixed λ never share one.
pub(super) fn method_colour(methods: &[Method], m: &Method) -> usize {
    let nth = |same: fn(&Method) -> bool| {
        methods
            .iter()
            .filter(|x| same(x))
            .position(|x| x == m)
            .unwrap_or(0)
    };
    match m {
        Method::Meta => META_COLOUR,
        Method::Random => RANDOM_COLOUR,
        Method::Fixed(_) => {
            FIXED_COLOURS[nth(|x| matches!(x, Method::Fixed(_))) % FIXED_COLOURS.len()]
        }
        Method::Schedule { .. } => {
            SCHEDULE_COLOURS[nth(|x| matches!(x, Method::Schedule { .. })) % SCHEDULE_COLOURS.len()]
        }
    }
}

fn series(name: &str, stats: &[StepStats], lambda: bool, colour: usize) -> Series {
    let mut points = Vec::new();
    let mut band = Vec::new();
    for s in stats {
        let ci = if lambda { s.log_lambda } else { s.ret };
        if lambda && ci.is_none() && s.step + 1 == stats.len() {
            continue; // no λ at the last step
        }
        let x = s.step as f64;
        // λ: the geometric mean and the band exp(mean ± h) of ln λ.
        let back = |v: f64| if lambda { libm::exp(v) } else { v };
        match ci {
            Some(c) => {
                points.push((x, back(c.mean)));
                band.push((back(c.lo()), back(c.hi())));
            }
            None => {
                points.push((x, f64::NAN));
                band.push((f64::NAN, f64::NAN));
            }
        }
    }
    Series {
        name: name.to_string(),
        points,
        band: Some(band),
        colour: Some(colour),
    }
}

/// Every figure's plot: `(file name, plot)`, two per test architecture
/// (`figures/<arch>-return.svg`, `figures/<arch>-lambda.svg`).
pub fn plots(outcome: &Outcome) -> Result<Vec<(String, LinePlot)>, ReportError> {
    let mut out = Vec::new();
    let mut used: BTreeMap<String, usize> = BTreeMap::new();
    for (a, arch) in outcome.test.iter().enumerate() {
        let base = slug(&arch.architecture);
        let n = used.entry(base.clone()).or_insert(0);
        *n += 1;
        let name = if *n == 1 { base } else { format!("{base}-{n}") };
        let seen = if arch.seen_in_training {
            "seen"
        } else {
            "unseen"
        };
        let (level, runs) = (percent(outcome.ci_level), arch_runs(arch));
        let mut ret = LinePlot {
            title: format!("{}: {} ({seen}), return", outcome.env, arch.architecture),
            x_label: "step".into(),
            y_label: format!("mean return ({level}% CI, n = {runs} runs)"),
            series: Vec::new(),
            log_y: false,
        };
        let mut lam = LinePlot {
            title: format!(
                "{}: {} ({seen}), λ per step",
                outcome.env, arch.architecture
            ),
            x_label: "step".into(),
            y_label: format!("λ (geometric mean, {level}% CI of ln λ, n = {runs} runs)"),
            series: Vec::new(),
            log_y: true,
        };
        let pooled = pooled_meta_curve(outcome, a)?;
        let methods: Vec<Method> = arch.methods.iter().map(|x| x.method.clone()).collect();
        for (m, legend) in figure_methods(outcome, arch) {
            let colour = method_colour(&methods, &m.method);
            let (legend, stats) = match (&pooled, &m.method) {
                (Some(p), Method::Meta) => (
                    format!(
                        "meta (pooled over {} replicates)",
                        outcome.replicate_count()
                    ),
                    p.clone(),
                ),
                _ => (
                    legend,
                    curve_stats(m, outcome.test_steps, outcome.ci_level)?,
                ),
            };
            ret.series.push(series(&legend, &stats, false, colour));
            lam.series.push(series(&legend, &stats, true, colour));
        }
        for (suffix, plot) in [("return", ret), ("lambda", lam)] {
            out.push((format!("figures/{name}-{suffix}.svg"), plot));
        }
    }
    Ok(out)
}

/// Every figure: `(file name, SVG)`, two per test architecture.
pub fn figures(outcome: &Outcome) -> Result<Vec<(String, String)>, ReportError> {
    render(&plots(outcome)?)
}

/// The SVG of each plot.
pub fn render(plots: &[(String, LinePlot)]) -> Result<Vec<(String, String)>, ReportError> {
    plots
        .iter()
        .map(|(file, plot)| {
            let svg = plot.to_svg().map_err(|source| ReportError::Plot {
                file: file.clone(),
                source,
            })?;
            Ok((file.clone(), svg))
        })
        .collect()
}

/// The columns of `figures.csv`.
pub const FIGURE_COLUMNS: [&str; 11] = [
    "figure", "title", "x_label", "y_label", "log_y", "series", "colour", "x", "y", "lo", "hi",
];

/// `figures.csv`: every point the figures draw, one row per (figure, series, point), so that
/// `trmeta figures` renders the same SVGs from the table alone (a golden or an old results
/// directory). Missing values (a diverged step, λ at the last step) are empty.
pub fn figures_table(plots: &[(String, LinePlot)]) -> Result<Table, ReportError> {
    let mut t = Table::new(&FIGURE_COLUMNS);
    let opt = |v: f64| {
        if v.is_finite() {
            Cell::Float(v)
        } else {
            Cell::Text(String::new())
        }
    };
    for (file, plot) in plots {
        for s in &plot.series {
            for (i, &(x, y)) in s.points.iter().enumerate() {
                let (lo, hi) = s
                    .band
                    .as_ref()
                    .and_then(|b| b.get(i).copied())
                    .unwrap_or((f64::NAN, f64::NAN));
                push(
                    &mut t,
                    "figures.csv",
                    vec![
                        Cell::from(file.as_str()),
                        Cell::from(plot.title.as_str()),
                        Cell::from(plot.x_label.as_str()),
                        Cell::from(plot.y_label.as_str()),
                        Cell::from(plot.log_y),
                        Cell::from(s.name.as_str()),
                        Cell::from(s.colour.unwrap_or(0)),
                        Cell::Float(x),
                        opt(y),
                        opt(lo),
                        opt(hi),
                    ],
                )?;
            }
        }
    }
    Ok(t)
}

/// The plots of a `figures.csv` text, in its order (the inverse of [`figures_table`]).
pub fn plots_from_csv(text: &str) -> Result<Vec<(String, LinePlot)>, String> {
    let records = parse_csv(text).map_err(|e| format!("figures.csv: {e}"))?;
    let Some((header, rows)) = records.split_first() else {
        return Err("figures.csv is empty".into());
    };
    if header.fields != FIGURE_COLUMNS {
        return Err(format!(
            "figures.csv: expected the columns {}, found {}",
            FIGURE_COLUMNS.join(","),
            header.fields.join(",")
        ));
    }
    let num = |r: &Record, i: usize| -> Result<f64, String> {
        r.number(i)
            .map(|x| x.unwrap_or(f64::NAN))
            .map_err(|e| format!("figures.csv: {e} in `{}`", FIGURE_COLUMNS[i]))
    };
    let mut out: Vec<(String, LinePlot)> = Vec::new();
    for r in rows {
        if r.fields.len() != FIGURE_COLUMNS.len() {
            return Err(format!(
                "figures.csv line {}: {} fields, expected {}",
                r.line,
                r.fields.len(),
                FIGURE_COLUMNS.len()
            ));
        }
        let f = &r.fields;
        let log_y = match f[4].as_str() {
            "true" => true,
            "false" => false,
            other => return Err(format!("figures.csv line {}: log_y `{other}`", r.line)),
        };
        let colour: usize = f[6]
            .parse()
            .map_err(|_| format!("figures.csv line {}: colour `{}`", r.line, f[6]))?;
        if out.last().is_none_or(|(file, _)| *file != f[0]) {
            out.push((
                f[0].clone(),
                LinePlot {
                    title: f[1].clone(),
                    x_label: f[2].clone(),
                    y_label: f[3].clone(),
                    series: Vec::new(),
                    log_y,
                },
            ));
        }
        let Some((_, plot)) = out.last_mut() else {
            continue;
        };
        if plot.series.last().is_none_or(|s| s.name != f[5]) {
            plot.series.push(Series {
                name: f[5].clone(),
                points: Vec::new(),
                band: Some(Vec::new()),
                colour: Some(colour),
            });
        }
        if let Some(s) = plot.series.last_mut() {
            s.points.push((num(r, 7)?, num(r, 8)?));
            if let Some(b) = s.band.as_mut() {
                b.push((num(r, 9)?, num(r, 10)?));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::finite::{ci_of_finite, logs};

    #[test]
    fn lambda_curves_are_geometric_means_with_log_bands() {
        // Two runs at λ = 0.01 and λ = 1: arithmetic mean 0.505, geometric mean 0.1, and a
        // band symmetric around it in log λ (so it stays positive on the log axis).
        let lambdas = [0.01, 1.0];
        let stats = vec![StepStats {
            step: 0,
            runs: 2,
            diverged: 0,
            ret: ci_of_finite(&[1.0, 2.0], 0.9).unwrap(),
            lambda: ci_of_finite(&lambdas, 0.9).unwrap(),
            log_lambda: ci_of_finite(&logs(&lambdas), 0.9).unwrap(),
        }];
        let s = series("meta", &stats, true, 0);
        let (_, mean) = s.points[0];
        assert!((mean - 0.1).abs() < 1e-15, "{mean}");
        let (lo, hi) = s.band.as_ref().unwrap()[0];
        assert!(lo > 0.0 && lo < 0.01 && hi > 1.0);
        assert!((libm::log(hi) + libm::log(lo) - 2.0 * libm::log(0.1)).abs() < 1e-12);
        // The return curve stays arithmetic.
        assert_eq!(series("meta", &stats, false, 0).points[0].1, 1.5);
    }

    #[test]
    fn meta_random_schedules_and_seven_fixed_lambdas_never_share_a_colour() {
        // Cartpole's paper list: meta, 7 fixed λ, random, 2 schedules (11 methods, more than
        // the 8 colours a position-cycled palette of Okabe & Ito gives).
        let mut methods = vec![Method::Meta];
        methods.extend([1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0].map(Method::Fixed));
        methods.push(Method::Random);
        methods.push(Method::Schedule {
            lambda0: 0.3,
            kappa: 0.9,
        });
        methods.push(Method::Schedule {
            lambda0: 0.1,
            kappa: 0.95,
        });
        let colours: Vec<usize> = methods.iter().map(|m| method_colour(&methods, m)).collect();
        let mut distinct = colours.clone();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(distinct.len(), methods.len(), "{colours:?}");
        assert!(colours
            .iter()
            .all(|&c| c < crate::report::svg::PALETTE.len()));
        // A method's colour depends on the list, not on which methods a panel shows.
        assert_eq!(
            method_colour(&methods, &Method::Fixed(0.1)),
            FIXED_COLOURS[4]
        );
        assert_eq!(colours[0], META_COLOUR);
    }

    #[test]
    fn levels_read_as_plain_percentages() {
        assert_eq!(percent(0.9), "90");
        assert_eq!(percent(0.95), "95");
        assert_eq!(percent(0.999), "99.9");
    }
}
