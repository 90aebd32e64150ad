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

use super::mesh::IndexedMesh;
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

/// Bounding boxes of at most this many pixel centres are tested pixel by
/// pixel; larger triangles are walked in spans.
const SMALL: u32 = 16;

/// A screen triangle whose inside is where [`orient2d`] is positive on all
/// three edges, with 1/w at the vertices.
struct ScreenTriangle {
    edges: [([f64; 2], [f64; 2]); 3],
    iw: [f64; 3],
    s: [[f64; 2]; 3],
}

impl ScreenTriangle {
    fn new(s: [[f64; 2]; 3], iw: [f64; 3]) -> Self {
        let edges = [(s[1], s[2]), (s[2], s[0]), (s[0], s[1])];
        ScreenTriangle { edges, iw, s }
    }

    /// Every covered centre of the box, each tested exactly; the depth is
    /// the barycentric blend of the vertices' 1/w.
    fn each_pixel(&self, xs: [u32; 2], ys: [u32; 2], put: &mut impl FnMut(u32, u32, f64)) {
        let iw = self.iw;
        for y in ys[0]..ys[1] + 1 {
            for x in xs[0]..xs[1] + 1 {
                let p = [x as f64 + 0.5, y as f64 + 0.5];
                if let Some(e) = inside(&self.edges, p) {
                    let inv_w = (e[0] * iw[0] + e[1] * iw[1] + e[2] * iw[2]) / (e[0] + e[1] + e[2]);
                    put(x, y, inv_w);
                }
            }
        }
    }

    /// Row by row: where each edge crosses the row is computed once; centres
    /// farther than a safe margin inside all edges are covered without a
    /// test, those near a crossing get the exact per-pixel test, so the
    /// result is the same as [`Self::each_pixel`]'s. The depth is the plane
    /// of 1/w over the screen, clamped to the vertices' range.
    fn each_span(&self, xs: [u32; 2], ys: [u32; 2], put: &mut impl FnMut(u32, u32, f64)) {
        let s = self.s;
        let scale = s.iter().flatten().fold(1.0f64, |m, c| m.max(c.abs()));
        // Crossings are computed to a few ulps of `scale`; 1e-9 is millions
        // of ulps, and costs only an exact test for centres that close.
        let margin = 1e-9 * scale;
        let depth = DepthPlane::new(s, self.iw);
        for y in ys[0]..ys[1] + 1 {
            let py = y as f64 + 0.5;
            let Some(span) = self.row_span(py, margin) else {
                continue;
            };
            let lo = fast_ceil((span.maybe[0] - 0.5).max(xs[0] as f64)) as u32;
            let hi = fast_floor((span.maybe[1] - 0.5).min(xs[1] as f64));
            if hi < lo as f64 {
                continue;
            }
            for x in lo..hi as u32 + 1 {
                let px = x as f64 + 0.5;
                let sure = px > span.sure[0] && px < span.sure[1];
                if sure || inside(&self.edges, [px, py]).is_some() {
                    put(x, y, depth.at(px, py));
                }
            }
        }
    }

    /// The interval of x on row `py` inside all edges, widened (`maybe`) and
    /// narrowed (`sure`) by `margin`; `None` if a horizontal edge excludes
    /// the whole row.
    #[inline]
    fn row_span(&self, py: f64, margin: f64) -> Option<RowSpan> {
        let mut span = RowSpan {
            sure: [f64::NEG_INFINITY, f64::INFINITY],
            maybe: [f64::NEG_INFINITY, f64::INFINITY],
        };
        for &(a, b) in &self.edges {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            if dy == 0.0 {
                // E = dx (py - ay) on the whole row; its sign is exact.
                let e = dx * (py - a[1]);
                if !(e > 0.0 || (e == 0.0 && top_left(a, b))) {
                    return None;
                }
                continue;
            }
            // E = dx (py - ay) - dy (px - ax) is zero at px = xc.
            let xc = a[0] + (py - a[1]) * (dx / dy);
            if dy > 0.0 {
                span.sure[1] = span.sure[1].min(xc - margin);
                span.maybe[1] = span.maybe[1].min(xc + margin);
            } else {
                span.sure[0] = span.sure[0].max(xc + margin);
                span.maybe[0] = span.maybe[0].max(xc - margin);
            }
        }
        Some(span)
    }
}

/// Where a row is certainly and possibly inside a triangle.
struct RowSpan {
    sure: [f64; 2],
    maybe: [f64; 2],
}

/// 1/w as an affine function of the image position.
struct DepthPlane {
    origin: [f64; 2],
    base: f64,
    grad: [f64; 2],
    range: [f64; 2],
}

impl DepthPlane {
    fn new(s: [[f64; 2]; 3], iw: [f64; 3]) -> Self {
        let e1 = [s[1][0] - s[0][0], s[1][1] - s[0][1]];
        let e2 = [s[2][0] - s[0][0], s[2][1] - s[0][1]];
        let (d1, d2) = (iw[1] - iw[0], iw[2] - iw[0]);
        let det = e1[0] * e2[1] - e1[1] * e2[0];
        DepthPlane {
            origin: s[0],
            base: iw[0],
            grad: [
                (d1 * e2[1] - d2 * e1[1]) / det,
                (e1[0] * d2 - e2[0] * d1) / det,
            ],
            range: [iw[0].min(iw[1]).min(iw[2]), iw[0].max(iw[1]).max(iw[2])],
        }
    }

    #[inline(always)]
    fn at(&self, px: f64, py: f64) -> f64 {
        let v =
            self.base + (px - self.origin[0]) * self.grad[0] + (py - self.origin[1]) * self.grad[1];
        // A sliver's gradient is ill-conditioned; the true value is a blend.
        v.max(self.range[0]).min(self.range[1])
    }
}

/// `ceil` for |x| < 2^52 without a libm call (baseline x86-64 has no
/// rounding instruction); NaN gives 0.
#[inline(always)]
fn fast_ceil(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t < x {
        t + 1.0
    } else {
        t
    }
}

/// `floor` for |x| < 2^52, as [`fast_ceil`].
#[inline(always)]
fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// The edge functions at `p` if `p` is covered, else `None`.
#[inline(always)]
fn inside(edges: &[([f64; 2], [f64; 2]); 3], p: [f64; 2]) -> Option<[f64; 3]> {
    let mut e = [0.0; 3];
    for k in 0..3 {
        e[k] = orient2d(edges[k].0, edges[k].1, p);
        // Ownership matters only exactly on the edge: decided there.
        if !(e[k] > 0.0 || (e[k] == 0.0 && top_left(edges[k].0, edges[k].1))) {
            return None;
        }
    }
    Some(e)
}

/// The pixel indices whose centres `i + 0.5` lie in [min, max] of the three
/// coordinates, clamped to [0, size - 1]; `None` if there are none.
#[inline(always)]
fn pixel_span(a: f64, b: f64, c: f64, size: u32) -> Option<[u32; 2]> {
    // Clamped first, so the conversions are exact truncations; rounded
    // with comparisons, not branches: for tiny triangles they are coin
    // flips the branch predictor would lose.
    let lo_f = (a.min(b).min(c) - 0.5).max(0.0).min(size as f64);
    let hi_f = (a.max(b).max(c) - 0.5).min(size as f64 - 1.0).max(-1.0);
    let lo = lo_f as i64 + ((lo_f as i64 as f64) < lo_f) as i64;
    let hi = hi_f as i64 - ((hi_f as i64 as f64) > hi_f) as i64;
    (lo <= hi).then_some([lo as u32, hi as u32])
}

/// The top-left rule for an edge `a -> b` of a triangle whose inside is
/// where [`orient2d`] is positive (image coordinates, y down): a point on
/// the edge belongs to the triangle when the edge is a left edge (going up
/// the image) or a top edge (horizontal, inside below it). Of the two
/// triangles sharing an edge, exactly one owns it.
pub(crate) fn top_left(a: [f64; 2], b: [f64; 2]) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    dy < 0.0 || (dy == 0.0 && dx > 0.0)
}

/// Shewchuk's error bound for the first stage of orient2d.
const CCW_ERRBOUND_A: f64 = 3.330_669_073_875_471_6e-16;

/// `(b - a) x (p - a)` with an exact sign (Shewchuk's adaptive predicate):
/// positive when `p` is to the left of `a -> b` in a y-up frame. The fast
/// path decides all but points within rounding of the line.
#[inline(always)]
pub(crate) fn orient2d(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let l = (a[0] - p[0]) * (b[1] - p[1]);
    let r = (a[1] - p[1]) * (b[0] - p[0]);
    let det = l - r;
    if det.abs() > CCW_ERRBOUND_A * (l.abs() + r.abs()) {
        det
    } else {
        orient2d_exact(a, b, p)
    }
}

#[cold]
#[inline(never)]
fn orient2d_exact(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let c = |q: [f64; 2]| robust::Coord { x: q[0], y: q[1] };
    robust::orient2d(c(a), c(b), c(p))
}

/// `det [v0; v1; v2]` of clip-space (x, y, w) rows.
fn det3(v: [[f64; 3]; 3]) -> f64 {
    let [a, b, c] = v;
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0])
}

/// A convex polygon of at most 9 clip-space (x, y, w) points.
pub(crate) struct Polygon {
    /// The points, in the triangle's winding.
    pub pts: [[f64; 3]; 9],
    /// How many are used.
    pub len: usize,
}

impl Polygon {
    fn push(&mut self, p: [f64; 3]) {
        self.pts[self.len] = p;
        self.len += 1;
    }
}

/// The part of triangle `v` (mesh vertex indices `idx`) with view depth w in
/// [near, far]: its vertices in the slab and the points where its edges
/// cross the planes, in boundary order. The planes are parallel, so no
/// other vertex can arise. Each crossing is computed from the edge's
/// lower-indexed vertex, so neighbours sharing the edge get the same point.
pub(crate) fn clip_to_slab(idx: [u32; 3], v: [[f64; 3]; 3], near: f64, far: f64) -> Polygon {
    let mut poly = Polygon {
        pts: [[0.0; 3]; 9],
        len: 0,
    };
    let inside = |p: &[f64; 3]| p[2] >= near && p[2] <= far;
    for k in 0..3 {
        let (a, b) = (k, (k + 1) % 3);
        if inside(&v[a]) {
            poly.push(v[a]);
        }
        // The planes in the order the edge meets them going from a to b.
        let planes = if v[a][2] <= v[b][2] {
            [near, far]
        } else {
            [far, near]
        };
        for plane in planes {
            if (v[a][2] < plane) != (v[b][2] < plane) {
                let (lo, hi) = if idx[a] <= idx[b] { (a, b) } else { (b, a) };
                poly.push(crossing(v[lo], v[hi], plane));
            }
        }
    }
    poly
}

/// The point of segment `a b` (clip space) at view depth `plane`; the two
/// ends straddle it.
fn crossing(a: [f64; 3], b: [f64; 3], plane: f64) -> [f64; 3] {
    let t = (plane - a[2]) / (b[2] - a[2]);
    let mut p = [0.0; 3];
    for i in 0..2 {
        p[i] = a[i] + t * (b[i] - a[i]);
    }
    // Exactly on the plane: no rounding can put it behind the eye.
    p[2] = plane;
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_edge_belongs_to_exactly_one_side() {
        // Every direction, both orientations of the shared edge.
        for (a, b) in [
            ([0.0, 0.0], [1.0, 0.0]),
            ([0.0, 0.0], [0.0, 1.0]),
            ([0.0, 0.0], [1.0, 1.0]),
            ([0.0, 0.0], [-1.0, 2.0]),
        ] {
            assert_ne!(top_left(a, b), top_left(b, a));
        }
    }

    #[test]
    fn orient2d_is_exact_near_the_line() {
        let a = [0.5, 0.5];
        let b = [12.0, 12.0];
        // Points within rounding of the line y = x.
        for k in 0..100 {
            let x = 0.5 + k as f64 * 0.1;
            let p = [x, x];
            assert_eq!(orient2d(a, b, p), 0.0, "{x}");
            let above = [x, f64::from_bits(x.to_bits() + 1)];
            assert!(orient2d(a, b, above) > 0.0);
        }
    }

    #[test]
    fn keys_order_by_depth_then_index() {
        let bits = id_bits(1000);
        assert!(depth_key(0.5, 999, bits) < depth_key(0.25, 0, bits));
        assert!(depth_key(0.5, 3, bits) < depth_key(0.5, 4, bits));
        assert!(depth_key(1e-300, 999, bits) < EMPTY);
    }

    #[test]
    fn slab_clip_keeps_the_part_in_front() {
        // One vertex behind the eye, one before near, one inside.
        let v = [[0.0, 0.0, -1.0], [1.0, 0.0, 5.0], [0.0, 1.0, 0.05]];
        let poly = clip_to_slab([0, 1, 2], v, 0.1, 100.0);
        assert_eq!(poly.len, 3);
        assert!(poly.pts[..3].iter().all(|p| p[2] >= 0.1));
        // Crossing both planes on one edge.
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 200.0], [0.0, 1.0, 50.0]];
        let poly = clip_to_slab([0, 1, 2], v, 0.1, 100.0);
        assert_eq!(poly.len, 5);
        assert!(poly.pts[..5].iter().all(|p| p[2] >= 0.1 && p[2] <= 100.0));
    }
}
