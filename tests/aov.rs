//! AOVs (`render --aov depth,normal,prim`), the interior mask they give
//! (`compare --mask interior[=N]`), and WebGPU's projection matrix: each
//! against values computed here from the contract.

use crate::common;

use common::{camera_ray, hit_sphere};
use glam::{DMat4, DVec3, DVec4};
use phongref::aov::{AovSet, NO_PRIM};
use phongref::{Film, Prepared, RenderOptions};

const SINGLE_SPHERE: &str = include_str!("../reference/single_sphere.toml");

fn with_aovs(src: &str) -> Film {
    let options = RenderOptions {
        aovs: AovSet::parse("depth,normal,prim").unwrap(),
        ..RenderOptions::default()
    };
    let prepared = Prepared::from_scene(common::scene(src), false, 0.0);
    prepared.render(&options, &|_| {}).0
}

/// Depth, normal and ids of the single sphere, pixel by pixel, against the
/// closed form: view depth t (d . f), normal (p - c) / r, the one sphere
/// as primitive 0 (the scene has no triangles) and its own surface.
#[test]
fn aovs_of_a_sphere_match_the_closed_form() {
    let film = with_aovs(SINGLE_SPHERE);
    let a = &film.aovs;
    let (depth, normal) = (a.depth.as_ref().unwrap(), a.normal.as_ref().unwrap());
    let (prim, surface) = (a.prim.as_ref().unwrap(), a.surface.as_ref().unwrap());
    let eye = DVec3::new(0.0, 0.0, 5.0);
    let forward = -DVec3::Z;
    let mut hits = 0;
    for j in 0..128 {
        for i in 0..128 {
            let k = (j * 128 + i) as usize;
            let d = camera_ray(eye, DVec3::ZERO, DVec3::Y, 30.0, 128, 128, i, j);
            match hit_sphere(eye, d, DVec3::ZERO, 1.0) {
                Some(t) => {
                    hits += 1;
                    let z = t * d.dot(forward);
                    approx::assert_relative_eq!(f64::from(depth[k]), z, max_relative = 1e-6);
                    let n = (eye + d * t).normalize();
                    for c in 0..3 {
                        let got = f64::from(normal[3 * k + c]);
                        approx::assert_abs_diff_eq!(got, n[c], epsilon = 1e-5);
                    }
                    assert_eq!((prim[k], surface[k]), (0, 0));
                }
                None => {
                    assert_eq!(depth[k], 0.0);
                    assert_eq!((prim[k], surface[k]), (NO_PRIM, NO_PRIM));
                }
            }
        }
    }
    assert!(hits > 5000);
}

/// The EXR carries the AOV channels, and reads them back exactly; without
/// `--aov` it has only R, G, B and A.
#[test]
fn aov_channels_round_trip_through_the_exr_and_are_absent_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::reference_dir().join("three_spheres.toml");
    let run = |out: &str, extra: &[&str]| {
        let path = dir.path().join(out);
        let mut args = vec![
            "render",
            scene.to_str().unwrap(),
            "-o",
            path.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        common::assert_success(&common::phongref(&args));
        Film::read_exr(&path).unwrap()
    };
    let plain = run("plain.exr", &[]);
    assert_eq!(plain.aovs, Default::default());
    let film = run("aov.exr", &["--aov", "depth,normal,prim"]);
    let direct = with_aovs(&std::fs::read_to_string(&scene).unwrap());
    assert_eq!(
        film.aovs, direct.aovs,
        "the EXR holds exactly the AOVs rendered"
    );
    assert_eq!(film.rgb, plain.rgb, "AOVs do not change the image");
    // The plane's two triangles share an edge: one surface, the smaller id.
    let (prim, surface) = (film.aovs.prim.unwrap(), film.aovs.surface.unwrap());
    let plane: Vec<usize> = (0..prim.len()).filter(|&k| prim[k] < 2).collect();
    assert!(plane.iter().any(|&k| prim[k] == 0) && plane.iter().any(|&k| prim[k] == 1));
    assert!(plane.iter().all(|&k| surface[k] == 0));
    // The three spheres come after the two triangles, each its own surface.
    for s in 2..5 {
        let k = prim
            .iter()
            .position(|&p| p == s)
            .expect("every sphere is seen");
        assert_eq!(surface[k], s);
    }
}

/// The interior of the single sphere at distance 1 and 3, computed here by
/// the documented rule from the sphere's closed-form coverage and depth:
/// a pixel is a boundary pixel if it or a 4-neighbour is uncovered, or the
/// second difference of 1 / depth across it (along a row or a column)
/// exceeds `DEPTH_JUMP` times its 1 / depth; the interior is every pixel
/// with no boundary pixel within n. compare counts exactly those.
#[test]
fn the_interior_mask_keeps_pixels_away_from_the_silhouette() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("ref.exr");
    let mut with_aov = with_aovs(SINGLE_SPHERE);
    with_aov.write_exr(&reference, &[]).unwrap();
    let eye = DVec3::new(0.0, 0.0, 5.0);
    // 1 / view depth per pixel, None where the ray misses.
    let inv_depth: Vec<Option<f64>> = (0..128 * 128)
        .map(|k| {
            let d = camera_ray(eye, DVec3::ZERO, DVec3::Y, 30.0, 128, 128, k % 128, k / 128);
            hit_sphere(eye, d, DVec3::ZERO, 1.0).map(|t| 1.0 / (t * -d.z))
        })
        .collect();
    let at = |x: i64, y: i64| {
        ((0..128).contains(&x) && (0..128).contains(&y))
            .then(|| inv_depth[(y * 128 + x) as usize])
            .flatten()
    };
    let jump = |a: Option<f64>, b: Option<f64>, c: f64| match (a, b) {
        (Some(a), Some(b)) => (a - 2.0 * c + b).abs() > phongref::oracle::interior::DEPTH_JUMP * c,
        _ => false,
    };
    let boundary = |x: i64, y: i64| {
        let Some(c) = at(x, y) else { return true };
        let (l, r, u, d) = (at(x - 1, y), at(x + 1, y), at(x, y - 1), at(x, y + 1));
        [l, r, u, d].iter().any(Option::is_none) || jump(l, r, c) || jump(u, d, c)
    };
    let mut depth_rule = 0;
    for n in [1i64, 3] {
        let inside = (0..128 * 128)
            .filter(|&k| {
                let (x, y) = (k % 128, k / 128);
                (-n..=n).all(|dy| (-n..=n).all(|dx| !boundary(x + dx, y + dy)))
            })
            .count();
        let mask = format!("--mask=interior={n}");
        let r = reference.to_str().unwrap();
        let (v, _) = common::json_run(dir.path(), &["compare", r, r, &mask, "--json"]);
        assert_eq!(v["pixels"].as_u64(), Some(inside as u64), "n = {n}");
        assert!(inside > 5000);
        depth_rule = (0..128 * 128)
            .filter(|&k| at(k % 128, k / 128).is_some() && boundary(k % 128, k / 128))
            .count();
    }
    // The depth rule itself marks pixels here, not only the silhouette.
    let silhouette = (0..128i64 * 128)
        .filter(|&k| {
            let (x, y) = (k % 128, k / 128);
            at(x, y).is_some()
                && [at(x - 1, y), at(x + 1, y), at(x, y - 1), at(x, y + 1)]
                    .iter()
                    .any(Option::is_none)
        })
        .count();
    assert!(depth_rule > silhouette, "{depth_rule} vs {silhouette}");
    // A reference without the channels is refused with a message.
    with_aov.aovs = Default::default();
    with_aov.write_exr(&reference, &[]).unwrap();
    let r = reference.to_str().unwrap();
    let out = common::phongref(&["compare", r, r, "--mask=interior"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(common::stderr(&out).contains("depth and primitive channels"));
}

/// Two spheres, one in front of the other: where the front one's
/// silhouette crosses the back one, the surfaces change, so those pixels
/// leave the interior even though both sides are covered.
#[test]
fn a_change_of_surface_is_a_boundary() {
    let src = SINGLE_SPHERE.replace(
        "[[object]]",
        "[[object]]\nshape = \"sphere\"\ncenter = [0.6, 0.0, 1.5]\nradius = 0.3\nmaterial = \"red_plastic\"\n\n[[object]]",
    );
    let film = with_aovs(&src);
    let surface = film.aovs.surface.clone().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("ref.exr");
    film.write_exr(&reference, &[]).unwrap();
    let mask = phongref::oracle::Mask::Interior(1);
    let keep = phongref::oracle::compare(
        &film,
        &film,
        &phongref::oracle::Options {
            mask,
            ..Default::default()
        },
    )
    .unwrap();
    // A pixel of each sphere next to a pixel of the other: not interior.
    let w = 128;
    let mut crossings = 0;
    for k in 0..surface.len() - 1 {
        let (a, b) = (surface[k], surface[k + 1]);
        if a != b && a != NO_PRIM && b != NO_PRIM && (k + 1) % w != 0 {
            crossings += 1;
        }
    }
    assert!(crossings > 10, "the two spheres meet in the image");
    let covered = film.alpha.iter().filter(|&&a| a > 0.0).count() as u64;
    assert!(keep.pixels < covered);
}

/// WebGPU's projection: the GL matrix's x, y and w, with depth mapped to
/// [0, 1] (near to 0, far to 1) instead of [-1, 1].
#[test]
fn webgpu_projection_maps_near_to_0_and_far_to_1() {
    let scene = common::scene(SINGLE_SPHERE);
    let cam = &scene.camera;
    let (gl, wgpu): (DMat4, DMat4) = (cam.projection_matrix(), cam.webgpu_projection_matrix());
    for (z, want) in [(-cam.near, 0.0), (-cam.far, 1.0), (-1.0, f64::NAN)] {
        let p = DVec4::new(0.3, -0.2, z, 1.0);
        let (a, b) = (gl * p, wgpu * p);
        assert_eq!((a.x, a.y, a.w), (b.x, b.y, b.w));
        // GL's depth [-1, 1] mapped to [0, 1] is WebGPU's.
        approx::assert_abs_diff_eq!(b.z / b.w, 0.5 * (a.z / a.w) + 0.5, epsilon = 1e-12);
        if !want.is_nan() {
            approx::assert_abs_diff_eq!(b.z / b.w, want, epsilon = 1e-12);
        }
    }
}
