//! The software rasterizer: the shading modes the reference exists to judge.
//!
//! It draws the very triangles `phongref render --tessellate` ray-casts (a
//! [`Geometry`] built with tessellated spheres), through the camera's
//! gluLookAt view and gluPerspective projection, and lights them with the
//! one equation of [`crate::lighting`] in `f32`, with no shadows:
//!
//! - [`Mode::Flat`]: one evaluation per triangle, at its centroid, with its
//!   geometric normal;
//! - [`Mode::Gouraud`]: evaluations at the vertices with the vertex normals,
//!   colours interpolated perspective-correctly;
//! - [`Mode::Phong`]: vertex normals and positions interpolated
//!   perspective-correctly, the normal renormalised, one evaluation per
//!   pixel.
//!
//! A frame is three passes. Vertices are transformed; triangles are
//! rejected and binned by the bands of 16 rows their pixels can lie in.
//! Then each band is one task: its triangles are clipped against the near
//! and far planes in clip space and rasterized at pixel centres with exact
//! edge functions and the top-left rule into the band's depth buffer of
//! (depth, triangle) keys (`coverage.rs`), and each covered pixel is shaded
//! from the triangle it kept while those keys are still in cache
//! (`resolve.rs`). Every pass is parallel on rayon and every pixel is a
//! pure function of the scene, so the image has the same bits on any
//! number of threads.

// Unsafe by exception: the AVX2 dispatch of the band tasks.
#[cfg_attr(target_arch = "x86_64", allow(unsafe_code))]
mod avx2;
mod clipping;
mod coverage;
mod mesh;
mod predicates;
mod resolve;
mod scan;

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Mutex;

use rayon::prelude::*;

use crate::cancel::Cancel;
use crate::film::{Film, Repairs};
use crate::geometry::Geometry;
use crate::light::Light;
use crate::lighting::{shade_lanes, Environment, Kernel, Material, PointLanes};
use crate::plan::{KernelJob, Plan};
use crate::real::{Lanes3, V3};
use crate::sampling::{hash4, stratified, unit2};
use crate::scene::Scene;

use coverage::{Coverage, CoverageStats, Viewport, EMPTY};
use resolve::Shaded;
// Their sizes are memory costs (`crate::budget`).
pub(crate) use coverage::ClipVertex;
pub(crate) use coverage::BAND;
pub(crate) use mesh::IndexedMesh;
pub(crate) use mesh::Vertex;
#[cfg(feature = "gpu")]
pub(crate) use resolve::face_normal;

/// A rasterizer shading mode (docs/scene-format.md, "Shading modes of the
/// rasterizer").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// One evaluation per triangle at its centroid, geometric normal.
    Flat,
    /// Evaluation per vertex, colours interpolated.
    Gouraud,
    /// Normals and positions interpolated, evaluation per pixel.
    Phong,
}

impl Mode {
    /// All modes, in the contract's order.
    pub const ALL: [Mode; 3] = [Mode::Flat, Mode::Gouraud, Mode::Phong];

    /// The mode's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Flat => "flat",
            Mode::Gouraud => "gouraud",
            Mode::Phong => "phong",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Counts from one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RasterStats {
    /// Triangles submitted.
    pub triangles: u64,
    /// Triangles that covered at least one pixel centre (before the depth
    /// test).
    pub drawn: u64,
    /// Triangles that crossed the near or far plane and were clipped.
    pub clipped: u64,
    /// Pixel centres covered by some triangle, counted once per triangle.
    pub fragments: u64,
    /// Pixels covered in the final image, each shaded once.
    pub pixels_shaded: u64,
    /// Evaluations of the lighting equation (per triangle, vertex or pixel
    /// by mode).
    pub evaluations: u64,
    /// What the image could not hold as computed (NaN, overflow); Gouraud
    /// counts an overflowing vertex colour once, at the vertex.
    pub repairs: crate::film::Repairs,
}

/// The last of several timed frames, and their median time.
#[derive(Clone, Debug)]
pub struct TimedFrames {
    /// The image (every frame draws the same).
    pub film: Film,
    /// Its counts.
    pub stats: RasterStats,
    /// The median frame time, milliseconds.
    pub frame_ms: f64,
}

/// A scene prepared for rasterizing: its triangles as an indexed mesh and
/// its lights and materials in `f32`.
pub struct Rasterizer<'a> {
    scene: &'a Scene,
    mesh: IndexedMesh,
    lights: Vec<Light<f32>>,
    materials: Vec<Material<f32>>,
    ambient: V3<f32>,
    /// Per light, its fixed area-light sample positions (empty otherwise).
    light_uv: Vec<Vec<[f32; 2]>>,
    /// Buffers kept from frame to frame, as a GL context keeps its
    /// framebuffer: fresh allocations of this size cost page faults.
    scratch: Mutex<Scratch>,
    /// What the scene needs (shadows never: the rasterizer has none).
    plan: Plan,
    /// The lighting kernel the plan picked, chosen once, not per pixel:
    /// at one point (flat, Gouraud, and a Phong pixel left over alone)...
    shade: ShadeFn<1>,
    /// ... and at `LANES` points at once (Phong pixels).
    shade_lanes: ShadeFn<LANES>,
}

/// Pixels `phong` shades at once: four f64 lanes of AVX2 for the
/// interpolation, four f32 lanes for the equation.
pub(crate) const LANES: usize = 4;

/// The lighting equation in f32 with a chosen kernel at `N` points of one
/// material: `lighting::shade_lanes`,
/// visibility 1, the fixed area-light samples. For `N = 1`, what
/// `lighting::shade_with` gives.
type ShadeFn<const N: usize> =
    for<'r, 's> fn(&'r Rasterizer<'s>, &PointLanes<f32, N>, u32) -> Lanes3<f32, N>;

/// [`ShadeFn`] for kernel `K`, compiled for AVX2 where the CPU has it.
fn shade_kernel<K: Kernel, const N: usize>(
    r: &Rasterizer,
    pts: &PointLanes<f32, N>,
    material: u32,
) -> Lanes3<f32, N> {
    avx2::run(LaneShading::<K, N> {
        r,
        pts,
        material,
        kernel: std::marker::PhantomData,
    })
}

/// One call of [`shade_kernel`].
struct LaneShading<'a, 'b, K, const N: usize> {
    r: &'a Rasterizer<'b>,
    pts: &'a PointLanes<f32, N>,
    material: u32,
    kernel: std::marker::PhantomData<K>,
}

impl<K: Kernel, const N: usize> avx2::Task for LaneShading<'_, '_, K, N> {
    type Out = Lanes3<f32, N>;
    #[inline(always)]
    fn run(self) -> Self::Out {
        let r = self.r;
        let env = Environment {
            lights: &r.lights,
            ambient: r.ambient,
            model: r.scene.render.model,
        };
        shade_lanes::<f32, K, N>(
            self.pts,
            &r.materials[self.material as usize],
            &env,
            |li, s| r.light_uv[li][s as usize],
        )
    }
}

/// Picks [`shade_kernel`] for a plan's kernel, at one point and in lanes.
struct PickShade;

impl KernelJob for PickShade {
    type Output = (ShadeFn<1>, ShadeFn<LANES>);
    fn run<K: Kernel>(self) -> Self::Output {
        (shade_kernel::<K, 1>, shade_kernel::<K, LANES>)
    }
}

/// Per-frame buffers, reused.
#[derive(Default)]
struct Scratch {
    verts: Vec<coverage::ClipVertex>,
    clip: Vec<[f64; 3]>,
    /// Lighting computed once per frame (`resolve::Lit`), and the frame's
    /// tag in it.
    lit: resolve::Lit,
    epoch: u32,
    /// Per triangle, `coverage::FRONT` and `coverage::DREW` bits.
    facing: Vec<AtomicU8>,
}

/// Position of sample `s` of `n` of area light `light` in the rasterizer:
/// one fixed stratified set per light, the same for every shading point.
pub fn light_sample_uv(light: usize, s: u32, n: u32) -> [f64; 2] {
    // The pixel slots of the hash hold u64::MAX, which no pixel has, so the
    // set is independent of the ray caster's per-pixel sets.
    stratified(
        s,
        n,
        unit2(hash4(u64::MAX, u64::MAX, light as u64, s as u64 + 1)),
    )
}

/// Per light, its fixed area-light sample positions in f32 (empty for
/// lights that are not area lights): what every rasterizer evaluates them
/// at, the CPU's and the GPU's.
pub(crate) fn fixed_light_samples<R>(lights: &[Light<R>]) -> Vec<Vec<[f32; 2]>>
where
    R: crate::real::Real,
{
    lights
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if !l.is_area() {
                return Vec::new();
            }
            let n = l.samples.max(1);
            (0..n)
                .map(|s| light_sample_uv(i, s, n).map(|x| x as f32))
                .collect()
        })
        .collect()
}

impl<'a> Rasterizer<'a> {
    /// Prepares `geometry` (built from `scene` with tessellated spheres;
    /// analytic spheres in `geometry.spheres` are not drawn).
    pub fn new(scene: &'a Scene, geometry: &Geometry) -> Self {
        Self::with_plan(scene, geometry, Plan::new(scene, geometry, false, 1))
    }

    /// A rasterizer running every term (the general path), for proofs of
    /// equivalence and benchmarks.
    pub fn general(scene: &'a Scene, geometry: &Geometry) -> Self {
        Self::with_plan(scene, geometry, Plan::general(scene, geometry, false, 1))
    }

    /// The plan this rasterizer follows.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    fn with_plan(scene: &'a Scene, geometry: &Geometry, plan: Plan) -> Self {
        let lights: Vec<Light<f32>> = scene.lights.iter().map(|l| l.cast()).collect();
        let light_uv = fixed_light_samples(&lights);
        let (shade, shade_lanes) = plan.dispatch(PickShade);
        Rasterizer {
            scene,
            mesh: IndexedMesh::build(geometry),
            lights,
            materials: scene.materials.iter().map(|m| m.cast()).collect(),
            ambient: scene.render.ambient.cast(),
            light_uv,
            scratch: Mutex::new(Scratch::default()),
            shade,
            shade_lanes,
            plan,
        }
    }

    /// Number of triangles drawn per frame.
    pub fn triangles(&self) -> usize {
        self.mesh.tris.len()
    }

    /// Number of distinct vertices (bit-identical corners merged).
    pub fn vertices(&self) -> usize {
        self.mesh.vertices.len()
    }

    /// Draws one frame in `mode` on the current rayon pool.
    pub fn draw(&self, mode: Mode) -> (Film, RasterStats) {
        let mut film = Film::new(0, 0);
        let stats = self.draw_into(mode, &mut film);
        (film, stats)
    }

    /// Draws `frames` frames in `mode` (at least one), timing each:
    /// what a GL program measures for a frame, the vertex transform to the
    /// last shaded pixel. `progress` is called after each frame.
    pub fn draw_timed(&self, mode: Mode, frames: u32, progress: &dyn Fn()) -> TimedFrames {
        self.frames(mode, frames, progress, &Cancel::new())
    }

    /// [`Rasterizer::draw_timed`] that stops soon after `cancel` is set (it
    /// checks between frames and between a frame's passes) and then returns
    /// [`crate::Error::Cancelled`] instead of an unfinished image.
    pub fn draw_timed_cancellable(
        &self,
        mode: Mode,
        frames: u32,
        progress: &dyn Fn(),
        cancel: &Cancel,
    ) -> crate::Result<TimedFrames> {
        let timed = self.frames(mode, frames, progress, cancel);
        cancel.check()?;
        Ok(timed)
    }

    /// `frames` timed frames, fewer once `cancel` is set.
    fn frames(&self, mode: Mode, frames: u32, progress: &dyn Fn(), cancel: &Cancel) -> TimedFrames {
        let mut film = Film::new(0, 0);
        let mut stats = RasterStats::default();
        let mut times = Vec::with_capacity(frames as usize);
        for _ in 0..frames.max(1) {
            if cancel.is_cancelled() {
                break;
            }
            let start = std::time::Instant::now();
            stats = self.frame(mode, &mut film, cancel);
            times.push(start.elapsed().as_secs_f64() * 1e3);
            progress();
        }
        TimedFrames {
            film,
            stats,
            frame_ms: crate::timing::median(&mut times),
        }
    }

    /// Draws one frame in `mode` into `film` (resized to the camera's image
    /// if needed, every pixel rewritten), reusing its memory.
    pub fn draw_into(&self, mode: Mode, film: &mut Film) -> RasterStats {
        self.frame(mode, film, &Cancel::new())
    }

    /// [`Rasterizer::draw_into`], given up between passes once `cancel` is
    /// set (the film is then unfinished).
    fn frame(&self, mode: Mode, film: &mut Film, cancel: &Cancel) -> RasterStats {
        let view = Viewport::new(&self.scene.camera);
        let pixels = view.width as usize * view.height as usize;
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let scratch = &mut *guard;
        view.transform_into(&self.mesh, &mut scratch.verts, &mut scratch.clip);
        let tris = self.mesh.tris.len();
        reset(
            &mut scratch.facing,
            tris,
            || AtomicU8::new(0),
            |f| f.store(0, Ordering::Relaxed),
        );
        // Tags start at 0, which no frame has; entries tagged by an earlier
        // frame (of any mode) count as not computed.
        scratch.epoch = scratch.epoch.checked_add(1).unwrap_or_else(|| {
            scratch.lit = Default::default();
            1
        });
        match mode {
            Mode::Flat => scratch.lit.resize(tris),
            Mode::Gouraud => scratch.lit.resize(2 * self.mesh.vertices.len()),
            Mode::Phong => {}
        }
        let (w, h) = (view.width, view.height);
        if (film.width, film.height) != (w, h) {
            *film = Film::new(w, h);
        }
        let mut bg_repairs = Repairs::default();
        let bg = bg_repairs.store_rgb(self.scene.render.background.to_f64(), (0, 0));
        let cov = self.coverage(&view, &scratch.verts, &scratch.clip);
        let bins = cov.bin();
        if cancel.is_cancelled() {
            // Nothing is drawn yet: the band depth buffers are untouched
            // (EMPTY) for the next frame.
            return RasterStats::default();
        }
        let frame = resolve::Frame {
            r: self,
            view: &view,
            clip: &scratch.clip,
            facing: &scratch.facing,
            id_mask: (1u64 << cov.id_bits) - 1,
            bg,
            lit: &scratch.lit,
            epoch: scratch.epoch,
            toward_eye: {
                let cam = &self.scene.camera;
                (cam.eye - cam.look_at).normalize_or_zero()
            },
        };
        let rows = BAND * (w as usize).max(1);
        let (c, shaded) = film
            .rgb
            .par_chunks_mut(3 * rows)
            .zip(film.alpha.par_chunks_mut(rows))
            .enumerate()
            .map(|(b, (rgb, alpha))| {
                with_band_keys(alpha.len(), |keys| {
                    // The band's keys stay in this core's cache from the
                    // coverage to the shading, which leaves them EMPTY.
                    let band = Band {
                        cov: &cov,
                        bins: &bins,
                        b,
                        facing: &scratch.facing,
                        frame: &frame,
                        mode,
                        keys,
                        rgb,
                        alpha,
                    };
                    avx2::run(band)
                })
            })
            .reduce(Default::default, |(c, s), (d, t)| (c + d, s + t));
        let c = cov.finish(&bins, c, &scratch.facing);
        let mut repairs = shaded.repairs;
        let uncovered = pixels as u64 - shaded.pixels;
        repairs.saturated_values += bg_repairs.saturated_values * uncovered;
        repairs.saturated_values += self.scene.values_beyond_f32();
        let (pixels_shaded, evaluations) = (shaded.pixels, shaded.evaluations);
        RasterStats {
            triangles: self.mesh.tris.len() as u64,
            drawn: c.drawn,
            clipped: c.clipped,
            fragments: c.fragments,
            pixels_shaded,
            evaluations,
            repairs,
        }
    }

    /// How many triangles cover each pixel centre, without the depth test,
    /// row-major from the top-left: the fill rule's and the clipper's
    /// bookkeeping made visible (a closed tiling of the screen gives 1
    /// everywhere).
    pub fn fragment_counts(&self) -> Vec<u32> {
        let view = Viewport::new(&self.scene.camera);
        let pixels = view.width as usize * view.height as usize;
        let (mut verts, mut clip) = (Vec::new(), Vec::new());
        view.transform_into(&self.mesh, &mut verts, &mut clip);
        let mut counts = vec![0u32; pixels];
        let facing = par_vec(self.mesh.tris.len(), || AtomicU8::new(0));
        self.coverage(&view, &verts, &clip)
            .run(&mut counts, &facing);
        counts
    }

    fn coverage<'b>(
        &'b self,
        view: &'b Viewport,
        verts: &'b [coverage::ClipVertex],
        clip: &'b [[f64; 3]],
    ) -> Coverage<'b> {
        Coverage {
            view,
            mesh: &self.mesh,
            verts,
            clip,
            id_bits: coverage::id_bits(self.mesh.tris.len()),
        }
    }
}

std::thread_local! {
    /// This thread's band depth buffer, kept from band to band and frame
    /// to frame (a fresh one of this size would be fresh pages from the
    /// OS, zeroed, every time), and whether it is all [`EMPTY`].
    static BAND_KEYS: std::cell::RefCell<(Vec<u64>, bool)> = const {
        std::cell::RefCell::new((Vec::new(), true))
    };
}

/// Runs `f` on this thread's band depth buffer of `n` slots, all
/// [`EMPTY`]; `f` must leave them so (else, after a panic, say, the next
/// use refills them).
fn with_band_keys<T>(n: usize, f: impl FnOnce(&mut [u64]) -> T) -> T {
    BAND_KEYS.with_borrow_mut(|(keys, clean)| {
        if keys.len() < n || !*clean {
            keys.clear();
            keys.resize(n, EMPTY);
        }
        *clean = false;
        let out = f(&mut keys[..n]);
        *clean = true;
        out
    })
}

/// One band's task: its coverage, then its shading ([`avx2::run`]).
struct Band<'a, 'c, 'f> {
    keys: &'a mut [u64],
    rgb: &'a mut [f32],
    alpha: &'a mut [f32],
    cov: &'a Coverage<'c>,
    bins: &'a coverage::Bins,
    b: usize,
    facing: &'a [AtomicU8],
    frame: &'a resolve::Frame<'f>,
    mode: Mode,
}

impl avx2::Task for Band<'_, '_, '_> {
    type Out = (CoverageStats, Shaded);
    /// Rasterizes and shades the band into its keys (left EMPTY) and its
    /// film rows.
    #[inline(always)]
    fn run(self) -> Self::Out {
        let c = self.cov.band(self.bins, self.b, self.keys, self.facing);
        let s = self
            .frame
            .shade_band(self.mode, self.b * BAND, self.keys, self.rgb, self.alpha);
        (c, s)
    }
}

/// Makes `v` hold `n` values: reset in place with `clear` when it already
/// has `n`, else made anew by `make`.
fn reset<T: Send + Sync>(
    v: &mut Vec<T>,
    n: usize,
    make: impl Fn() -> T + Sync + Send,
    clear: impl Fn(&T) + Sync + Send,
) {
    if v.len() == n {
        v.par_iter().with_min_len(1 << 14).for_each(clear);
    } else {
        *v = par_vec(n, make);
    }
}

/// A vector of `n` values made by `f`, filled in parallel.
fn par_vec<T: Send>(n: usize, f: impl Fn() -> T + Sync + Send) -> Vec<T> {
    (0..n)
        .into_par_iter()
        .with_min_len(1 << 14)
        .map(|_| f())
        .collect()
}
