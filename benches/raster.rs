//! One 1024 x 1024 frame in `gouraud` and `phong` mode: a procedural mesh
//! (a finely tessellated sphere on a floor), and the OBJ named by
//! `$PHONGREF_BENCH_MESH` when set (framed by the camera of
//! docs/bvh-bench.md, two lights).
//!
//! `cargo bench --bench raster`; `PHONGREF_BENCH_MESH=path/to/mesh.obj cargo bench --bench raster`
//! (docs/benchmarks.md names the meshes its figures use).

use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use phongref::film::Film;
use phongref::geometry::Geometry;
use phongref::raster::{Mode, Rasterizer};
use phongref::scene::Scene;

#[path = "../tests/common/mod.rs"]
mod common;

use common::{directional, material, plane, point, sphere, SceneText};

/// A 1024 x 1024 camera, a point light and a sun, and the material `m`.
fn lit() -> SceneText {
    SceneText::new()
        .camera([0.0, 1.0, 4.0], [0.0, 0.0, 0.0], 45.0, 1024, 1024)
        .near_far(0.01, 100.0)
        .render("ambient = [0.1, 0.1, 0.1]")
        .light(point([3.0, 5.0, 4.0]).color([0.8, 0.8, 0.8]))
        .light(directional([-0.3, -1.0, -0.5]).color([0.4, 0.4, 0.4]))
        .material(
            material("m")
                .ka([0.2, 0.2, 0.2])
                .kd([0.7, 0.6, 0.5])
                .ks([0.5, 0.5, 0.5])
                .shininess(30.0),
        )
}

/// About 262k triangles of sphere and a floor.
fn procedural() -> Scene {
    let src = lit()
        .object(
            sphere()
                .center([0.0, 0.0, 0.0])
                .radius(1.2)
                .uv(256, 512)
                .material("m"),
        )
        .object(
            plane()
                .center([0.0, -1.2, 0.0])
                .normal([0.0, 1.0, 0.0])
                .size([8.0, 8.0])
                .material("m"),
        )
        .build();
    Scene::from_source(Path::new("procedural.toml"), &src).expect("procedural scene")
}

/// The mesh at `path`, framed by docs/bvh-bench.md's camera: eye at
/// c + r (0, 0.3, 2.5) looking at c, fov 45.
fn mesh_scene(path: &Path) -> Scene {
    let mesh = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let src = lit()
        .object(common::mesh(&mesh.display().to_string()).material("m"))
        .build();
    let mut scene = Scene::from_source(Path::new("mesh.toml"), &src).expect("mesh scene");
    let g = Geometry::build(&scene, true);
    let points = g.triangles.iter().flat_map(|t| t.p);
    let (lo, hi) = points.fold((DVec3::MAX, DVec3::MIN), |(lo, hi), p| {
        (lo.min(p), hi.max(p))
    });
    let (c, r) = ((lo + hi) / 2.0, (hi - lo).length() / 2.0);
    let cam = &mut scene.camera;
    cam.eye = c + DVec3::new(0.0, 0.3, 2.5) * r;
    cam.look_at = c;
    cam.near = 0.05 * r;
    cam.far = 10.0 * r;
    for l in &mut scene.lights {
        if let phongref::light::Emitter::Point { position } = &mut l.emitter {
            *position = phongref::real::V3::from_dvec(c + DVec3::new(1.5, 2.5, 1.5) * r);
        }
    }
    scene
}

fn bench_scene(c: &mut Criterion, name: &str, scene: &Scene) {
    let geometry = Geometry::build(scene, true);
    let r = Rasterizer::new(scene, &geometry);
    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    // The film persists across frames, as a GL framebuffer does.
    let mut film = Film::new(0, 0);
    for mode in [Mode::Gouraud, Mode::Phong] {
        group.bench_function(mode.name(), |b| b.iter(|| r.draw_into(mode, &mut film)));
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_scene(c, "raster_procedural_1024", &procedural());
    if let Some(path) = std::env::var_os("PHONGREF_BENCH_MESH") {
        let path = PathBuf::from(path);
        let name = path.file_stem().unwrap_or_default().to_string_lossy();
        bench_scene(c, &format!("raster_{name}_1024"), &mesh_scene(&path));
    }
}

criterion_group!(raster, benches);
criterion_main!(raster);
