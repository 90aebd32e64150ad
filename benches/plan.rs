//! The scene plan's gain: lean kernel against the forced general path, on a
//! diffuse-only single-light scene and on a scene whose shadows cannot occur.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use phongref::pipeline::Prepared;
use phongref::raycast::RenderOptions;
use phongref::scene::Scene;

#[path = "../tests/common/mod.rs"]
mod common;

use common::{directional, material, point, sphere, SceneText, Table};

/// A sphere in `material`, lit by `light`, 256 x 256.
fn sphere_scene(light: Table, material: Table) -> String {
    SceneText::new()
        .camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 30.0, 256, 256)
        .render("ambient = [0.1, 0.1, 0.1]")
        .light(light)
        .material(material)
        .object(sphere().material("matte"))
        .build()
}

fn scenes() -> Vec<(&'static str, String)> {
    let matte = || material("matte").ka([0.2, 0.2, 0.2]).kd([0.7, 0.6, 0.5]);
    let diffuse = sphere_scene(directional([-1.0, -1.0, -1.0]), matte());
    let glossy_point = sphere_scene(
        point([2.0, 3.0, 4.0]).attenuation([1.0, 0.1, 0.01]),
        matte().ks([0.5, 0.5, 0.5]).shininess(40.0),
    );
    vec![
        ("diffuse_directional", diffuse),
        ("glossy_point_no_shadow_possible", glossy_point),
    ]
}

fn bench(c: &mut Criterion) {
    for (name, src) in scenes() {
        let scene = Scene::from_source(Path::new("bench.toml"), &src).expect("bench scene");
        let prepared = Prepared::from_scene(scene, false, 0.0);
        let mut group = c.benchmark_group(name);
        for (label, general) in [("plan", false), ("general", true)] {
            let options = RenderOptions {
                general,
                ..RenderOptions::default()
            };
            group.bench_function(label, |b| b.iter(|| prepared.render(&options, &|_| {})));
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
