//! The accuracy oracle (`phongref compare`, `oracle::compare`) and the scene
//! export (`phongref scene --json`), on images and scenes made here.

use std::path::{Path, PathBuf};
use std::process::Command;

use approx::{abs_diff_eq, assert_abs_diff_eq, assert_relative_eq};
use phongref::film::Film;
use phongref::oracle::{
    self, fmt_g, IdiffThresholds, Limit, Mask, Metric, Options, Thresholds, Verdict,
};

use crate::common;

use common::{
    assert_success, directional, json_object, material, phongref, plane, sphere, spot, stderr,
    stdout, SceneText,
};

/// A `w` x `h` film filled by `f(x, y) -> rgb`, fully covered.
fn film(w: u32, h: u32, mut f: impl FnMut(u32, u32) -> [f32; 3]) -> Film {
    let mut film = Film::new(w, h);
    for y in 0..h {
        for x in 0..w {
            film.set(x, y, f(x, y), 1.0);
        }
    }
    film
}

/// Deterministic pseudo-random values in [0, 1) (a 64-bit LCG).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn noise(w: u32, h: u32, seed: u64) -> Film {
    let mut rng = Lcg(seed);
    film(w, h, |_, _| [rng.next(), rng.next(), rng.next()])
}

fn metrics(reference: &Film, image: &Film) -> oracle::Metrics {
    oracle::compare(reference, image, &Options::default()).expect("comparable")
}

#[test]
fn constant_offset_gives_rmse_c_and_psnr_minus_20_log10_c() {
    let c = 0.05f32;
    let reference = film(8, 6, |_, _| [0.25, 0.5, 0.75]);
    let image = film(8, 6, |_, _| [0.25 + c, 0.5 + c, 0.75 + c]);
    let m = metrics(&reference, &image);
    let c = f64::from(c);
    assert_abs_diff_eq!(m.rmse, c, epsilon = 1e-6);
    assert_abs_diff_eq!(m.mae, c, epsilon = 1e-6);
    assert_abs_diff_eq!(m.max_abs, c, epsilon = 1e-6);
    assert_abs_diff_eq!(m.psnr, -20.0 * c.log10(), epsilon = 1e-4);
    let rel = (c / 0.26 + c / 0.51 + c / 0.76) / 3.0;
    assert_abs_diff_eq!(m.mean_rel, rel, epsilon = 1e-6);
    assert_eq!((m.pixels, m.over_fail, m.over_warn), (48, 48, 48));
    assert_eq!(m.verdict, Verdict::Pass, "no threshold: report only");
    assert!(!m.checked);
}

#[test]
fn identical_images_give_zero_error_and_infinite_psnr() {
    let a = noise(13, 7, 1);
    let m = metrics(&a, &a);
    assert_eq!((m.rmse, m.mae, m.max_abs, m.mean_rel), (0.0, 0.0, 0.0, 0.0));
    assert_eq!(m.psnr, f64::INFINITY);
    assert_eq!(m.flip_mean, 0.0);
    let json = oracle::json(&m);
    assert_eq!(json["psnr"], "inf");
    assert!(oracle::report(&m, "a", "b").contains("  Peak SNR = inf\n"));
    assert!(oracle::report(&m, "a", "b").contains("  Max error  = 0\n"));
}

#[test]
fn max_error_is_found_at_the_planted_pixel() {
    let reference = noise(9, 5, 2);
    let mut image = reference.clone();
    let mut p = image.pixel(6, 3);
    let (before, after) = (p[1], p[1] + 0.5);
    p[1] = after;
    image.set(6, 3, p, 1.0);
    let thresholds = Thresholds {
        idiff: Some(IdiffThresholds {
            fail: 0.25,
            ..IdiffThresholds::default()
        }),
        limits: vec![],
    };
    let m = oracle::compare(&reference, &image, &Options::with_thresholds(thresholds)).unwrap();
    assert_eq!((m.max_at.x, m.max_at.y, m.max_at.channel), (6, 3, 1));
    assert_eq!((m.max_at.reference, m.max_at.image), (before, after));
    assert_eq!(m.max_abs, f64::from(after - before));
    assert_eq!((m.over_fail, m.over_warn), (1, 1));
    assert_eq!(m.verdict, Verdict::Failure);
    let json = oracle::json(&m);
    assert_eq!(json["max_at"]["channel"], "G");
    assert_eq!(
        (json["max_at"]["x"].as_u64(), json["max_at"]["y"].as_u64()),
        (Some(6), Some(3))
    );
}

/// What idiff prints for a pair, computed here from its definitions: the
/// mean and RMS of |a - b| over every channel, PSNR 20 log10(1 / rms), the
/// first largest difference, and pixels with any channel over a threshold.
struct IdiffFigures {
    mean: f64,
    rms: f64,
    psnr: f64,
    max: f64,
    at: (u32, u32, usize),
    over_warn: u64,
    over_fail: u64,
}

fn idiff_figures(a: &Film, b: &Film, warn: f64, fail: f64) -> IdiffFigures {
    let (mut sum, mut sq, mut max, mut at) = (0.0, 0.0, 0.0, (0, 0, 0));
    let (mut over_warn, mut over_fail) = (0, 0);
    for y in 0..a.height {
        for x in 0..a.width {
            let (p, q) = (a.pixel(x, y), b.pixel(x, y));
            let d: Vec<f64> = (0..3).map(|c| f64::from((p[c] - q[c]).abs())).collect();
            for (c, &d) in d.iter().enumerate() {
                sum += d;
                sq += d * d;
                if d > max {
                    (max, at) = (d, (x, y, c));
                }
            }
            over_warn += u64::from(d.iter().any(|&d| d > warn));
            over_fail += u64::from(d.iter().any(|&d| d > fail));
        }
    }
    let n = 3.0 * f64::from(a.width * a.height);
    let rms = (sq / n).sqrt();
    IdiffFigures {
        mean: sum / n,
        rms,
        psnr: 20.0 * (1.0 / rms).log10(),
        max,
        at,
        over_warn,
        over_fail,
    }
}

/// Two 8-bit images (what idiff and phongref both read as value / 255).
fn png_pair(dir: &Path) -> (PathBuf, PathBuf) {
    let quantise = |f: Film| {
        let mut f = f;
        f.rgb
            .iter_mut()
            .for_each(|v| *v = (*v * 255.0).round() / 255.0);
        f
    };
    let a = quantise(noise(24, 16, 3));
    let mut rng = Lcg(4);
    let mut b = quantise(film(24, 16, |x, y| {
        let p = a.pixel(x, y);
        p.map(|v| (v + 0.1 * (rng.next() - 0.5)).clamp(0.0, 1.0))
    }));
    // One distinct largest difference: equal 8-bit differences can differ
    // in their last float bit between readers, so ties may break apart.
    let mut p = a.pixel(7, 9);
    p[2] = if p[2] > 0.5 { p[2] - 0.4 } else { p[2] + 0.4 };
    b.set(7, 9, p, 1.0);
    let (pa, pb) = (dir.join("a.png"), dir.join("b.png"));
    a.write_png(&pa, false).unwrap();
    b.write_png(&pb, false).unwrap();
    (pa, pb)
}

#[test]
fn compare_prints_the_figures_idiff_prints() {
    let dir = tempfile::tempdir().unwrap();
    let (pa, pb) = png_pair(dir.path());
    let (a, b) = (
        oracle::read_image(&pa, false).unwrap(),
        oracle::read_image(&pb, false).unwrap(),
    );
    let want = idiff_figures(&a, &b, 0.02, 0.04);
    let m = oracle::compare(&a, &b, &Options::default()).unwrap();
    assert_abs_diff_eq!(m.mae, want.mean, epsilon = 1e-12);
    assert_abs_diff_eq!(m.rmse, want.rms, epsilon = 1e-12);
    assert_abs_diff_eq!(m.psnr, want.psnr, epsilon = 1e-9);
    assert_eq!(m.max_abs, want.max);
    assert_eq!((m.max_at.x, m.max_at.y, m.max_at.channel), want.at);

    let out = phongref(&[
        "compare",
        path(&pa),
        path(&pb),
        "--warn",
        "0.02",
        "--fail",
        "0.04",
        "--failpercent",
        "100",
    ]);
    let text = stdout(&out);
    let n = a.width * a.height;
    let pct = |k: u64| fmt_g(100.0 * k as f64 / f64::from(n), 3);
    let channel = ["R", "G", "B"][want.at.2];
    let expected = [
        format!("  Mean error = {}", fmt_g(want.mean, 6)),
        format!("  RMS error = {}", fmt_g(want.rms, 6)),
        format!("  Peak SNR = {}", fmt_g(want.psnr, 6)),
        format!(
            "  Max error  = {} @ ({}, {}, {channel})",
            fmt_g(want.max, 6),
            want.at.0,
            want.at.1
        ),
        format!(
            "  {} pixels ({}%) over 0.02",
            want.over_warn,
            pct(want.over_warn)
        ),
        format!(
            "  {} pixels ({}%) over 0.04",
            want.over_fail,
            pct(want.over_fail)
        ),
    ];
    for line in &expected {
        assert!(text.contains(line.as_str()), "missing `{line}` in\n{text}");
    }
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.ends_with("WARNING\n"), "{text}");
    idiff_agrees(&pa, &pb, &text);
}

/// When OpenImageIO's idiff is installed, its lines match ours exactly, but
/// for the pixel values after the max error: OIIO reads 8-bit values as
/// `v * (1/255)`, phongref as `v / 255`, which can differ in the last bit.
fn idiff_agrees(a: &Path, b: &Path, ours: &str) {
    let Ok(out) = Command::new("idiff")
        .args([
            "-v",
            "-warn",
            "0.02",
            "-fail",
            "0.04",
            "-failpercent",
            "100",
        ])
        .args([a, b])
        .output()
    else {
        eprintln!("idiff not installed: skipping the cross-check");
        return;
    };
    let theirs = String::from_utf8_lossy(&out.stdout);
    for line in theirs.lines().skip(1).take(6) {
        let line = line.split("  values are").next().unwrap_or(line);
        assert!(
            ours.contains(line),
            "idiff printed `{line}`; we printed\n{ours}"
        );
    }
}

#[test]
fn fmt_g_prints_like_printf_g() {
    let cases = [
        (1e-6, 6, "1e-06"),
        (0.00450079, 6, "0.00450079"),
        (42.33571, 6, "42.3357"),
        (82.1004, 3, "82.1"),
        (100.0, 3, "100"),
        (0.0, 3, "0"),
        (1234567.0, 6, "1.23457e+06"),
        (0.0001, 6, "0.0001"),
        (f64::INFINITY, 6, "inf"),
    ];
    for (v, p, s) in cases {
        assert_eq!(fmt_g(v, p), s, "{v} at {p}");
    }
}

/// LDR-FLIP of two uniform images, derived from the FLIP paper's colour
/// pipeline: the spatial filters keep a constant image, feature differences
/// vanish, so the error is the remapped HyAB distance (Hunt-adjusted
/// L*a*b*, power 0.7) between the two colours as 8-bit sRGB decodes them.
fn flip_of_uniform(a: [f32; 3], b: [f32; 3]) -> f64 {
    let lab = |rgb: [f64; 3]| {
        let m = [
            [
                10135552.0 / 24577794.0,
                8788810.0 / 24577794.0,
                4435075.0 / 24577794.0,
            ],
            [
                2613072.0 / 12288897.0,
                8788810.0 / 12288897.0,
                887015.0 / 12288897.0,
            ],
            [
                1425312.0 / 73733382.0,
                8788810.0 / 73733382.0,
                70074185.0 / 73733382.0,
            ],
        ];
        let white = [0.950428545, 1.0, 1.088900371];
        let f = |t: f64| {
            let d: f64 = 6.0 / 29.0;
            if t > d.powi(3) {
                t.cbrt()
            } else {
                t / (3.0 * d * d) + 4.0 / 29.0
            }
        };
        let xyz: Vec<f64> = (0..3)
            .map(|i| f((0..3).map(|j| m[i][j] * rgb[j]).sum::<f64>() / white[i]))
            .collect();
        let l = 116.0 * xyz[1] - 16.0;
        // Hunt: chroma scaled by 0.01 L.
        [
            l,
            0.01 * l * 500.0 * (xyz[0] - xyz[1]),
            0.01 * l * 200.0 * (xyz[1] - xyz[2]),
        ]
    };
    let hyab = |p: [f64; 3], q: [f64; 3]| (p[0] - q[0]).abs() + (p[1] - q[1]).hypot(p[2] - q[2]);
    let decoded = |c: [f32; 3]| {
        c.map(|v| {
            let s = f64::from(phongref::film::to_u8(v, true)) / 255.0;
            if s <= 0.04045 {
                s / 12.92
            } else {
                ((s + 0.055) / 1.055).powf(2.4)
            }
        })
    };
    let cmax = hyab(lab([0.0, 1.0, 0.0]), lab([0.0, 0.0, 1.0])).powf(0.7);
    let pccmax = 0.4 * cmax;
    let e = hyab(lab(decoded(a)), lab(decoded(b))).powf(0.7);
    if e < pccmax {
        e * 0.95 / pccmax
    } else {
        0.95 + (e - pccmax) / (cmax - pccmax) * 0.05
    }
}

#[test]
fn flip_matches_values_derived_from_the_reference_pipeline() {
    let pairs = [
        ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
        ([0.2, 0.2, 0.2], [0.25, 0.25, 0.25]),
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.2, 0.4, 0.6], [0.25, 0.35, 0.7]),
        ([0.05, 0.5, 0.9], [0.05, 0.5, 0.85]),
    ];
    for (a, b) in pairs {
        let m = metrics(&film(32, 24, |_, _| a), &film(32, 24, |_, _| b));
        let want = flip_of_uniform(a, b);
        assert_abs_diff_eq!(m.flip_mean, want, epsilon = 1e-3);
    }
    // Black against white, FLIP's largest colour error short of 1: the
    // figure docs/compare.md states, 0.96739, both as derived and as
    // measured (margin 1e-4, a tenth of the agreement asked above).
    let black_white = metrics(
        &film(32, 24, |_, _| [0.0; 3]),
        &film(32, 24, |_, _| [1.0; 3]),
    );
    assert_abs_diff_eq!(flip_of_uniform([0.0; 3], [1.0; 3]), 0.96739, epsilon = 1e-4);
    assert_abs_diff_eq!(black_white.flip_mean, 0.96739, epsilon = 1e-4);
}

#[test]
fn flip_mean_averages_the_error_map_over_the_mask() {
    let (a, b) = (noise(20, 12, 5), noise(20, 12, 6));
    let map = oracle::flip::error_map(&a, &b, 67.0);
    let keep: Vec<bool> = (0..240).map(|i| i % 3 == 0).collect();
    let want = map.iter().step_by(3).map(|&v| f64::from(v)).sum::<f64>() / 80.0;
    assert_abs_diff_eq!(
        oracle::flip::masked_mean(&map, &keep),
        want,
        epsilon = 1e-12
    );
    let whole = map.iter().map(|&v| f64::from(v)).sum::<f64>() / 240.0;
    assert_abs_diff_eq!(metrics(&a, &b).flip_mean, whole, epsilon = 1e-12);
}

#[test]
fn coverage_mask_compares_only_covered_pixels() {
    let reference = film(10, 4, |x, _| if x < 5 { [0.5; 3] } else { [0.0; 3] });
    let mut reference = reference;
    for y in 0..4 {
        for x in 5..10 {
            reference.set(x, y, [0.0; 3], 0.0);
        }
    }
    // The image differs only where the reference covers nothing.
    let image = film(10, 4, |x, _| if x < 5 { [0.5; 3] } else { [0.9; 3] });
    let options = Options {
        mask: Mask::ReferenceCoverage,
        ..Options::default()
    };
    let m = oracle::compare(&reference, &image, &options).unwrap();
    assert_eq!((m.pixels, m.rmse, m.max_abs), (20, 0.0, 0.0));
    let unmasked = metrics(&reference, &image);
    assert_abs_diff_eq!(unmasked.rmse, (0.81f64 / 2.0).sqrt(), epsilon = 1e-6);
    let mask = film(
        10,
        4,
        |x, y| if x == 9 && y == 1 { [1.0; 3] } else { [0.0; 3] },
    );
    let options = Options {
        mask: Mask::Image(mask),
        ..Options::default()
    };
    let m = oracle::compare(&reference, &image, &options).unwrap();
    assert_eq!(m.pixels, 1);
    assert_abs_diff_eq!(m.max_abs, 0.9, epsilon = 1e-6);
}

#[test]
fn idiff_rules_decide_pass_warning_and_failure() {
    let t = |fail: f64, warn: f64| IdiffThresholds {
        fail,
        warn,
        ..IdiffThresholds::default()
    };
    let reference = film(10, 10, |_, _| [0.5; 3]);
    // 5 of 100 pixels off by 0.2, the rest by 0.01.
    let image = film(10, 10, |x, y| {
        [if y == 0 && x < 5 { 0.7 } else { 0.51 }, 0.5, 0.5]
    });
    let verdict = |idiff: IdiffThresholds| {
        let options = Options::with_thresholds(Thresholds {
            idiff: Some(idiff),
            limits: vec![],
        });
        oracle::compare(&reference, &image, &options)
            .unwrap()
            .verdict
    };
    assert_eq!(verdict(t(0.5, 0.5)), Verdict::Pass);
    assert_eq!(
        verdict(t(0.5, 0.1)),
        Verdict::Warning,
        "warn applies with no failure"
    );
    assert_eq!(verdict(t(0.1, 0.1)), Verdict::Failure);
    let pct = |p: f64| IdiffThresholds {
        fail_percent: p,
        ..t(0.1, 0.1)
    };
    assert_eq!(verdict(pct(5.0)), Verdict::Warning, "5 failures within 5%");
    assert_eq!(verdict(pct(4.0)), Verdict::Failure);
    let hard = IdiffThresholds {
        hard_fail: 0.15,
        ..pct(5.0)
    };
    assert_eq!(
        verdict(hard),
        Verdict::Failure,
        "hardfail overrides failpercent"
    );
    let allow = |n: u64| IdiffThresholds {
        allow_failures: n,
        ..hard
    };
    assert_eq!(
        verdict(allow(5)),
        Verdict::Warning,
        "allowfailures beats hardfail"
    );
    assert_eq!(verdict(allow(4)), Verdict::Failure);
    let hardwarn = IdiffThresholds {
        hard_warn: 0.1,
        warn_percent: 100.0,
        ..t(0.5, 0.05)
    };
    assert_eq!(verdict(hardwarn), Verdict::Warning);
}

#[test]
fn metric_limits_fail_above_and_psnr_fails_below() {
    let reference = film(4, 4, |_, _| [0.2; 3]);
    let image = film(4, 4, |_, _| [0.3; 3]);
    let verdict = |t: Thresholds| {
        oracle::compare(&reference, &image, &Options::with_thresholds(t))
            .unwrap()
            .verdict
    };
    let limit = |m, v| Thresholds::default().limit(m, v);
    assert_eq!(verdict(limit(Metric::Rmse, 0.11)), Verdict::Pass);
    assert_eq!(verdict(limit(Metric::Rmse, 0.09)), Verdict::Failure);
    assert_eq!(verdict(limit(Metric::Psnr, 19.0)), Verdict::Pass);
    assert_eq!(verdict(limit(Metric::Psnr, 21.0)), Verdict::Failure);
    assert_eq!(
        Limit::parse("max_abs=0.5", false).unwrap().metric,
        Metric::MaxAbs
    );
    assert!(
        Limit::parse("psnr=40", false).is_err(),
        "psnr is --fail-below"
    );
    assert!(Limit::parse("rmse=0.1", true).is_err());
    assert!(Limit::parse("psnr=40", true).is_ok());
    assert!(Limit::parse("sharpness=1", false).is_err());
    assert!(Limit::parse("rmse=abc", false).is_err());
}

#[test]
fn json_has_exactly_the_documented_keys() {
    let m = metrics(&noise(5, 5, 7), &noise(5, 5, 8));
    let json = oracle::json(&m);
    let keys: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    let expected = [
        "rmse",
        "mae",
        "max_abs",
        "max_at",
        "psnr",
        "mean_rel",
        "flip_mean",
        "pixels",
        "over_fail",
        "over_warn",
        "verdict",
    ];
    assert_eq!(keys, expected);
    let at: Vec<&str> = json["max_at"]
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    assert_eq!(at, ["x", "y", "channel", "reference", "image"]);
    assert_eq!(json["pixels"], 25);
    assert!(json["psnr"].is_f64() && json["flip_mean"].as_f64().unwrap() > 0.0);
}

#[test]
fn sizes_must_match_and_the_error_names_both() {
    let e = oracle::compare(&Film::new(4, 3), &Film::new(3, 4), &Options::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the reference is 4x3 but the image is 3x4: images must be the same size"
    );
}

#[test]
fn heatmap_maps_error_to_magma_with_a_scale_bar() {
    let dir = tempfile::tempdir().unwrap();
    let reference = film(40, 30, |_, _| [0.5; 3]);
    let image = film(40, 30, |x, _| [0.5 + 0.01 * x as f32, 0.5, 0.5]);
    let out = dir.path().join("heat.png");
    oracle::write_heatmap(&out, &reference, &image, &Mask::All, None).unwrap();
    let heat = image::open(&out).unwrap().to_rgb8();
    assert!(heat.width() > 40 + 12, "a bar right of the image");
    assert_eq!(heat.height(), 30);
    let lut = nv_flip::magma_lut().to_vec();
    assert_eq!(
        heat.get_pixel(0, 10).0,
        [lut[0], lut[1], lut[2]],
        "no error: map start"
    );
    assert_eq!(
        heat.get_pixel(39, 10).0,
        [lut[765], lut[766], lut[767]],
        "max: map end"
    );
    let mid = heat.get_pixel(20, 10).0;
    assert!(mid != heat.get_pixel(0, 10).0 && mid != heat.get_pixel(39, 10).0);
}

#[test]
fn assert_close_returns_metrics_within_tolerance() {
    let a = film(6, 6, |_, _| [0.4; 3]);
    let b = film(6, 6, |_, _| [0.41; 3]);
    let options = Options::with_thresholds(Thresholds::default().limit(Metric::MaxAbs, 0.02));
    let dir = tempfile::tempdir().unwrap();
    let m = oracle::assert_close(&a, &b, &options, dir.path().join("h.png"));
    assert_abs_diff_eq!(m.max_abs, 0.01, epsilon = 1e-6);
    assert!(
        !dir.path().join("h.png").exists(),
        "a heatmap only on failure"
    );
}

#[test]
fn assert_close_panics_with_the_report_and_writes_the_heatmap() {
    let a = film(6, 6, |_, _| [0.4; 3]);
    let b = film(6, 6, |_, _| [0.5; 3]);
    let options = Options::with_thresholds(Thresholds::default().limit(Metric::Rmse, 0.05));
    let dir = tempfile::tempdir().unwrap();
    let heat = dir.path().join("h.png");
    let result = std::panic::catch_unwind(|| oracle::assert_close(&a, &b, &options, &heat));
    let message = *result.unwrap_err().downcast::<String>().unwrap();
    assert!(message.contains("  RMS error = 0.1"), "{message}");
    assert!(
        message.contains("rmse 0.1 > 0.05 (limit: rmse <= 0.05)"),
        "{message}"
    );
    assert!(message.contains("FAILURE"), "{message}");
    assert!(heat.exists());
}

// ---- the command line ----

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A reference EXR and an image EXR offset by `offset` everywhere.
fn exr_pair(dir: &Path, offset: f32) -> (PathBuf, PathBuf) {
    let a = noise(16, 8, 9);
    let mut b = a.clone();
    b.rgb.iter_mut().for_each(|v| *v += offset);
    let (pa, pb) = (dir.join("ref.exr"), dir.join("img.exr"));
    a.write_exr(&pa, &[]).unwrap();
    b.write_exr(&pb, &[]).unwrap();
    (pa, pb)
}

#[test]
fn compare_exits_0_within_tolerance_1_over_it_and_2_on_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = exr_pair(dir.path(), 0.01);
    let (a, b) = (path(&a), path(&b));

    let within = phongref(&["compare", a, b, "--fail", "0.02", "--warn", "0.02"]);
    assert_eq!(within.status.code(), Some(0), "{}", stdout(&within));
    assert!(stdout(&within).ends_with("PASS\n"));

    let warned = phongref(&["compare", a, b, "-fail", "0.02", "-warn", "0.005"]);
    assert_eq!(
        warned.status.code(),
        Some(0),
        "idiff spelling, WARNING exits 0"
    );
    assert!(stdout(&warned).ends_with("WARNING\n"));

    let over = phongref(&["compare", a, b, "--fail", "0.005"]);
    assert_eq!(over.status.code(), Some(1));
    assert!(stdout(&over).ends_with("FAILURE\n"));

    let over_metric = phongref(&["compare", a, b, "--fail-above", "rmse=0.001", "--json"]);
    assert_eq!(over_metric.status.code(), Some(1));
    let json = json_object(&over_metric);
    assert_eq!(json["verdict"], "FAILURE");
    assert_abs_diff_eq!(json["rmse"].as_f64().unwrap(), 0.01, epsilon = 1e-6);

    let report_only = phongref(&["compare", a, b]);
    assert_eq!(report_only.status.code(), Some(0));
}

#[test]
fn compare_bad_input_exits_2_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let (a, _) = exr_pair(dir.path(), 0.0);
    let small = dir.path().join("small.png");
    Film::new(3, 3).write_png(&small, false).unwrap();
    let missing = dir.path().join("missing.png");
    let cases: [(Vec<&str>, &str); 6] = [
        (vec!["compare", path(&a), path(&small)], "is 16x8 but"),
        (vec!["compare", path(&a), path(&missing)], "missing.png"),
        (
            vec!["compare", path(&a), path(&a), "--fail-above", "psnr=30"],
            "--fail-below",
        ),
        (
            vec!["compare", path(&a), path(&a), "--fail=-1"],
            "`fail` threshold must be a number >= 0",
        ),
        (
            vec!["compare", path(&a), path(&a), "--failpercent", "150"],
            "[0, 100]",
        ),
        (
            vec!["compare", path(&a), path(&a), "--mask", path(&small)],
            "small.png",
        ),
    ];
    for (args, needle) in cases {
        let out = phongref(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
    }
    let both = phongref(&["compare", path(&a), path(&small)]);
    let err = stderr(&both);
    assert!(
        err.contains("ref.exr") && err.contains("small.png"),
        "{err}"
    );
}

#[test]
fn compare_mask_heatmap_and_json_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let mut reference = noise(12, 6, 10);
    for x in 0..12 {
        reference.set(x, 0, [0.0; 3], 0.0);
    }
    let mut image = reference.clone();
    image.set(3, 0, [1.0; 3], 1.0); // off the covered area
    let (pa, pb) = (dir.path().join("r.exr"), dir.path().join("i.exr"));
    reference.write_exr(&pa, &[]).unwrap();
    image.write_exr(&pb, &[]).unwrap();
    let heat = dir.path().join("sub").join("heat.png");
    let out = phongref(&[
        "compare",
        path(&pa),
        path(&pb),
        "--json",
        "--heatmap",
        path(&heat),
        "--fail",
        "0.1",
        "--mask",
    ]);
    assert_success(&out);
    let json = json_object(&out);
    assert_eq!(
        (json["pixels"].as_u64(), json["max_abs"].as_f64()),
        (Some(60), Some(0.0))
    );
    assert_eq!(json["psnr"], "inf");
    assert!(heat.exists());
    let unmasked = phongref(&["compare", path(&pa), path(&pb), "--json", "--fail", "0.1"]);
    assert_eq!(unmasked.status.code(), Some(1));
}

// ---- scene export ----

/// A spot and a sun, a tessellated sphere and a transformed plane.
fn export_scene() -> String {
    SceneText::new()
        .camera([1.0, 2.0, 6.0], [0.0, 0.5, 0.0], 40.0, 160, 120)
        .near_far(0.1, 50.0)
        .light(
            spot([0.0, 5.0, 0.0], [0.0, -2.0, 0.0], 30.0)
                .exponent(8.0)
                .color([1.0, 1.0, 1.0]),
        )
        .light(directional([-1.0, -2.0, -2.0]).color([0.3, 0.3, 0.3]))
        .material(
            material("red")
                .kd([0.7, 0.1, 0.1])
                .ks([0.5, 0.5, 0.5])
                .shininess(32.0),
        )
        .object(
            sphere()
                .center([0.0, 1.0, 0.0])
                .radius(1.0)
                .uv(8, 16)
                .material("red"),
        )
        .object(
            plane()
                .center([0.0, 0.0, 0.0])
                .normal([0.0, 1.0, 0.0])
                .size([10.0, 10.0])
                .rotate([0.0, 90.0, 0.0])
                .translate([1.0, 2.0, 3.0])
                .scale(2.0),
        )
        .build()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn assert_all_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            abs_diff_eq!(g, w, epsilon = 1e-12),
            "{what}[{i}]: {g} vs {w}"
        );
    }
}

#[test]
fn scene_json_gives_opengl_matrices_lights_and_objects() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(&file, export_scene()).unwrap();
    let out = phongref(&["scene", path(&file), "--json"]);
    assert_success(&out);
    let j = json_object(&out);

    // gluLookAt(eye, look_at, up), column-major.
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let norm = |a: [f64; 3]| {
        let l = dot(a, a).sqrt();
        a.map(|c| c / l)
    };
    let eye = [1.0, 2.0, 6.0];
    let f = norm(sub([0.0, 0.5, 0.0], eye));
    let s = norm(cross(f, [0.0, 1.0, 0.0]));
    let u = cross(s, f);
    let view = [
        s[0],
        u[0],
        -f[0],
        0.0,
        s[1],
        u[1],
        -f[1],
        0.0,
        s[2],
        u[2],
        -f[2],
        0.0,
        -dot(s, eye),
        -dot(u, eye),
        dot(f, eye),
        1.0,
    ];
    assert_all_close(&numbers(&j["view_matrix"]), &view, "view_matrix");

    // gluPerspective(40, 160/120, 0.1, 50).
    let cot = 1.0 / (20f64.to_radians()).tan();
    let (n, fa) = (0.1, 50.0);
    let mut proj = [0.0; 16];
    proj[0] = cot / (160.0 / 120.0);
    proj[5] = cot;
    proj[10] = (fa + n) / (n - fa);
    proj[11] = -1.0;
    proj[14] = 2.0 * fa * n / (n - fa);
    assert_all_close(
        &numbers(&j["projection_matrix"]),
        &proj,
        "projection_matrix",
    );
    assert_eq!(numbers(&j["viewport"]), [0.0, 0.0, 160.0, 120.0]);

    let spot = &j["lights"][0];
    assert_eq!(spot["kind"], "spot");
    assert_all_close(
        &numbers(&spot["direction"]),
        &[0.0, -1.0, 0.0],
        "unit spot axis",
    );
    assert_eq!(spot["cutoff"], 30.0);
    let sun = &j["lights"][1];
    assert_all_close(
        &numbers(&sun["direction"]),
        &[-1.0 / 3.0, -2.0 / 3.0, -2.0 / 3.0],
        "sun",
    );
    assert_all_close(
        &numbers(&sun["gl_position"]),
        &[1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 0.0],
        "w=0",
    );

    let sphere = &j["objects"][0];
    assert_eq!(sphere["triangles"], 2 * 16 * 7);
    assert_eq!(sphere["materials"][0]["name"], "red");
    assert_eq!(numbers(&sphere["materials"][0]["kd"]), [0.7, 0.1, 0.1]);
    // T + Ry(90) * 2: x -> -2z, z -> 2x.
    let plane = &j["objects"][1];
    let model = [
        0.0, 0.0, -2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 1.0,
    ];
    assert_all_close(&numbers(&plane["transform"]), &model, "plane transform");
    assert_eq!(plane["triangles"], 2);
    assert_eq!(plane["materials"][0]["name"], "(OpenGL default)");
    assert_eq!(numbers(&plane["materials"][0]["kd"]), [0.8, 0.8, 0.8]);
    assert_eq!(j["triangles"], 2 * 16 * 7 + 2);
}

#[test]
fn scene_of_a_missing_file_exits_2() {
    let out = phongref(&["scene", "/nonexistent/scene.toml", "--json"]);
    assert_eq!(out.status.code(), Some(2));
}

/// The worked example of docs/compare.md, through the library:
/// `reference/three_spheres.toml` rendered with shadows (the reference)
/// and without, then compared under `--fail-above rmse=0.01`. Counts and
/// the place of the largest difference are asserted exactly; the errors
/// within a factor of 2 of the figures the page prints (PSNR within the
/// 6.02 dB that a factor of 2 in RMSE makes). The render's ray counts are
/// the closing line docs/rendering.md shows.
#[test]
fn the_documented_example_comparison() {
    use phongref::pipeline::Prepared;
    use phongref::raycast::RenderOptions;
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/three_spheres.toml");
    let prepared = Prepared::load(&scene, false).expect("the reference scene loads");
    let (shadowed, stats) = prepared.render(&RenderOptions::default(), &|_| {});
    let no_shadows = RenderOptions {
        no_shadows: true,
        ..RenderOptions::default()
    };
    let (free, _) = prepared.render(&no_shadows, &|_| {});
    assert_eq!((stats.primary_rays, stats.shadow_rays), (24576, 15188));
    let options = Options::with_thresholds(Thresholds::default().limit(Metric::Rmse, 0.01));
    let m = oracle::compare(&shadowed, &free, &options).expect("comparable");
    assert_eq!((m.pixels, m.over_warn, m.over_fail), (24576, 517, 517));
    assert_eq!((m.max_at.x, m.max_at.y, m.max_at.channel), (139, 83, 0));
    assert_relative_eq!(m.mae, 0.00658891, max_relative = 0.5);
    assert_relative_eq!(m.rmse, 0.0467573, max_relative = 0.5);
    assert_abs_diff_eq!(m.psnr, 26.603, epsilon = 6.03);
    assert_relative_eq!(m.max_abs, 0.473756, max_relative = 0.5);
    assert_relative_eq!(m.mean_rel, 0.193791, max_relative = 0.5);
    assert_relative_eq!(m.flip_mean, 0.0277231, max_relative = 0.5);
    assert_eq!(m.verdict, Verdict::Failure);
    assert_eq!(m.broken.len(), 1);
    assert!(m.broken[0].starts_with("rmse 0.0"), "{:?}", m.broken);
}
