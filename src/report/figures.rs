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

use super::error::ReportError;
use super::fmt::{fmt_sig, DIGITS};
use super::intervals::{curve_stats, StepStats};
use super::replicates::pooled_meta_curve;
use super::svg::{LinePlot, Series};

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
fn percent(level: f64) -> String {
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

/// Every figure: `(file name, SVG)`, two per test architecture.
pub fn figures(outcome: &Outcome) -> Result<Vec<(String, String)>, ReportError> {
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
        for (m, legend) in figure_methods(outcome, arch) {
            // A method's colour is its position in the experiment's method list (the same
            // for every architecture), so fixed:1 has one colour in every panel.
            let colour = arch
                .methods
                .iter()
                .position(|x| x.method == m.method)
                .unwrap_or(0);
            let (legend, stats) = match (&pooled, &m.method) {
                (Some(p), Method::Meta) => (
                    format!(
                        "meta (mean of {} replicates, CI over them)",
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
            let file = format!("figures/{name}-{suffix}.svg");
            let svg = plot.to_svg().map_err(|source| ReportError::Plot {
                file: file.clone(),
                source,
            })?;
            out.push((file, svg));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::intervals::{ci_of_finite, logs};

    #[test]
    fn lambda_curves_are_geometric_means_with_log_bands() {
        // Two runs at λ = 0.01 and λ = 1: arithmetic mean 0.505, geometric mean 0.1, and a
        // band symmetric around it in log λ (so it stays positive on the log axis).
        let lambdas = [0.01, 1.0];
        let stats = vec![StepStats {
            step: 0,
            runs: 2,
            diverged: 0,
            ret: ci_of_finite(&[1.0, 2.0], 0.9, "r").unwrap(),
            lambda: ci_of_finite(&lambdas, 0.9, "l").unwrap(),
            log_lambda: ci_of_finite(&logs(&lambdas), 0.9, "l").unwrap(),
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
    fn levels_read_as_plain_percentages() {
        assert_eq!(percent(0.9), "90");
        assert_eq!(percent(0.95), "95");
        assert_eq!(percent(0.999), "99.9");
    }
}
