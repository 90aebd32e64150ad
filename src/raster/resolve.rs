//! Shading the pixels the coverage pass kept, by mode.
//!
//! Attributes are interpolated with the perspective-correct barycentrics of
//! the pixel centre's ray on the triangle's plane, computed from the clip
//! coordinates of the triangle's own vertices: the same weights the ray
//! caster's hit has, whether or not the triangle was clipped. Lighting is
//! evaluated only where a pixel needs it: per visible triangle (`flat`), per
//! vertex of a visible triangle and side (`gouraud`), or per pixel
//! (`phong`).

use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use super::coverage::{ClipVertex, Viewport, EMPTY};
use super::{Mode, Rasterizer};
use crate::film::Film;
use crate::lighting::{shade, Environment, ShadingPoint};
use crate::raycast::to_f32;
use crate::real::V3;

/// One frame after the coverage pass.
pub(crate) struct Frame<'a> {
    /// The prepared scene.
    pub r: &'a Rasterizer<'a>,
    /// The frame's camera numbers.
    pub view: &'a Viewport,
    /// Transformed vertices.
    pub verts: &'a [ClipVertex],
    /// Per pixel, the depth-buffer key, or [`EMPTY`].
    pub keys: &'a [u64],
    /// Per triangle, 1 if front-facing.
    pub facing: &'a [u8],
    /// Mask of a key's triangle bits.
    pub id_mask: u64,
}

impl Frame<'_> {
    /// The image, the number of covered pixels and of evaluations.
    pub fn shade(&self, mode: Mode) -> (Film, u64, u64) {
        match mode {
            Mode::Flat => {
                let (colors, evals) = self.flat_colors();
                let (film, n) = self.fill(|_, t| colors[t]);
                (film, n, evals)
            }
            Mode::Gouraud => {
                let (colors, evals) = self.vertex_colors();
                let (film, n) = self.fill(|px, t| {
                    let side = self.side(t);
                    let lam = self.barycentrics(px, t);
                    let mut c = [0.0f64; 3];
                    for (k, &v) in self.r.mesh.tris[t].iter().enumerate() {
                        let col = colors[v as usize][side];
                        for i in 0..3 {
                            c[i] += lam[k] * col[i] as f64;
                        }
                    }
                    c.map(to_f32)
                });
                (film, n, evals)
            }
            Mode::Phong => {
                let (film, n) = self.fill(|px, t| self.phong(px, t));
                (film, n, n)
            }
        }
    }

    /// 1 for a back face lit from behind (two-sided), else 0.
    fn side(&self, t: usize) -> usize {
        (self.facing[t] == 0 && self.r.scene.render.two_sided) as usize
    }

    /// The film: background where no triangle was kept, else `color` of the
    /// pixel (x, y) and its triangle; and the number of covered pixels.
    fn fill(&self, color: impl Fn([u32; 2], usize) -> [f32; 3] + Sync) -> (Film, u64) {
        let (w, h) = (self.view.width, self.view.height);
        let mut film = Film::new(w, h);
        let bg = self.r.scene.render.background.to_f64().map(to_f32);
        let covered = film
            .rgb
            .par_chunks_mut(3 * w as usize)
            .zip(film.alpha.par_chunks_mut(w as usize))
            .enumerate()
            .map(|(y, (rgb, alpha))| {
                let mut n = 0;
                for x in 0..w as usize {
                    let key = self.keys[y * w as usize + x];
                    let (c, a) = if key == EMPTY {
                        (bg, 0.0)
                    } else {
                        n += 1;
                        let t = (key & self.id_mask) as usize;
                        (color([x as u32, y as u32], t), 1.0)
                    };
                    rgb[3 * x..3 * x + 3].copy_from_slice(&c);
                    alpha[x] = a;
                }
                n
            })
            .sum();
        debug_assert!(h == 0 || film.alpha.len() == (w * h) as usize);
        (film, covered)
    }

    /// Perspective-correct barycentrics of triangle `t` at the centre of
    /// pixel `px`: the weights `l` with `sum l_k (x_k, y_k) = (x, y) sum l_k
    /// w_k` in clip space, i.e. the point of the triangle's plane on the
    /// pixel's ray.
    fn barycentrics(&self, [x, y]: [u32; 2], t: usize) -> [f64; 3] {
        let nx = 2.0 * (x as f64 + 0.5) / self.view.width as f64 - 1.0;
        let ny = 1.0 - 2.0 * (y as f64 + 0.5) / self.view.height as f64;
        let v = self.r.mesh.tris[t].map(|i| self.verts[i as usize].xyw);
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

    /// Flat colours of the triangles some pixel kept, and how many.
    fn flat_colors(&self) -> (Vec<[f32; 3]>, u64) {
        let seen = self.mark(self.r.mesh.tris.len(), |t, mark| mark(t));
        let colors: Vec<[f32; 3]> = (0..self.r.mesh.tris.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|t| {
                if !seen[t].load(Ordering::Relaxed) {
                    return [0.0; 3];
                }
                let c = self.r.mesh.corners(t);
                let centroid = (c[0].p + c[1].p + c[2].p) / 3.0;
                let ng = face_normal(c.map(|v| v.p));
                let n = if self.side(t) == 1 { -ng } else { ng };
                self.eval(centroid, n, self.r.mesh.materials[t])
            })
            .collect();
        (colors, count(&seen))
    }

    /// Per vertex, its front and back colours, each evaluated only if a
    /// kept triangle shows that side of it; and the number of evaluations.
    fn vertex_colors(&self) -> (Vec<[[f32; 3]; 2]>, u64) {
        let nv = self.r.mesh.vertices.len();
        let sides = self.mark(2 * nv, |t, mark| {
            let side = self.side(t);
            for &v in &self.r.mesh.tris[t] {
                mark(2 * v as usize + side);
            }
        });
        let colors = self
            .r
            .mesh
            .vertices
            .par_iter()
            .enumerate()
            .with_min_len(1024)
            .map(|(i, v)| {
                let mut out = [[0.0; 3]; 2];
                for (side, sign) in [(0, 1.0), (1, -1.0)] {
                    if sides[2 * i + side].load(Ordering::Relaxed) {
                        out[side] = self.eval(v.p, v.n_unit * sign, v.material);
                    }
                }
                out
            })
            .collect();
        (colors, count(&sides))
    }

    /// `n` flags, set by `visit(triangle, mark)` for the triangle of every
    /// covered pixel. Racing threads only ever store `true`.
    fn mark(&self, n: usize, visit: impl Fn(usize, &dyn Fn(usize)) + Sync) -> Vec<AtomicBool> {
        let flags: Vec<AtomicBool> = (0..n)
            .into_par_iter()
            .with_min_len(1 << 14)
            .map(|_| AtomicBool::new(false))
            .collect();
        self.keys.par_chunks(4096).for_each(|keys| {
            let mut last = EMPTY;
            for &key in keys {
                // Neighbouring pixels mostly keep the same triangle.
                if key == EMPTY || key == last {
                    continue;
                }
                last = key;
                let t = (key & self.id_mask) as usize;
                visit(t, &|i| flags[i].store(true, Ordering::Relaxed));
            }
        });
        flags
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
            .unwrap_or(cam.eye - cam.look_at);
        let sp = ShadingPoint {
            p: V3::from_dvec(p),
            n: V3::from_dvec(n),
            v: V3::from_dvec(v.normalize_or_zero()),
        };
        let env = Environment {
            lights: &r.lights,
            ambient: r.ambient,
            model: r.scene.render.model,
        };
        let c = shade(
            &sp,
            &r.materials[material as usize],
            &env,
            |li, s| r.light_uv[li][s as usize],
            |_, _| 1.0,
        );
        [c.x, c.y, c.z]
    }
}

/// The unit geometric normal of a triangle (zero if degenerate).
fn face_normal(p: [DVec3; 3]) -> DVec3 {
    (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero()
}

fn count(flags: &[AtomicBool]) -> u64 {
    flags
        .par_iter()
        .with_min_len(1 << 14)
        .filter(|f| f.load(Ordering::Relaxed))
        .count() as u64
}
