//! The float formats of every table: exact for machines ([`fmt_f64`]), rounded for humans
//! ([`fmt_sig`]).
//!
//! [`fmt_f64`] writes the *shortest* decimal that parses back to the same bits. The digits
//! come from Rust's `{:e}` formatting (shortest round trip, correctly rounded, the same on
//! every platform); the layout is ours, so a change of std's `Display`/`Debug` heuristics can
//! never move a golden table:
//!
//! - `1e-4 ≤ |x| < 1e16`: positional, always with a fractional part (`1.0`, `0.1`, `-2.5`,
//!   `123456.0`, `0.0001`);
//! - otherwise scientific with the shortest mantissa (`1e16`, `1.5e-7`, `5e-324`,
//!   `-1.7976931348623157e308`);
//! - `0.0` and `-0.0` (the sign is kept: the bits round-trip), `NaN`, `inf`, `-inf` (which
//!   `str::parse::<f64>` and pandas read back).

use crate::stats::Ci;

/// Significant digits of the Markdown numbers.
pub const DIGITS: usize = 4;

/// The shortest round-trip decimal of `x` (layout in the module doc).
pub fn fmt_f64(x: f64) -> String {
    if x.is_nan() {
        return "NaN".to_string();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.to_string();
    }
    if x == 0.0 {
        return if x.is_sign_negative() { "-0.0" } else { "0.0" }.to_string();
    }
    let (negative, digits, exp) = sci_parts(&format!("{x:e}"));
    let mut out = String::with_capacity(digits.len() + 8);
    if negative {
        out.push('-');
    }
    if (-4..16).contains(&exp) {
        positional(&mut out, &digits, exp, true);
    } else {
        scientific(&mut out, &digits, exp);
    }
    out
}

/// `x` rounded to `digits` significant digits (at least 1) for human-read tables: `1.235`,
/// `0.001235`, `-12.30`; integer digits are never dropped (`123457` for 123456.7 at 4
/// digits); below 1e-4 in scientific notation (`1.235e-7`). Zero of either sign is `0`;
/// NaN and infinities as in [`fmt_f64`].
pub fn fmt_sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return fmt_f64(x);
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let digits = digits.max(1);
    let (negative, mantissa, exp) = sci_parts(&format!("{x:.*e}", digits - 1));
    let mut out = String::new();
    if negative {
        out.push('-');
    }
    if exp >= digits as i32 {
        // More integer digits than significant ones: round to an integer, keep them all.
        let int = format!("{:.0}", x.abs());
        out.push_str(&int);
    } else if exp >= -4 {
        positional(&mut out, &mantissa, exp, false);
    } else {
        scientific(&mut out, &mantissa, exp);
    }
    out
}

/// A mean with its CI half-width for humans: `"12.35 ± 0.4321"` (each to `digits`
/// significant digits).
pub fn fmt_ci(mean: f64, half_width: f64, digits: usize) -> String {
    format!(
        "{} ± {}",
        fmt_sig(mean, digits),
        fmt_sig(half_width, digits)
    )
}

/// A mean with its half-width and a p-value for humans: `"12.35 ± 0.4321 (p = 0.0123)"`
/// (mean and half-width to [`DIGITS`], the p-value to 3 significant digits).
pub fn fmt_ci_p(mean: f64, half_width: f64, p_value: f64) -> String {
    format!(
        "{} (p = {})",
        fmt_ci(mean, half_width, DIGITS),
        fmt_sig(p_value, 3)
    )
}

/// A CI of a mean for humans: `m ± h`, `m (n = 1)` with one value, `—` without one.
pub fn ci_text(ci: Option<Ci>) -> String {
    match ci {
        Some(c) if c.n >= 2 => fmt_ci(c.mean, c.half_width, DIGITS),
        Some(c) => format!("{} (n = 1)", fmt_sig(c.mean, DIGITS)),
        None => "—".to_string(),
    }
}

/// Splits Rust's `{:e}` output (`-1.2345e-7`) into (negative, "12345", -7).
fn sci_parts(s: &str) -> (bool, String, i32) {
    let (negative, rest) = match s.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, s),
    };
    let (mantissa, exp) = rest.split_once('e').unwrap_or((rest, "0"));
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    // `{:e}` always prints a decimal exponent that fits an i32.
    let exp = exp.parse::<i32>().unwrap_or(0);
    (negative, digits, exp)
}

/// `d₀.d₁d₂… × 10^exp` written positionally. With `force_fraction`, integers get `.0`.
fn positional(out: &mut String, digits: &str, exp: i32, force_fraction: bool) {
    if exp >= 0 {
        let int_len = exp as usize + 1;
        if digits.len() <= int_len {
            out.push_str(digits);
            out.push_str(&"0".repeat(int_len - digits.len()));
            if force_fraction {
                out.push_str(".0");
            }
        } else {
            out.push_str(&digits[..int_len]);
            out.push('.');
            out.push_str(&digits[int_len..]);
        }
    } else {
        out.push_str("0.");
        out.push_str(&"0".repeat((-exp - 1) as usize));
        out.push_str(digits);
    }
}

/// `d₀.d₁d₂…e<exp>` (no `.` for a single digit).
fn scientific(out: &mut String, digits: &str, exp: i32) {
    out.push_str(&digits[..1]);
    if digits.len() > 1 {
        out.push('.');
        out.push_str(&digits[1..]);
    }
    out.push('e');
    out.push_str(&exp.to_string());
}
