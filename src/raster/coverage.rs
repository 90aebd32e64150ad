//! Which triangle each pixel centre sees: vertex transform, clipping against
//! the near and far planes, exact edge functions with the top-left rule, and
//! the depth test.
//!
//! The depth buffer holds, per pixel, one `u64` key: the quantised depth in
//! the high bits and the triangle index in the low bits. A fragment keeps the
//! smaller key (`fetch_min`), so each pixel ends with the nearest covering
//! triangle, ties going to the lowest index: the minimum does not depend on
//! the order fragments arrive in, so the image is the same on any number of
//! threads without binning.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use glam::{DMat4, DVec4};
use rayon::prelude::*;

use super::clipping::clip_to_slab;
use super::mesh::IndexedMesh;
use super::predicates::{det3, orient2d};
use super::scan::{pixel_span, ScreenTriangle, SMALL};
use crate::camera::Camera;

/// The key of a pixel no triangle covers.
pub(crate) const EMPTY: u64 = u64::MAX;

/// Triangles per parallel work item: large enough to amortise scheduling,
/// small enough to balance two threads on a mesh whose cost is uneven.
const CHUNK: usize = 4096;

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

/// Where fragments go: a pixel index and the fragment's key.
pub(crate) trait Sink: Sync {
    /// Receives one fragment.
    fn put(&self, pixel: usize, key: u64);
}

/// The depth test: keep the smallest key.
pub(crate) struct DepthBuffer(pub Vec<AtomicU64>);

impl Sink for DepthBuffer {
    #[inline]
    fn put(&self, pixel: usize, key: u64) {
        let slot = &self.0[pixel];
        // A plain load rejects most hidden fragments without a locked op.
        if key < slot.load(Ordering::Relaxed) {
            slot.fetch_min(key, Ordering::Relaxed);
        }
    }
}

/// Counts fragments per pixel (no depth test): the fill rule's witness.
pub(crate) struct Counter(pub Vec<AtomicU32>);

impl Sink for Counter {
    fn put(&self, pixel: usize, _key: u64) {
        self.0[pixel].fetch_add(1, Ordering::Relaxed);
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

impl Coverage<'_> {
    /// Rasterizes every triangle into `sink`; `facing[t]` is set to 1 for a
    /// front-facing triangle `t` that produced a fragment, 0 otherwise.
    pub fn run(&self, sink: &impl Sink, facing: &mut [u8]) -> CoverageStats {
        facing
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, out)| {
                let mut stats = CoverageStats::default();
                for (k, f) in out.iter_mut().enumerate() {
                    *f = self.triangle(c * CHUNK + k, sink, &mut stats);
                }
                stats
            })
            .reduce(CoverageStats::default, |a, b| a + b)
    }

    /// One triangle: trivial rejection, clipping if it crosses the near or
    /// far plane, then its pixels. Returns 1 if it is front-facing and drew.
    fn triangle(&self, t: usize, sink: &impl Sink, stats: &mut CoverageStats) -> u8 {
        let idx = self.mesh.tris[t];
        let v = idx.map(|i| &self.verts[i as usize]);
        if v[0].code & v[1].code & v[2].code != 0 {
            return 0;
        }
        let id = t as u32;
        let before = stats.fragments;
        let front = if (v[0].code | v[1].code | v[2].code) & (NEAR | FAR) == 0 {
            let s = v.map(|v| v.s);
            let iw = v.map(|v| v.inv_w);
            self.raster(s, iw, None, id, sink, stats)
        } else {
            stats.clipped += 1;
            self.clipped(idx, id, sink, stats)
        };
        if stats.fragments > before {
            stats.drawn += 1;
        }
        front.unwrap_or(false) as u8
    }

    /// A triangle crossing the near or far plane: its part between them, a
    /// convex polygon whose vertices all have w > 0 (so nothing wraps
    /// around through infinity), drawn as a fan.
    fn clipped(
        &self,
        idx: [u32; 3],
        id: u32,
        sink: &impl Sink,
        stats: &mut CoverageStats,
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
                sink,
                stats,
            );
        }
        Some(front)
    }

    /// The pixels of one screen triangle: centres inside all three edges,
    /// or on an edge the top-left rule gives it. Returns whether it is
    /// front-facing (counter-clockwise in NDC), `None` if degenerate, off
    /// screen, or (for a piece of a clipped triangle) not of the winding
    /// `want` its triangle has.
    fn raster(
        &self,
        mut s: [[f64; 2]; 3],
        mut iw: [f64; 3],
        want: Option<bool>,
        id: u32,
        sink: &impl Sink,
        stats: &mut CoverageStats,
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
        let tri = ScreenTriangle::new(s, iw);
        let mut put = |x: u32, y: u32, inv_w: f64| {
            sink.put(
                y as usize * w as usize + x as usize,
                depth_key(inv_w, id, self.id_bits),
            );
            stats.fragments += 1;
        };
        if (x1 - x0 + 1) * (y1 - y0 + 1) <= SMALL {
            tri.each_pixel([x0, x1], [y0, y1], &mut put);
        } else {
            tri.each_span([x0, x1], [y0, y1], &mut put);
        }
        Some(front)
    }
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
