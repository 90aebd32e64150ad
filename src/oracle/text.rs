//! The comparison as text (idiff's familiar lines) and as JSON.

use serde_json::{json, Value};

use super::{Metrics, CHANNELS};

/// Formats like C's `printf("%.*g")`: `precision` significant digits,
/// trailing zeros dropped, exponent form below 1e-4 or at 10^precision and
/// above (`1e-06`, `38.9226`); `inf`, `-inf` and `nan` as idiff prints them.
pub fn fmt_g(v: f64, precision: usize) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let p = precision.max(1);
    let sci = format!("{:.*e}", p - 1, v);
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if exp < -4 || exp >= p as i32 {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip_zeros(mantissa), exp.abs())
    } else {
        let decimals = (p as i32 - 1 - exp).max(0) as usize;
        strip_zeros(&format!("{v:.decimals$}")).to_string()
    }
}

fn strip_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// The report `phongref compare` prints: idiff's lines (mean error, RMS
/// error, peak SNR, max error with its place and both pixels, the pixels
/// over the warning and failure thresholds), then the relative error, FLIP,
/// the compared pixel count, any broken metric limit, and the verdict.
pub fn report(m: &Metrics, reference_name: &str, image_name: &str) -> String {
    let mut out = format!("Comparing \"{reference_name}\" and \"{image_name}\"\n");
    out += &format!("  Mean error = {}\n", fmt_g(m.mae, 6));
    out += &format!("  RMS error = {}\n", fmt_g(m.rmse, 6));
    out += &format!("  Peak SNR = {}\n", fmt_g(m.psnr, 6));
    out += &format!("  Max error  = {}{}\n", fmt_g(m.max_abs, 6), max_place(m));
    out += &over_line(m.over_warn, m.pixels, m.warn_threshold);
    out += &over_line(m.over_fail, m.pixels, m.fail_threshold);
    out += &format!("  Mean relative error = {}\n", fmt_g(m.mean_rel, 6));
    out += &format!("  FLIP mean = {}\n", fmt_g(m.flip_mean, 6));
    out += &format!("  Compared pixels = {}\n", m.pixels);
    for broken in &m.broken {
        out += &format!("  {broken}\n");
    }
    out += &m.verdict.to_string();
    if !m.checked {
        out += " (no threshold given: report only)";
    }
    out + "\n"
}

/// ` @ (x, y, C)  values are r, g, b vs r, g, b`, or nothing when no
/// pixel differs.
fn max_place(m: &Metrics) -> String {
    if m.max_abs == 0.0 {
        return String::new();
    }
    let a = &m.max_at;
    let list = |p: [f32; 3]| format!("{}, {}, {}", p[0], p[1], p[2]);
    format!(
        " @ ({}, {}, {})  values are {} vs {}",
        a.x,
        a.y,
        CHANNELS[a.channel],
        list(a.reference_pixel),
        list(a.image_pixel)
    )
}

fn over_line(count: u64, pixels: u64, threshold: f64) -> String {
    let percent = 100.0 * count as f64 / pixels.max(1) as f64;
    format!(
        "  {count} pixels ({}%) over {}\n",
        fmt_g(percent, 3),
        fmt_g(threshold, 6)
    )
}

/// A number for JSON: non-finite values as the strings `"inf"`, `"-inf"`
/// and `"nan"` (JSON has no such numbers).
fn number(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        json!(fmt_g(v, 6))
    }
}

/// An f32 (a pixel value, or a difference of two) as its shortest decimal
/// (`0.024`, not `0.024000000208616257`).
fn short(v: f32) -> Value {
    number(v.to_string().parse().unwrap_or(f64::from(v)))
}

/// The `--json` object, with exactly the keys `rmse`, `mae`, `max_abs`,
/// `max_at` (`x`, `y`, `channel`, `reference`, `image`), `psnr`,
/// `mean_rel`, `flip_mean`, `pixels`, `over_fail`, `over_warn` and
/// `verdict`. An infinite PSNR (identical images) is the string `"inf"`.
pub fn json(m: &Metrics) -> Value {
    json!({
        "rmse": number(m.rmse),
        "mae": number(m.mae),
        "max_abs": short(m.max_abs as f32),
        "max_at": {
            "x": m.max_at.x,
            "y": m.max_at.y,
            "channel": CHANNELS[m.max_at.channel],
            "reference": short(m.max_at.reference),
            "image": short(m.max_at.image),
        },
        "psnr": number(m.psnr),
        "mean_rel": number(m.mean_rel),
        "flip_mean": number(m.flip_mean),
        "pixels": m.pixels,
        "over_fail": m.over_fail,
        "over_warn": m.over_warn,
        "verdict": m.verdict.to_string(),
    })
}
