//! The error heatmap: per-pixel absolute error in a perceptually ordered
//! colour map (magma, the map FLIP uses), with a labelled scale bar.

use std::path::Path;

use super::metrics::channel_difference;
use super::{check_same_size, fmt_g, Mask};
use crate::error::Result;
use crate::film::Film;

/// Colour of pixels the mask leaves out.
const EXCLUDED: [u8; 3] = [64, 64, 64];
/// Colour of the margin around the scale bar.
const MARGIN: [u8; 3] = [255, 255, 255];
/// Label colour.
const INK: [u8; 3] = [0, 0, 0];
/// Width of the colour bar, in pixels.
const BAR_WIDTH: u32 = 12;
/// Gaps around the bar and its labels, in pixels.
const PAD: u32 = 4;

/// Writes the heatmap of `|image - reference|` (the largest channel
/// difference per pixel) to the PNG `path`, atomically. The colour map runs
/// from 0 (black) to `max` (pale yellow), by default the largest error; the
/// bar on the right is labelled with both ends. Pixels the mask leaves out
/// are grey.
pub fn write_heatmap(
    path: &Path,
    reference: &Film,
    image: &Film,
    mask: &Mask,
    max: Option<f64>,
) -> Result<()> {
    check_same_size(reference, "the reference", image, "the image")?;
    let keep = mask.select(reference)?;
    let errors = pixel_errors(reference, image);
    let top = max.unwrap_or_else(|| {
        errors
            .iter()
            .zip(&keep)
            .filter(|(e, &k)| k && e.is_finite())
            .fold(0.0f64, |m, (&e, _)| m.max(e))
    });
    let top = if top > 0.0 && top.is_finite() {
        top
    } else {
        1.0
    };
    let lut = nv_flip::magma_lut().to_vec();
    let mut canvas = Canvas::new(reference.width, reference.height, &labels(top));
    for (i, (&e, &k)) in errors.iter().zip(&keep).enumerate() {
        let colour = if k { magma(&lut, e / top) } else { EXCLUDED };
        let w = reference.width as usize;
        canvas.put((i % w) as u32, (i / w) as u32, colour);
    }
    canvas.scale_bar(&lut, reference.width);
    canvas.film().write_png(path, false)
}

/// The largest channel difference per pixel.
fn pixel_errors(reference: &Film, image: &Film) -> Vec<f64> {
    reference
        .rgb
        .chunks_exact(3)
        .zip(image.rgb.chunks_exact(3))
        .map(|(a, b)| {
            (0..3)
                .filter_map(|c| channel_difference(a[c], b[c]))
                .fold(0.0, f64::max)
        })
        .collect()
}

/// The map's colour for `t` in [0, 1] (clamped; NaN reads 1).
fn magma(lut: &[u8], t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 1.0 } else { t.clamp(0.0, 1.0) };
    let i = 3 * (t * 255.0).round() as usize;
    [lut[i], lut[i + 1], lut[i + 2]]
}

/// The scale's labels: its top value, midpoint and 0.
fn labels(top: f64) -> [String; 3] {
    [fmt_g(top, 3), fmt_g(top / 2.0, 3), "0".to_string()]
}

/// An 8-bit RGB canvas: the image, then a margin with the bar and labels.
struct Canvas {
    width: u32,
    height: u32,
    bytes: Vec<u8>,
    labels: [String; 3],
    scale: u32,
}

impl Canvas {
    fn new(image_width: u32, image_height: u32, labels: &[String; 3]) -> Canvas {
        let scale = if image_height >= 160 { 2 } else { 1 };
        let longest = labels.iter().map(|l| l.len()).max().unwrap_or(1) as u32;
        let text_width = longest * (GLYPH_W + 1) * scale;
        let width = image_width + PAD + BAR_WIDTH + PAD + text_width + PAD;
        let height = image_height.max(4 * GLYPH_H * scale);
        let mut bytes = Vec::with_capacity(3 * (width * height) as usize);
        for _ in 0..width * height {
            bytes.extend_from_slice(&MARGIN);
        }
        Canvas {
            width,
            height,
            bytes,
            labels: labels.clone(),
            scale,
        }
    }

    fn put(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = 3 * (y * self.width + x) as usize;
            self.bytes[i..i + 3].copy_from_slice(&c);
        }
    }

    /// The bar (top = the maximum) right of the image, with labels at its
    /// top, middle and bottom.
    fn scale_bar(&mut self, lut: &[u8], image_width: u32) {
        let x0 = image_width + PAD;
        let glyph_h = GLYPH_H * self.scale;
        let (top, bottom) = (glyph_h / 2, self.height - 1 - glyph_h / 2);
        for y in top..=bottom {
            let t = f64::from(bottom - y) / f64::from((bottom - top).max(1));
            for x in x0..x0 + BAR_WIDTH {
                self.put(x, y, magma(lut, t));
            }
        }
        let text_x = x0 + BAR_WIDTH + PAD;
        let rows = [top, (top + bottom) / 2, bottom];
        for (label, row) in self.labels.clone().iter().zip(rows) {
            self.text(text_x, row.saturating_sub(glyph_h / 2), label);
        }
    }

    fn text(&mut self, x: u32, y: u32, s: &str) {
        let s_ = self.scale;
        for (k, ch) in s.chars().enumerate() {
            let bits = glyph(ch);
            let gx = x + k as u32 * (GLYPH_W + 1) * s_;
            for row in 0..GLYPH_H {
                for col in 0..GLYPH_W {
                    if bits[row as usize] >> (GLYPH_W - 1 - col) & 1 == 1 {
                        self.block(gx + col * s_, y + row * s_);
                    }
                }
            }
        }
    }

    fn block(&mut self, x: u32, y: u32) {
        for dy in 0..self.scale {
            for dx in 0..self.scale {
                self.put(x + dx, y + dy, INK);
            }
        }
    }

    /// The canvas as a film whose PNG encoding gives back these bytes.
    fn film(&self) -> Film {
        let mut film = Film::new(self.width, self.height);
        for (dst, &b) in film.rgb.iter_mut().zip(&self.bytes) {
            *dst = f32::from(b) / 255.0;
        }
        film
    }
}

const GLYPH_W: u32 = 3;
const GLYPH_H: u32 = 5;

/// A 3x5 bitmap glyph for the characters numbers are printed with; rows top
/// to bottom, the leftmost column in bit 2.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        '+' => [0, 2, 7, 2, 0],
        'e' => [0, 7, 7, 4, 7],
        'i' => [2, 0, 2, 2, 2],
        'n' => [0, 6, 5, 5, 5],
        'f' => [3, 4, 6, 4, 4],
        _ => [0; 5],
    }
}
