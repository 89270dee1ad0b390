//! The SVG line plot: well-formed, deterministic, robust to NaN.

use trmeta::report::{LinePlot, Series};

fn plot() -> LinePlot {
    let meta: Vec<(f64, f64)> = (0..20)
        .map(|t| (t as f64, -50.0 + 2.0 * t as f64))
        .collect();
    let band = meta.iter().map(|&(_, y)| (y - 3.0, y + 3.0)).collect();
    let mut fixed: Vec<(f64, f64)> = (0..20)
        .map(|t| (t as f64, -50.0 + 1.5 * t as f64))
        .collect();
    fixed[7].1 = f64::NAN; // a diverged step breaks the line
    LinePlot {
        title: "Minigolf <unseen> & \"linear\"".into(),
        x_label: "step".into(),
        y_label: "return".into(),
        series: vec![
            Series {
                name: "meta".into(),
                points: meta,
                band: Some(band),
                colour: None,
            },
            Series {
                name: "fixed:0.01".into(),
                points: fixed,
                band: None,
                colour: None,
            },
        ],
        log_y: false,
    }
}

/// Checks that every tag is closed in order, like an XML parser would (no attributes with
/// `<` or `>` inside, which the writer escapes).
fn assert_balanced(svg: &str) {
    let mut stack: Vec<String> = Vec::new();
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').expect("unclosed <") + start;
        let tag = &rest[start + 1..end];
        assert!(!tag.contains('<'), "nested < in {tag}");
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched </{name}>"
            );
        } else if !tag.ends_with('/') {
            let name = tag.split_whitespace().next().unwrap().to_string();
            stack.push(name);
        }
        // Attribute quotes are balanced.
        assert_eq!(tag.matches('"').count() % 2, 0, "odd quotes in <{tag}>");
        rest = &rest[end + 1..];
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
}

#[test]
fn svg_is_well_formed_and_has_axes_legend_and_band() {
    let svg = plot().to_svg().unwrap();
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(svg.ends_with("</svg>\n"));
    assert_balanced(&svg);
    assert!(svg.contains("Minigolf &lt;unseen&gt; &amp; &quot;linear&quot;"));
    assert!(svg.contains(">meta</text>") && svg.contains(">fixed:0.01</text>"));
    assert!(svg.contains("fill-opacity=\"0.18\""), "band drawn");
    // The NaN splits the fixed series into two paths: 3 curve paths + 1 band path in total.
    assert_eq!(svg.matches("<path").count(), 4);
    assert!(!svg.contains("NaN") && !svg.contains("inf"));
    // Nice ticks: y spans -50..-12 → ticks at multiples of 10.
    assert!(svg.contains(">-50</text>") && svg.contains(">-10</text>"));
}

#[test]
fn svg_output_is_deterministic() {
    let a = plot().to_svg().unwrap();
    let b = plot().to_svg().unwrap();
    assert_eq!(a, b);
}

#[test]
fn degenerate_plots_still_render() {
    let empty = LinePlot::default().to_svg().unwrap();
    assert_balanced(&empty);
    let flat = LinePlot {
        series: vec![Series {
            name: "one".into(),
            points: vec![(3.0, 7.0)],
            band: None,
            colour: None,
        }],
        ..Default::default()
    };
    let svg = flat.to_svg().unwrap();
    assert_balanced(&svg);
    assert!(svg.contains("<circle"));
}

#[test]
fn band_of_the_wrong_length_is_an_error() {
    let mut p = plot();
    p.series[0].band.as_mut().unwrap().pop();
    let err = p.to_svg().unwrap_err();
    assert!(err.to_string().contains("meta"), "{err}");
}

#[test]
fn log_axis_has_decade_ticks_and_survives_non_positive_values() {
    let plot = LinePlot {
        series: vec![Series {
            name: "lambda".into(),
            points: vec![(0.0, 0.002), (1.0, 0.3), (2.0, 0.0), (3.0, 7.0)],
            band: Some(vec![(-1.0, 0.004), (0.1, 0.5), (0.0, 0.0), (5.0, 9.0)]),
            colour: None,
        }],
        log_y: true,
        ..Default::default()
    };
    let svg = plot.to_svg().unwrap();
    assert_balanced(&svg);
    // The decades inside the data's range (0.002 … 9) and its margins, as plain numbers.
    for label in [">0.01<", ">0.1<", ">1<", ">10<"] {
        assert!(svg.contains(label), "missing tick {label}");
    }
    assert!(!svg.contains("NaN"));
    assert_eq!(svg, plot.to_svg().unwrap());
}

#[test]
fn a_series_keeps_its_chosen_colour_whatever_its_position() {
    let one = |colour: Option<usize>| Series {
        name: "fixed:1".into(),
        points: vec![(0.0, 1.0), (1.0, 2.0)],
        band: None,
        colour,
    };
    let first = LinePlot {
        series: vec![one(Some(3))],
        ..Default::default()
    };
    let second = LinePlot {
        series: vec![one(None), one(None), one(Some(3))],
        ..Default::default()
    };
    let colour_of = |svg: &str| {
        let at = svg.find("stroke-width=\"1.8\"").expect("a curve");
        let start = svg[..at].rfind("stroke=\"").expect("a stroke") + 8;
        svg[start..start + 7].to_string()
    };
    let a = first.to_svg().expect("svg");
    let b = second.to_svg().expect("svg");
    let last_curve = b.rfind("stroke-width=\"1.8\"").expect("curves");
    let start = b[..last_curve].rfind("stroke=\"").expect("a stroke") + 8;
    assert_eq!(colour_of(&a), b[start..start + 7].to_string());
    assert_ne!(
        colour_of(&b),
        b[start..start + 7].to_string(),
        "position 0 differs from 3"
    );
}

/// The frame's top and bottom y (the black rectangle) and every y of the lines drawn.
fn frame_and_line_ys(svg: &str) -> ((f64, f64), Vec<f64>) {
    let num = |tag: &str, attr: &str| -> f64 {
        let at = tag.find(&format!(" {attr}=\"")).expect(attr) + attr.len() + 3;
        tag[at..].split('"').next().unwrap().parse().unwrap()
    };
    let frame = svg
        .lines()
        .find(|l| l.starts_with("<rect") && l.contains("stroke=\"black\""))
        .expect("frame");
    let (top, height) = (num(frame, "y"), num(frame, "height"));
    let mut ys = Vec::new();
    for l in svg
        .lines()
        .filter(|l| l.starts_with("<path") && l.contains("fill=\"none\""))
    {
        let d = l.split("d=\"").nth(1).unwrap().split('"').next().unwrap();
        let nums: Vec<f64> = d
            .split([' ', 'M', 'L'])
            .filter(|t| !t.is_empty())
            .map(|t| t.parse().unwrap())
            .collect();
        ys.extend(nums.chunks(2).map(|p| p[1]));
    }
    ((top, top + height), ys)
}

#[test]
fn values_at_the_data_extremes_are_drawn_inside_the_frame() {
    // A fixed λ equal to λ_max (10, a decade) and one at λ_min (0.01), on the log axis; a
    // return of exactly 0 and one of -50 on the linear one.
    for (log_y, hi, lo) in [(true, 10.0, 0.01), (false, 0.0, -50.0)] {
        let flat = |y: f64| Series {
            name: format!("fixed:{y}"),
            points: (0..5).map(|t| (t as f64, y)).collect(),
            band: None,
            colour: None,
        };
        let plot = LinePlot {
            series: vec![flat(hi), flat(lo)],
            log_y,
            ..Default::default()
        };
        let svg = plot.to_svg().unwrap();
        let ((top, bottom), ys) = frame_and_line_ys(&svg);
        assert_eq!(ys.len(), 10, "{svg}");
        for y in ys {
            assert!(
                y > top + 2.0 && y < bottom - 2.0,
                "log_y {log_y}: line at y = {y}, frame {top}..{bottom}"
            );
        }
    }
}

#[test]
fn bar_charts_draw_one_bar_per_value_and_refuse_ragged_series() {
    use trmeta::report::svg::BarChart;
    let chart = BarChart {
        title: "t <&>".into(),
        x_label: "share".into(),
        categories: vec!["a".into(), "b".into()],
        series: vec![
            ("one".into(), vec![0.5, 0.25], 0),
            ("two".into(), vec![-1.0, f64::NAN], 1),
        ],
    };
    let svg = chart.to_svg().expect("svg");
    assert_eq!(svg, chart.to_svg().unwrap(), "deterministic");
    assert!(svg.contains("t &lt;&amp;&gt;"), "escaped title");
    // Four bars and two legend swatches besides the background; the negative and the NaN
    // value are empty bars.
    assert_eq!(svg.matches("<rect").count(), 1 + 4 + 2);
    assert_eq!(svg.matches(r#"width="0.00""#).count(), 2);
    let widths: Vec<f64> = svg
        .lines()
        .filter(|l| l.starts_with("<rect") && l.contains("height=\"7.00\""))
        .filter_map(|l| l.split("width=\"").nth(1)?.split('"').next()?.parse().ok())
        .collect();
    assert!((widths[0] - 2.0 * widths[2]).abs() < 0.02, "{widths:?}");
    let ragged = BarChart {
        series: vec![("x".into(), vec![1.0], 0)],
        ..chart
    };
    assert!(ragged.to_svg().is_err());
}
