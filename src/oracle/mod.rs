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
pub mod interior;
mod metrics;
mod testing;
mod text;
mod thresholds;

use std::path::Path;

use crate::error::{Error, Result};
use crate::film::Film;

pub use heatmap::write_heatmap;
pub use metrics::{psnr, MaxAt, Metrics, CHANNELS, REL_EPSILON};
pub use testing::assert_close;
pub use text::{fmt_g, json, report};
pub use thresholds::{
    IdiffThresholds, Limit, Metric, Thresholds, Verdict, IDIFF_DEFAULT_THRESHOLD,
};

use metrics::Sums;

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
    /// Covered pixels of the reference farther than this many pixels from
    /// an edge between surfaces, a depth discontinuity or an uncovered
    /// pixel, from the reference's depth and primitive channels
    /// ([`interior`]).
    Interior(u32),
}

impl Mask {
    /// Per-pixel inclusion for images like `reference`, row-major from the
    /// top left: the pixels [`compare`] measures.
    pub fn select(&self, reference: &Film) -> Result<Vec<bool>> {
        let n = reference.alpha.len();
        match self {
            Mask::All => Ok(vec![true; n]),
            Mask::ReferenceCoverage => Ok(reference.alpha.iter().map(|&a| a > 0.0).collect()),
            Mask::Image(mask) => {
                check_same_size(reference, "the reference", mask, "the mask")?;
                Ok(mask.rgb.chunks_exact(3).map(|p| p[0] >= 0.5).collect())
            }
            Mask::Interior(n) => interior::interior(reference, *n),
        }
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

fn is_exr(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
}

/// The width and height an image file declares, from its header alone (no
/// pixel is read), as [`read_image`] would read it; refused, naming the
/// file, when it is not an image or declares more than
/// [`crate::scene::MAX_PIXELS`] pixels.
pub fn declared_size(path: &Path) -> Result<(u32, u32)> {
    if is_exr(path) {
        Film::exr_size(path)
    } else {
        Film::png_size(path)
    }
}

/// Reads an image for comparison: EXR by its extension (`.exr`, linear),
/// anything else through the PNG reader as value / max, sRGB-decoded when
/// `srgb`.
pub fn read_image(path: &Path, srgb: bool) -> Result<Film> {
    let film = if is_exr(path) {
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
    thresholds::decide(&mut metrics, &options.thresholds);
    Ok(metrics)
}
