//! Which triangle each pixel centre sees: vertex transform, clipping against
//! the near and far planes, exact edge functions with the top-left rule, and
//! the depth test.
//!
//! The depth buffer holds, per pixel, one `u64` key: the quantised depth in
//! the high bits and the triangle index in the low bits. A fragment keeps the
//! smaller key, so each pixel ends with the nearest covering triangle, ties
//! going to the lowest index: the minimum does not depend on the order
//! fragments arrive in, so the image is the same on any number of threads.
//!
//! The image is cut into bands of [`BAND`] rows. Triangles are first binned
//! by the bands their pixels can lie in, then each band is a task that
//! draws its triangles' rows within it into its own part of the buffer:
//! plain loads and stores, no atomic operation per fragment.

use std::sync::atomic::{AtomicU8, Ordering};

use glam::{DMat4, DVec4};
use rayon::prelude::*;

use super::clipping::clip_to_slab;
use super::mesh::IndexedMesh;
use super::predicates::{det3, orient2d};
use super::scan::{pixel_span, DepthPlane, Fragments, ScreenTriangle, SMALL};
use crate::camera::Camera;

/// The key of a pixel no triangle covers.
pub(crate) const EMPTY: u64 = u64::MAX;

/// Triangles per parallel work item of the binning: large enough to
/// amortise scheduling, small enough to balance two threads.
const CHUNK: usize = 4096;

/// Image rows per band: a band's keys, colours and coverage (16 rows of a
/// 1024-pixel image: 448 KiB) stay in a core's cache while it is drawn and
/// shaded.
pub(crate) const BAND: usize = 16;

/// Bits of a triangle's `facing` entry: front-facing, and drew a fragment.
pub(crate) const FRONT: u8 = 1;
/// See [`FRONT`].
pub(crate) const DREW: u8 = 2;

/// Outcode bits: outside the plane `x = -w`, `x = w`, `y = -w`, `y = w`,
/// and in front of the near or beyond the far plane.
const LEFT: u8 = 1;
const RIGHT: u8 = 2;
const BOTTOM: u8 = 4;
const TOP: u8 = 8;
const NEAR: u8 = 16;
const FAR: u8 = 32;

/// What the coverage pass reads of a vertex after the view and projection
/// matrices, kept small (its clip-space x, y, w are in a separate array,
/// read only for clipped triangles and for shading).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ClipVertex {
    /// Image position in pixels (x right, y down); valid when w > 0.
    pub s: [f64; 2],
    /// `1 / w`, interpolated linearly on screen for the depth test.
    pub inv_w: f64,
    /// Outcode bits.
    code: u8,
}

/// What the coverage pass needs to know about the frame.
pub(crate) struct Viewport {
    /// `projection * view`.
    pub matrix: DMat4,
    /// Image size in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Near and far view depths.
    pub near: f64,
    /// Far view depth.
    pub far: f64,
}

impl Viewport {
    /// The camera's view and projection (gluLookAt, gluPerspective).
    pub fn new(camera: &Camera) -> Viewport {
        Viewport {
            matrix: camera.projection_matrix() * camera.view_matrix(),
            width: camera.width,
            height: camera.height,
            near: camera.near,
            far: camera.far,
        }
    }

    /// The vertex of world point `p`, and its clip-space x, y, w.
    fn vertex(&self, p: glam::DVec3) -> (ClipVertex, [f64; 3]) {
        let c: DVec4 = self.matrix * p.extend(1.0);
        let (x, y, w) = (c.x, c.y, c.w);
        let mut code = 0;
        code |= if x < -w { LEFT } else { 0 };
        code |= if x > w { RIGHT } else { 0 };
        code |= if y < -w { BOTTOM } else { 0 };
        code |= if y > w { TOP } else { 0 };
        // Clipping on the view depth w itself (the planes z = -w and z = w
        // of clip space) keeps the test exactly the ray caster's t range.
        // A NaN w (a vertex beyond f64) counts as outside both, so its
        // triangles go through the clipper, which drops what is not finite.
        code |= if w < self.near || w.is_nan() { NEAR } else { 0 };
        code |= if w > self.far || w.is_nan() { FAR } else { 0 };
        let mut v = ClipVertex {
            code,
            ..ClipVertex::default()
        };
        if w > 0.0 {
            v.s = self.screen([x, y, w]);
            v.inv_w = 1.0 / w;
        }
        (v, [x, y, w])
    }

    /// Clip (x, y, w) with w > 0 to image pixels: the inverse of the ray
    /// caster's `NDC x = 2 px / width - 1`, `y = 1 - 2 py / height`.
    fn screen(&self, [x, y, w]: [f64; 3]) -> [f64; 2] {
        [
            (x / w + 1.0) * (self.width as f64 * 0.5),
            (1.0 - y / w) * (self.height as f64 * 0.5),
        ]
    }

    /// Every vertex of `mesh`, transformed in parallel into `out` and its
    /// clip coordinates into `clip`.
    pub fn transform_into(
        &self,
        mesh: &IndexedMesh,
        out: &mut Vec<ClipVertex>,
        clip: &mut Vec<[f64; 3]>,
    ) {
        out.resize(mesh.positions.len(), ClipVertex::default());
        clip.resize(mesh.positions.len(), [0.0; 3]);
        out.par_iter_mut()
            .zip(clip.par_iter_mut())
            .zip(&mesh.positions)
            .with_min_len(4096)
            .for_each(|((o, c), &p)| (*o, *c) = self.vertex(p));
    }
}

/// Counts from the coverage pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct CoverageStats {
    /// Triangles that produced at least one fragment.
    pub drawn: u64,
    /// Triangles that crossed the near or far plane.
    pub clipped: u64,
    /// Pixel centres found inside a triangle (before the depth test).
    pub fragments: u64,
}

impl std::ops::Add for CoverageStats {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        CoverageStats {
            drawn: self.drawn + o.drawn,
            clipped: self.clipped + o.clipped,
            fragments: self.fragments + o.fragments,
        }
    }
}

/// What a buffer slot does with a fragment's key.
pub(crate) trait Sink: Send {
    /// Receives one fragment into its pixel's slot.
    fn put(&mut self, key: u64);
}

/// The depth test: keep the smallest key.
impl Sink for u64 {
    #[inline(always)]
    fn put(&mut self, key: u64) {
        // A select, not a branch: the runs of `put_run` vectorise.
        *self = key.min(*self);
    }
}

/// Counts fragments per pixel (no depth test): the fill rule's witness.
impl Sink for u32 {
    #[inline(always)]
    fn put(&mut self, _key: u64) {
        *self += 1;
    }
}

/// The coverage pass over all triangles of a frame.
pub(crate) struct Coverage<'a> {
    /// The frame.
    pub view: &'a Viewport,
    /// The mesh.
    pub mesh: &'a IndexedMesh,
    /// Its transformed vertices.
    pub verts: &'a [ClipVertex],
    /// Their clip-space x, y, w.
    pub clip: &'a [[f64; 3]],
    /// Low bits of a key that hold the triangle index.
    pub id_bits: u32,
}

/// Bits needed so that every triangle index is below `2^bits - 1` (the
/// all-ones pattern stays free for [`EMPTY`]).
pub(crate) fn id_bits(triangles: usize) -> u32 {
    (64 - (triangles as u64).leading_zeros()).max(1)
}

/// The key of a fragment at `1 / w = inv_w` of triangle `id`: nearer
/// (larger `inv_w`) is smaller. The positive f64 bits of `inv_w` are
/// monotonic; their top `64 - id_bits` bits are kept.
#[inline]
pub(crate) fn depth_key(inv_w: f64, id: u32, id_bits: u32) -> u64 {
    let bits = inv_w.to_bits() & (i64::MAX as u64);
    let far_first = (i64::MAX as u64) - bits;
    ((far_first >> (id_bits - 1)) << id_bits) | id as u64
}

/// The triangles of each band, by chunks of triangles.
pub(crate) struct Bins {
    chunks: Vec<ChunkBins>,
    /// Triangles that cross the near or far plane.
    clipped: u64,
}

/// The triangles of one chunk of [`CHUNK`] by band: `list[start[b]..start[b
/// + 1]]` for band `b`, in triangle order.
struct ChunkBins {
    start: Vec<u32>,
    list: Vec<u32>,
}

impl Coverage<'_> {
    /// Rasterizes every triangle into `buffer` (one slot per pixel,
    /// row-major); `facing[t]` gets [`FRONT`] for a front-facing triangle
    /// `t` and [`DREW`] if it produced a fragment (it must be 0 before).
    pub fn run<S: Sink>(&self, buffer: &mut [S], facing: &[AtomicU8]) -> CoverageStats {
        let bins = self.bin();
        let rows = BAND * (self.view.width as usize).max(1);
        let stats = buffer
            .par_chunks_mut(rows)
            .enumerate()
            .map(|(b, slots)| self.band(&bins, b, slots, facing))
            .reduce(CoverageStats::default, |a, b| a + b);
        self.finish(&bins, stats, facing)
    }

    /// The totals of a frame whose bands gave `stats`: `drawn` counted
    /// from `facing`, `clipped` from the binning.
    pub fn finish(&self, bins: &Bins, stats: CoverageStats, facing: &[AtomicU8]) -> CoverageStats {
        let drawn = facing
            .par_iter()
            .with_min_len(1 << 14)
            .filter(|f| f.load(Ordering::Relaxed) & DREW != 0)
            .count() as u64;
        CoverageStats {
            drawn,
            clipped: bins.clipped,
            ..stats
        }
    }

    /// Rasterizes band `b`'s triangles (binned in `bins`) into `slots`, the
    /// band's slots; marks `facing` as [`Coverage::run`] says. The counts
    /// have this band's fragments.
    #[inline(always)]
    pub fn band<S: Sink>(
        &self,
        bins: &Bins,
        b: usize,
        slots: &mut [S],
        facing: &[AtomicU8],
    ) -> CoverageStats {
        let w = (self.view.width as usize).max(1);
        let mut stats = CoverageStats::default();
        let band = Band {
            first_row: (b * BAND) as u32,
            last_row: (b * BAND + slots.len() / w) as u32 - 1,
            first: b * BAND * w,
        };
        let mut out = BandOut {
            slots,
            stats: &mut stats,
        };
        let mine = bins
            .chunks
            .iter()
            .flat_map(|c| &c.list[c.start[b] as usize..c.start[b + 1] as usize]);
        for &t in mine {
            let before = out.stats.fragments;
            let front = self.triangle(t as usize, &band, &mut out);
            let drew = if out.stats.fragments > before {
                DREW
            } else {
                0
            };
            let bits = drew | if front { FRONT } else { 0 };
            if bits != 0 {
                facing[t as usize].fetch_or(bits, Ordering::Relaxed);
            }
        }
        stats
    }

    /// The bands each triangle's pixels can lie in, as lists per band for
    /// each chunk of triangles, and the number of triangles that cross the
    /// near or far plane.
    pub fn bin(&self) -> Bins {
        let n = self.mesh.tris.len();
        let bands = (self.view.height as usize).div_ceil(BAND);
        let chunks: Vec<(ChunkBins, u64)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut clipped = 0;
                let tris = c * CHUNK..(c * CHUNK + CHUNK).min(n);
                let ranges: Vec<[u32; 2]> = tris
                    .clone()
                    .map(|t| {
                        let (rows, clip) = self.rows(t);
                        clipped += clip as u64;
                        rows.map_or([1, 0], |[y0, y1]| [y0 / BAND as u32, y1 / BAND as u32])
                    })
                    .collect();
                // A counting sort by band.
                let mut start = vec![0u32; bands + 1];
                for r in &ranges {
                    for b in r[0]..=r[1].min(bands as u32 - 1) {
                        start[b as usize + 1] += 1;
                    }
                }
                for b in 0..bands {
                    start[b + 1] += start[b];
                }
                let mut at = start.clone();
                let mut list = vec![0u32; start[bands] as usize];
                for (t, r) in tris.zip(&ranges) {
                    for b in r[0]..=r[1].min(bands as u32 - 1) {
                        list[at[b as usize] as usize] = t as u32;
                        at[b as usize] += 1;
                    }
                }
                (ChunkBins { start, list }, clipped)
            })
            .collect();
        Bins {
            clipped: chunks.iter().map(|c| c.1).sum(),
            chunks: chunks.into_iter().map(|c| c.0).collect(),
        }
    }

    /// The rows triangle `t` can cover (`None`: none), and whether it
    /// crosses the near or far plane.
    fn rows(&self, t: usize) -> (Option<[u32; 2]>, bool) {
        let idx = self.mesh.tris[t];
        let v = idx.map(|i| &self.verts[i as usize]);
        if v[0].code & v[1].code & v[2].code != 0 {
            return (None, false);
        }
        let h = self.view.height;
        if (v[0].code | v[1].code | v[2].code) & (NEAR | FAR) == 0 {
            return (pixel_span(v[0].s[1], v[1].s[1], v[2].s[1], h), false);
        }
        let xyw = idx.map(|i| self.clip[i as usize]);
        let poly = clip_to_slab(idx, xyw, self.view.near, self.view.far);
        let ys = poly.pts[..poly.len].iter().map(|&p| self.view.screen(p)[1]);
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        });
        let rows = if poly.len < 3 {
            None
        } else {
            pixel_span(lo, hi, hi, h)
        };
        (rows, true)
    }

    /// Triangle `t`'s pixels in `band`: clipping if it crosses the near or
    /// far plane, then its pixels. Returns whether it is front-facing.
    #[inline(always)]
    fn triangle<S: Sink>(&self, t: usize, band: &Band, out: &mut BandOut<S>) -> bool {
        let idx = self.mesh.tris[t];
        let v = idx.map(|i| &self.verts[i as usize]);
        let id = t as u32;
        let front = if (v[0].code | v[1].code | v[2].code) & (NEAR | FAR) == 0 {
            let s = v.map(|v| v.s);
            let iw = v.map(|v| v.inv_w);
            self.raster(s, iw, None, id, band, out)
        } else {
            self.clipped(idx, id, band, out)
        };
        front.unwrap_or(false)
    }

    /// A triangle crossing the near or far plane: its part between them, a
    /// convex polygon whose vertices all have w > 0 (so nothing wraps
    /// around through infinity), drawn as a fan.
    fn clipped<S: Sink>(
        &self,
        idx: [u32; 3],
        id: u32,
        band: &Band,
        out: &mut BandOut<S>,
    ) -> Option<bool> {
        let xyw = idx.map(|i| self.clip[i as usize]);
        let poly = clip_to_slab(idx, xyw, self.view.near, self.view.far);
        if poly.len < 3 {
            return None;
        }
        // Front and back are one decision per triangle: the sign of the
        // clip-space determinant, which is the winding on screen of the
        // visible part whatever the signs of w.
        let front = det3(xyw) > 0.0;
        let pts = &poly.pts[..poly.len];
        let s: Vec<[f64; 2]> = pts.iter().map(|&p| self.view.screen(p)).collect();
        let iw: Vec<f64> = pts.iter().map(|p| 1.0 / p[2]).collect();
        for k in 1..poly.len - 1 {
            self.raster(
                [s[0], s[k], s[k + 1]],
                [iw[0], iw[k], iw[k + 1]],
                Some(front),
                id,
                band,
                out,
            );
        }
        Some(front)
    }

    /// The pixels of one screen triangle in `band`: centres inside all
    /// three edges, or on an edge the top-left rule gives it. Returns
    /// whether it is front-facing (counter-clockwise in NDC), `None` if
    /// degenerate, off screen, or (for a piece of a clipped triangle) not
    /// of the winding `want` its triangle has.
    #[inline(always)]
    fn raster<S: Sink>(
        &self,
        mut s: [[f64; 2]; 3],
        mut iw: [f64; 3],
        want: Option<bool>,
        id: u32,
        band: &Band,
        out: &mut BandOut<S>,
    ) -> Option<bool> {
        let (w, h) = (self.view.width, self.view.height);
        let [x0, x1] = pixel_span(s[0][0], s[1][0], s[2][0], w)?;
        let [y0, y1] = pixel_span(s[0][1], s[1][1], s[2][1], h)?;
        let orient = orient2d(s[0], s[1], s[2]);
        // Degenerate, or beyond f64 (a vertex whose projection overflowed):
        // nothing to draw, and nothing a NaN could wrongly cover.
        if orient == 0.0 || !orient.is_finite() {
            return None;
        }
        // Image y points down, so a triangle counter-clockwise in NDC has a
        // negative orientation here.
        let front = orient < 0.0;
        if want.is_some_and(|f| f != front) {
            return None;
        }
        if front {
            s.swap(1, 2);
            iw.swap(1, 2);
        }
        // The walk is chosen by the whole box (the two walks interpolate
        // depth differently), then cut to the band.
        let small = (x1 - x0 + 1) * (y1 - y0 + 1) <= SMALL;
        let (y0, y1) = (y0.max(band.first_row), y1.min(band.last_row));
        if y0 > y1 {
            return Some(front);
        }
        let tri = ScreenTriangle::new(s, iw);
        let mut frags = BandFragments {
            slots: &mut *out.slots,
            fragments: &mut out.stats.fragments,
            width: w as usize,
            first: band.first,
            id,
            id_bits: self.id_bits,
        };
        if small {
            tri.each_pixel([x0, x1], [y0, y1], &mut frags);
        } else {
            tri.each_span([x0, x1], [y0, y1], &mut frags);
        }
        Some(front)
    }
}

/// A triangle's fragments into a band's slots.
struct BandFragments<'s, S> {
    slots: &'s mut [S],
    fragments: &'s mut u64,
    width: usize,
    first: usize,
    id: u32,
    id_bits: u32,
}

impl<S: Sink> Fragments for BandFragments<'_, S> {
    #[inline(always)]
    fn put(&mut self, x: u32, y: u32, inv_w: f64) {
        let i = y as usize * self.width + x as usize - self.first;
        self.slots[i].put(depth_key(inv_w, self.id, self.id_bits));
        *self.fragments += 1;
    }

    #[inline(always)]
    fn put_run(&mut self, y: u32, x0: u32, x1: u32, depth: &DepthPlane) {
        let row = y as usize * self.width - self.first;
        let py = y as f64 + 0.5;
        let (id, bits) = (self.id, self.id_bits);
        for (x, slot) in (x0..).zip(&mut self.slots[row + x0 as usize..=row + x1 as usize]) {
            slot.put(depth_key(depth.at(x as f64 + 0.5, py), id, bits));
        }
        *self.fragments += (x1 - x0 + 1) as u64;
    }
}

/// The rows of one band and the index of its first pixel.
struct Band {
    first_row: u32,
    last_row: u32,
    first: usize,
}

/// A band's slots and counts.
struct BandOut<'a, 's, S> {
    slots: &'s mut [S],
    stats: &'a mut CoverageStats,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_order_by_depth_then_index() {
        let bits = id_bits(1000);
        assert!(depth_key(0.5, 999, bits) < depth_key(0.25, 0, bits));
        assert!(depth_key(0.5, 3, bits) < depth_key(0.5, 4, bits));
        assert!(depth_key(1e-300, 999, bits) < EMPTY);
    }
}
