//! The reference ray caster: pixels to rays to hits to the lighting
//! equation in f64, with shadow rays, into a [`Film`].
//!
//! Tiles run in parallel on rayon; every pixel is a pure function of the
//! scene, so the image is bit-identical on any number of threads.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use crate::accel::wide::PACKET;
use crate::accel::{offset_origin, Accel, Hit, Prim, Ray64};
use crate::aov::{self, AovSample, AovSet, Aovs};
use crate::camera::{Camera, Frame};
use crate::cancel::Cancel;
use crate::error::{Error, Result};
use crate::film::{Film, Repairs};
use crate::geometry::Geometry;
use crate::light::Light;
use crate::lighting::{shade_with, Environment, Kernel, Material, ShadingPoint};
use crate::plan::{KernelJob, Plan};
use crate::real::{Real, V3};
use crate::sampling::{light_uv, pixel_offset};
use crate::scene::{Scene, Terminator};

/// The floating-point type the lighting equation is evaluated in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Double precision: the reference.
    #[default]
    F64,
    /// Single precision, as a GPU shader evaluates it: the same generic code
    /// instantiated for f32, fed the f64 hit rounded to f32.
    F32,
}

/// Choices that override the scene for one render.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    /// The precision of the lighting evaluation (`--precision`).
    pub precision: Precision,
    /// Force shadows off (`--no-shadows`).
    pub no_shadows: bool,
    /// Override every area light's sample count (`--light-samples`).
    pub light_samples: Option<u32>,
    /// Override samples per pixel (`--spp`).
    pub samples_per_pixel: Option<u32>,
    /// Override the shadow-terminator method (`--terminator`).
    pub terminator: Option<Terminator>,
    /// Run the general kernel with every term and shadow ray, ignoring the
    /// scene plan (`--general`): for proofs of equivalence and benchmarks.
    pub general: bool,
    /// Trace every camera and shadow ray on its own instead of in packets
    /// (`--single-rays`): the same image and ray counts, for proofs of
    /// equivalence and benchmarks.
    pub single_rays: bool,
    /// Extra channels to record (`--aov`): depth, normal, primitive.
    pub aovs: AovSet,
}

impl RenderOptions {
    /// Checks the overrides as the scene loader checks the scene's own
    /// values: samples per pixel a square k*k >= 1, light samples >= 1.
    /// A render with options that fail this is not meaningful.
    pub fn check(&self) -> Result<()> {
        if let Some(spp) = self.samples_per_pixel {
            if spp == 0 || crate::sampling::exact_sqrt(spp).is_none() {
                return Err(Error::Usage(format!(
                    "samples per pixel must be a square k*k >= 1, not {spp}"
                )));
            }
        }
        if self.light_samples == Some(0) {
            return Err(Error::Usage("light samples must be at least 1".into()));
        }
        Ok(())
    }

    /// The effective settings in words, for the EXR header:
    /// `shadows=true spp=1 light_samples=scene precision=f64`.
    pub fn describe(&self, scene: &Scene) -> String {
        format!(
            "shadows={} spp={} light_samples={} precision={} terminator={:?} plan={}",
            scene.render.shadows && !self.no_shadows,
            self.samples_per_pixel
                .unwrap_or(scene.render.samples_per_pixel),
            self.light_samples
                .map_or("scene".to_string(), |n| n.to_string()),
            match self.precision {
                Precision::F64 => "f64",
                Precision::F32 => "f32",
            },
            self.terminator.unwrap_or(scene.render.terminator),
            if self.general { "general" } else { "scene" },
        ) + &self.describe_aovs()
    }

    /// ` aovs=depth,prim`, or nothing.
    fn describe_aovs(&self) -> String {
        let names = self.aovs.names();
        if names.is_empty() {
            String::new()
        } else {
            format!(" aovs={}", names.join(","))
        }
    }
}

/// Counts from one render.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Camera rays traced.
    pub primary_rays: u64,
    /// Shadow rays traced.
    pub shadow_rays: u64,
    /// What the image could not hold as computed (NaN, overflow).
    pub repairs: Repairs,
}

/// A scene ready to ray-cast: geometry and its BVH.
pub(crate) struct RayCaster<'a> {
    scene: &'a Scene,
    geometry: &'a Geometry,
    accel: &'a Accel,
    lights: Vec<Light<f64>>,
    lights_f32: Vec<Light<f32>>,
    aovs: AovSet,
    materials_f32: Vec<Material<f32>>,
    precision: Precision,
    terminator: Terminator,
    plan: Plan,
    spp: u32,
    /// The camera: the scene's, or a smaller one for a probe.
    camera: Camera,
    /// The camera frame, computed once rather than per pixel.
    frame: Frame,
    /// Trace camera rays and shadow rays in packets (where the scene has
    /// [`PACKET_TRIANGLES`] triangles or more).
    packets: bool,
    /// Stops the render: checked per tile, per pixel sample and per light
    /// sample; a cancelled render's image is unfinished.
    cancel: Cancel,
}

/// Colour and coverage per pixel of a tile, in its row-major order.
type TilePixels = Vec<([f32; 3], f32)>;

/// What the pixels of one tile accumulate.
struct TileState<'t> {
    /// Shadow rays traced.
    shadow_rays: &'t mut u64,
    /// Scratch for [`RayCaster::trace_ahead`].
    ahead: &'t mut Ahead,
    /// What the stored values needed.
    repairs: &'t mut Repairs,
    /// The tile's pixels so far.
    out: &'t mut TilePixels,
    /// What each pixel's first sample saw, when AOVs are recorded.
    aov: &'t mut Vec<AovSample>,
}

/// A shadow-ray query: the ray, its range, and the primitive it must not
/// see.
type ShadowQuery = (Ray64, f64, f64, Option<Prim>);

/// Shadow rays traced ahead of shading, `[light][sample][lane]`.
type Ahead = Vec<Vec<[Option<Traced>; PACKET]>>;

/// A light sample a point faces, as [`RayCaster::trace_ahead`] found it:
/// the direction and distance to it (in the render's precision, widened
/// to f64 exactly), and its visibility if traced.
#[derive(Clone, Copy)]
struct Traced {
    dir: DVec3,
    dist: f64,
    visible: Option<bool>,
}

/// Scenes with fewer triangles are traced one ray at a time: a packet
/// saves traversal work, and a tree this small (or one of analytic
/// spheres, whose obvhs traversal is per ray anyway) has little to save,
/// so there packets cost more than they gain (measured: see
/// docs/benchmarks.md, "Packets in the renderer"). The image is the same
/// either way.
pub(crate) const PACKET_TRIANGLES: usize = 256;

/// Tile edge in pixels: small enough to balance two threads on a 64-pixel
/// image, large enough that scheduling costs nothing.
const TILE: u32 = 16;

/// What a primary ray hit, ready to shade.
struct Surface {
    sp: ShadingPoint<f64>,
    /// Unit geometric normal on the side the ray came from.
    ng_toward_viewer: DVec3,
    /// Where shadow rays start (before the offset): the hit point, or its
    /// lift with the terminator method.
    shadow_from: DVec3,
    material: u32,
    prim: Prim,
}

impl<'a> RayCaster<'a> {
    /// Prepares a render of `scene` over `geometry` and its `accel`.
    pub fn new(
        scene: &'a Scene,
        geometry: &'a Geometry,
        accel: &'a Accel,
        options: &RenderOptions,
    ) -> Self {
        let lights = scene
            .lights
            .iter()
            .map(|l| Light {
                samples: match options.light_samples {
                    Some(n) if l.is_area() => n.max(1),
                    _ => l.samples,
                },
                ..*l
            })
            .collect::<Vec<_>>();
        RayCaster {
            scene,
            geometry,
            accel,
            lights_f32: lights.iter().map(Light::cast).collect(),
            materials_f32: scene.materials.iter().map(Material::cast).collect(),
            precision: options.precision,
            aovs: options.aovs,
            terminator: options.terminator.unwrap_or(scene.render.terminator),
            lights,
            plan: plan_for(scene, geometry, options),
            camera: scene.camera.clone(),
            frame: scene.camera.frame(),
            packets: !options.single_rays && accel.triangle_count() >= PACKET_TRIANGLES,
            spp: options
                .samples_per_pixel
                .unwrap_or(scene.render.samples_per_pixel),
            cancel: Cancel::new(),
        }
    }

    /// This render through `camera` instead of the scene's (a probe of the
    /// same view at another resolution).
    pub fn with_camera(self, camera: Camera) -> Self {
        RayCaster {
            frame: camera.frame(),
            camera,
            ..self
        }
    }

    /// This render, stopping soon after `cancel` is set (its image is then
    /// unfinished: the caller checks the token and throws it away).
    pub fn with_cancel(self, cancel: &Cancel) -> Self {
        RayCaster {
            cancel: cancel.clone(),
            ..self
        }
    }

    /// Renders the image with the kernel the plan picks; `progress` is
    /// called with the number of pixels of each finished tile.
    pub fn render(&self, progress: &(dyn Fn(u64) + Sync)) -> (Film, RenderStats) {
        self.plan.dispatch(RenderJob {
            caster: self,
            progress,
        })
    }

    fn render_with<K: Kernel>(&self, progress: &(dyn Fn(u64) + Sync)) -> (Film, RenderStats) {
        let cam = &self.camera;
        let (w, h) = (cam.width, cam.height);
        let tiles_x = w.div_ceil(TILE);
        let tiles = (tiles_x * h.div_ceil(TILE)) as usize;
        let shadow_rays = AtomicU64::new(0);
        let results: Vec<(TilePixels, Repairs, Vec<AovSample>)> = (0..tiles)
            .into_par_iter()
            .map(|t| {
                if self.cancel.is_cancelled() {
                    return (Vec::new(), Repairs::default(), Vec::new());
                }
                let (x0, y0) = ((t as u32 % tiles_x) * TILE, (t as u32 / tiles_x) * TILE);
                let mut shadows = 0;
                let mut out = Vec::with_capacity((TILE * TILE) as usize);
                let mut repairs = Repairs::default();
                let mut aov = Vec::new();
                let mut ahead = Ahead::new();
                let x1 = (x0 + TILE).min(w);
                for y in y0..(y0 + TILE).min(h) {
                    for x in (x0..x1).step_by(PACKET) {
                        let xs = x..(x + PACKET as u32).min(x1);
                        let mut tile = TileState {
                            shadow_rays: &mut shadows,
                            ahead: &mut ahead,
                            repairs: &mut repairs,
                            out: &mut out,
                            aov: &mut aov,
                        };
                        self.pixels::<K>(xs, y, &mut tile);
                    }
                }
                shadow_rays.fetch_add(shadows, Ordering::Relaxed);
                progress(out.len() as u64);
                (out, repairs, aov)
            })
            .collect();
        let mut film = Film::new(w, h);
        let mut repairs = Repairs::default();
        let record = self.aovs.any();
        let mut samples = vec![AovSample::MISS; if record { film.alpha.len() } else { 0 }];
        for (t, (tile, tile_repairs, aov)) in results.into_iter().enumerate() {
            repairs.merge(&tile_repairs);
            let (x0, y0) = ((t as u32 % tiles_x) * TILE, (t as u32 / tiles_x) * TILE);
            let tw = (x0 + TILE).min(w) - x0;
            for (k, (rgb, a)) in tile.into_iter().enumerate() {
                film.set(x0 + k as u32 % tw, y0 + k as u32 / tw, rgb, a);
            }
            for (k, sample) in aov.into_iter().enumerate() {
                let (x, y) = (x0 + k as u32 % tw, y0 + k as u32 / tw);
                samples[y as usize * w as usize + x as usize] = sample;
            }
        }
        if record {
            let surfaces = aov::surfaces(self.geometry);
            film.aovs = Aovs::from_samples(self.aovs, &samples, &surfaces);
        }
        let mut stats = RenderStats {
            primary_rays: w as u64 * h as u64 * self.spp as u64,
            shadow_rays: shadow_rays.into_inner(),
            repairs,
        };
        if self.precision == Precision::F32 {
            stats.repairs.saturated_values += self.scene.values_beyond_f32();
        }
        (film, stats)
    }

    /// Pixels `xs` (at most [`PACKET`]) of row `y`: the box-filtered mean
    /// of each one's samples, and its coverage, appended to `tile.out`.
    /// Sample `s` of all the pixels is traced as one packet.
    fn pixels<K: Kernel>(&self, xs: std::ops::Range<u32>, y: u32, tile: &mut TileState) {
        let cam = &self.camera;
        let frame = &self.frame;
        let n = xs.len();
        let pixel = |x: u32| y as u64 * cam.width as u64 + x as u64;
        let mut sum = [V3::zero(); PACKET];
        let mut hits = [0u32; PACKET];
        let mut found = [None; PACKET];
        for s in 0..self.spp {
            if self.cancel.is_cancelled() {
                break;
            }
            let rays: [(Ray64, f64, f64); PACKET] = std::array::from_fn(|l| {
                let x = xs.start + (l.min(n - 1)) as u32;
                let [dx, dy] = pixel_offset(pixel(x), s, self.spp);
                let pr = cam.ray(frame, x as f64 + dx, y as f64 + dy);
                (Ray64::new(pr.origin, pr.dir), pr.t_min, pr.t_max)
            });
            if self.packets {
                self.accel
                    .closest_packet(self.geometry, &rays[..n], &mut found[..n]);
            } else {
                for ((ray, t_min, t_max), f) in rays.iter().zip(&mut found[..n]) {
                    *f = self.accel.closest(self.geometry, ray, *t_min, *t_max);
                }
            }
            let surfaces: [Option<Surface>; PACKET] =
                std::array::from_fn(|l| found[l].map(|hit| self.surface(&rays[l].0, &hit)));
            if s == 0 && self.aovs.any() {
                for l in 0..n {
                    tile.aov
                        .push(self.aov_sample(&rays[l].0, found[l], &surfaces[l]));
                }
            }
            let pixels: [u64; PACKET] = std::array::from_fn(|l| pixel(xs.start + l as u32));
            let ahead = &mut *tile.ahead;
            self.trace_ahead::<K>(&surfaces[..n], &pixels, s, ahead);
            for (l, x) in xs.clone().enumerate() {
                sum[l] = sum[l]
                    + match &surfaces[l] {
                        Some(surf) => {
                            hits[l] += 1;
                            let ahead = |li: usize, ls: u32| {
                                ahead.get(li)?.get(ls as usize).and_then(|lanes| lanes[l])
                            };
                            self.shade_hit::<K>(surf, pixel(x), s, tile.shadow_rays, ahead)
                        }
                        None => self.scene.render.background,
                    };
            }
        }
        for (l, x) in xs.enumerate() {
            let c = sum[l] / self.spp as f64;
            let rgb = tile.repairs.store_rgb(c.to_f64(), (x, y));
            tile.out.push((rgb, hits[l] as f32 / self.spp as f32));
        }
    }

    /// What the AOVs record of a camera ray's hit (or miss).
    fn aov_sample(&self, ray: &Ray64, hit: Option<Hit>, surf: &Option<Surface>) -> AovSample {
        let (Some(hit), Some(surf)) = (hit, surf) else {
            return AovSample::MISS;
        };
        let prim = match hit.prim {
            Prim::Triangle(i) => i,
            Prim::Sphere(i) => self.geometry.triangles.len() as u32 + i,
        };
        AovSample {
            depth: (hit.t * ray.dir.dot(self.frame.forward)) as f32,
            normal: surf.sp.n.to_f64().map(|v| v as f32),
            prim,
        }
    }

    fn surface(&self, ray: &Ray64, hit: &Hit) -> Surface {
        let g = self.geometry;
        let two_sided = self.scene.render.two_sided;
        let (p, ng, ns, material, lifted) = match hit.prim {
            Prim::Triangle(i) => {
                let tri = &g.triangles[i as usize];
                let [b0, b1, b2] = hit.bary;
                let p = tri.p[0] * b0 + tri.p[1] * b1 + tri.p[2] * b2;
                // A triangle that was hit has a non-zero area; the fallback
                // only guards against underflow.
                let ng = tri.cross().try_normalize().unwrap_or(-ray.dir);
                let ns = (tri.n[0] * b0 + tri.n[1] * b1 + tri.n[2] * b2)
                    .try_normalize()
                    .unwrap_or(ng);
                let flip = two_sided && ng.dot(ray.dir) > 0.0;
                let lifted = match self.terminator {
                    Terminator::None => p,
                    Terminator::Hanika => hanika_lift(tri, hit.bary, p, flip),
                };
                (p, ng, ns, tri.material, lifted)
            }
            Prim::Sphere(i) => {
                let s = &g.spheres[i as usize];
                let on = ray.origin + ray.dir * hit.t;
                // Re-project onto the surface: removes the error of o + t d.
                let ng = (on - s.center).normalize();
                let p = s.center + ng * s.radius;
                (p, ng, ng, s.material, p)
            }
        };
        let back = ng.dot(ray.dir) > 0.0;
        let n = if back && two_sided { -ns } else { ns };
        Surface {
            sp: ShadingPoint {
                p: V3::from_dvec(p),
                n: V3::from_dvec(n),
                v: V3::from_dvec(-ray.dir),
            },
            ng_toward_viewer: if back { -ng } else { ng },
            shadow_from: lifted,
            material,
            prim: hit.prim,
        }
    }

    /// The lighting equation at `surf`; `ahead(light, sample)` is that
    /// light sample as [`RayCaster::trace_ahead`] found it, if it did.
    fn shade_hit<K: Kernel>(
        &self,
        surf: &Surface,
        pixel: u64,
        ps: u32,
        shadow_rays: &mut u64,
        ahead: impl Fn(usize, u32) -> Option<Traced>,
    ) -> V3<f64> {
        let m = surf.material as usize;
        let at = (pixel, ps);
        match self.precision {
            Precision::F64 => {
                let material = &self.scene.materials[m];
                self.shade_in::<f64, K>(surf, &self.lights, material, at, shadow_rays, ahead)
            }
            Precision::F32 => {
                let material = &self.materials_f32[m];
                self.shade_in::<f32, K>(surf, &self.lights_f32, material, at, shadow_rays, ahead)
                    .cast()
            }
        }
    }

    /// Traces, as packets, the shadow rays the lighting equation is about
    /// to ask for at `surfaces` (one per lane, `None` for a miss; lane `l`
    /// is pixel `pixels[l]`, pixel sample `ps`): for each light that can be
    /// occluded and each of its samples, from each point facing it.
    /// `ahead[light][sample][lane]` becomes the visibility, `None` where
    /// not traced (`ahead` is scratch kept between calls).
    /// The equation still decides what it asks (an answer it does not ask
    /// for is unused); it is asked the same questions, so the image and the
    /// ray counts are the same as with one shadow ray at a time.
    fn trace_ahead<K: Kernel>(
        &self,
        surfaces: &[Option<Surface>],
        pixels: &[u64; PACKET],
        ps: u32,
        ahead: &mut Ahead,
    ) {
        ahead.resize_with(self.lights.len(), Vec::new);
        for rows in ahead.iter_mut() {
            rows.clear();
        }
        if !K::SHADOWS || !self.packets {
            return;
        }
        for (li, rows) in ahead.iter_mut().enumerate() {
            if !self.plan.occludable[li] {
                continue;
            }
            let light = &self.lights[li];
            let area = K::AREA && light.is_area();
            let count = if area { light.samples.max(1) } else { 1 };
            for ls in 0..count {
                if self.cancel.is_cancelled() {
                    return;
                }
                // Each lane's direction and distance to the sample, where
                // its point faces it; a shadow ray only for packets of two
                // or more (a lone lane's is traced with its pixel).
                let mut row: [Option<Traced>; PACKET] = std::array::from_fn(|l| {
                    let surf = surfaces.get(l)?.as_ref()?;
                    let uv = if area {
                        light_uv(pixels[l], ps, li, ls, light.samples)
                    } else {
                        [0.0; 2]
                    };
                    let (dir, dist) = self.toward_light(surf, li, uv)?;
                    Some(Traced {
                        dir,
                        dist,
                        visible: None,
                    })
                });
                let mut lanes = [0; PACKET];
                let mut n = 0;
                for (l, t) in row.iter().enumerate() {
                    if t.is_some() {
                        lanes[n] = l;
                        n += 1;
                    }
                }
                if n >= 2 {
                    let query = |l: usize| {
                        let (surf, t) = (surfaces[l].as_ref(), row[l].as_ref());
                        let (surf, t) = surf.zip(t).expect("`lanes` holds lanes with a sample");
                        self.shadow_query(surf, t.dir, t.dist)
                    };
                    let queries: [ShadowQuery; PACKET] =
                        std::array::from_fn(|k| query(lanes[k.min(n - 1)]));
                    let occluded = self.accel.occluded_packet(self.geometry, &queries[..n]);
                    for (k, &l) in lanes[..n].iter().enumerate() {
                        if let Some(t) = &mut row[l] {
                            t.visible = Some(occluded & (1 << k) == 0);
                        }
                    }
                }
                rows.push(row);
            }
        }
    }

    /// The unit direction and distance from `surf` to sample `uv` of light
    /// `li`, computed as the lighting equation computes them, if `surf`
    /// faces it (else the equation asks nothing: both terms need N.L > 0).
    fn toward_light(&self, surf: &Surface, li: usize, uv: [f64; 2]) -> Option<(DVec3, f64)> {
        fn toward<R: Real>(
            sp: &ShadingPoint<f64>,
            light: &Light<R>,
            uv: [f64; 2],
        ) -> Option<(DVec3, f64)> {
            let (dir, dist) = light.toward(sp.p.cast(), uv.map(R::of));
            (sp.n.cast::<R>().dot(dir) > R::zero())
                .then(|| (DVec3::from(dir.to_f64()), dist.to_f64()))
        }
        match self.precision {
            Precision::F64 => toward(&surf.sp, &self.lights[li], uv),
            Precision::F32 => toward(&surf.sp, &self.lights_f32[li], uv),
        }
    }

    /// The lighting equation at `surf` in precision `R`; shadow rays are
    /// traced in f64 whatever `R` is.
    fn shade_in<R: Real, K: Kernel>(
        &self,
        surf: &Surface,
        lights: &[Light<R>],
        material: &Material<R>,
        (pixel, ps): (u64, u32),
        shadow_rays: &mut u64,
        ahead: impl Fn(usize, u32) -> Option<Traced>,
    ) -> V3<R> {
        let sp = ShadingPoint {
            p: surf.sp.p.cast(),
            n: surf.sp.n.cast(),
            v: surf.sp.v.cast(),
        };
        let env = Environment {
            lights,
            ambient: self.scene.render.ambient.cast(),
            model: self.scene.render.model,
        };
        shade_with::<R, K>(
            &sp,
            material,
            &env,
            // Checked per light sample: one pixel of an area light with
            // billions of samples must still stop when cancelled.
            |li, s| {
                (!self.cancel.is_cancelled())
                    .then(|| light_uv(pixel, ps, li, s, lights[li].samples).map(R::of))
            },
            // Found ahead in precision `R`: narrowing back is exact.
            |li, s| {
                let t = ahead(li, s)?;
                Some((V3::<f64>::from_dvec(t.dir).cast::<R>(), R::of(t.dist)))
            },
            |li, ls, inc| {
                if !self.plan.occludable[li] {
                    return R::one();
                }
                *shadow_rays += 1;
                let visible = ahead(li, ls).and_then(|t| t.visible).unwrap_or_else(|| {
                    let l = DVec3::from(inc.dir.to_f64());
                    let (ray, t_min, t_max, skip) = self.shadow_query(surf, l, inc.dist.to_f64());
                    !self.accel.occluded(self.geometry, &ray, t_min, t_max, skip)
                });
                if visible {
                    R::one()
                } else {
                    R::zero()
                }
            },
        )
    }

    /// The shadow-ray query from the surface along the unit `l` to the
    /// light at distance `dist`: the offset ray, its range, and the
    /// primitive it must not see.
    fn shadow_query(&self, surf: &Surface, l: DVec3, dist: f64) -> ShadowQuery {
        let ng = surf.ng_toward_viewer;
        let side = if ng.dot(l) >= 0.0 { ng } else { -ng };
        let origin = offset_origin(surf.shadow_from, side);
        let dist = if dist.is_finite() {
            (DVec3::from(surf.sp.p.to_f64()) + l * dist - origin).length()
        } else {
            f64::INFINITY
        };
        // A triangle cannot shadow its own points; a sphere can (from inside).
        let skip = match surf.prim {
            Prim::Triangle(_) => Some(surf.prim),
            Prim::Sphere(_) => None,
        };
        (Ray64::new(origin, l), 0.0, dist, skip)
    }
}

/// The plan a render follows: the scene's, or the general one if forced.
pub fn plan_for(scene: &Scene, geometry: &Geometry, options: &RenderOptions) -> Plan {
    let shadows = scene.render.shadows && !options.no_shadows;
    let spp = options
        .samples_per_pixel
        .unwrap_or(scene.render.samples_per_pixel);
    if options.general {
        Plan::general(scene, geometry, shadows, spp)
    } else {
        Plan::new(scene, geometry, shadows, spp)
    }
}

/// A render waiting for its kernel type.
struct RenderJob<'r, 'a> {
    caster: &'r RayCaster<'a>,
    progress: &'r (dyn Fn(u64) + Sync),
}

impl KernelJob for RenderJob<'_, '_> {
    type Output = (Film, RenderStats);
    fn run<K: Kernel>(self) -> Self::Output {
        self.caster.render_with::<K>(self.progress)
    }
}

/// Hanika's shadow-terminator lift: the hit point moved, per vertex, onto
/// the tangent plane of that vertex's (unit) normal where it lies below it,
/// and blended barycentrically. Points above every tangent plane stay put.
fn hanika_lift(tri: &crate::geometry::Triangle, bary: [f64; 3], p: DVec3, flip: bool) -> DVec3 {
    let mut lifted = p;
    for ((vertex, normal), weight) in tri.p.iter().zip(tri.n).zip(bary) {
        let Some(mut n) = normal.try_normalize() else {
            continue;
        };
        if flip {
            n = -n;
        }
        let below = (p - *vertex).dot(n).min(0.0);
        lifted -= n * (below * weight);
    }
    lifted
}
