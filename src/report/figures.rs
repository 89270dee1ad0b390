//! `figures/<arch>-return.svg` and `figures/<arch>-lambda.svg`: per test architecture, the
//! return curves and λ_t per step of meta, the best fixed λ and the other baselines, with CI
//! bands. With replicates, meta's curve is the mean over replicates of each replicate's mean
//! over runs, its band the t-interval over replicates.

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

fn series(name: &str, stats: &[StepStats], lambda: bool, colour: usize) -> Series {
    let mut points = Vec::new();
    let mut band = Vec::new();
    for s in stats {
        let ci = if lambda { s.lambda } else { s.ret };
        if lambda && ci.is_none() && s.step + 1 == stats.len() {
            continue; // no λ at the last step
        }
        let x = s.step as f64;
        match ci {
            Some(c) => {
                points.push((x, c.mean));
                band.push((c.lo(), c.hi()));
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
        let mut ret = LinePlot {
            title: format!("{}: {} ({seen}), return", outcome.env, arch.architecture),
            x_label: "step".into(),
            y_label: format!(
                "mean return ({}% CI)",
                fmt_sig(outcome.ci_level * 100.0, DIGITS)
            ),
            series: Vec::new(),
            log_y: false,
        };
        let mut lam = LinePlot {
            title: format!(
                "{}: {} ({seen}), λ per step",
                outcome.env, arch.architecture
            ),
            x_label: "step".into(),
            y_label: "λ (mean over runs, log scale)".into(),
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
