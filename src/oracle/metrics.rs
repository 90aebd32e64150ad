//! What a comparison measures: the sums of one pass over the pixels and the
//! metrics computed from them.

use super::thresholds::{IdiffThresholds, Verdict};
use crate::film::Film;

/// The guard in the relative error's denominator: `|ref| + REL_EPSILON`.
pub const REL_EPSILON: f64 = 0.01;

/// Names of the compared channels, in order.
pub const CHANNELS: [&str; 3] = ["R", "G", "B"];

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

/// The running sums of one pass over the pixels.
pub(super) struct Sums {
    /// Compared pixels.
    pub pixels: u64,
    abs: f64,
    sq: f64,
    rel: f64,
    over_fail: u64,
    over_warn: u64,
    max_abs: f64,
    max_at: Option<MaxAt>,
}

impl Sums {
    pub(super) fn accumulate(
        reference: &Film,
        image: &Film,
        keep: &[bool],
        t: &IdiffThresholds,
    ) -> Sums {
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

    pub(super) fn metrics(&self, flip_mean: f64, t: &IdiffThresholds) -> Metrics {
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
pub(super) fn channel_difference(a: f32, b: f32) -> Option<f64> {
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
