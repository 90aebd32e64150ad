//! Shading the pixels the coverage pass kept, by mode, a band of rows at a
//! time while its depth keys are still in cache.
//!
//! Attributes are interpolated with the perspective-correct barycentrics of
//! the pixel centre's ray on the triangle's plane, computed from the clip
//! coordinates of the triangle's own vertices: the same weights the ray
//! caster's hit has, whether or not the triangle was clipped. Lighting is
//! evaluated only where a pixel needs it: per visible triangle (`flat`), per
//! vertex of a visible triangle and side (`gouraud`), or per pixel
//! (`phong`). The first pixel that needs a triangle's or a vertex's colour
//! in a frame computes it ([`Lit`]); pixels are shaded in image order, each
//! band writing its own rows of the film.

use std::array::from_fn;
use std::sync::atomic::{AtomicU32, AtomicU8, Ordering};

use glam::DVec3;

use super::coverage::{Viewport, EMPTY, FRONT};
use super::mesh::Vertex;
use super::{Mode, Rasterizer, LANES};
use crate::film::Repairs;
use crate::lighting::{PointLanes, ShadingPoint};
use crate::real::{Lanes3, V3};

/// One frame's shading.
pub(crate) struct Frame<'a> {
    /// The prepared scene.
    pub r: &'a Rasterizer<'a>,
    /// The frame's camera numbers.
    pub view: &'a Viewport,
    /// Clip-space x, y, w of the vertices.
    pub clip: &'a [[f64; 3]],
    /// Per triangle, its `coverage::FRONT` and `DREW` bits.
    pub facing: &'a [AtomicU8],
    /// Mask of a key's triangle bits.
    pub id_mask: u64,
    /// The background as stored.
    pub bg: [f32; 3],
    /// `flat`: per triangle; `gouraud`: per vertex and side (`2 v + side`).
    pub lit: &'a Lit,
    /// This frame's tag in `lit`.
    pub epoch: u32,
    /// The view vector where a point sits on the eye, which has none
    /// (only a clipped triangle's centroid can): any direction is then as
    /// good as another.
    pub toward_eye: DVec3,
}

/// What shading one band counted.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Shaded {
    /// Covered pixels.
    pub pixels: u64,
    /// Evaluations of the lighting equation this band was the first to
    /// need.
    pub evaluations: u64,
    /// What the stored values needed.
    pub repairs: Repairs,
}

impl std::ops::Add for Shaded {
    type Output = Shaded;
    fn add(mut self, o: Shaded) -> Shaded {
        self.pixels += o.pixels;
        self.evaluations += o.evaluations;
        self.repairs.merge(&o.repairs);
        self
    }
}

impl Frame<'_> {
    /// Shades one band: `keys` (its depth keys, per pixel the key of the
    /// triangle it shows or [`EMPTY`]; all [`EMPTY`] afterwards, for the
    /// next band), into its film rows `rgb` and `alpha`, whose first row is
    /// image row `first_row`. Uncovered pixels get the background.
    #[inline(always)]
    pub fn shade_band(
        &self,
        mode: Mode,
        first_row: usize,
        keys: &mut [u64],
        rgb: &mut [f32],
        alpha: &mut [f32],
    ) -> Shaded {
        let w = self.view.width as usize;
        let mut out = Shaded::default();
        let mut tri = TriangleCache::default();
        // The lit colours of the last triangle: its own (flat) or its
        // vertices' (gouraud).
        let mut lit = (usize::MAX, [[0.0f32; 3]; 3]);
        let bg = Background::new(&self.bg);
        // The pixels before this one are written: shaded, or background.
        let mut written = 0;
        for Run { i, x, row, t, len } in Runs::new(keys, w, self.id_mask) {
            bg.fill(rgb, alpha, written..i);
            written = i + len;
            let y = (first_row + row) as u32;
            let tri = tri.get(self, t);
            if mode != Mode::Phong && lit.0 != t {
                lit = (t, self.lit_colors(mode, tri, &mut out));
            }
            let rgb = &mut rgb[3 * i..3 * (i + len)];
            if mode == Mode::Flat {
                // One colour for the run: stored once, its repairs counted
                // for every pixel (the first NaN is the run's first pixel).
                let mut once = Repairs::default();
                let c = once.store_rgb(lit.1[0].map(f64::from), (x as u32, y));
                once.nan_values *= len as u64;
                once.saturated_values *= len as u64;
                out.repairs.merge(&once);
                for p in rgb.chunks_exact_mut(3) {
                    p.copy_from_slice(&c);
                }
            } else if mode == Mode::Gouraud {
                self.gouraud_run(tri, x, y, &lit.1, rgb, &mut out.repairs);
            } else {
                out.evaluations += len as u64;
                self.phong_run(tri, x, y, rgb, &mut out.repairs);
            }
            alpha[i..i + len].fill(1.0);
            out.pixels += len as u64;
        }
        bg.fill(rgb, alpha, written..alpha.len());
        out
    }

    /// 1 for a back face lit from behind (two-sided), else 0.
    fn side(&self, t: usize) -> usize {
        let front = self.facing[t].load(Ordering::Relaxed) & FRONT != 0;
        (!front && self.r.scene.render.two_sided) as usize
    }

    /// NDC x of the centres of pixel column `x`.
    fn ndc_x(&self, x: usize) -> f64 {
        2.0 * (x as f64 + 0.5) / self.view.width as f64 - 1.0
    }

    /// What the barycentrics of `tri` need of pixel row `y`: per vertex
    /// `y_k - ny w_k` in clip space, `ny` the row centres' NDC y.
    fn row_terms(&self, y: u32, tri: &Tri) -> [f64; 3] {
        let ny = 1.0 - 2.0 * (y as f64 + 0.5) / self.view.height as f64;
        tri.clip.map(|c| c[1] - ny * c[2])
    }

    /// Phong pixels: a run of pixels of `tri` (row `y`, from column `x`;
    /// `rgb` is theirs), [`LANES`] at a time ([`Frame::phong_lanes`]); of
    /// the pixels left over, one alone in one lane, two or three in
    /// [`LANES`] lanes (one call of the lane kernel costs less than two of
    /// the single one: 0.96 of the bunny's Phong instructions).
    #[inline(always)]
    fn phong_run(&self, tri: &Tri, x: usize, y: u32, rgb: &mut [f32], repairs: &mut Repairs) {
        let run = PhongRun::new(self, tri, y);
        let whole = rgb.len() / (3 * LANES) * (3 * LANES);
        let (lanes, rest) = rgb.split_at_mut(whole);
        for (q, out) in lanes.chunks_exact_mut(3 * LANES).enumerate() {
            let x0 = x + LANES * q;
            self.phong_lanes::<LANES>(&run, x0, y, out, self.r.shade_lanes, repairs);
        }
        let x0 = x + whole / 3;
        if rest.len() > 3 {
            // Lanes past the run compute pixels nobody stores.
            self.phong_lanes::<LANES>(&run, x0, y, rest, self.r.shade_lanes, repairs);
        } else if !rest.is_empty() {
            self.phong_lanes::<1>(&run, x0, y, rest, self.r.shade, repairs);
        }
    }

    /// `N` Phong pixels of a run from column `x0` (`out` is theirs; if it
    /// holds fewer, the lanes past it are computed and dropped):
    /// interpolated position and raw normal, the normal normalised (the
    /// face normal if it vanishes, as in the ray caster) and the view
    /// vector, in arrays of lanes, then the equation in lanes with `shade`.
    /// Each lane has the bits one pixel alone would have.
    #[inline(always)]
    fn phong_lanes<const N: usize>(
        &self,
        run: &PhongRun,
        x0: usize,
        y: u32,
        out: &mut [f32],
        shade: super::ShadeFn<N>,
        repairs: &mut Repairs,
    ) {
        let lam = barycentrics(from_fn(|j| self.ndc_x(x0 + j)), run.b, &run.tri.clip);
        let p = blend(run.c.map(|v| v.p), &lam);
        let mut n = normalize_or(&blend(run.c.map(|v| v.n), &lam), run.face);
        if run.tri.side == 1 {
            // The normal flipped after normalising, as for one pixel
            // (a negation, exact in f32 as in f64).
            n = Lanes3 {
                x: n.x.map(|c| -c),
                y: n.y.map(|c| -c),
                z: n.z.map(|c| -c),
            };
        }
        let eye = self.r.scene.camera.eye;
        let to_eye = from_fn(|i| from_fn(|j| eye[i] - p[i][j]));
        let pts = PointLanes {
            p: Lanes3 {
                x: p[0].map(|c| c as f32),
                y: p[1].map(|c| c as f32),
                z: p[2].map(|c| c as f32),
            },
            n,
            v: normalize_or(&to_eye, self.toward_eye),
        };
        let col = shade(self.r, &pts, run.material);
        for (j, p) in out.chunks_exact_mut(3).enumerate() {
            let v = col.get(j);
            if v.is_finite() {
                // What the film store gives a finite f32: itself.
                p.copy_from_slice(&[v.x, v.y, v.z]);
            } else {
                let at = ((x0 + j) as u32, y);
                p.copy_from_slice(&repairs.store_rgb([v.x, v.y, v.z].map(f64::from), at));
            }
        }
    }

    /// The colours `flat` (the triangle's, first) or `gouraud` (its
    /// vertices') shades `tri`'s pixels with.
    fn lit_colors(&self, mode: Mode, tri: &Tri, out: &mut Shaded) -> [[f32; 3]; 3] {
        if mode == Mode::Flat {
            [self.flat(tri, out), [0.0; 3], [0.0; 3]]
        } else {
            tri.verts
                .map(|v| self.vertex_color(v as usize, tri.side, out))
        }
    }

    /// A flat triangle's colour, at the centroid with the geometric normal,
    /// evaluated by the first pixel that needs it.
    fn flat(&self, tri: &Tri, out: &mut Shaded) -> [f32; 3] {
        let t = tri.t;
        let (c, first) = self.lit.get(t, self.epoch, || {
            let c = self.r.mesh.corners(t);
            let centroid = (c[0].p + c[1].p + c[2].p) / 3.0;
            let ng = face_normal(c.map(|v| v.p));
            let n = if tri.side == 1 { -ng } else { ng };
            (self.eval(centroid, n, self.r.mesh.materials[t]), ())
        });
        out.evaluations += first.is_some() as u64;
        c
    }

    /// Gouraud pixels: a run of pixels of `tri` (row `y`, from column `x`;
    /// `rgb` is theirs), each `colors` (its vertex colours on its side,
    /// [`Frame::vertex_color`]) blended with the perspective-correct
    /// barycentrics ([`gouraud4`]), stored. Four pixels at a time in arrays
    /// so that they vectorise, the row's terms computed once.
    #[inline(always)]
    fn gouraud_run(
        &self,
        tri: &Tri,
        x: usize,
        y: u32,
        colors: &[[f32; 3]; 3],
        rgb: &mut [f32],
        repairs: &mut Repairs,
    ) {
        let b = self.row_terms(y, tri);
        let col = colors.map(|c| c.map(f64::from));
        for (q, out) in rgb.chunks_mut(12).enumerate() {
            let x0 = x + 4 * q;
            // Lanes past the run compute a pixel nobody stores.
            let nx = from_fn(|j| self.ndc_x(x0 + j));
            let c = gouraud4(barycentrics(nx, b, &tri.clip), &col);
            for (j, p) in out.chunks_exact_mut(3).enumerate() {
                if c[j].iter().all(|v| v.is_finite()) {
                    p.copy_from_slice(&c[j]);
                } else {
                    let at = ((x0 + j) as u32, y);
                    p.copy_from_slice(&repairs.store_rgb(c[j].map(f64::from), at));
                }
            }
        }
    }

    /// The colour of vertex `v` lit on `side` (0 front, 1 back), held at
    /// `±f32::MAX` where infinite (so that a vertex of weight 0 adds 0 to
    /// a pixel, not `0 * inf = NaN`), each such value counted once per
    /// frame. A NaN is left to reach the pixels, where the film store
    /// counts it with its place.
    #[inline]
    fn vertex_color(&self, v: usize, side: usize, out: &mut Shaded) -> [f32; 3] {
        let (c, first) = self.lit.get(2 * v + side, self.epoch, || {
            let vx = &self.r.mesh.vertices[v];
            let sign = if side == 0 { 1.0 } else { -1.0 };
            let c = self.eval(vx.p, vx.n_unit * sign, vx.material);
            let held = c.iter().filter(|x| x.is_infinite()).count() as u64;
            (c.map(|x| x.clamp(-f32::MAX, f32::MAX)), held)
        });
        if let Some(held) = first {
            out.evaluations += 1;
            out.repairs.saturated_values += held;
        }
        c
    }

    /// The lighting equation in f32 at `p` with unit normal `n`, the view
    /// vector toward the eye, no shadows, the fixed area-light samples.
    fn eval(&self, p: DVec3, n: DVec3, material: u32) -> [f32; 3] {
        let sp = self.shading_point(p, n);
        let pts = PointLanes {
            p: Lanes3::splat(sp.p),
            n: Lanes3::splat(sp.n),
            v: Lanes3::splat(sp.v),
        };
        let c = (self.r.shade)(self.r, &pts, material).get(0);
        [c.x, c.y, c.z]
    }

    /// The equation's point at `p` with unit normal `n`, seen from the eye.
    fn shading_point(&self, p: DVec3, n: DVec3) -> ShadingPoint<f32> {
        let v = (self.r.scene.camera.eye - p)
            .try_normalize()
            .unwrap_or(self.toward_eye);
        ShadingPoint {
            p: V3::from_dvec(p),
            n: V3::from_dvec(n),
            v: V3::from_dvec(v),
        }
    }
}

/// Perspective-correct barycentrics at `N` pixel centres of a row, of NDC
/// x `nx`, whose row gave `b` ([`Frame::row_terms`]), on the triangle of
/// clip-space x, y, w `v`: by vertex, by lane, the weights `l` with
/// `sum l_k (x_k, y_k) = (x, y) sum l_k w_k`, i.e. the point of the
/// triangle's plane on the pixel's ray. In arrays of lanes, so that it
/// vectorises; each lane computes what one pixel alone would.
#[inline(always)]
fn barycentrics<const N: usize>(nx: [f64; N], b: [f64; 3], v: &[[f64; 3]; 3]) -> [[f64; N]; 3] {
    let a: [[f64; N]; 3] = from_fn(|k| from_fn(|j| v[k][0] - nx[j] * v[k][2]));
    let l: [[f64; N]; 3] = [
        from_fn(|j| a[1][j] * b[2] - a[2][j] * b[1]),
        from_fn(|j| a[2][j] * b[0] - a[0][j] * b[2]),
        from_fn(|j| a[0][j] * b[1] - a[1][j] * b[0]),
    ];
    let sum: [f64; N] = from_fn(|j| l[0][j] + l[1][j] + l[2][j]);
    from_fn(|k| {
        from_fn(|j| {
            if sum[j].is_normal() {
                l[k][j] / sum[j]
            } else {
                // Only an edge-on triangle, which covers no pixel centre.
                1.0 / 3.0
            }
        })
    })
}

/// The blend of the vertex colours `col` with the barycentrics `lam` of
/// four pixels ([`barycentrics`]), in f64. Beyond f32's range a value
/// rounds to infinity, which the film store saturates and counts; NaN
/// passes through to be counted.
#[inline(always)]
fn gouraud4(lam: [[f64; 4]; 3], col: &[[f64; 3]; 3]) -> [[f32; 3]; 4] {
    from_fn(|j| {
        from_fn(|i| {
            let mut c = 0.0f64;
            for k in 0..3 {
                c += lam[k][j] * col[k][i];
            }
            c as f32
        })
    })
}

/// `sum_k lam_k a_k` per component and lane: glam's `a0 * l0 + a1 * l1 +
/// a2 * l2`, lane by lane.
#[inline(always)]
fn blend<const N: usize>(a: [DVec3; 3], lam: &[[f64; N]; 3]) -> [[f64; N]; 3] {
    from_fn(|i| from_fn(|j| a[0][i] * lam[0][j] + a[1][i] * lam[1][j] + a[2][i] * lam[2][j]))
}

/// glam's `try_normalize().unwrap_or(fallback)` lane by lane, of the
/// vectors `d` (by component, by lane), converted to f32.
#[inline(always)]
fn normalize_or<const N: usize>(d: &[[f64; N]; 3], fallback: DVec3) -> Lanes3<f32, N> {
    let dot: [f64; N] = from_fn(|j| d[0][j] * d[0][j] + d[1][j] * d[1][j] + d[2][j] * d[2][j]);
    let rcp: [f64; N] = from_fn(|j| 1.0 / dot[j].sqrt());
    let ok: [bool; N] = from_fn(|j| rcp[j].is_finite() & (rcp[j] > 0.0));
    let c = |i: usize| from_fn(|j| if ok[j] { d[i][j] * rcp[j] } else { fallback[i] } as f32);
    Lanes3 {
        x: c(0),
        y: c(1),
        z: c(2),
    }
}

/// Lighting computed at most once per frame per entry (a triangle, or a
/// vertex side), by whichever pixel needs it first: entries carry the
/// frame that computed them, so nothing is cleared between frames.
#[derive(Default)]
pub(crate) struct Lit {
    tag: Vec<AtomicU32>,
    rgb: Vec<[AtomicU32; 3]>,
}

impl Lit {
    /// Makes room for `n` entries, none computed for any frame after 0.
    pub fn resize(&mut self, n: usize) {
        if self.tag.len() != n {
            self.tag = (0..n).map(|_| AtomicU32::new(0)).collect();
            self.rgb = (0..n).map(|_| Default::default()).collect();
        }
    }

    /// Entry `i`'s colour in frame `epoch` (never 0), computed by `f`
    /// (which returns it and a count that goes with it) unless some pixel
    /// of this frame did; the count if this call is the one that counts as
    /// its evaluation. Two threads may compute the same entry at once: `f`
    /// is a pure function, so they store the same bits, and only one of
    /// them wins the tag.
    #[inline]
    fn get<T>(
        &self,
        i: usize,
        epoch: u32,
        f: impl FnOnce() -> ([f32; 3], T),
    ) -> ([f32; 3], Option<T>) {
        let (tag, rgb) = (&self.tag[i], &self.rgb[i]);
        if tag.load(Ordering::Acquire) == epoch {
            return (
                rgb.each_ref()
                    .map(|c| f32::from_bits(c.load(Ordering::Relaxed))),
                None,
            );
        }
        let (c, count) = f();
        for (slot, v) in rgb.iter().zip(c) {
            slot.store(v.to_bits(), Ordering::Relaxed);
        }
        let first = tag.swap(epoch, Ordering::AcqRel) != epoch;
        (c, first.then_some(count))
    }
}

/// The background, written only where no triangle covers a pixel (each
/// pixel of the film is stored once): copied from a row of it, with
/// memcpy's wide stores, where a loop storing three floats a pixel would
/// not be vectorised.
struct Background {
    row: [f32; 3 * Background::PIXELS],
}

impl Background {
    /// Pixels of background copied at once.
    const PIXELS: usize = 64;

    fn new(bg: &[f32; 3]) -> Self {
        Background {
            row: from_fn(|i| bg[i % 3]),
        }
    }

    /// Pixels `span` of a block of rows (`rgb`, `alpha` theirs) as the
    /// background, uncovered.
    #[inline(always)]
    fn fill(&self, rgb: &mut [f32], alpha: &mut [f32], span: std::ops::Range<usize>) {
        for chunk in rgb[3 * span.start..3 * span.end].chunks_mut(self.row.len()) {
            chunk.copy_from_slice(&self.row[..chunk.len()]);
        }
        alpha[span].fill(0.0);
    }
}

/// Every run of covered pixels of a row showing the same triangle, in
/// image order, in a block of rows `width` wide whose depth keys are
/// `keys`; each depth slot is left empty for the next frame as the runs
/// go by. An iterator rather than a loop taking a closure: the closure
/// of all three modes was too big to inline, and a call would leave the
/// AVX2 code of [`super::avx2`].
struct Runs<'k> {
    keys: &'k mut [u64],
    width: usize,
    id_mask: u64,
    /// The next slot to look at.
    at: usize,
}

/// A run of [`Runs`].
struct Run {
    /// Its first pixel's index in the block.
    i: usize,
    /// Its first pixel's column.
    x: usize,
    /// Its row in the block.
    row: usize,
    /// The triangle (its key's bits under the mask).
    t: usize,
    /// Its length in pixels.
    len: usize,
}

impl<'k> Runs<'k> {
    fn new(keys: &'k mut [u64], width: usize, id_mask: u64) -> Self {
        Runs {
            keys,
            width: width.max(1),
            id_mask,
            at: 0,
        }
    }
}

impl Iterator for Runs<'_> {
    type Item = Run;

    #[inline(always)]
    fn next(&mut self) -> Option<Run> {
        while self.at < self.keys.len() {
            let (row, x) = (self.at / self.width, self.at % self.width);
            let first = self.at - x;
            let end = (first + self.width).min(self.keys.len());
            let line = &mut self.keys[first..end];
            let mut x = x;
            if line[x] == EMPTY {
                // Eight empty slots at a time (an AND of eight, which
                // vectorises), then one at a time.
                while x + 8 <= line.len()
                    && line[x..x + 8].iter().fold(EMPTY, |a, &k| a & k) == EMPTY
                {
                    x += 8;
                }
                while x < line.len() && line[x] == EMPTY {
                    x += 1;
                }
                self.at = row * self.width + x;
                continue;
            }
            // EMPTY's triangle bits are all ones, which no triangle has, so
            // a run stops at an empty slot too.
            let t = line[x] & self.id_mask;
            let start = x;
            while x < line.len() && line[x] & self.id_mask == t {
                line[x] = EMPTY;
                x += 1;
            }
            self.at = row * self.width + x;
            return Some(Run {
                i: row * self.width + start,
                x: start,
                row,
                t: t as usize,
                len: x - start,
            });
        }
        None
    }
}

/// What shading a pixel reads of its triangle, loaded once for a run of
/// pixels of the same triangle.
#[derive(Clone, Copy)]
struct Tri {
    t: usize,
    /// Clip-space x, y, w of its vertices.
    clip: [[f64; 3]; 3],
    verts: [u32; 3],
    /// [`Frame::side`].
    side: usize,
}

/// What a run of Phong pixels shares.
struct PhongRun<'a> {
    tri: &'a Tri,
    /// The row's terms of the barycentrics ([`Frame::row_terms`]).
    b: [f64; 3],
    /// The triangle's vertices.
    c: [&'a Vertex; 3],
    /// Its face normal, for a normal that vanishes.
    face: DVec3,
    material: u32,
}

impl<'a> PhongRun<'a> {
    #[inline(always)]
    fn new(f: &'a Frame, tri: &'a Tri, y: u32) -> Self {
        let c = tri.verts.map(|i| &f.r.mesh.vertices[i as usize]);
        PhongRun {
            tri,
            b: f.row_terms(y, tri),
            c,
            face: face_normal(c.map(|v| v.p)),
            material: f.r.mesh.materials[tri.t],
        }
    }
}

/// The last [`Tri`] loaded (`t == usize::MAX`: none yet).
struct TriangleCache(Tri);

impl Default for TriangleCache {
    fn default() -> Self {
        TriangleCache(Tri {
            t: usize::MAX,
            clip: [[0.0; 3]; 3],
            verts: [0; 3],
            side: 0,
        })
    }
}

impl TriangleCache {
    /// Triangle `t`'s data, loaded unless it is the last one's.
    #[inline(always)]
    fn get(&mut self, f: &Frame, t: usize) -> &Tri {
        if self.0.t != t {
            let verts = f.r.mesh.tris[t];
            self.0 = Tri {
                t,
                clip: verts.map(|i| f.clip[i as usize]),
                verts,
                side: f.side(t),
            };
        }
        &self.0
    }
}

/// The unit geometric normal of a triangle (zero if degenerate).
pub(crate) fn face_normal(p: [DVec3; 3]) -> DVec3 {
    (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero()
}
