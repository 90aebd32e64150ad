//! The steps every command shares: load a scene, build its geometry and
//! BVH, render, and write the images with their metadata.

use std::path::Path;
use std::time::Instant;

use crate::accel::Accel;
use crate::budget;
use crate::cancel::Cancel;
use crate::error::Result;
use crate::film::Film;
use crate::geometry::Geometry;
use crate::raycast::{RayCaster, RenderOptions, RenderStats};
use crate::scene::Scene;

/// A loaded scene with its geometry and BVH, and what that took.
pub struct Prepared {
    /// The validated scene.
    pub scene: Scene,
    /// Its world geometry.
    pub geometry: Geometry,
    /// The BVH over `geometry`.
    pub(crate) accel: Accel,
    /// Seconds to read and validate the scene and its meshes.
    pub load_s: f64,
    /// Seconds to build geometry and BVH.
    pub build_s: f64,
}

impl Prepared {
    /// Loads `path` and builds what the ray caster needs. `tessellate`
    /// replaces analytic spheres with the rasterizer's triangles.
    pub fn load(path: &Path, tessellate: bool) -> Result<Prepared> {
        let start = Instant::now();
        let scene = Scene::load(path)?;
        let load_s = start.elapsed().as_secs_f64();
        Ok(Self::from_scene(scene, tessellate, load_s))
    }

    /// Builds geometry and BVH for an already loaded scene.
    pub fn from_scene(scene: Scene, tessellate: bool, load_s: f64) -> Prepared {
        let start = Instant::now();
        let geometry = Geometry::build(&scene, tessellate);
        let accel = Accel::build(&geometry, scene.camera.eye.abs().max_element());
        Prepared {
            scene,
            geometry,
            accel,
            load_s,
            build_s: start.elapsed().as_secs_f64(),
        }
    }

    /// The plan a render with `options` follows: what it keeps, what it
    /// leaves out, and why.
    pub fn plan(&self, options: &RenderOptions) -> crate::plan::Plan {
        crate::raycast::plan_for(&self.scene, &self.geometry, options)
    }

    /// Ray-casts the scene; `progress` is called with the number of pixels
    /// of each finished tile.
    pub fn render(
        &self,
        options: &RenderOptions,
        progress: &(dyn Fn(u64) + Sync),
    ) -> (Film, RenderStats) {
        RayCaster::new(&self.scene, &self.geometry, &self.accel, options).render(progress)
    }

    /// [`Prepared::render`] that stops soon after `cancel` is set (it checks
    /// between tiles, pixel samples and light samples, so even one pixel
    /// of billions of samples stops within moments) and then returns
    /// [`crate::Error::Cancelled`] instead of an unfinished image. The image of a
    /// render that was not cancelled is [`Prepared::render`]'s, bit for bit.
    pub fn render_cancellable(
        &self,
        options: &RenderOptions,
        progress: &(dyn Fn(u64) + Sync),
        cancel: &Cancel,
    ) -> Result<(Film, RenderStats)> {
        cancel.check()?;
        let done = self.render_until(options, progress, cancel);
        cancel.check()?;
        Ok(done)
    }

    /// [`Prepared::render`], given up soon after `cancel` is set: the image
    /// is then unfinished, for the caller to throw away.
    pub(crate) fn render_until(
        &self,
        options: &RenderOptions,
        progress: &(dyn Fn(u64) + Sync),
        cancel: &Cancel,
    ) -> (Film, RenderStats) {
        RayCaster::new(&self.scene, &self.geometry, &self.accel, options)
            .with_cancel(cancel)
            .render(progress)
    }

    /// [`Prepared::load`] for a render with `options` on the current
    /// thread pool, refused with [`crate::Error::Memory`] before the geometry and
    /// BVH are built if the render's estimated peak memory
    /// ([`budget::Estimate::render`]) exceeds what the process may have.
    pub fn load_for(path: &Path, tessellate: bool, options: &RenderOptions) -> Result<Prepared> {
        let start = Instant::now();
        let scene = Scene::load(path)?;
        let threads = rayon::current_num_threads();
        budget::Estimate::render(&scene, tessellate, options, threads).check()?;
        let load_s = start.elapsed().as_secs_f64();
        Ok(Self::from_scene(scene, tessellate, load_s))
    }
}

/// Renders whose work (camera rays plus light samples evaluated) exceeds
/// this many units (about a minute at 20 million a second) are long: the
/// command line prints their estimate, work and time, before it starts
/// them.
pub const LONG_RENDER_WORK: u64 = 1 << 30;

/// Pixels of the probe render [`Prepared::estimate_work`] measures with.
const PROBE_PIXELS: f64 = 4096.0;

/// Most samples per pixel and per area light in the probe: enough work
/// per pixel that the probe measures tracing, not its own start-up.
const PROBE_SAMPLES: u32 = 64;

/// What a render will do, estimated before it starts. Its work is counted
/// in camera rays and light samples: each camera ray that hits evaluates
/// the equation once per light (per sample for area lights), and traces a
/// shadow ray for the samples that face the light and can be occluded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorkEstimate {
    /// Camera rays: pixels times samples per pixel, exactly.
    pub primary_rays: u64,
    /// Light samples evaluated, at most: one per camera ray and light, or
    /// per sample of an area light.
    pub light_samples: u64,
    /// Shadow rays: at most one per light sample of a light the plan can
    /// occlude; scaled by the share a probe traced, when one ran.
    pub shadow_rays: u64,
    /// Seconds the render takes at the rate a probe measured, when one
    /// ran.
    pub seconds: Option<f64>,
}

impl WorkEstimate {
    /// Camera rays and light samples: what [`LONG_RENDER_WORK`] counts.
    pub fn work(&self) -> u64 {
        self.primary_rays.saturating_add(self.light_samples)
    }

    /// True above [`LONG_RENDER_WORK`].
    pub fn is_long(&self) -> bool {
        self.work() > LONG_RENDER_WORK
    }

    /// `a long render: 3.07e3 camera rays, up to 1.23e13 light samples
    /// (about 0.00e0 shadow rays): about 2.1 days at the rate a probe
    /// measured on 2 threads`.
    pub fn describe(&self, threads: usize) -> String {
        let mut s = format!(
            "a long render: {:.2e} camera rays, up to {:.2e} light samples (about {:.2e} shadow rays)",
            self.primary_rays as f64, self.light_samples as f64, self.shadow_rays as f64
        );
        if let Some(t) = self.seconds {
            s += &format!(
                ": about {} at the rate a probe measured on {threads} thread{}",
                duration(t),
                if threads == 1 { "" } else { "s" }
            );
        }
        s
    }
}

/// The largest square `k * k <= n`, at least 1 (`n` small: f64 is exact).
fn largest_square(n: u32) -> u32 {
    let k = (f64::from(n).sqrt().floor() as u32).max(1);
    k * k
}

/// A duration for people: `42 s`, `12 min`, `3.4 hours`, `5.2 days`,
/// `7.0 years`.
pub fn duration(seconds: f64) -> String {
    const MIN: f64 = 60.0;
    const HOUR: f64 = 3600.0;
    const DAY: f64 = 86400.0;
    const YEAR: f64 = 365.25 * DAY;
    match seconds {
        s if s < MIN => format!("{s:.0} s"),
        s if s < HOUR => format!("{:.0} min", s / MIN),
        s if s < DAY => format!("{:.1} hours", s / HOUR),
        s if s < YEAR => format!("{:.1} days", s / DAY),
        s => format!("{:.1} years", s / YEAR),
    }
}

impl Prepared {
    /// The work of a render with `options`, bounded without tracing
    /// anything: see [`WorkEstimate`] (no time).
    pub fn work_bound(&self, options: &RenderOptions) -> WorkEstimate {
        self.work_through(&self.scene.camera, options)
    }

    /// [`Prepared::work_bound`] through `camera`.
    fn work_through(
        &self,
        camera: &crate::camera::Camera,
        options: &RenderOptions,
    ) -> WorkEstimate {
        let spp = options
            .samples_per_pixel
            .unwrap_or(self.scene.render.samples_per_pixel);
        let pixels = u64::from(camera.width) * u64::from(camera.height);
        let primary = pixels.saturating_mul(spp.into());
        let (samples, occludable) = self.samples_per_camera_ray(options);
        WorkEstimate {
            primary_rays: primary,
            light_samples: primary.saturating_mul(samples),
            shadow_rays: primary.saturating_mul(occludable),
            seconds: None,
        }
    }

    /// The light samples one camera ray evaluates at most, and those of
    /// them of lights the plan can occlude (the most shadow rays it asks).
    fn samples_per_camera_ray(&self, options: &RenderOptions) -> (u64, u64) {
        let plan = self.plan(options);
        let mut all = 0u64;
        let mut occludable = 0u64;
        for (l, &o) in self.scene.lights.iter().zip(&plan.occludable) {
            let n = match options.light_samples {
                Some(n) if l.is_area() => u64::from(n),
                _ if l.is_area() => u64::from(l.samples),
                _ => 1,
            };
            all = all.saturating_add(n);
            if o {
                occludable = occludable.saturating_add(n);
            }
        }
        (all, occludable)
    }

    /// [`Prepared::work_bound`], refined when the render is long
    /// ([`WorkEstimate::is_long`]) by a probe: the same view at about
    /// 4096 pixels (16 tiles, enough to share among threads), at most 64
    /// samples per pixel (a square) and 64 per area light (and again with
    /// one per area light, to tell the time of a camera ray from that of a
    /// light sample), each rendered once to warm up and then for 0.1 s, to
    /// measure those times and the share of the shadow-ray bound actually
    /// traced. Cancellable like a render.
    pub fn estimate_work(&self, options: &RenderOptions, cancel: &Cancel) -> Result<WorkEstimate> {
        let bound = self.work_bound(options);
        if !bound.is_long() {
            return Ok(bound);
        }
        let cam = &self.scene.camera;
        let scale = (PROBE_PIXELS / (f64::from(cam.width) * f64::from(cam.height))).sqrt();
        let side = |n: u32| ((f64::from(n) * scale.min(1.0)).round() as u32).max(1);
        let camera = crate::camera::Camera {
            width: side(cam.width),
            height: side(cam.height),
            ..cam.clone()
        };
        let spp = options
            .samples_per_pixel
            .unwrap_or(self.scene.render.samples_per_pixel);
        let lights = self.scene.lights.iter().filter(|l| l.is_area());
        let most = lights.map(|l| l.samples).max();
        let light_samples = options.light_samples.or(most).unwrap_or(1);
        let probe = |samples: u32| RenderOptions {
            samples_per_pixel: Some(largest_square(spp.min(PROBE_SAMPLES))),
            light_samples: Some(samples),
            aovs: crate::aov::AovSet::default(),
            ..options.clone()
        };
        // The time of a camera ray and of a light sample, apart: from two
        // probes that differ only in light samples when there are several
        // (a camera ray costs far more than a light sample).
        let many = probe(light_samples.min(PROBE_SAMPLES));
        let (seconds, stats) = self.time_probe(&camera, &many, cancel)?;
        let work = self.work_through(&camera, &many);
        let (per_ray, per_sample) = if light_samples > 1 {
            let one = probe(1);
            let (seconds_one, _) = self.time_probe(&camera, &one, cancel)?;
            let work_one = self.work_through(&camera, &one);
            let extra = work
                .light_samples
                .saturating_sub(work_one.light_samples)
                .max(1);
            let per_sample = ((seconds - seconds_one) / extra as f64).max(0.0);
            let rest = seconds_one - per_sample * work_one.light_samples as f64;
            (rest.max(0.0) / work.primary_rays.max(1) as f64, per_sample)
        } else {
            let per = seconds / work.work().max(1) as f64;
            (per, per)
        };
        let shadow = if work.shadow_rays == 0 {
            0.0
        } else {
            stats.shadow_rays as f64 / work.shadow_rays as f64
        };
        let seconds = bound.primary_rays as f64 * per_ray + bound.light_samples as f64 * per_sample;
        Ok(WorkEstimate {
            shadow_rays: (bound.shadow_rays as f64 * shadow) as u64,
            seconds: Some(seconds),
            ..bound
        })
    }

    /// Seconds per render of the probe `options` through `camera` (one
    /// warm-up run for cold caches and sleeping workers, then runs timed
    /// for a tenth of a second), and its counts.
    fn time_probe(
        &self,
        camera: &crate::camera::Camera,
        options: &RenderOptions,
        cancel: &Cancel,
    ) -> Result<(f64, RenderStats)> {
        let caster = RayCaster::new(&self.scene, &self.geometry, &self.accel, options)
            .with_camera(camera.clone())
            .with_cancel(cancel);
        let mut stats = caster.render(&|_| {}).1;
        cancel.check()?;
        let mut runs = 0u32;
        let start = Instant::now();
        while start.elapsed().as_secs_f64() < 0.1 && runs < 1000 {
            stats = caster.render(&|_| {}).1;
            cancel.check()?;
            runs += 1;
        }
        Ok((start.elapsed().as_secs_f64() / f64::from(runs), stats))
    }
}

/// Writes an image of `scene` as every command does: the EXR with the
/// header attributes of [`exr_attributes`] (`described`: the settings
/// used), and the 8-bit PNG beside it when `png` is given.
pub fn write_images(
    film: &Film,
    scene: &Scene,
    described: &str,
    (exr, png): (&Path, Option<&Path>),
    srgb: bool,
) -> Result<()> {
    film.write_exr(exr, &exr_attributes(scene, described))?;
    if let Some(png) = png {
        film.write_png(png, srgb)?;
    }
    Ok(())
}

/// The EXR header attributes phongref writes: version, the scene's SHA-256
/// and the options used.
pub fn exr_attributes(scene: &Scene, options: &str) -> Vec<(String, String)> {
    vec![
        ("phongref:version".into(), env!("CARGO_PKG_VERSION").into()),
        ("phongref:scene".into(), scene.file.display().to_string()),
        ("phongref:scene_sha256".into(), scene.sha256.clone()),
        ("phongref:options".into(), options.into()),
    ]
}

/// The `phongref:options` EXR attribute of a reference render: the
/// tessellation choice and the effective settings
/// (`render tessellate=false shadows=true spp=1 ...`).
pub fn render_description(tessellate: bool, options: &RenderOptions, scene: &Scene) -> String {
    format!("render tessellate={tessellate} {}", options.describe(scene))
}

/// What one reference render cost and counted: `phongref render --json`,
/// and each scene's `stats` in a corpus manifest. The times and `mrays`
/// vary from run to run; the counts do not.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderSummary {
    /// Seconds to read and validate the scene and its meshes.
    pub load_s: f64,
    /// Seconds to build geometry and BVH.
    pub build_s: f64,
    /// Seconds to ray-cast.
    pub render_s: f64,
    /// Camera rays traced.
    pub primary_rays: u64,
    /// Shadow rays traced.
    pub shadow_rays: u64,
    /// Millions of rays (camera and shadow) a second.
    pub mrays: f64,
    /// Worker threads.
    pub threads: usize,
    /// NaN values repaired.
    pub nan_values: u64,
    /// Values beyond the image's range held at its largest.
    pub saturated_values: u64,
}

impl RenderSummary {
    /// The summary of a render of `prepared` that gave `stats` in
    /// `render_s` seconds on `threads` workers.
    pub fn new(
        prepared: &Prepared,
        stats: &RenderStats,
        render_s: f64,
        threads: usize,
    ) -> RenderSummary {
        let rays = stats.primary_rays + stats.shadow_rays;
        RenderSummary {
            load_s: prepared.load_s,
            build_s: prepared.build_s,
            render_s,
            primary_rays: stats.primary_rays,
            shadow_rays: stats.shadow_rays,
            mrays: rays as f64 / render_s.max(1e-9) / 1e6,
            threads,
            nan_values: stats.repairs.nan_values,
            saturated_values: stats.repairs.saturated_values,
        }
    }

    /// The `--json` object, its keys in the order above.
    pub fn json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }

    /// The summary line's tail: `0.012 s (load 0.001 s, build 0.000 s),
    /// 1024 primary + 2048 shadow rays, 25.60 Mrays/s, 2 threads`.
    pub fn text(&self) -> String {
        format!(
            "{:.3} s (load {:.3} s, build {:.3} s), {} primary + {} shadow rays, {:.2} Mrays/s, {} threads",
            self.render_s,
            self.load_s,
            self.build_s,
            self.primary_rays,
            self.shadow_rays,
            self.mrays,
            self.threads
        )
    }
}
