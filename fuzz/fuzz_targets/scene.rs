//! Scene text (TOML and JSON) through parsing, validation, geometry, BVH
//! and a tiny render: no panic, every error names a file, every pixel
//! finite.

#![no_main]

#[path = "common.rs"]
mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use phongref::pipeline::Prepared;
use phongref::raycast::RenderOptions;
use phongref::scene::{Scene, Shape, Tessellation};

/// Scenes with more pixels are rendered at a reduced size.
const MAX_PIXELS: u64 = 4096;
/// Rays (primary and shadow) one render may trace before the sample counts
/// are overridden down.
const MAX_RAYS: u64 = 200_000;
/// Triangles a tessellated render may have (otherwise only the analytic
/// render runs).
const MAX_TRIANGLES: u64 = 50_000;

/// The folder the scene is "in": the meshes the seed scenes name are there.
fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        common::scratch(
            "scene",
            &[
                ("m.obj", include_str!("../corpus/obj/cube.obj")),
                (
                    "meshes/two_tone.obj",
                    include_str!("../../reference/meshes/two_tone.obj"),
                ),
                (
                    "meshes/two_tone.mtl",
                    include_str!("../../reference/meshes/two_tone.mtl"),
                ),
            ],
        )
    })
}

fn triangles(scene: &Scene) -> u64 {
    scene
        .objects
        .iter()
        .map(|o| match &o.shape {
            Shape::Mesh(m) => m.len() as u64,
            Shape::Plane { .. } => 2,
            Shape::Sphere { tessellation, .. } => match *tessellation {
                Tessellation::Uv { stacks, slices } => 2 * slices as u64 * (stacks as u64 - 1),
                Tessellation::Ico { subdivisions } => 20u64 << (2 * subdivisions.min(20)),
            },
        })
        .sum()
}

/// Scales the image down to at most `max` pixels, keeping its shape.
fn shrink(scene: &mut Scene, max: u64) {
    let cam = &mut scene.camera;
    let pixels = cam.width as u64 * cam.height as u64;
    if pixels > max {
        let s = (max as f64 / pixels as f64).sqrt();
        cam.width = ((cam.width as f64 * s) as u32).clamp(1, max as u32);
        cam.height = ((cam.height as f64 * s) as u32).clamp(1, (max / cam.width as u64) as u32);
    }
}

fn rays(scene: &Scene, options: &RenderOptions) -> u64 {
    let cam = &scene.camera;
    let per_sample: u64 = 1 + scene
        .lights
        .iter()
        .map(|l| match options.light_samples {
            Some(n) if l.is_area() => n as u64,
            _ => l.samples as u64,
        })
        .sum::<u64>();
    let spp = options
        .samples_per_pixel
        .unwrap_or(scene.render.samples_per_pixel);
    cam.width as u64 * cam.height as u64 * spp as u64 * per_sample
}

fn render(mut scene: Scene) {
    // A tiny version of the same view, with the work capped.
    shrink(&mut scene, MAX_PIXELS);
    let mut options = RenderOptions::default();
    if rays(&scene, &options) > MAX_RAYS {
        options.samples_per_pixel = Some(1);
        options.light_samples = Some(1);
        let per_pixel =
            rays(&scene, &options) / (scene.camera.width as u64 * scene.camera.height as u64);
        shrink(&mut scene, (MAX_RAYS / per_pixel).max(1));
    }
    let tessellated = (triangles(&scene) <= MAX_TRIANGLES).then(|| scene.clone());
    common::render_and_check(&Prepared::from_scene(scene, false, 0.0), &options);
    if let Some(scene) = tessellated {
        common::render_and_check(&Prepared::from_scene(scene, true, 0.0), &options);
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    for name in ["fuzz.toml", "fuzz.json"] {
        let file = dir().join(name);
        match Scene::from_source(&file, src) {
            Ok(scene) => render(scene),
            Err(e) => common::check_error(&e),
        }
    }
});
