//! Shading the pixels the coverage pass kept, by mode.
//!
//! Attributes are interpolated with the perspective-correct barycentrics of
//! the pixel centre's ray on the triangle's plane, computed from the clip
//! coordinates of the triangle's own vertices: the same weights the ray
//! caster's hit has, whether or not the triangle was clipped. Lighting is
//! evaluated only where a pixel needs it: per visible triangle (`flat`), per
//! vertex of a visible triangle and side (`gouraud`), or per pixel
//! (`phong`).

use std::sync::atomic::{AtomicU64, Ordering};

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
    /// Mask of a key's triangle bits.
    pub id_mask: u64,
}

/// Triangle runs per parallel work item in the shading pass.
const RUNS_PER_TASK: usize = 512;

/// The covered pixels as `triangle << 32 | pixel`, sorted by triangle (then
/// pixel), and where each triangle's run starts (with the end appended).
/// Shading in this order walks the mesh almost sequentially instead of
/// jumping through it pixel by pixel.
struct Visible {
    entries: Vec<u64>,
    runs: Vec<usize>,
}

impl Visible {
    fn triangle(&self, i: usize) -> usize {
        (self.entries[i] >> 32) as usize
    }
    fn pixel(&self, i: usize) -> usize {
        (self.entries[i] & 0xffff_ffff) as usize
    }
}

impl Frame<'_> {
    /// Writes the image into `film`; returns the number of covered pixels,
    /// of evaluations, and what the stored values needed.
    pub fn shade(&self, mode: Mode, film: &mut Film) -> (u64, u64, Repairs) {
        let (vis, mut repairs) = self.visible(film);
        let (colors, evals) = match mode {
            Mode::Flat => self.flat(&vis),
            Mode::Gouraud => self.gouraud(&vis, &mut repairs),
            Mode::Phong => {
                let c = self.per_run(&vis, |t, px| self.phong(px, t));
                let n = c.len() as u64;
                (c, n)
            }
        };
        self.film(&vis, &colors, film, &mut repairs);
        (vis.entries.len() as u64, evals, repairs)
    }

    /// The covered pixels, grouped by triangle. On the way, the film gets
    /// the background and the coverage, and the depth buffer is left empty
    /// for the next frame: one pass over the image instead of three. The
    /// repairs are the background's, once per uncovered pixel.
    fn visible(&self, film: &mut Film) -> (Visible, Repairs) {
        let (w, h) = (self.view.width, self.view.height);
        if (film.width, film.height) != (w, h) {
            *film = Film::new(w, h);
        }
        let w = w as usize;
        let rows = 16 * w.max(1);
        let mut bg_repairs = Repairs::default();
        let background = self.r.scene.render.background.to_f64();
        let bg = bg_repairs.store_rgb(background, (0, 0));
        let parts: Vec<Vec<u64>> = self
            .keys
            .par_chunks(rows)
            .zip(film.rgb.par_chunks_mut(3 * rows))
            .zip(film.alpha.par_chunks_mut(rows))
            .enumerate()
            .map(|(block, ((keys, rgb), alpha))| {
                let first = block * rows;
                let mut out = Vec::new();
                for (i, k) in keys.iter().enumerate() {
                    let key = k.load(Ordering::Relaxed);
                    if key == EMPTY {
                        rgb[3 * i..3 * i + 3].copy_from_slice(&bg);
                        alpha[i] = 0.0;
                    } else {
                        k.store(EMPTY, Ordering::Relaxed);
                        out.push(((key & self.id_mask) << 32) | (first + i) as u64);
                        alpha[i] = 1.0;
                    }
                }
                out
            })
            .collect();
        let mut entries = parts.concat();
        radix_sort_high(&mut entries, 64 - self.id_mask.leading_zeros());
        let mut runs: Vec<usize> = (0..entries.len())
            .filter(|&i| i == 0 || entries[i] >> 32 != entries[i - 1] >> 32)
            .collect();
        runs.push(entries.len());
        let uncovered = film.alpha.len() as u64 - entries.len() as u64;
        let repairs = Repairs {
            saturated_values: bg_repairs.saturated_values * uncovered,
            ..Repairs::default()
        };
        (Visible { entries, runs }, repairs)
    }

    /// `color(triangle, pixel)` for every visible entry, in order, a group
    /// of triangle runs per work item.
    fn per_run(
        &self,
        vis: &Visible,
        color: impl Fn(usize, [u32; 2]) -> [f32; 3] + Sync,
    ) -> Vec<[f32; 3]> {
        let w = self.view.width as usize;
        // Each group of runs writes its own slice of the output.
        let mut out = vec![[0.0f32; 3]; vis.entries.len()];
        let triangles = vis.runs.len() - 1;
        let mut slices = Vec::with_capacity(triangles / RUNS_PER_TASK + 1);
        let mut rest = out.as_mut_slice();
        for first in (0..triangles).step_by(RUNS_PER_TASK) {
            let (start, end) = (
                vis.runs[first],
                vis.runs[(first + RUNS_PER_TASK).min(triangles)],
            );
            let (head, tail) = rest.split_at_mut(end - start);
            slices.push((start, head));
            rest = tail;
        }
        slices.into_par_iter().for_each(|(start, dst)| {
            let mut t = 0;
            for (k, c) in dst.iter_mut().enumerate() {
                let i = start + k;
                if k == 0 || vis.entries[i] >> 32 != vis.entries[i - 1] >> 32 {
                    t = vis.triangle(i);
                }
                let px = vis.pixel(i);
                *c = color(t, [(px % w) as u32, (px / w) as u32]);
            }
        });
        out
    }

    /// Every visible pixel's colour into the film, through `repairs`.
    fn film(&self, vis: &Visible, colors: &[[f32; 3]], film: &mut Film, repairs: &mut Repairs) {
        let w = self.view.width as usize;
        for (i, c) in colors.iter().enumerate() {
            let px = vis.pixel(i);
            let at = ((px % w) as u32, (px / w) as u32);
            let c = repairs.store_rgb(c.map(f64::from), at);
            film.rgb[3 * px..3 * px + 3].copy_from_slice(&c);
        }
    }

    /// 1 for a back face lit from behind (two-sided), else 0.
    fn side(&self, t: usize) -> usize {
        (self.facing[t] == 0 && self.r.scene.render.two_sided) as usize
    }

    /// Perspective-correct barycentrics of triangle `t` at the centre of
    /// pixel `px`: the weights `l` with `sum l_k (x_k, y_k) = (x, y) sum l_k
    /// w_k` in clip space, i.e. the point of the triangle's plane on the
    /// pixel's ray.
    fn barycentrics(&self, [x, y]: [u32; 2], t: usize) -> [f64; 3] {
        let nx = 2.0 * (x as f64 + 0.5) / self.view.width as f64 - 1.0;
        let ny = 1.0 - 2.0 * (y as f64 + 0.5) / self.view.height as f64;
        let v = self.r.mesh.tris[t].map(|i| self.clip[i as usize]);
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
    fn phong(&self, px: [u32; 2], t: usize) -> [f32; 3] {
        let lam = self.barycentrics(px, t);
        let c = self.r.mesh.corners(t);
        let p = c[0].p * lam[0] + c[1].p * lam[1] + c[2].p * lam[2];
        let ns = (c[0].n * lam[0] + c[1].n * lam[1] + c[2].n * lam[2])
            .try_normalize()
            .unwrap_or_else(|| face_normal(c.map(|v| v.p)));
        let n = if self.side(t) == 1 { -ns } else { ns };
        self.eval(p, n, self.r.mesh.materials[t])
    }

    /// One evaluation per visible triangle, at its centroid with its
    /// geometric normal.
    fn flat(&self, vis: &Visible) -> (Vec<[f32; 3]>, u64) {
        let colors: Vec<[f32; 3]> = vis
            .runs
            .par_windows(2)
            .with_min_len(RUNS_PER_TASK)
            .map(|run| {
                let t = vis.triangle(run[0]);
                let c = self.r.mesh.corners(t);
                let centroid = (c[0].p + c[1].p + c[2].p) / 3.0;
                let ng = face_normal(c.map(|v| v.p));
                let n = if self.side(t) == 1 { -ng } else { ng };
                self.eval(centroid, n, self.r.mesh.materials[t])
            })
            .collect();
        let mut out = Vec::with_capacity(vis.entries.len());
        for (run, c) in vis.runs.windows(2).zip(&colors) {
            out.extend(std::iter::repeat_n(*c, run[1] - run[0]));
        }
        (out, colors.len() as u64)
    }

    /// Vertex colours (each side of a vertex evaluated once, and only if a
    /// visible triangle shows it), interpolated perspective-correctly.
    fn gouraud(&self, vis: &Visible, repairs: &mut Repairs) -> (Vec<[f32; 3]>, u64) {
        let (colors, evals, saturated) = self.vertex_colors(vis);
        repairs.saturated_values += saturated;
        let c = self.per_run(vis, |t, px| {
            let side = self.side(t);
            let lam = self.barycentrics(px, t);
            let mut c = [0.0f64; 3];
            for (k, &v) in self.r.mesh.tris[t].iter().enumerate() {
                let col = colors[v as usize][side];
                for i in 0..3 {
                    c[i] += lam[k] * col[i] as f64;
                }
            }
            // Beyond f32's range this rounds to infinity, which the film
            // store saturates and counts; NaN passes through to be counted.
            c.map(|x| x as f32)
        });
        (c, evals)
    }

    /// Per vertex, its front and back colours where needed, the number of
    /// evaluations, and of colour values held at `±f32::MAX`: an infinite
    /// vertex colour is, so that a vertex of weight 0 adds 0 to a pixel,
    /// not `0 * inf = NaN`. A NaN is left to reach the pixels, where the
    /// film store counts it with its place.
    fn vertex_colors(&self, vis: &Visible) -> (Vec<[[f32; 3]; 2]>, u64, u64) {
        let mesh = &self.r.mesh;
        let mut needed = vec![false; 2 * mesh.vertices.len()];
        for run in vis.runs.windows(2) {
            let t = vis.triangle(run[0]);
            let side = self.side(t);
            for &v in &mesh.tris[t] {
                needed[2 * v as usize + side] = true;
            }
        }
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

/// The unit geometric normal of a triangle (zero if degenerate).
pub(crate) fn face_normal(p: [DVec3; 3]) -> DVec3 {
    (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero()
}

/// Sorts by the high 32 bits (of which the low `bits` are used), stably:
/// a least-significant-digit radix sort, 11 bits a pass.
fn radix_sort_high(v: &mut Vec<u64>, bits: u32) {
    const DIGIT: u32 = 11;
    let mut tmp = vec![0u64; v.len()];
    let mut shift = 32;
    while shift < 32 + bits {
        let digit = |x: u64| ((x >> shift) & ((1 << DIGIT) - 1)) as usize;
        let mut start = vec![0usize; 1 << DIGIT];
        for &x in v.iter() {
            start[digit(x)] += 1;
        }
        let mut sum = 0;
        for s in start.iter_mut() {
            (*s, sum) = (sum, sum + *s);
        }
        for &x in v.iter() {
            let d = digit(x);
            tmp[start[d]] = x;
            start[d] += 1;
        }
        std::mem::swap(v, &mut tmp);
        shift += DIGIT;
    }
}
