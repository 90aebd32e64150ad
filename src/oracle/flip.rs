//! LDR-FLIP through the `nv-flip` crate, which builds NVIDIA's C++
//! reference implementation.
//!
//! LDR-FLIP compares images as a display shows them: both images are
//! clamped to [0, 1], encoded with the sRGB curve and quantised to 8 bits
//! (`floor(255 v + 0.5)`, as phongref's `--srgb` PNGs are), exactly what
//! FLIP sees when it reads a pair of sRGB PNGs. FLIP filters whole images,
//! so a mask only selects which pixels of the error map are averaged.

use crate::film::{to_u8, Film};

/// The sRGB-encoded 8-bit RGB bytes FLIP is given for `film`.
pub(crate) fn srgb8(film: &Film) -> Vec<u8> {
    film.rgb.iter().map(|&v| to_u8(v, true)).collect()
}

/// FLIP's per-pixel error in [0, 1], row-major from the top left, at
/// `ppd` pixels per degree. The images must have the same size.
pub fn error_map(reference: &Film, image: &Film, ppd: f32) -> Vec<f32> {
    let (w, h) = (reference.width, reference.height);
    let r = nv_flip::FlipImageRgb8::with_data(w, h, &srgb8(reference));
    let t = nv_flip::FlipImageRgb8::with_data(w, h, &srgb8(image));
    nv_flip::flip(r, t, ppd).to_vec()
}

/// The mean of `map` over the pixels where `keep` is true (0 if none).
pub fn masked_mean(map: &[f32], keep: &[bool]) -> f64 {
    let (sum, n) = map
        .iter()
        .zip(keep)
        .filter(|(_, &k)| k)
        .fold((0.0f64, 0u64), |(s, n), (&v, _)| (s + f64::from(v), n + 1));
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}
