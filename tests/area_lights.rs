//! Area lights (rect, disk, sphere) and supersampling: convergence to
//! closed forms, shadows and penumbrae, determinism.

use crate::common;

use common::{disk, material, plane, point, rect, sphere_light, SceneText, Table};

use approx::assert_relative_eq;
use phongref::film::Film;
use phongref::raycast::RenderOptions;

/// Looking straight down at a diffuse floor (y = 0) from y = `height`
/// with a field of view of `fov_y`; 33 x 33 so that pixel (16, 16) looks
/// exactly at the origin.
fn looking_down(height: f64, fov_y: f64) -> SceneText {
    SceneText::new()
        .camera([0.0, height, 0.0], [0.0, 0.0, 0.0], fov_y, 33, 33)
        .up([0.0, 0.0, -1.0])
        .render("ambient = [0.1, 0.1, 0.1]")
        .material(material("floor").ka([1.0, 1.0, 1.0]).kd([0.5, 0.5, 0.5]))
        .object(plane().size([40.0, 40.0]).material("floor"))
}

/// The floor from y = 5, fov 60, lit by `light`.
fn top_down(light: Table) -> String {
    looking_down(5.0, 60.0).light(light).build()
}

fn render_with(src: &str, light_samples: Option<u32>, spp: Option<u32>) -> Film {
    let options = RenderOptions {
        light_samples,
        samples_per_pixel: spp,
        ..RenderOptions::default()
    };
    common::render_scene(common::scene(src), &options)
}

/// Centre pixel of a disk light of radius R at height h with f_att = 1/d^2:
/// the mean over the disk of cos(theta) / d^2 is (2 / R^2)(1 - h / sqrt(h^2 + R^2)).
///
/// The errors at 1, 4, 16, 64, 256 and 1024 samples are the figures
/// docs/numerics.md states, each asserted within a factor of 2 either way
/// (max_relative = 0.5 is the band [x / 2, 2 x]): the sample positions are
/// a fixed hash, so the errors are a property of the code.
#[test]
fn disk_light_converges_to_the_closed_form_irradiance() {
    let (h, r) = (2.0f64, 1.5f64);
    let src = top_down(
        disk([0.0, h, 0.0], [0.0, -1.0, 0.0], r)
            .color([1.0, 1.0, 1.0])
            .attenuation([0.0, 0.0, 1.0]),
    );
    let exact = 0.1 + 0.5 * (2.0 / (r * r)) * (1.0 - h / (h * h + r * r).sqrt());
    let stated = [1.6e-2, 1.9e-3, 2.9e-3, 9.5e-5, 2.9e-4, 3.5e-5];
    let mut errors = Vec::new();
    for (n, stated) in [1, 4, 16, 64, 256, 1024].into_iter().zip(stated) {
        let film = render_with(&src, Some(n), None);
        let error = ((film.pixel(16, 16)[0] as f64) - exact).abs();
        assert_relative_eq!(error, stated, max_relative = 0.5);
        errors.push(error);
    }
    // Converged at 1024 stratified samples (the integrand is smooth).
    assert!(errors[5] < 2e-4 * exact, "errors {errors:?}, exact {exact}");
    // The error falls as samples grow.
    assert!(
        errors[5] < errors[3] && errors[3] < errors[1] && errors[1] < errors[0],
        "errors {errors:?}"
    );
}

/// A 1 cm square light 10 m away is a point light at its centre to within
/// the relative variation of 1/d^2 and N.L over the square: 1e-4 here.
#[test]
fn small_far_rect_light_matches_a_point_light() {
    let rect = rect([1.995, 10.0, -0.005], [0.01, 0.0, 0.0], [0.0, 0.0, 0.01])
        .color([50.0, 50.0, 50.0])
        .attenuation([0.0, 0.0, 1.0])
        .samples(16);
    let point = point([2.0, 10.0, 0.0])
        .color([50.0, 50.0, 50.0])
        .attenuation([0.0, 0.0, 1.0]);
    let a = common::render(&top_down(rect));
    let b = common::render(&top_down(point));
    for (x, y) in a.rgb.iter().zip(&b.rgb) {
        assert_relative_eq!(x, y, max_relative = 1e-4);
    }
}

/// A large occluder (a horizontal plane covering x < 0 at y = 1) under a
/// rect light spanning x in [-1, 1] at y = 3, seen from under the blocker;
/// with `shadows = false` when not `shadows`.
fn under_the_blocker(shadows: bool) -> String {
    let scene = looking_down(0.9, 120.0)
        .material(material("blocker").kd([0.0, 0.0, 0.0]))
        .object(
            plane()
                .center([-10.0, 1.0, 0.0])
                .normal([0.0, -1.0, 0.0])
                .size([20.0, 20.0])
                .material("blocker"),
        )
        .light(rect([-1.0, 3.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]).color([1.0, 1.0, 1.0]));
    if shadows {
        scene.build()
    } else {
        scene.render("shadows = false").build()
    }
}

#[test]
fn umbra_is_exactly_ambient_and_full_light_has_no_shadow_loss_at_any_sample_count() {
    // The camera sits under the blocker (y = 0.9) and sees the floor for
    // x in +-1.56: umbra for x < -0.5, full light for x > 0.5.
    let src = under_the_blocker(true);
    let no_shadow = under_the_blocker(false);
    for n in [4, 16, 64, 256] {
        let film = render_with(&src, Some(n), None);
        let free = render_with(&no_shadow, Some(n), None);
        // Umbra: floor far left (x ~ -1.4 at y = 0) sees no part of the light.
        assert_eq!(film.pixel(2, 16), [0.1, 0.1, 0.1], "umbra at {n} samples");
        // Fully lit floor on the right: identical to the unshadowed render.
        assert_eq!(
            film.pixel(31, 16),
            free.pixel(31, 16),
            "full light at {n} samples"
        );
    }
}

#[test]
fn penumbra_profile_is_monotonic_across_the_edge() {
    let src = under_the_blocker(true);
    let no_shadow = under_the_blocker(false);
    let film = render_with(&src, Some(1024), None);
    let free = render_with(&no_shadow, Some(1024), None);
    let vis: Vec<f64> = (0..33)
        .map(|i| {
            // The ambient term, 0.1 rounded to f32, is what the image holds.
            let lit = (film.pixel(i, 16)[0] - 0.1f32) as f64;
            let full = (free.pixel(i, 16)[0] - 0.1f32) as f64;
            lit / full
        })
        .collect();
    assert!(vis[2] == 0.0 && vis[31] == 1.0, "{vis:?}");
    let interior = vis.iter().filter(|v| **v > 0.0 && **v < 1.0).count();
    assert!(interior >= 8, "a real penumbra: {vis:?}");
    for w in vis.windows(2) {
        assert!(w[1] >= w[0] - 1e-9, "not monotonic: {vis:?}");
    }
}

#[test]
fn sphere_light_matches_its_surface_average() {
    // A sphere light far above: its points average to nearly a point light
    // at the centre (symmetric: the 1/d^2 mean over a sphere's surface at
    // distance D from a point is exactly 1/(D^2 - r^2)).
    let sphere = sphere_light([0.0, 4.0, 0.0], 1.0)
        .attenuation([0.0, 0.0, 1.0])
        .samples(1024);
    let film = common::render(&top_down(sphere));
    // Points q on the sphere below the horizon of p still count (no emitter
    // cosine, not geometry): the mean of (q - p).n / |q - p|^3 over the
    // sphere is (c - p).n / D^3 (the field of a uniform shell), D = 4.
    let exact = 0.1 + 0.5 * (4.0 / 64.0);
    let got = film.pixel(16, 16)[0] as f64;
    assert_relative_eq!(got, exact, max_relative = 1e-3);
}

#[test]
fn supersampling_gives_coverage_and_box_filtered_colour() {
    // An emissive plane whose edge x = 0.05 crosses the centre pixel.
    let src = SceneText::new()
        .camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 30.0, 33, 33)
        .render("background = [0.0, 0.0, 1.0]")
        .render("samples_per_pixel = 16")
        .material(material("glow").emission([1.0, 0.0, 0.0]))
        .object(
            plane()
                .center([-4.975, 0.0, 0.0])
                .normal([0.0, 0.0, 1.0])
                .size([10.0, 10.0])
                .material("glow"),
        )
        .build();
    let film = common::render(&src);
    let a = film.coverage(16, 16);
    assert!(a > 0.0 && a < 1.0, "edge pixel coverage {a}");
    assert_eq!(
        film.pixel(16, 16),
        [a, 0.0, 1.0 - a],
        "box filter of the samples"
    );
    assert_eq!(film.coverage(0, 16), 1.0);
    assert_eq!(film.coverage(32, 16), 0.0);
}

#[test]
fn area_lights_and_supersampling_are_bit_identical_on_1_and_2_threads() {
    let src = std::fs::read_to_string(common::reference_dir().join("every_light.toml")).unwrap();
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| render_with(&src, None, Some(4)))
    };
    let (a, b) = (run(1), run(2));
    assert!(a
        .rgb
        .iter()
        .zip(&b.rgb)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_eq!(a.alpha, b.alpha);
}
