//! The accuracy oracle: how far an image is from a reference.
//!
//! [`compare`] measures two images of the same size over the pixels a
//! [`Mask`] keeps, on the R, G and B channels:
//!
//! - `mae`: the mean of `|image - reference|` over every channel of every
//!   compared pixel (idiff's "Mean error");
//! - `rmse`: the square root of the mean squared difference (idiff's "RMS
//!   error");
//! - `max_abs` and `max_at`: the largest channel difference, at the first
//!   pixel and channel (row-major from the top left, R before G before B)
//!   where it occurs, with both values;
//! - `psnr`: `20 log10(1 / rmse)`, peak 1.0; infinite for identical images;
//! - `mean_rel`: the mean of `|image - reference| / (|reference| + 0.01)`, the
//!   relative error with [`REL_EPSILON`] guarding the denominator where the
//!   reference is black (tev's convention);
//! - `flip_mean`: NVIDIA's LDR-FLIP averaged over the compared pixels (see
//!   [`flip`]);
//! - `over_warn`, `over_fail`: pixels with any channel difference above the
//!   warning and failure thresholds.
//!
//! Non-finite values follow idiff: a NaN against a NaN, or an infinity
//! against an infinity, is no difference; any other non-finite pair is an
//! infinite difference that counts over every threshold and sets `max_abs`
//! to infinity, but adds nothing to the means.
//!
//! The verdict follows OpenImageIO's `idiff` ([`IdiffThresholds`]) plus
//! per-metric limits ([`Limit`]); with neither, `compare` only measures and
//! the verdict is `PASS`.

pub mod flip;
mod heatmap;
mod text;

use std::cmp::Ordering;
use std::fmt;
use std::path::Path;

use crate::error::{Error, Result};
use crate::film::Film;

pub use heatmap::write_heatmap;
pub use text::{fmt_g, json, report};

/// The guard in the relative error's denominator: `|ref| + REL_EPSILON`.
pub const REL_EPSILON: f64 = 0.01;

/// idiff's default failure and warning thresholds.
pub const IDIFF_DEFAULT_THRESHOLD: f64 = 1e-6;

/// Names of the compared channels, in order.
pub const CHANNELS: [&str; 3] = ["R", "G", "B"];

/// The outcome of a comparison, as idiff prints it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verdict {
    /// Within every threshold (or none was given).
    Pass,
    /// Over a warning threshold only.
    Warning,
    /// Over a failure threshold or a metric limit.
    Failure,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Pass => "PASS",
            Verdict::Warning => "WARNING",
            Verdict::Failure => "FAILURE",
        })
    }
}

/// Which pixels are compared.
#[derive(Clone, Debug, Default)]
pub enum Mask {
    /// Every pixel.
    #[default]
    All,
    /// Pixels the reference covers: coverage (its EXR `A` channel) > 0. A
    /// reference read from a PNG covers every pixel.
    ReferenceCoverage,
    /// Pixels whose R value in this image (same size) is at least 0.5:
    /// white is compared, black is not.
    Image(Film),
}

impl Mask {
    /// Per-pixel inclusion for images like `reference`.
    pub(crate) fn select(&self, reference: &Film) -> Result<Vec<bool>> {
        let n = reference.alpha.len();
        match self {
            Mask::All => Ok(vec![true; n]),
            Mask::ReferenceCoverage => Ok(reference.alpha.iter().map(|&a| a > 0.0).collect()),
            Mask::Image(mask) => {
                check_same_size(reference, "the reference", mask, "the mask")?;
                Ok(mask.rgb.chunks_exact(3).map(|p| p[0] >= 0.5).collect())
            }
        }
    }
}

/// OpenImageIO idiff's pass / warn / fail rules, with its defaults.
///
/// A pixel is over a threshold when any channel's absolute difference is
/// greater than it. The verdict is `FAILURE` when more than
/// `allow_failures` pixels are over `fail` and either more than
/// `fail_percent` % of the compared pixels are, or `max_abs > hard_fail`.
/// Otherwise it is `WARNING` when more than `warn_percent` % of the pixels
/// are over `warn` or `max_abs > hard_warn`, and `PASS` else.
///
/// idiff 2.4 and later skip the warning test whenever no more than
/// `allow_failures` pixels fail (so a difference over `warn` but under
/// `fail` prints `PASS`); phongref applies it as idiff documents it and as
/// idiff 2.3 did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdiffThresholds {
    /// `-fail`: the failure threshold per channel.
    pub fail: f64,
    /// `-failpercent`: the share of pixels (percent) allowed over `fail`.
    pub fail_percent: f64,
    /// `-hardfail`: fail if the maximum error exceeds this.
    pub hard_fail: f64,
    /// `-warn`: the warning threshold per channel.
    pub warn: f64,
    /// `-warnpercent`: the share of pixels (percent) allowed over `warn`.
    pub warn_percent: f64,
    /// `-hardwarn`: warn if the maximum error exceeds this.
    pub hard_warn: f64,
    /// `-allowfailures`: this many pixels may fail by any amount.
    pub allow_failures: u64,
}

impl Default for IdiffThresholds {
    fn default() -> Self {
        IdiffThresholds {
            fail: IDIFF_DEFAULT_THRESHOLD,
            fail_percent: 0.0,
            hard_fail: f64::INFINITY,
            warn: IDIFF_DEFAULT_THRESHOLD,
            warn_percent: 0.0,
            hard_warn: f64::INFINITY,
            allow_failures: 0,
        }
    }
}

impl IdiffThresholds {
    fn verdict(&self, over_fail: u64, over_warn: u64, max_abs: f64, pixels: u64) -> Verdict {
        let share = |percent: f64| percent / 100.0 * pixels as f64;
        let failed = over_fail > self.allow_failures
            && (over_fail as f64 > share(self.fail_percent) || max_abs > self.hard_fail);
        if failed {
            Verdict::Failure
        } else if over_warn as f64 > share(self.warn_percent) || max_abs > self.hard_warn {
            Verdict::Warning
        } else {
            Verdict::Pass
        }
    }

    /// Checks that every threshold is a number >= 0 and every share a
    /// percentage.
    pub fn validate(&self) -> Result<()> {
        let values = [
            ("--fail", self.fail),
            ("--hardfail", self.hard_fail),
            ("--warn", self.warn),
            ("--hardwarn", self.hard_warn),
        ];
        for (name, v) in values {
            if v.is_nan() || v < 0.0 {
                return Err(Error::Usage(format!(
                    "{name} must be a number >= 0, not {v}"
                )));
            }
        }
        for (name, v) in [
            ("--failpercent", self.fail_percent),
            ("--warnpercent", self.warn_percent),
        ] {
            if !(0.0..=100.0).contains(&v) {
                return Err(Error::Usage(format!("{name} must be in [0, 100], not {v}")));
            }
        }
        Ok(())
    }
}

/// A metric by its JSON name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// `rmse`.
    Rmse,
    /// `mae`.
    Mae,
    /// `max_abs`.
    MaxAbs,
    /// `psnr` (higher is better).
    Psnr,
    /// `mean_rel`.
    MeanRel,
    /// `flip_mean`.
    FlipMean,
}

impl Metric {
    /// Every metric, in report order.
    pub const ALL: [Metric; 6] = [
        Metric::Rmse,
        Metric::Mae,
        Metric::MaxAbs,
        Metric::Psnr,
        Metric::MeanRel,
        Metric::FlipMean,
    ];

    /// The JSON key and command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Rmse => "rmse",
            Metric::Mae => "mae",
            Metric::MaxAbs => "max_abs",
            Metric::Psnr => "psnr",
            Metric::MeanRel => "mean_rel",
            Metric::FlipMean => "flip_mean",
        }
    }

    /// True for PSNR, a similarity: larger values are better.
    pub fn higher_is_better(self) -> bool {
        self == Metric::Psnr
    }

    /// The value of this metric in `m`.
    pub fn of(self, m: &Metrics) -> f64 {
        match self {
            Metric::Rmse => m.rmse,
            Metric::Mae => m.mae,
            Metric::MaxAbs => m.max_abs,
            Metric::Psnr => m.psnr,
            Metric::MeanRel => m.mean_rel,
            Metric::FlipMean => m.flip_mean,
        }
    }

    fn parse(name: &str) -> Result<Metric> {
        Metric::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                let names: Vec<_> = Metric::ALL.iter().map(|m| m.name()).collect();
                Error::Usage(format!(
                    "unknown metric `{name}`: expected one of {}",
                    names.join(", ")
                ))
            })
    }
}

/// A metric tolerance: the image fails when the metric is worse than
/// `value` (above it for an error, below it for PSNR).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    /// What is limited.
    pub metric: Metric,
    /// The worst value that still passes.
    pub value: f64,
}

impl Limit {
    /// Parses `METRIC=VALUE` for `--fail-above` (`below = false`: an error
    /// metric) or `--fail-below` (`below = true`: only `psnr`).
    pub fn parse(spec: &str, below: bool) -> Result<Limit> {
        let option = if below {
            "--fail-below"
        } else {
            "--fail-above"
        };
        let (name, value) = spec
            .split_once('=')
            .ok_or_else(|| Error::Usage(format!("{option} wants METRIC=VALUE, not `{spec}`")))?;
        let metric = Metric::parse(name.trim())?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| Error::Usage(format!("{option} {name}: `{value}` is not a number")))?;
        if value.is_nan() {
            return Err(Error::Usage(format!("{option} {name}: the value is NaN")));
        }
        match (metric.higher_is_better(), below) {
            (true, false) => Err(Error::Usage(
                "psnr grows as images agree: use --fail-below psnr=VALUE".into(),
            )),
            (false, true) => Err(Error::Usage(format!(
                "{name} is an error, lower is better: use --fail-above {name}=VALUE"
            ))),
            _ => Ok(Limit { metric, value }),
        }
    }

    /// True when `m` breaks this limit (a NaN metric breaks every limit).
    pub fn broken_by(&self, m: &Metrics) -> bool {
        let worse = if self.metric.higher_is_better() {
            Ordering::Less
        } else {
            Ordering::Greater
        };
        self.metric
            .of(m)
            .partial_cmp(&self.value)
            .is_none_or(|o| o == worse)
    }
}

/// Pass / fail criteria. With none (the default) a comparison only measures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Thresholds {
    /// idiff's pixel thresholds, when any idiff option was given.
    pub idiff: Option<IdiffThresholds>,
    /// Metric limits (`--fail-above`, `--fail-below`).
    pub limits: Vec<Limit>,
}

impl Thresholds {
    /// Adds a limit: fail when `metric` is worse than `value`.
    pub fn limit(mut self, metric: Metric, value: f64) -> Self {
        self.limits.push(Limit { metric, value });
        self
    }

    /// True when nothing can fail.
    pub fn is_empty(&self) -> bool {
        self.idiff.is_none() && self.limits.is_empty()
    }

    /// The pixel thresholds counted in `over_fail` and `over_warn`: idiff's
    /// (or its defaults).
    fn pixel(&self) -> IdiffThresholds {
        self.idiff.unwrap_or_default()
    }
}

/// How to compare.
#[derive(Clone, Debug)]
pub struct Options {
    /// Which pixels count.
    pub mask: Mask,
    /// Pass / fail criteria.
    pub thresholds: Thresholds,
    /// FLIP's pixels per degree of visual angle (67 by default: a 0.7 m
    /// wide 4K monitor seen from 0.7 m).
    pub flip_ppd: f32,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            mask: Mask::All,
            thresholds: Thresholds::default(),
            flip_ppd: nv_flip::DEFAULT_PIXELS_PER_DEGREE,
        }
    }
}

impl Options {
    /// Default options with these thresholds.
    pub fn with_thresholds(thresholds: Thresholds) -> Self {
        Options {
            thresholds,
            ..Options::default()
        }
    }
}

/// Where the largest difference is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaxAt {
    /// Column from the left.
    pub x: u32,
    /// Row from the top.
    pub y: u32,
    /// Channel index into [`CHANNELS`].
    pub channel: usize,
    /// The reference's value there.
    pub reference: f32,
    /// The image's value there.
    pub image: f32,
    /// The reference's whole pixel there.
    pub reference_pixel: [f32; 3],
    /// The image's whole pixel there.
    pub image_pixel: [f32; 3],
}

/// Everything a comparison measures, and its verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// Root-mean-square error over channels and compared pixels.
    pub rmse: f64,
    /// Mean absolute error.
    pub mae: f64,
    /// Largest absolute channel difference.
    pub max_abs: f64,
    /// Where `max_abs` is (the first compared pixel when all agree).
    pub max_at: MaxAt,
    /// Peak signal-to-noise ratio in dB, peak 1.0; infinite when identical.
    pub psnr: f64,
    /// Mean relative error, `|d| / (|ref| + REL_EPSILON)`.
    pub mean_rel: f64,
    /// Mean LDR-FLIP error over the compared pixels, in [0, 1].
    pub flip_mean: f64,
    /// Number of compared pixels.
    pub pixels: u64,
    /// Pixels with a channel difference over the failure threshold.
    pub over_fail: u64,
    /// Pixels with a channel difference over the warning threshold.
    pub over_warn: u64,
    /// The threshold `over_fail` counts against.
    pub fail_threshold: f64,
    /// The threshold `over_warn` counts against.
    pub warn_threshold: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// False when no threshold was given: the verdict is then `PASS` and
    /// the comparison only reports.
    pub checked: bool,
    /// The metric limits that failed, in words.
    pub broken: Vec<String>,
}

/// Checks that two images have the same size, naming both otherwise.
pub fn check_same_size(a: &Film, a_name: &str, b: &Film, b_name: &str) -> Result<()> {
    if (a.width, a.height) == (b.width, b.height) {
        return Ok(());
    }
    Err(Error::Usage(format!(
        "{a_name} is {}x{} but {b_name} is {}x{}: images must be the same size",
        a.width, a.height, b.width, b.height
    )))
}

/// Reads an image for comparison: EXR by its extension (`.exr`, linear),
/// anything else through the PNG reader as value / max, sRGB-decoded when
/// `srgb`.
pub fn read_image(path: &Path, srgb: bool) -> Result<Film> {
    let is_exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let film = if is_exr {
        Film::read_exr(path)?
    } else {
        Film::read_png(path, srgb)?
    };
    if film.width == 0 || film.height == 0 {
        return Err(Error::in_file(path, "the image has no pixels"));
    }
    Ok(film)
}

/// Compares `image` against `reference` (same size) and decides the verdict.
pub fn compare(reference: &Film, image: &Film, options: &Options) -> Result<Metrics> {
    check_same_size(reference, "the reference", image, "the image")?;
    if !(options.flip_ppd.is_finite() && options.flip_ppd > 0.0) {
        return Err(Error::Usage(format!(
            "FLIP's pixels per degree must be > 0, not {}",
            options.flip_ppd
        )));
    }
    if let Some(t) = &options.thresholds.idiff {
        t.validate()?;
    }
    let keep = options.mask.select(reference)?;
    let pixel = options.thresholds.pixel();
    let sums = Sums::accumulate(reference, image, &keep, &pixel);
    if sums.pixels == 0 {
        return Err(Error::Usage("the mask leaves no pixel to compare".into()));
    }
    let flip_map = flip::error_map(reference, image, options.flip_ppd);
    let mut metrics = sums.metrics(flip::masked_mean(&flip_map, &keep), &pixel);
    decide(&mut metrics, &options.thresholds);
    Ok(metrics)
}

/// Sets the verdict and the broken limits.
fn decide(m: &mut Metrics, thresholds: &Thresholds) {
    let mut verdict = match &thresholds.idiff {
        Some(t) => t.verdict(m.over_fail, m.over_warn, m.max_abs, m.pixels),
        None => Verdict::Pass,
    };
    m.broken = thresholds
        .limits
        .iter()
        .filter(|l| l.broken_by(m))
        .map(|l| {
            let (side, option) = if l.metric.higher_is_better() {
                ("<", "--fail-below")
            } else {
                (">", "--fail-above")
            };
            let name = l.metric.name();
            format!(
                "{name} {} {side} {} ({option} {name}={})",
                fmt_g(l.metric.of(m), 6),
                fmt_g(l.value, 6),
                fmt_g(l.value, 6)
            )
        })
        .collect();
    if !m.broken.is_empty() {
        verdict = Verdict::Failure;
    }
    m.verdict = verdict;
    m.checked = !thresholds.is_empty();
}

/// The running sums of one pass over the pixels.
struct Sums {
    abs: f64,
    sq: f64,
    rel: f64,
    pixels: u64,
    over_fail: u64,
    over_warn: u64,
    max_abs: f64,
    max_at: Option<MaxAt>,
}

impl Sums {
    fn accumulate(reference: &Film, image: &Film, keep: &[bool], t: &IdiffThresholds) -> Sums {
        let mut s = Sums {
            abs: 0.0,
            sq: 0.0,
            rel: 0.0,
            pixels: 0,
            over_fail: 0,
            over_warn: 0,
            max_abs: 0.0,
            max_at: None,
        };
        let w = reference.width as usize;
        for (i, _) in keep.iter().enumerate().filter(|(_, &k)| k) {
            let (x, y) = ((i % w) as u32, (i / w) as u32);
            s.pixel(
                &reference.rgb[3 * i..3 * i + 3],
                &image.rgb[3 * i..3 * i + 3],
                (x, y),
                t,
            );
        }
        s
    }

    fn pixel(&mut self, a: &[f32], b: &[f32], (x, y): (u32, u32), t: &IdiffThresholds) {
        self.pixels += 1;
        let (mut failed, mut warned) = (false, false);
        for c in 0..3 {
            let Some(d) = channel_difference(a[c], b[c]) else {
                continue;
            };
            if d.is_finite() {
                self.abs += d;
                self.sq += d * d;
                self.rel += d / (f64::from(a[c]).abs() + REL_EPSILON);
            }
            if self.max_at.is_none() || d > self.max_abs {
                self.max_abs = d;
                self.max_at = Some(MaxAt {
                    x,
                    y,
                    channel: c,
                    reference: a[c],
                    image: b[c],
                    reference_pixel: [a[0], a[1], a[2]],
                    image_pixel: [b[0], b[1], b[2]],
                });
            }
            failed |= d > t.fail;
            warned |= d > t.warn;
        }
        self.over_fail += u64::from(failed);
        self.over_warn += u64::from(warned);
    }

    fn metrics(&self, flip_mean: f64, t: &IdiffThresholds) -> Metrics {
        let values = 3.0 * self.pixels as f64;
        let rmse = (self.sq / values).sqrt();
        Metrics {
            rmse,
            mae: self.abs / values,
            max_abs: self.max_abs,
            max_at: self.max_at.unwrap_or(MaxAt {
                x: 0,
                y: 0,
                channel: 0,
                reference: 0.0,
                image: 0.0,
                reference_pixel: [0.0; 3],
                image_pixel: [0.0; 3],
            }),
            psnr: psnr(rmse),
            mean_rel: self.rel / values,
            flip_mean,
            pixels: self.pixels,
            over_fail: self.over_fail,
            over_warn: self.over_warn,
            fail_threshold: t.fail,
            warn_threshold: t.warn,
            verdict: Verdict::Pass,
            checked: false,
            broken: Vec::new(),
        }
    }
}

/// `|a - b|` as idiff computes it (the difference in f32, then widened),
/// never NaN; `None` when both are NaN or both infinite (no difference), infinity for
/// any other non-finite pair.
fn channel_difference(a: f32, b: f32) -> Option<f64> {
    if a.is_finite() && b.is_finite() {
        return Some(f64::from((a - b).abs()));
    }
    if a.is_nan() == b.is_nan() && a.is_infinite() == b.is_infinite() {
        None
    } else {
        Some(f64::INFINITY)
    }
}

/// `20 log10(1 / rmse)`: peak 1.0, infinite for rmse 0.
pub fn psnr(rmse: f64) -> f64 {
    if rmse == 0.0 {
        f64::INFINITY
    } else {
        20.0 * (1.0 / rmse).log10()
    }
}

/// Test helper: compares and panics with the full report when the verdict
/// is `FAILURE`, after writing the error heatmap to `heatmap` (its scale
/// runs from 0 to the largest error). Returns the metrics otherwise.
///
/// ```no_run
/// # use phongref::{film::Film, oracle::{self, Metric, Options, Thresholds}};
/// # let (reference, image) = (Film::new(1, 1), Film::new(1, 1));
/// let tolerances = Thresholds::default()
///     .limit(Metric::Rmse, 0.01)
///     .limit(Metric::MaxAbs, 0.1);
/// oracle::assert_close(&reference, &image, &Options::with_thresholds(tolerances),
///                      "out/failure-heatmap.png");
/// ```
pub fn assert_close(
    reference: &Film,
    image: &Film,
    options: &Options,
    heatmap: impl AsRef<Path>,
) -> Metrics {
    let metrics = match compare(reference, image, options) {
        Ok(m) => m,
        Err(e) => panic!("oracle::assert_close: cannot compare: {e}"),
    };
    if metrics.verdict != Verdict::Failure {
        return metrics;
    }
    let heatmap = heatmap.as_ref();
    let written = match write_heatmap(heatmap, reference, image, &options.mask, None) {
        Ok(()) => format!("heatmap: {}", heatmap.display()),
        Err(e) => format!("heatmap not written: {e}"),
    };
    panic!(
        "images differ beyond tolerance\n{}{written}",
        report(&metrics, "reference", "image")
    );
}
