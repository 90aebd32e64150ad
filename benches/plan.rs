//! The scene plan's gain: lean kernel against the forced general path, on a
//! diffuse-only single-light scene and on a scene whose shadows cannot occur.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use phongref::pipeline::Prepared;
use phongref::raycast::RenderOptions;
use phongref::scene::Scene;

const DIFFUSE: &str = r#"
[camera]
eye = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 30.0
width = 256
height = 256
near = 0.1
far = 100.0

[render]
ambient = [0.1, 0.1, 0.1]

[[light]]
kind = "directional"
direction = [-1.0, -1.0, -1.0]

[[material]]
name = "matte"
ka = [0.2, 0.2, 0.2]
kd = [0.7, 0.6, 0.5]

[[object]]
shape = "sphere"
material = "matte"
"#;

fn scenes() -> Vec<(&'static str, String)> {
    let glossy_point = DIFFUSE
        .replace(
            "kd = [0.7, 0.6, 0.5]",
            "kd = [0.7, 0.6, 0.5]\nks = [0.5, 0.5, 0.5]\nshininess = 40.0",
        )
        .replace(
            "kind = \"directional\"\ndirection = [-1.0, -1.0, -1.0]",
            "kind = \"point\"\nposition = [2.0, 3.0, 4.0]\nattenuation = [1.0, 0.1, 0.01]",
        );
    vec![
        ("diffuse_directional", DIFFUSE.to_string()),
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
