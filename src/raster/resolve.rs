//! Shading the pixels the coverage pass kept, by mode.
//!
//! Attributes are interpolated with the perspective-correct barycentrics of
//! the pixel centre's ray on the triangle's plane, computed from the clip
//! coordinates of the triangle's own vertices: the same weights the ray
//! caster's hit has, whether or not the triangle was clipped. Lighting is
//! evaluated only where a pixel needs it: per visible triangle (`flat`), per
//! vertex of a visible triangle and side (`gouraud`), or per pixel
//! (`phong`).

use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use super::coverage::{Viewport, EMPTY};
use super::{Mode, Rasterizer};
use crate::film::{Film, Repairs};
use crate::lighting::ShadingPoint;
use crate::real::V3;

/// One frame after the coverage pass.
pub(crate) struct Frame<'a> {
    /// The prepared scene.
    pub r: &'a Rasterizer<'a>,
    /// The frame's camera numbers.
    pub view: &'a Viewport,
    /// Clip-space x, y, w of the vertices.
    pub clip: &'a [[f64; 3]],
    /// Per pixel, the depth-buffer key, or [`EMPTY`]; all [`EMPTY`] after
    /// [`Frame::shade`].
    pub keys: &'a [AtomicU64],
    /// Per triangle, 1 if front-facing.
    pub facing: &'a [u8],
    /// Per triangle, set to 1 when a pixel shows it; all 0 between frames
    /// (the `flat` and `gouraud` passes clear what they set).
    pub seen: &'a [AtomicU8],
    /// Mask of a key's triangle bits.
    pub id_mask: u64,
}

/// Image rows per parallel work item of the shading passes.
const ROWS: usize = 16;

/// The covered pixels of one block of rows, as `(row << 28 | x) << 32 |
/// triangle` (the row within the block), in row-major order.
type Covered = Vec<u64>;

/// The x bits of a [`Covered`] entry's pixel (images are at most 2^28
/// pixels).
const X_MASK: usize = (1 << 28) - 1;

/// The per-pixel data of one block of rows: its depth keys, film colour
/// and coverage slices, and the index of its first pixel.
type Block<'k, 'f> = (usize, (&'k [AtomicU64], (&'f mut [f32], &'f mut [f32])));

impl Frame<'_> {
    /// Writes the image into `film`; returns the number of covered pixels,
    /// of evaluations, and what the stored values needed.
    ///
    /// Pixels are shaded in image order, a block of rows per work item,
    /// each writing its own rows of the film: no sort, no scatter. `phong`
    /// needs one pass; `flat` and `gouraud` first find the visible
    /// triangles (their lighting is evaluated once per triangle or vertex),
    /// then colour the pixels they found.
    pub fn shade(&self, mode: Mode, film: &mut Film) -> (u64, u64, Repairs) {
        let (w, h) = (self.view.width, self.view.height);
        if (film.width, film.height) != (w, h) {
            *film = Film::new(w, h);
        }
        let mut bg_repairs = Repairs::default();
        let background = self.r.scene.render.background.to_f64();
        let bg = bg_repairs.store_rgb(background, (0, 0));
        let (covered, evals, mut repairs) = match mode {
            Mode::Phong => {
                let (n, r) = self.each_block(film, |block| self.phong_block(block, &bg));
                (n, n, r)
            }
            Mode::Flat | Mode::Gouraud => {
                let (found, n) = self.covered(film, &bg);
                let (evals, r) = self.colour_found(mode, &found, film);
                (n, evals, r)
            }
        };
        let uncovered = film.alpha.len() as u64 - covered;
        repairs.saturated_values += bg_repairs.saturated_values * uncovered;
        (covered, evals, repairs)
    }

    /// Runs `f(first pixel, block)` on every block of [`ROWS`] rows in
    /// parallel; sums the counts and merges the repairs it returns.
    fn each_block(
        &self,
        film: &mut Film,
        f: impl Fn(Block) -> (u64, Repairs) + Sync,
    ) -> (u64, Repairs) {
        let rows = ROWS * (self.view.width as usize).max(1);
        self.keys
            .par_chunks(rows)
            .zip(
                film.rgb
                    .par_chunks_mut(3 * rows)
                    .zip(film.alpha.par_chunks_mut(rows)),
            )
            .enumerate()
            .map(|(b, block)| f((b * rows, block)))
            .reduce(
                || (0, Repairs::default()),
                |(n, mut r), (m, q)| {
                    r.merge(&q);
                    (n + m, r)
                },
            )
    }

    /// One block in `phong` mode: every pixel shaded where it lies (the
    /// background where nothing covers it), its depth slot emptied for the
    /// next frame.
    fn phong_block(&self, (first, (keys, (rgb, alpha))): Block, bg: &[f32; 3]) -> (u64, Repairs) {
        let w = self.view.width as usize;
        let mut repairs = Repairs::default();
        let mut n = 0;
        let mut tri = TriangleCache::default();
        fill_background(rgb, alpha, bg);
        for_covered(keys, w, |i, x, row, key| {
            let t = (key & self.id_mask) as usize;
            let at = (x as u32, (first / w + row) as u32);
            let c = self.phong(tri.get(self, t), [at.0, at.1]);
            let c = repairs.store_rgb(c.map(f64::from), at);
            rgb[3 * i..3 * i + 3].copy_from_slice(&c);
            alpha[i] = 1.0;
            n += 1;
        });
        (n, repairs)
    }

    /// For `flat` and `gouraud`: the covered pixels of every block, and
    /// their number; on the way the film gets the background and the
    /// coverage, the depth buffer is left empty for the next frame, and the
    /// visible triangles are marked in `seen`.
    fn covered(&self, film: &mut Film, bg: &[f32; 3]) -> (Vec<Covered>, u64) {
        let w = self.view.width as usize;
        let rows = ROWS * w.max(1);
        let found: Vec<Covered> = self
            .keys
            .par_chunks(rows)
            .zip(
                film.rgb
                    .par_chunks_mut(3 * rows)
                    .zip(film.alpha.par_chunks_mut(rows)),
            )
            .map(|(keys, (rgb, alpha))| {
                fill_background(rgb, alpha, bg);
                let mut out = Vec::new();
                let mut last = u64::MAX;
                for_covered(keys, w, |i, x, row, key| {
                    let t = key & self.id_mask;
                    if t != last {
                        self.seen[t as usize].store(1, Ordering::Relaxed);
                        last = t;
                    }
                    out.push(((row << 28 | x) as u64) << 32 | t);
                    alpha[i] = 1.0;
                });
                out
            })
            .collect();
        let n = found.iter().map(|f| f.len() as u64).sum();
        (found, n)
    }

    /// Colours the pixels `found` in `flat` or `gouraud` mode: the lighting
    /// of each visible triangle (`flat`) or of each side of a vertex that a
    /// visible triangle shows (`gouraud`), then every pixel from it.
    /// Returns the evaluations and the repairs.
    fn colour_found(&self, mode: Mode, found: &[Covered], film: &mut Film) -> (u64, Repairs) {
        let mut repairs = Repairs::default();
        let (flat, gouraud, evals) = if mode == Mode::Flat {
            let (colors, evals) = self.flat();
            (colors, vec![], evals)
        } else {
            let (colors, evals, saturated) = self.vertex_colors();
            repairs.saturated_values += saturated;
            (vec![], colors, evals)
        };
        let w = self.view.width as usize;
        let rows = ROWS * w.max(1);
        let r = film
            .rgb
            .par_chunks_mut(3 * rows)
            .zip(found)
            .enumerate()
            .map(|(b, (rgb, found))| {
                let mut repairs = Repairs::default();
                let mut tri = TriangleCache::default();
                for &e in found {
                    let t = (e & 0xffff_ffff) as usize;
                    let (x, row) = ((e >> 32) as usize & X_MASK, (e >> 60) as usize);
                    let i = row * w + x;
                    let at = (x as u32, (b * ROWS + row) as u32);
                    let c = if mode == Mode::Flat {
                        flat[t]
                    } else {
                        self.gouraud(tri.get(self, t), [at.0, at.1], &gouraud)
                    };
                    let c = repairs.store_rgb(c.map(f64::from), at);
                    rgb[3 * i..3 * i + 3].copy_from_slice(&c);
                }
                repairs
            })
            .reduce(Repairs::default, |mut a, b| {
                a.merge(&b);
                a
            });
        repairs.merge(&r);
        (evals, repairs)
    }

    /// 1 for a back face lit from behind (two-sided), else 0.
    fn side(&self, t: usize) -> usize {
        (self.facing[t] == 0 && self.r.scene.render.two_sided) as usize
    }

    /// Perspective-correct barycentrics of triangle `tri` at the centre of
    /// pixel `px`: the weights `l` with `sum l_k (x_k, y_k) = (x, y) sum l_k
    /// w_k` in clip space, i.e. the point of the triangle's plane on the
    /// pixel's ray.
    fn barycentrics(&self, [x, y]: [u32; 2], tri: &Tri) -> [f64; 3] {
        let nx = 2.0 * (x as f64 + 0.5) / self.view.width as f64 - 1.0;
        let ny = 1.0 - 2.0 * (y as f64 + 0.5) / self.view.height as f64;
        let v = tri.clip;
        let a = v.map(|c| c[0] - nx * c[2]);
        let b = v.map(|c| c[1] - ny * c[2]);
        let l = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        let sum = l[0] + l[1] + l[2];
        if sum.is_normal() {
            l.map(|x| x / sum)
        } else {
            // Only an edge-on triangle, which covers no pixel centre.
            [1.0 / 3.0; 3]
        }
    }

    /// Per-pixel lighting: interpolated position and raw normal, the normal
    /// normalised (the face normal if it vanishes, as in the ray caster).
    fn phong(&self, tri: &Tri, px: [u32; 2]) -> [f32; 3] {
        let lam = self.barycentrics(px, tri);
        let c = tri.verts.map(|i| &self.r.mesh.vertices[i as usize]);
        let p = c[0].p * lam[0] + c[1].p * lam[1] + c[2].p * lam[2];
        let ns = (c[0].n * lam[0] + c[1].n * lam[1] + c[2].n * lam[2])
            .try_normalize()
            .unwrap_or_else(|| face_normal(c.map(|v| v.p)));
        let n = if tri.side == 1 { -ns } else { ns };
        self.eval(p, n, self.r.mesh.materials[tri.t])
    }

    /// A Gouraud pixel: the vertex colours of its side, blended with the
    /// perspective-correct barycentrics.
    fn gouraud(&self, tri: &Tri, px: [u32; 2], colors: &[[[f32; 3]; 2]]) -> [f32; 3] {
        let lam = self.barycentrics(px, tri);
        let mut c = [0.0f64; 3];
        for (k, &v) in tri.verts.iter().enumerate() {
            let col = colors[v as usize][tri.side];
            for i in 0..3 {
                c[i] += lam[k] * col[i] as f64;
            }
        }
        // Beyond f32's range this rounds to infinity, which the film store
        // saturates and counts; NaN passes through to be counted.
        c.map(|x| x as f32)
    }

    /// `f(t, out_t)` for each visible triangle `t` (marked in `seen`, which
    /// this leaves clear for the next frame), in parallel, with `out`'s
    /// entry for it; returns their number.
    fn each_seen<T: Send>(&self, out: &mut [T], f: impl Fn(usize, &mut T) + Sync) -> u64 {
        const CHUNK: usize = 4096;
        out.par_chunks_mut(CHUNK)
            .zip(self.seen.par_chunks(CHUNK))
            .enumerate()
            .map(|(c, (out, seen))| {
                let mut n = 0;
                for (k, (o, s)) in out.iter_mut().zip(seen).enumerate() {
                    if s.load(Ordering::Relaxed) != 0 {
                        s.store(0, Ordering::Relaxed);
                        f(c * CHUNK + k, o);
                        n += 1;
                    }
                }
                n
            })
            .sum()
    }

    /// One evaluation per visible triangle, at its centroid with its
    /// geometric normal: the colours by triangle, and their number.
    fn flat(&self) -> (Vec<[f32; 3]>, u64) {
        let mut colors = vec![[0.0f32; 3]; self.seen.len()];
        let evals = self.each_seen(&mut colors, |t, out| {
            let c = self.r.mesh.corners(t);
            let centroid = (c[0].p + c[1].p + c[2].p) / 3.0;
            let ng = face_normal(c.map(|v| v.p));
            let n = if self.side(t) == 1 { -ng } else { ng };
            *out = self.eval(centroid, n, self.r.mesh.materials[t]);
        });
        (colors, evals)
    }

    /// Per vertex, its front and back colours where needed (each side of a
    /// vertex evaluated once, and only if a visible triangle shows it), the
    /// number of evaluations, and of colour values held at `±f32::MAX`: an
    /// infinite vertex colour is, so that a vertex of weight 0 adds 0 to a
    /// pixel, not `0 * inf = NaN`. A NaN is left to reach the pixels, where
    /// the film store counts it with its place.
    fn vertex_colors(&self) -> (Vec<[[f32; 3]; 2]>, u64, u64) {
        let mesh = &self.r.mesh;
        let needed: Vec<AtomicU8> = (0..2 * mesh.vertices.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|_| AtomicU8::new(0))
            .collect();
        let mut unused = vec![(); self.seen.len()];
        self.each_seen(&mut unused, |t, _| {
            let side = self.side(t);
            for &v in &mesh.tris[t] {
                needed[2 * v as usize + side].store(1, Ordering::Relaxed);
            }
        });
        let needed: Vec<bool> = needed.into_iter().map(|n| n.into_inner() != 0).collect();
        let saturated = AtomicU64::new(0);
        let colors = mesh
            .vertices
            .par_iter()
            .enumerate()
            .with_min_len(1024)
            .map(|(i, v)| {
                let mut out = [[0.0; 3]; 2];
                for (side, sign) in [(0, 1.0), (1, -1.0)] {
                    if needed[2 * i + side] {
                        out[side] = self.eval(v.p, v.n_unit * sign, v.material);
                    }
                }
                for c in out.iter_mut().flatten().filter(|c| c.is_infinite()) {
                    *c = c.clamp(-f32::MAX, f32::MAX);
                    saturated.fetch_add(1, Ordering::Relaxed);
                }
                out
            })
            .collect();
        let evals = needed.iter().filter(|&&x| x).count() as u64;
        (colors, evals, saturated.into_inner())
    }

    /// The lighting equation in f32 at `p` with unit normal `n`, the view
    /// vector toward the eye, no shadows, the fixed area-light samples.
    fn eval(&self, p: DVec3, n: DVec3, material: u32) -> [f32; 3] {
        let r = self.r;
        let cam = &r.scene.camera;
        // Only a clipped triangle's centroid can sit on the eye; any
        // direction is then as good as another.
        let v = (cam.eye - p)
            .try_normalize()
            .unwrap_or((cam.eye - cam.look_at).normalize_or_zero());
        let sp = ShadingPoint {
            p: V3::from_dvec(p),
            n: V3::from_dvec(n),
            v: V3::from_dvec(v),
        };
        let c = (r.shade)(r, &sp, material);
        [c.x, c.y, c.z]
    }
}

/// Every pixel of a block as the background, uncovered: a fill the
/// compiler vectorises, overwritten where a triangle covers the pixel
/// (cheaper than deciding pixel by pixel).
fn fill_background(rgb: &mut [f32], alpha: &mut [f32], bg: &[f32; 3]) {
    let four: [f32; 12] = std::array::from_fn(|k| bg[k % 3]);
    let mut quads = rgb.chunks_exact_mut(12);
    for q in &mut quads {
        q.copy_from_slice(&four);
    }
    for p in quads.into_remainder().chunks_exact_mut(3) {
        p.copy_from_slice(bg);
    }
    alpha.fill(0.0);
}

/// `f(i, x, row, key)` for every covered pixel of a block of rows of
/// `width` (its index `i` in the block, column and row), in order, each
/// depth slot left empty for the next frame.
#[inline(always)]
fn for_covered(keys: &[AtomicU64], width: usize, mut f: impl FnMut(usize, usize, usize, u64)) {
    for (row, line) in keys.chunks(width.max(1)).enumerate() {
        for (x, k) in line.iter().enumerate() {
            let key = k.load(Ordering::Relaxed);
            if key != EMPTY {
                k.store(EMPTY, Ordering::Relaxed);
                f(row * width + x, x, row, key);
            }
        }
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
fn face_normal(p: [DVec3; 3]) -> DVec3 {
    (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero()
}
