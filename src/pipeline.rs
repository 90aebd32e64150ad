//! The steps every command shares: load a scene, build its geometry and
//! BVH, render, and write the images with their metadata.

use std::path::Path;
use std::time::Instant;

use crate::accel::Accel;
use crate::budget;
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
