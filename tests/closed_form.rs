//! Rendered pixels against the lighting equation evaluated independently
//! in the test: hit points, normals and every term computed here.

use crate::common;

use common::{
    assert_rgb, blinn_phong, camera_ray, directional, hit_sphere, material, plane, point, render,
    sphere, spot, SceneText, Table,
};
use glam::DVec3;

const SINGLE_SPHERE: &str = include_str!("../reference/single_sphere.toml");

/// Every pixel of the single-sphere scene equals the closed form (f64
/// reference, compared after rounding to f32: 1e-6 relative).
#[test]
fn single_sphere_every_pixel_matches_closed_form() {
    let film = render(SINGLE_SPHERE);
    let (eye, at, up) = (DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, DVec3::Y);
    let l = DVec3::new(1.0, 1.0, 1.0).normalize();
    let (mut lit, mut background, mut highlight, mut grazing) = (0, 0, 0, 0);
    for j in 0..128 {
        for i in 0..128 {
            let d = camera_ray(eye, at, up, 30.0, 128, 128, i, j);
            let got = film.pixel(i, j);
            let Some(t) = hit_sphere(eye, d, DVec3::ZERO, 1.0) else {
                assert_eq!(got, [0.0; 3], "background at ({i}, {j})");
                assert_eq!(film.coverage(i, j), 0.0);
                background += 1;
                continue;
            };
            let n = (eye + d * t).normalize();
            let v = -d;
            let c = blinn_phong(
                [0.2, 0.0, 0.0],
                [0.7, 0.1, 0.1],
                [0.5; 3],
                32.0,
                [0.1; 3],
                &[(l, [1.0; 3])],
                n,
                v,
                false,
            );
            assert_rgb(got, c, 1e-6, &format!("pixel ({i}, {j})"));
            assert_eq!(film.coverage(i, j), 1.0);
            lit += (n.dot(l) > 0.0) as u32;
            highlight += (n.dot((l + v).normalize()) > 0.995) as u32;
            grazing += (n.dot(v) < 0.2) as u32;
        }
    }
    // The test covered every kind of pixel it claims to.
    assert!(lit > 1000 && background > 5000 && highlight > 3 && grazing > 100);
}

/// A plane y = 0 seen from above, with one light; returns the render and
/// the closed-form colour at pixel (i, j).
struct PlaneCase {
    light: Table,
    model: &'static str,
}

/// The plane's material.
fn plane_material() -> Table {
    material("m")
        .ka([0.5, 0.5, 0.5])
        .kd([0.6, 0.5, 0.4])
        .ks([0.4, 0.4, 0.4])
        .shininess(12.0)
}

/// The plane y = 0 in `material`, seen from `eye` (fov 60, 64 x 48),
/// shaded with `model`; lit by what the caller adds.
fn plane_scene(eye: [f64; 3], model: &str, material: Table) -> SceneText {
    SceneText::new()
        .camera(eye, [0.0, 0.0, 0.0], 60.0, 64, 48)
        .render(&format!("model = \"{model}\""))
        .render("ambient = [0.1, 0.2, 0.3]")
        .material(material)
        .object(plane().size([40.0, 40.0]).material("m"))
}

const ABOVE: [f64; 3] = [0.0, 4.0, 3.0];

/// The lighting equation for the plane's material (as `plane_material`
/// gives it) under the scene's ambient, written out from the contract.
fn plane_closed_form(lights: &[(DVec3, [f64; 3])], n: DVec3, v: DVec3, phong: bool) -> [f64; 3] {
    let (ka, kd, ks, shininess) = ([0.5; 3], [0.6, 0.5, 0.4], [0.4; 3], 12.0);
    blinn_phong(ka, kd, ks, shininess, [0.1, 0.2, 0.3], lights, n, v, phong)
}

fn plane_point(i: u32, j: u32) -> (DVec3, DVec3) {
    let eye = DVec3::new(0.0, 4.0, 3.0);
    let d = camera_ray(eye, DVec3::ZERO, DVec3::Y, 60.0, 64, 48, i, j);
    (eye + d * (-eye.y / d.y), -d)
}

fn check_plane(case: PlaneCase, mut intensity: impl FnMut(DVec3) -> (DVec3, [f64; 3])) {
    let src = plane_scene(ABOVE, case.model, plane_material())
        .light(case.light.clone())
        .build();
    let film = render(&src);
    for (i, j) in [(32, 24), (5, 5), (60, 40), (10, 30), (50, 10), (20, 44)] {
        let (p, v) = plane_point(i, j);
        let (l, li) = intensity(p);
        let c = plane_closed_form(&[(l, li)], DVec3::Y, v, case.model == "phong");
        assert_rgb(
            film.pixel(i, j),
            c,
            1e-6,
            &format!("{} {} at ({i}, {j})", case.model, case.light),
        );
    }
}

#[test]
fn point_light_with_attenuation_both_models() {
    for model in ["blinn", "phong"] {
        let light = point([1.0, 2.0, 0.5])
            .color([0.9, 0.8, 0.7])
            .attenuation([0.5, 0.3, 0.2]);
        check_plane(PlaneCase { light, model }, |p| {
            let to = DVec3::new(1.0, 2.0, 0.5) - p;
            let d = to.length();
            let f = 1.0 / (0.5 + 0.3 * d + 0.2 * d * d);
            (to / d, [0.9 * f, 0.8 * f, 0.7 * f])
        });
    }
}

#[test]
fn directional_light_both_models() {
    for model in ["blinn", "phong"] {
        let light = directional([-1.0, -2.0, 0.5]).color([0.7, 0.7, 0.9]);
        check_plane(PlaneCase { light, model }, |_| {
            (DVec3::new(1.0, 2.0, -0.5).normalize(), [0.7, 0.7, 0.9])
        });
    }
}

#[test]
fn spot_light_cone_and_falloff_both_models() {
    for model in ["blinn", "phong"] {
        let light = spot([0.0, 3.0, 0.0], [0.2, -1.0, 0.1], 30.0)
            .exponent(5.0)
            .color([1.0, 0.9, 0.8])
            .attenuation([1.0, 0.0, 0.05]);
        let mut inside = 0;
        let mut outside = 0;
        check_plane(PlaneCase { light, model }, |p| {
            let pos = DVec3::new(0.0, 3.0, 0.0);
            let to = pos - p;
            let d = to.length();
            let l = to / d;
            let cos_phi = (-l).dot(DVec3::new(0.2, -1.0, 0.1).normalize());
            let spot = if cos_phi >= 30f64.to_radians().cos() {
                inside += 1;
                cos_phi.powf(5.0)
            } else {
                outside += 1;
                0.0
            };
            let f = spot / (1.0 + 0.05 * d * d);
            (l, [f, 0.9 * f, 0.8 * f])
        });
        assert!(
            inside > 0 && outside > 0,
            "the pixels straddle the cone edge"
        );
    }
}

/// A sphere above the plane shadows the point below it from a light above:
/// that pixel gets exactly the ambient term; a pixel far off gets the full
/// term (the equation with vis = 1).
#[test]
fn shadow_ray_blocks_exactly_the_occluded_light() {
    let src = plane_scene(ABOVE, "blinn", plane_material())
        .light(point([0.0, 3.0, 0.0]).color([1.0, 1.0, 1.0]))
        .object(sphere().center([0.0, 1.5, 0.0]).radius(0.5).material("m"))
        .build();
    let film = render(&src);
    let eye = DVec3::new(0.0, 4.0, 3.0);
    let mut shadowed = 0;
    let mut lit = 0;
    for j in 0..48 {
        for i in 0..64 {
            let d = camera_ray(eye, DVec3::ZERO, DVec3::Y, 60.0, 64, 48, i, j);
            if hit_sphere(eye, d, DVec3::new(0.0, 1.5, 0.0), 0.5).is_some() {
                continue;
            }
            let (p, v) = plane_point(i, j);
            let to = DVec3::new(0.0, 3.0, 0.0) - p;
            let l = to.normalize();
            let blocked =
                hit_sphere(p, l, DVec3::new(0.0, 1.5, 0.0), 0.5).is_some_and(|t| t < to.length());
            // Skip the penumbra-free but rounding-sensitive boundary.
            let clearance = {
                let c = DVec3::new(0.0, 1.5, 0.0) - p;
                (c - l * c.dot(l)).length() - 0.5
            };
            if clearance.abs() < 1e-3 {
                continue;
            }
            let lights = if blocked { vec![] } else { vec![(l, [1.0; 3])] };
            let c = plane_closed_form(&lights, DVec3::Y, v, false);
            assert_rgb(
                film.pixel(i, j),
                c,
                1e-6,
                &format!("({i}, {j}) blocked={blocked}"),
            );
            if blocked {
                assert_rgb(film.pixel(i, j), [0.05, 0.1, 0.15], 1e-6, "pure ambient");
                shadowed += 1;
            } else {
                lit += 1;
            }
        }
    }
    assert!(
        shadowed > 10 && lit > 1000,
        "shadowed {shadowed}, lit {lit}"
    );
}

/// Emission is added unlit, and back faces of a plane seen from below use
/// the negated normal with two_sided (and the given one without).
#[test]
fn emission_and_two_sided_back_faces() {
    let glowing = plane_material().emission([0.01, 0.02, 0.03]);
    let base = plane_scene([0.0, -4.0, 3.0], "blinn", glowing)
        .light(directional([0.0, 1.0, 0.0]).color([1.0, 1.0, 1.0]));
    let eye = DVec3::new(0.0, -4.0, 3.0);
    let d = camera_ray(eye, DVec3::ZERO, DVec3::Y, 60.0, 64, 48, 32, 24);
    let v = -d;
    for two_sided in [true, false] {
        let src = base
            .clone()
            .render(&format!("two_sided = {two_sided}"))
            .build();
        let film = render(&src);
        let n = if two_sided { -DVec3::Y } else { DVec3::Y };
        let mut c = plane_closed_form(&[(-DVec3::Y, [1.0; 3])], n, v, false);
        for (k, e) in [0.01, 0.02, 0.03].iter().enumerate() {
            c[k] += e;
        }
        assert_rgb(
            film.pixel(32, 24),
            c,
            1e-6,
            &format!("two_sided = {two_sided}"),
        );
    }
}
