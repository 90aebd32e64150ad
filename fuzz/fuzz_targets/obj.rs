//! OBJ (and MTL) text through the line scan, tobj, material checks,
//! geometry, BVH and a tiny render of the mesh, and through bvh-bench's
//! loader (the same, plus its coordinate bound): no panic, every error
//! names the OBJ, every pixel finite.
//!
//! The input is `OBJ [0xFF MTL]`: the part after the first 0xFF byte (never
//! valid UTF-8, so never part of a text file) is written as `m.mtl`, and
//! `mtllib m.mtl` is prepended to the OBJ if it names no library itself.

#![no_main]

#[path = "common.rs"]
mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

use glam::DVec3;
use libfuzzer_sys::fuzz_target;
use phongref::pipeline::Prepared;
use phongref::raycast::RenderOptions;
use phongref::scene::{Scene, Shape};

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| common::scratch("obj", &[]))
}

/// The scene around the mesh: a generic view first; `fit` then frames the
/// mesh's bounding box.
fn scene_text(eye: DVec3, look_at: DVec3, r: f64) -> String {
    let light = eye + DVec3::new(0.0, 2.0 * r, 0.0);
    let area = look_at + DVec3::new(-2.0 * r, 2.0 * r, 0.0);
    format!(
        r#"[camera]
eye = [{:?}, {:?}, {:?}]
look_at = [{:?}, {:?}, {:?}]
up = [0.0, 1.0, 0.0]
fov_y = 40.0
width = 8
height = 8
near = {:?}
far = {:?}

[render]
terminator = "hanika"

[[light]]
kind = "point"
position = [{:?}, {:?}, {:?}]

[[light]]
kind = "directional"
direction = [-1.0, -2.0, -0.5]

[[light]]
kind = "sphere"
center = [{:?}, {:?}, {:?}]
radius = {:?}
samples = 4

[[object]]
mesh = "m.obj"
"#,
        eye.x,
        eye.y,
        eye.z,
        look_at.x,
        look_at.y,
        look_at.z,
        r * 1e-3,
        r * 1e3,
        light.x,
        light.y,
        light.z,
        area.x,
        area.y,
        area.z,
        r * 0.1,
    )
}

fn bounds(scene: &Scene) -> Option<(DVec3, DVec3)> {
    let Shape::Mesh(mesh) = &scene.objects[0].shape else {
        unreachable!()
    };
    let mut used = mesh
        .indices
        .iter()
        .flatten()
        .map(|&i| mesh.positions[i as usize]);
    let first = used.next()?;
    Some(used.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
}

fn render(scene: Scene) {
    // Smooth (with the terminator lift) and flat.
    let mut flat = scene.clone();
    flat.objects[0].smooth = false;
    for scene in [scene, flat] {
        common::render_and_check(
            &Prepared::from_scene(scene, true, 0.0),
            &RenderOptions::default(),
        );
    }
}

fuzz_target!(|data: &[u8]| {
    let (obj, mtl) = match data.iter().position(|&b| b == 0xFF) {
        Some(i) => (&data[..i], Some(&data[i + 1..])),
        None => (data, None),
    };
    let dir = dir();
    let (obj_path, mtl_path) = (dir.join("m.obj"), dir.join("m.mtl"));
    let mut text = Vec::new();
    if mtl.is_some() && !obj.windows(6).any(|w| w == b"mtllib") {
        text.extend_from_slice(b"mtllib m.mtl\n");
    }
    text.extend_from_slice(obj);
    std::fs::write(&obj_path, &text).unwrap();
    match mtl {
        Some(mtl) => std::fs::write(&mtl_path, mtl).unwrap(),
        None => {
            let _ = std::fs::remove_file(&mtl_path);
        }
    }
    // bvh-bench's loader is the scene's: a mesh, checked, or an error.
    match phongref::bvhbench::Mesh::load_obj(&obj_path) {
        Ok(mesh) => {
            let n = mesh.positions.len() as u32;
            assert!(!mesh.is_empty() && mesh.indices.iter().flatten().all(|&i| i < n));
            assert!(mesh.positions.iter().flatten().all(|x| x.abs() <= 1e15));
        }
        Err(e) => common::check_error(&e),
    }
    let scene_file = dir.join("s.toml");
    let generic = scene_text(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, 1.0);
    let scene = match Scene::from_source(&scene_file, &generic) {
        Ok(scene) => scene,
        // The OBJ, its MTL, or whatever other library the OBJ names.
        Err(e) => return common::check_error(&e),
    };
    // Frame the mesh when its size allows a valid camera; else keep the
    // generic view.
    let framed = bounds(&scene).and_then(|(lo, hi)| {
        let c = (lo + hi) * 0.5;
        let r = ((hi - lo).length() * 0.5).max(c.abs().max_element() * 1e-9);
        let eye = c + DVec3::new(0.3, 0.4, 1.0).normalize() * (3.0 * r);
        Scene::from_source(&scene_file, &scene_text(eye, c, r)).ok()
    });
    render(framed.unwrap_or(scene));
});
