//! The scene plan: its decisions, and the proof that the lean kernels give
//! the same bits as the general path on every reference and stiff scene.

use crate::common;

use phongref::pipeline::Prepared;
use phongref::raycast::{Precision, RenderOptions};

fn reference_sources() -> Vec<(String, String)> {
    common::reference_scenes()
        .into_iter()
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect()
}

/// Stiff variants of the reference scenes (the cases of tests/stiff_cases.rs
/// that change what the plan may leave out).
fn stiff_sources() -> Vec<(String, String)> {
    let sphere = include_str!("../reference/single_sphere.toml");
    let three = include_str!("../reference/three_spheres.toml");
    let spot = include_str!("../reference/spotlight.toml");
    let v = vec![
        (
            "shininess 1e9",
            sphere.replace("shininess = 32.0", "shininess = 1e9"),
        ),
        (
            "diffuse only",
            sphere.replace("ks = [0.5, 0.5, 0.5]", "ks = [0.0, 0.0, 0.0]"),
        ),
        (
            "camera inside the sphere, light outside",
            sphere.replace("eye = [0.0, 0.0, 5.0]", "eye = [0.0, 0.0, 0.5]"),
        ),
        (
            "near plane cuts the sphere",
            sphere.replace("near = 0.1", "near = 4.5"),
        ),
        (
            "one-sided inside",
            sphere
                .replace("eye = [0.0, 0.0, 5.0]", "eye = [0.0, 0.0, 0.5]")
                .replace("[render]", "[render]\ntwo_sided = false"),
        ),
        (
            "tessellated coarse sphere",
            sphere.replace(
                "radius = 1.0",
                "radius = 1.0\ntessellation = { kind = \"uv\", stacks = 6, slices = 8 }",
            ),
        ),
        (
            "touching light k0 = 0",
            three
                .replace(
                    "attenuation = [1.0, 0.05, 0.02]",
                    "attenuation = [0.0, 0.0, 1.0]",
                )
                .replace("position = [2.0, 5.0, 3.0]", "position = [0.0, 0.0, 0.0]"),
        ),
        (
            "intensity 1e30",
            three.replace("color = [1.6, 1.6, 1.5]", "color = [1e30, 1e30, 1e30]"),
        ),
        (
            "spot cutoff 90 exponent 0",
            spot.replace("cutoff = 25.0", "cutoff = 90.0")
                .replace("exponent = 10.0", "exponent = 0.0"),
        ),
        (
            "spot cutoff 180 exponent 1e4",
            spot.replace("cutoff = 25.0", "cutoff = 180.0")
                .replace("exponent = 10.0", "exponent = 1e4"),
        ),
        (
            "supersampled",
            three.replace("[render]", "[render]\nsamples_per_pixel = 4"),
        ),
    ];
    v.into_iter().map(|(a, b)| (a.to_string(), b)).collect()
}

fn render(src: &str, tessellate: bool, general: bool, precision: Precision) -> (Vec<u32>, u64) {
    let prepared = Prepared::from_scene(common::scene(src), tessellate, 0.0);
    let options = RenderOptions {
        general,
        precision,
        ..RenderOptions::default()
    };
    let (film, stats) = prepared.render(&options, &|_| {});
    let bits = film
        .rgb
        .iter()
        .chain(&film.alpha)
        .map(|v| v.to_bits())
        .collect();
    (bits, stats.shadow_rays)
}

#[test]
fn lean_kernels_give_the_same_bits_as_the_general_path() {
    let mut lean_shadow_rays = 0;
    let mut general_shadow_rays = 0;
    for (name, src) in reference_sources().into_iter().chain(stiff_sources()) {
        for tessellate in [false, true] {
            for precision in [Precision::F64, Precision::F32] {
                let (lean, lean_rays) = render(&src, tessellate, false, precision);
                let (general, general_rays) = render(&src, tessellate, true, precision);
                assert!(
                    lean == general,
                    "{name} (tessellate {tessellate}, {precision:?}): the plan changed the image"
                );
                assert!(lean_rays <= general_rays);
                lean_shadow_rays += lean_rays;
                general_shadow_rays += general_rays;
            }
        }
    }
    // The plan did leave work out somewhere.
    assert!(lean_shadow_rays < general_shadow_rays);
}

fn plan_of(src: &str, tessellate: bool) -> phongref::plan::Plan {
    let prepared = Prepared::from_scene(common::scene(src), tessellate, 0.0);
    prepared.plan(&RenderOptions::default())
}

#[test]
fn the_plan_leaves_out_exactly_what_the_scene_does_not_need() {
    let sphere = include_str!("../reference/single_sphere.toml");
    let p = plan_of(sphere, false);
    assert!(p.specular && p.diffuse && p.ambient && !p.emission);
    assert!(!p.spot && !p.attenuation && !p.area && !p.supersampling);
    assert!(
        !p.shadows(),
        "a lone analytic sphere seen from outside casts no shadow"
    );
    assert!(p.explain().contains("skip shadow rays"));
    // Tessellated, the same sphere can shadow itself near the terminator.
    assert!(plan_of(sphere, true).shadows());
    // Seen from inside, two-sided, a light outside can be blocked.
    assert!(plan_of(
        &sphere.replace("eye = [0.0, 0.0, 5.0]", "eye = [0.0, 0.0, 0.5]"),
        false
    )
    .shadows());
    let diffuse = plan_of(
        &sphere.replace("ks = [0.5, 0.5, 0.5]", "ks = [0.0, 0.0, 0.0]"),
        false,
    );
    assert!(!diffuse.specular && diffuse.explain().contains("skip specular term"));
    let every = plan_of(include_str!("../reference/every_light.toml"), false);
    assert!(every.spot && every.attenuation && every.area && every.shadows());
    let three = plan_of(include_str!("../reference/three_spheres.toml"), false);
    assert!(three.attenuation && !three.spot && three.shadows());
    let no_shadows = plan_of(
        &include_str!("../reference/three_spheres.toml")
            .replace("[render]", "[render]\nshadows = false"),
        false,
    );
    assert!(!no_shadows.shadows() && no_shadows.explain().contains("shadows are off"));
}

#[test]
fn the_lean_path_traces_no_shadow_rays_where_none_can_be_blocked() {
    let sphere = include_str!("../reference/single_sphere.toml");
    let (_, lean) = render(sphere, false, false, Precision::F64);
    let (_, general) = render(sphere, false, true, Precision::F64);
    assert_eq!(lean, 0);
    assert!(general > 1000, "{general}");
}

#[test]
fn the_rasterizer_gives_the_same_bits_with_its_plan_and_the_general_path() {
    use phongref::geometry::Geometry;
    use phongref::raster::{Mode, Rasterizer};
    for (name, src) in reference_sources().into_iter().chain(stiff_sources()) {
        let scene = common::scene(&src);
        let geometry = Geometry::build(&scene, true);
        let lean = Rasterizer::new(&scene, &geometry);
        let general = Rasterizer::general(&scene, &geometry);
        assert!(
            !lean.plan().shadows(),
            "the rasterizer never traces shadows"
        );
        for mode in [Mode::Flat, Mode::Gouraud, Mode::Phong] {
            let (a, _) = lean.draw(mode);
            let (b, _) = general.draw(mode);
            let bits =
                |f: &phongref::film::Film| f.rgb.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert!(
                bits(&a) == bits(&b),
                "{name} {mode:?}: the plan changed the raster image"
            );
        }
    }
}
