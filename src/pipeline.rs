//! The steps every command shares: load a scene, build its geometry and
//! BVH, render, and write the images with their metadata.

use std::path::Path;
use std::time::Instant;

use crate::accel::Accel;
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

    /// Ray-casts the scene.
    pub fn render(
        &self,
        options: &RenderOptions,
        progress: &(dyn Fn(u64) + Sync),
    ) -> (Film, RenderStats) {
        RayCaster::new(&self.scene, &self.geometry, &self.accel, options).render(progress)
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
