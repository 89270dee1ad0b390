//! A dependency-free SVG line plot for the book's figures: axes with "nice" ticks, a legend,
//! shaded confidence bands and a fixed palette.
//!
//! The output is a pure function of the plot: no timestamps, no ids from counters shared
//! across plots, every coordinate written with two decimals, so a figure is as diffable as a
//! table. Non-finite points (a diverged run) break the line into segments instead of
//! poisoning the axes.

use std::fmt::{self, Write};

/// Okabe & Ito's (2008) colour-blind-safe palette (0–7), then wine, grey, brown and indigo
/// (8–11), cycled over the series.
pub const PALETTE: [&str; 12] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000",
    "#882255", "#999999", "#8B4513", "#332288",
];

const WIDTH: f64 = 820.0;
const HEIGHT: f64 = 420.0;
const LEFT: f64 = 72.0;
const RIGHT: f64 = 270.0; // room for the legend ("fixed:0.01 (best on validation)")
const TOP: f64 = 40.0;
const BOTTOM: f64 = 52.0;

/// One curve, optionally with a band `(lo, hi)` per point (e.g. the CI of the mean).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// When present, one `(lo, hi)` per point, drawn as a shaded band around the curve.
    pub band: Option<Vec<(f64, f64)>>,
    /// Its palette index, so that a method keeps its colour in every panel (default: its
    /// position among the plot's series).
    pub colour: Option<usize>,
}

/// A line plot of several series against one x axis.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// A logarithmic y axis with decade ticks (for λ, which spans decades). Non-positive
    /// points are gaps; non-positive band edges are drawn at the smallest positive value.
    pub log_y: bool,
}

/// A plot that cannot be drawn.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlotError(pub String);

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PlotError {}

/// Axis range and ticks.
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    decimals: usize,
}

/// Heckbert's "nice number" (Graphics Gems, 1990): 1, 2, 5 or 10 times a power of ten.
fn nice(x: f64, round: bool) -> f64 {
    let exp = libm::floor(libm::log10(x));
    let f = x / libm::pow(10.0, exp);
    let nf = if round {
        if f < 1.5 {
            1.0
        } else if f < 3.0 {
            2.0
        } else if f < 7.0 {
            5.0
        } else {
            10.0
        }
    } else if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    nf * libm::pow(10.0, exp)
}

/// The share of the data range added on each side, so that no value (a fixed λ at λ_max, a
/// return of exactly 0) lies on the frame, where the clip would hide half its line.
const MARGIN: f64 = 0.04;

/// `[lo, hi]` made finite and non-empty, then widened by [`MARGIN`] on each side.
fn padded(mut lo: f64, mut hi: f64, empty_pad: impl Fn(f64) -> f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        lo = 0.0;
        hi = 1.0;
    }
    if hi - lo <= 0.0 || hi - lo < 1e-12 * lo.abs().max(hi.abs()) {
        let pad = empty_pad(lo);
        lo -= pad;
        hi += pad;
    }
    let m = MARGIN * (hi - lo);
    (lo - m, hi + m)
}

/// A linear axis over the data `[lo, hi]` plus margins, with "nice" ticks inside it.
fn axis(lo: f64, hi: f64) -> Axis {
    let (lo, hi) = padded(lo, hi, |lo| if lo == 0.0 { 1.0 } else { 0.5 * lo.abs() });
    let step = nice(nice(hi - lo, false) / 4.0, true);
    let first = libm::ceil(lo / step);
    let n = (libm::floor(hi / step) - first).max(0.0) as usize;
    let ticks = (0..=n).map(|i| (first + i as f64) * step).collect();
    let decimals = (-libm::floor(libm::log10(step))).max(0.0) as usize;
    Axis {
        lo,
        hi,
        ticks,
        decimals,
    }
}

/// A log10 axis over the data `[lo, hi]` (already log10) plus margins, with a tick at every
/// decade inside; widened to the surrounding decades when fewer than two fall inside.
fn decade_axis(lo: f64, hi: f64) -> Axis {
    let (mut lo, mut hi) = padded(lo, hi, |_| 0.5);
    if libm::floor(hi) - libm::ceil(lo) < 1.0 {
        let m = MARGIN * (libm::ceil(hi) - libm::floor(lo));
        lo = libm::floor(lo) - m;
        hi = libm::ceil(hi) + m;
    }
    let first = libm::ceil(lo);
    let n = (libm::floor(hi) - first).max(0.0) as usize;
    Axis {
        lo,
        hi,
        ticks: (0..=n).map(|i| first + i as f64).collect(),
        decimals: 0,
    }
}

fn tick_label(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    // No "-0" or "-0.0" labels from a tick that is zero up to rounding.
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// XML text escaping for labels and names.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

impl LinePlot {
    /// Renders the plot as a standalone SVG document.
    ///
    /// Errors when a series' band does not have one `(lo, hi)` per point.
    pub fn to_svg(&self) -> Result<String, PlotError> {
        if self.log_y {
            self.log10_copy().render(true)
        } else {
            self.render(false)
        }
    }

    /// The plot with every y value replaced by its log10 (see [`LinePlot::log_y`]).
    fn log10_copy(&self) -> LinePlot {
        let floor = self
            .series
            .iter()
            .flat_map(|s| {
                let band = s.band.iter().flatten().flat_map(|&(lo, hi)| [lo, hi]);
                s.points.iter().map(|p| p.1).chain(band)
            })
            .filter(|y| y.is_finite() && *y > 0.0)
            .fold(f64::INFINITY, f64::min);
        let log = |y: f64| if y > 0.0 { libm::log10(y) } else { f64::NAN };
        let edge = |y: f64| if y > 0.0 { libm::log10(y) } else { log(floor) };
        LinePlot {
            series: self
                .series
                .iter()
                .map(|s| Series {
                    name: s.name.clone(),
                    points: s.points.iter().map(|&(x, y)| (x, log(y))).collect(),
                    band: s
                        .band
                        .as_ref()
                        .map(|b| b.iter().map(|&(lo, hi)| (edge(lo), edge(hi))).collect()),
                    colour: s.colour,
                })
                .collect(),
            log_y: false,
            ..self.clone()
        }
    }

    /// Draws the plot; with `log_y` its y values are already log10 and the axis gets decade
    /// ticks labelled 10^k.
    fn render(&self, log_y: bool) -> Result<String, PlotError> {
        for s in &self.series {
            if let Some(band) = &s.band {
                if band.len() != s.points.len() {
                    return Err(PlotError(format!(
                        "series {:?} has {} points but {} band entries",
                        s.name,
                        s.points.len(),
                        band.len()
                    )));
                }
            }
        }
        // Data ranges over finite values only.
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &self.series {
            for (i, &(x, y)) in s.points.iter().enumerate() {
                if !x.is_finite() {
                    continue;
                }
                let mut ys = vec![y];
                if let Some(band) = &s.band {
                    ys.push(band[i].0);
                    ys.push(band[i].1);
                }
                for y in ys.into_iter().filter(|y| y.is_finite()) {
                    x_lo = x_lo.min(x);
                    x_hi = x_hi.max(x);
                    y_lo = y_lo.min(y);
                    y_hi = y_hi.max(y);
                }
            }
        }
        let xa = axis(x_lo, x_hi);
        let ya = if log_y {
            decade_axis(y_lo, y_hi)
        } else {
            axis(y_lo, y_hi)
        };
        let y_tick_label = |t: f64| {
            if log_y {
                tick_label(libm::pow(10.0, t), (-t).max(0.0) as usize)
            } else {
                tick_label(t, ya.decimals)
            }
        };
        let pw = WIDTH - LEFT - RIGHT;
        let ph = HEIGHT - TOP - BOTTOM;
        let sx = |x: f64| LEFT + (x - xa.lo) / (xa.hi - xa.lo) * pw;
        let sy = |y: f64| TOP + (ya.hi - y) / (ya.hi - ya.lo) * ph;

        // The clip-path id must be unique when several figures are inlined in one HTML page,
        // and deterministic: derive it from the plot's text.
        let clip_id = format!(
            "plot-{}",
            &crate::store::sha256_hex(
                format!("{}\u{0}{}\u{0}{}", self.title, self.x_label, self.y_label).as_bytes()
            )[..12]
        );
        let mut o = String::new();
        // `write!` into a String cannot fail.
        let _ = writeln!(
            o,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(
            o,
            r#"<rect x="0" y="0" width="{WIDTH}" height="{HEIGHT}" fill="white"/>"#
        );
        let _ = writeln!(
            o,
            r#"<defs><clipPath id="{clip_id}"><rect x="{LEFT:.2}" y="{TOP:.2}" width="{pw:.2}" height="{ph:.2}"/></clipPath></defs>"#
        );
        // Grid and ticks.
        let _ = writeln!(o, r##"<g stroke="#dddddd" stroke-width="1">"##);
        for &t in &xa.ticks {
            let _ = writeln!(
                o,
                r#"<line x1="{x:.2}" y1="{TOP:.2}" x2="{x:.2}" y2="{y2:.2}"/>"#,
                x = sx(t),
                y2 = TOP + ph
            );
        }
        for &t in &ya.ticks {
            let _ = writeln!(
                o,
                r#"<line x1="{LEFT:.2}" y1="{y:.2}" x2="{x2:.2}" y2="{y:.2}"/>"#,
                y = sy(t),
                x2 = LEFT + pw
            );
        }
        let _ = writeln!(o, "</g>");
        let _ = writeln!(o, r#"<g text-anchor="middle">"#);
        for &t in &xa.ticks {
            let _ = writeln!(
                o,
                r#"<text x="{x:.2}" y="{y:.2}">{label}</text>"#,
                x = sx(t),
                y = TOP + ph + 18.0,
                label = tick_label(t, xa.decimals)
            );
        }
        let _ = writeln!(o, "</g>");
        let _ = writeln!(o, r#"<g text-anchor="end">"#);
        for &t in &ya.ticks {
            let _ = writeln!(
                o,
                r#"<text x="{x:.2}" y="{y:.2}">{label}</text>"#,
                x = LEFT - 6.0,
                y = sy(t) + 4.0,
                label = y_tick_label(t)
            );
        }
        let _ = writeln!(o, "</g>");
        // Axes frame.
        let _ = writeln!(
            o,
            r#"<rect x="{LEFT:.2}" y="{TOP:.2}" width="{pw:.2}" height="{ph:.2}" fill="none" stroke="black" stroke-width="1"/>"#
        );
        // Bands first, so every curve lies on top of every band.
        let _ = writeln!(o, r#"<g clip-path="url(#{clip_id})">"#);
        for (k, s) in self.series.iter().enumerate() {
            let Some(band) = &s.band else { continue };
            let colour = PALETTE[s.colour.unwrap_or(k) % PALETTE.len()];
            for seg in segments(s.points.len(), |i| {
                s.points[i].0.is_finite() && band[i].0.is_finite() && band[i].1.is_finite()
            }) {
                let mut d = String::new();
                for (j, &i) in seg.iter().enumerate() {
                    let cmd = if j == 0 { 'M' } else { 'L' };
                    let _ = write!(d, "{cmd}{:.2} {:.2} ", sx(s.points[i].0), sy(band[i].1));
                }
                for &i in seg.iter().rev() {
                    let _ = write!(d, "L{:.2} {:.2} ", sx(s.points[i].0), sy(band[i].0));
                }
                d.push('Z');
                let _ = writeln!(
                    o,
                    r#"<path d="{d}" fill="{colour}" fill-opacity="0.18" stroke="none"/>"#
                );
            }
        }
        for (k, s) in self.series.iter().enumerate() {
            let colour = PALETTE[s.colour.unwrap_or(k) % PALETTE.len()];
            for seg in segments(s.points.len(), |i| {
                s.points[i].0.is_finite() && s.points[i].1.is_finite()
            }) {
                let mut d = String::new();
                for (j, &i) in seg.iter().enumerate() {
                    let cmd = if j == 0 { 'M' } else { 'L' };
                    let _ = write!(d, "{cmd}{:.2} {:.2} ", sx(s.points[i].0), sy(s.points[i].1));
                }
                let d = d.trim_end();
                if seg.len() == 1 {
                    let (x, y) = s.points[seg[0]];
                    let _ = writeln!(
                        o,
                        r#"<circle cx="{:.2}" cy="{:.2}" r="2.5" fill="{colour}"/>"#,
                        sx(x),
                        sy(y)
                    );
                } else {
                    let _ = writeln!(
                        o,
                        r#"<path d="{d}" fill="none" stroke="{colour}" stroke-width="1.8"/>"#
                    );
                }
            }
        }
        let _ = writeln!(o, "</g>");
        // Labels.
        let _ = writeln!(
            o,
            r#"<text x="{x:.2}" y="22.00" text-anchor="middle" font-size="15">{t}</text>"#,
            x = LEFT + pw / 2.0,
            t = esc(&self.title)
        );
        let _ = writeln!(
            o,
            r#"<text x="{x:.2}" y="{y:.2}" text-anchor="middle">{t}</text>"#,
            x = LEFT + pw / 2.0,
            y = HEIGHT - 12.0,
            t = esc(&self.x_label)
        );
        let _ = writeln!(
            o,
            r#"<text x="18.00" y="{y:.2}" text-anchor="middle" transform="rotate(-90 18.00 {y:.2})">{t}</text>"#,
            y = TOP + ph / 2.0,
            t = esc(&self.y_label)
        );
        // Legend.
        let lx = LEFT + pw + 14.0;
        for (k, s) in self.series.iter().enumerate() {
            let colour = PALETTE[s.colour.unwrap_or(k) % PALETTE.len()];
            let y = TOP + 10.0 + 20.0 * k as f64;
            let _ = writeln!(
                o,
                r#"<line x1="{lx:.2}" y1="{y:.2}" x2="{x2:.2}" y2="{y:.2}" stroke="{colour}" stroke-width="2.5"/>"#,
                x2 = lx + 22.0
            );
            let _ = writeln!(
                o,
                r#"<text x="{x:.2}" y="{ty:.2}">{name}</text>"#,
                x = lx + 28.0,
                ty = y + 4.0,
                name = esc(&s.name)
            );
        }
        o.push_str("</svg>\n");
        Ok(o)
    }
}

/// Maximal runs of consecutive indices in `0..n` where `ok(i)` holds.
fn segments(n: usize, ok: impl Fn(usize) -> bool) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for i in 0..n {
        if ok(i) {
            cur.push(i);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// A horizontal bar chart: one row per category (top to bottom), in each row one bar per
/// series; negative values are drawn as empty bars (their numbers are in the tables).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct BarChart {
    pub title: String,
    pub x_label: String,
    pub categories: Vec<String>,
    /// `(name, one value per category, palette index)`.
    pub series: Vec<(String, Vec<f64>, usize)>,
}

impl BarChart {
    /// The SVG, or why the chart cannot be drawn (a series of the wrong length).
    pub fn to_svg(&self) -> Result<String, PlotError> {
        let rows = self.categories.len();
        if let Some((name, v, _)) = self.series.iter().find(|(_, v, _)| v.len() != rows) {
            return Err(PlotError(format!(
                "series {name:?} has {} values for {rows} categories",
                v.len()
            )));
        }
        let hi = self
            .series
            .iter()
            .flat_map(|(_, v, _)| v.iter().copied())
            .filter(|v| v.is_finite())
            .fold(0.0_f64, f64::max);
        let xa = axis(0.0, hi);
        let (left, right, top, row_h) = (190.0, 190.0, 40.0, 20.0);
        let bar_h = (row_h - 6.0) / self.series.len().max(1) as f64;
        let width = WIDTH;
        let height = top + row_h * rows as f64 + BOTTOM;
        let pw = width - left - right;
        let sx = |x: f64| left + (x.max(0.0) - xa.lo) / (xa.hi - xa.lo) * pw;
        let mut o = String::new();
        let _ = writeln!(
            o,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height:.0}" viewBox="0 0 {width} {height:.0}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(
            o,
            r#"<rect x="0" y="0" width="{width}" height="{height:.0}" fill="white"/>"#
        );
        let _ = writeln!(
            o,
            r#"<text x="{:.2}" y="22.00" text-anchor="middle" font-size="15">{}</text>"#,
            width / 2.0,
            esc(&self.title)
        );
        let bottom = top + row_h * rows as f64;
        for &t in &xa.ticks {
            let x = sx(t);
            let _ = writeln!(
                o,
                r##"<line x1="{x:.2}" y1="{top:.2}" x2="{x:.2}" y2="{bottom:.2}" stroke="#dddddd"/>"##
            );
            let _ = writeln!(
                o,
                r#"<text x="{x:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
                bottom + 16.0,
                tick_label(t, xa.decimals)
            );
        }
        for (r, cat) in self.categories.iter().enumerate() {
            let y0 = top + row_h * r as f64 + 3.0;
            let _ = writeln!(
                o,
                r#"<text x="{:.2}" y="{:.2}" text-anchor="end">{}</text>"#,
                left - 6.0,
                y0 + row_h / 2.0 + 1.0,
                esc(cat)
            );
            for (s, (_, values, colour)) in self.series.iter().enumerate() {
                let v = values[r];
                let w = if v.is_finite() { sx(v) - sx(0.0) } else { 0.0 };
                let _ = writeln!(
                    o,
                    r#"<rect x="{:.2}" y="{:.2}" width="{w:.2}" height="{bar_h:.2}" fill="{}"/>"#,
                    sx(0.0),
                    y0 + bar_h * s as f64,
                    PALETTE[colour % PALETTE.len()]
                );
            }
        }
        let _ = writeln!(
            o,
            r##"<line x1="{:.2}" y1="{top:.2}" x2="{:.2}" y2="{bottom:.2}" stroke="#000000"/>"##,
            sx(0.0),
            sx(0.0)
        );
        let _ = writeln!(
            o,
            r#"<text x="{:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
            left + pw / 2.0,
            bottom + 36.0,
            esc(&self.x_label)
        );
        for (s, (name, _, colour)) in self.series.iter().enumerate() {
            let y = top + 14.0 + 20.0 * s as f64;
            let x = width - right + 20.0;
            let _ = writeln!(
                o,
                r#"<rect x="{x:.2}" y="{:.2}" width="14" height="10" fill="{}"/>"#,
                y - 9.0,
                PALETTE[colour % PALETTE.len()]
            );
            let _ = writeln!(
                o,
                r#"<text x="{:.2}" y="{y:.2}">{}</text>"#,
                x + 20.0,
                esc(name)
            );
        }
        o.push_str("</svg>\n");
        Ok(o)
    }
}
