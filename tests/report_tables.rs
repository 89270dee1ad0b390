//! Float formatting, CSV and Markdown tables.

use trmeta::report::fmt::fmt_ci;
use trmeta::report::{fmt_f64, fmt_sig, parse_csv, Cell, Table};
use trmeta::rng::Rng;

#[test]
fn fmt_f64_round_trips_every_bit_pattern_tried() {
    let mut edge = vec![
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.1,
        1.0 / 3.0,
        2.0 / 3.0,
        1e-4,
        9.999999999999999e-5,
        1e16,
        9999999999999998.0,
        1e15,
        123456789012345680.0,
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        std::f64::consts::PI,
        -2.5e-300,
        4.35e-5,
    ];
    let mut rng = Rng::new(20261212);
    for _ in 0..20000 {
        // Random bit patterns cover every exponent; skip NaN payloads.
        let x = f64::from_bits(rng.next_u64());
        if x.is_finite() {
            edge.push(x);
        }
        edge.push(rng.normal() * 1000.0);
        edge.push(rng.uniform01());
    }
    for x in edge {
        let s = fmt_f64(x);
        let back: f64 = s.parse().unwrap_or_else(|e| panic!("{s}: {e}"));
        assert_eq!(back.to_bits(), x.to_bits(), "{x:?} formatted as {s}");
    }
}

#[test]
fn fmt_f64_layout_is_pinned() {
    let cases = [
        (0.0, "0.0"),
        (-0.0, "-0.0"),
        (1.0, "1.0"),
        (-2.5, "-2.5"),
        (0.1, "0.1"),
        (123456.0, "123456.0"),
        (0.0001, "0.0001"),
        (0.00001, "1e-5"),
        (1.5e-7, "1.5e-7"),
        (1e15, "1000000000000000.0"),
        (1e16, "1e16"),
        (1.25e300, "1.25e300"),
        (5e-324, "5e-324"),
        (f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
        (f64::NEG_INFINITY, "-inf"),
        (f64::MAX, "1.7976931348623157e308"),
        (0.30000000000000004, "0.30000000000000004"),
    ];
    for (x, s) in cases {
        assert_eq!(fmt_f64(x), s, "{x:?}");
    }
    assert!(fmt_f64(f64::NAN).parse::<f64>().unwrap().is_nan());
    assert_eq!(fmt_f64(-f64::NAN), "NaN");
}

#[test]
fn fmt_sig_rounds_for_humans() {
    let cases = [
        (1.23456, 4, "1.235"),
        (1.5, 4, "1.500"),
        (-12.3, 4, "-12.30"),
        (0.0012345678, 3, "0.00123"),
        (123456.7, 4, "123457"),
        (9.9996, 4, "10.00"),
        (1.2345e-7, 4, "1.235e-7"),
        (0.0, 3, "0"),
        (-0.0, 3, "0"),
        (42.0, 1, "42"), // integer digits are kept
        (f64::NAN, 3, "NaN"),
        (f64::NEG_INFINITY, 3, "-inf"),
    ];
    for (x, d, s) in cases {
        assert_eq!(fmt_sig(x, d), s, "{x} to {d} digits");
    }
    assert_eq!(fmt_ci(12.3456, 0.43219, 3), "12.3 ± 0.432");
}

fn sample() -> Table {
    let mut t = Table::new(&["method", "step", "return_mean", "return_ci"]);
    t.push(vec![
        "meta".into(),
        0usize.into(),
        Cell::Rounded(-12.345678, 3),
        0.1.into(),
    ])
    .unwrap();
    t.push(vec![
        "fixed:0.01, \"quoted\"".into(),
        10usize.into(),
        Cell::Rounded(1.0 / 3.0, 3),
        Cell::Float(f64::NAN),
    ])
    .unwrap();
    t
}

#[test]
fn csv_is_exact_quoted_and_newline_terminated() {
    let csv = sample().to_csv();
    assert_eq!(
        csv,
        "method,step,return_mean,return_ci\n\
         meta,0,-12.345678,0.1\n\
         \"fixed:0.01, \"\"quoted\"\"\",10,0.3333333333333333,NaN\n"
    );
    let records = parse_csv(&csv).unwrap();
    assert_eq!(records.len(), 3);
    assert_eq!(records[2].fields[0], "fixed:0.01, \"quoted\"");
    assert_eq!(records[2].line, 3);
    let back: f64 = records[2].fields[2].parse().unwrap();
    assert_eq!(back, 1.0 / 3.0);
}

#[test]
fn push_rejects_a_row_of_the_wrong_length() {
    let mut t = Table::new(&["a", "b"]);
    let err = t.push(vec![1usize.into()]).unwrap_err();
    assert_eq!((err.columns, err.cells), (2, 1));
    assert!(t.rows.is_empty());
}

#[test]
fn markdown_is_aligned_and_rounded() {
    let md = sample().to_markdown();
    let expected = "\
| method               | step | return_mean | return_ci |
| -------------------- | ---: | ----------: | --------: |
| meta                 |    0 |       -12.3 |       0.1 |
| fixed:0.01, \"quoted\" |   10 |       0.333 |       NaN |
";
    assert_eq!(md, expected);
    // Every line has the same width.
    let widths: Vec<usize> = md.lines().map(|l| l.chars().count()).collect();
    assert!(widths.windows(2).all(|w| w[0] == w[1]), "{widths:?}");
}

#[test]
fn markdown_escapes_pipes_and_newlines() {
    let mut t = Table::new(&["a|b"]);
    t.push(vec!["x\ny|z".into()]).unwrap();
    let md = t.to_markdown();
    assert!(md.contains("a\\|b"));
    assert!(md.contains("x y\\|z"));
    assert_eq!(md.lines().count(), 3);
}

#[test]
fn parse_csv_handles_crlf_embedded_newlines_and_errors() {
    let r = parse_csv("a,b\r\n\"x\ny\",2\r\n3,\n").unwrap();
    assert_eq!(r.len(), 3);
    assert_eq!(r[1].fields, vec!["x\ny", "2"]);
    assert_eq!(r[2].fields, vec!["3", ""]);
    assert_eq!(r[2].line, 4);
    let r = parse_csv("a,b\n1,2").unwrap();
    assert_eq!(r[1].fields, vec!["1", "2"]);
    assert!(parse_csv("").unwrap().is_empty());
    let e = parse_csv("a\n\"open\n").unwrap_err();
    assert_eq!(e.line, 2);
    assert!(parse_csv("a\nx\"y\n").is_err());
    assert!(parse_csv("a\n\"x\"y\n").is_err());
}
