//! Every reference scene with a golden, rendered by phongref and read from
//! its golden EXR, against the independent caster of
//! `tests/common/independent.rs` (written from docs/scene-format.md, sharing
//! nothing with the renderer but the parsed scene's numbers).
//!
//! Pixels are compared where the pixel centre and its 8 neighbours half a
//! pixel away (the corners and edge midpoints of the pixel's square; see
//! `independent::NEIGHBOUR` for why not whole pixels) hit the same smooth
//! piece (object, mesh polygon, side) with the same shadow state (which
//! point-like lights reach it: unshadowed, inside the cone, N.L > 0): there
//! both sides evaluate the same smooth function, so they must agree to
//! rounding, per channel within 1e-5 absolute or 1e-5 relative above 1
//! (`approx::relative_eq!` with `epsilon = 1e-5, max_relative = 1e-5`). Every
//! pixel must be finite, and a NaN on either side fails. The compared pixels
//! must be at least 90 % of the covered ones, with the same coverage; off
//! them, where rounding may flip what a pixel centre sees, at most 1 % of
//! the covered pixels may disagree (none do on any reference scene). Area
//! lights get a tolerance derived from the sample count: see
//! [`area_tolerance`].

use crate::common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use common::independent::{self, Image, Pixel, Quadrature, Reach};
use phongref::film::Film;
use phongref::pipeline::Prepared;
use phongref::raycast::RenderOptions;
use phongref::scene::Scene;

/// Scenes whose lights are all point-like: compared at 1e-5.
const POINT_LIT: [&str; 8] = [
    "coefficients",
    "highlight_blinn",
    "highlight_phong",
    "obj_materials",
    "report_default",
    "single_sphere",
    "spotlight",
    "three_spheres",
];

/// Every `phongref::` path the independent caster may name: the parsed
/// scene and the plain data types of its fields.
const ALLOWED_PHONGREF: [&str; 7] = [
    "phongref::scene::Scene",
    "phongref::scene::Shape",
    "phongref::light::Light",
    "phongref::light::Emitter",
    "phongref::lighting::Material",
    "phongref::lighting::Model",
    "phongref::real::V3",
];

/// Methods of those types (and other phongref functions) that compute
/// geometry, lighting, sampling or rays, or load scenes: the caster must
/// not call them.
const FORBIDDEN_CALLS: [&str; 16] = [
    ".incident",
    ".sample_point",
    ".factor(",
    ".is_area(",
    ".cast",
    ".frame(",
    ".ray(",
    ".point(",
    ".normal(",
    ".aspect(",
    "default_material",
    "opengl_default",
    "plane_frame",
    "_matrix(",
    "specular_factor",
    "::load",
];

const SOURCE: &str = include_str!("common/independent.rs");

/// The caster names nothing of phongref but scene data, and calls none of
/// its computing methods.
#[test]
fn independent_caster_reads_only_scene_data_from_phongref() {
    let paths: Vec<&str> = SOURCE
        .match_indices("phongref::")
        .map(|(at, _)| {
            let rest = &SOURCE[at..];
            let end = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(rest.len());
            &rest[..end]
        })
        .collect();
    for path in &paths {
        assert!(
            ALLOWED_PHONGREF.contains(path),
            "tests/common/independent.rs names `{path}`, not in the allow-list"
        );
    }
    // The check sees the imports it is meant to police.
    assert!(paths.len() >= ALLOWED_PHONGREF.len(), "{paths:?}");
    for call in FORBIDDEN_CALLS {
        assert!(
            !SOURCE.contains(call),
            "tests/common/independent.rs calls `{call}`"
        );
    }
}

/// No scene with a golden escapes the tests below.
#[test]
fn every_golden_scene_is_checked_independently() {
    let goldens: BTreeSet<String> = std::fs::read_dir(common::reference_dir().join("golden"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().to_string())
        .collect();
    let checked: BTreeSet<String> = POINT_LIT
        .iter()
        .chain(&["every_light"])
        .map(|s| s.to_string())
        .collect();
    assert_eq!(goldens, checked);
}

fn scene_path(name: &str) -> PathBuf {
    common::reference_dir().join(format!("{name}.toml"))
}

fn golden(name: &str) -> Film {
    let path = common::reference_dir()
        .join("golden")
        .join(format!("{name}.exr"));
    Film::read_exr(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn phongref_render(path: &Path, options: &RenderOptions) -> Film {
    let prepared = Prepared::load(path, false).unwrap();
    prepared.render(options, &|_| {}).0
}

/// What a comparison found.
struct Stats {
    /// Interior pixels over covered pixels.
    interior_fraction: f64,
    /// The largest |difference| on interior pixels.
    max_error: f64,
    /// The largest |difference| / tolerance on interior pixels.
    max_ratio: f64,
    /// Pixels off the interior that disagree.
    edge_misses: usize,
}

/// Compares `film` with the independent image: every pixel of `film` must
/// be finite; on interior pixels the coverage must be the same and each
/// channel within `relative_eq!(epsilon = tol(pixel, channel), max_relative
/// = 1e-5)`. Off the interior (at edges, where rounding may flip what a
/// pixel centre sees) at most 1 % of the covered pixels may disagree.
fn compare(what: &str, film: &Film, img: &Image, tol: &dyn Fn(&Pixel, usize) -> f64) -> Stats {
    assert_eq!((film.width, film.height), (img.width, img.height), "{what}");
    let (mut covered, mut interior, mut edge_misses) = (0usize, 0usize, 0usize);
    let (mut max_error, mut max_ratio) = (0.0f64, 0.0f64);
    for j in 0..img.height {
        for i in 0..img.width {
            let (p, got) = (img.at(i, j), film.pixel(i, j));
            assert!(
                got.iter().all(|x| x.is_finite()),
                "{what}: pixel ({i}, {j}) is {got:?}"
            );
            covered += p.covered as usize;
            match (agreement(film, p, i, j, tol), p.interior) {
                (Ok((e, r)), true) => {
                    interior += p.covered as usize;
                    max_error = max_error.max(e);
                    max_ratio = max_ratio.max(r);
                }
                (Err(why), true) => panic!("{what}: pixel ({i}, {j}): {why}"),
                (Ok(_), false) => {}
                (Err(_), false) => edge_misses += 1,
            }
        }
    }
    assert!(covered > 0, "{what}: nothing covered");
    let interior_fraction = interior as f64 / covered as f64;
    assert!(
        interior_fraction >= 0.9,
        "{what}: only {interior} of {covered} covered pixels are interior"
    );
    assert!(
        edge_misses * 100 <= covered,
        "{what}: {edge_misses} pixels off the interior disagree, over 1 % of the {covered} covered"
    );
    Stats {
        interior_fraction,
        max_error,
        max_ratio,
        edge_misses,
    }
}

/// The pixel's largest |difference| and |difference| / tolerance over its
/// channels, or what disagrees (a NaN on either side does).
fn agreement(
    film: &Film,
    p: &Pixel,
    i: u32,
    j: u32,
    tol: &dyn Fn(&Pixel, usize) -> f64,
) -> Result<(f64, f64), String> {
    let alpha = if p.covered { 1.0 } else { 0.0 };
    if film.coverage(i, j) != alpha {
        return Err(format!("coverage {} against {alpha}", film.coverage(i, j)));
    }
    let (mut error, mut ratio) = (0.0f64, 0.0f64);
    for (k, &g) in film.pixel(i, j).iter().enumerate() {
        let (a, b, eps) = (g as f64, p.rgb[k], tol(p, k));
        if !approx::relative_eq!(a, b, epsilon = eps, max_relative = 1e-5) {
            return Err(format!(
                "channel {k}: {a} against independent {b} (tolerance {eps})"
            ));
        }
        error = error.max((a - b).abs());
        ratio = ratio.max((a - b).abs() / eps);
    }
    Ok((error, ratio))
}

impl std::fmt::Display for Stats {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "interior {:.1} % of covered, max error {:.2e} ({:.3} of the tolerance), \
             {} pixels off the interior disagree",
            100.0 * self.interior_fraction,
            self.max_error,
            self.max_ratio,
            self.edge_misses
        )
    }
}

/// A point-lit scene: phongref's render and the golden file, each against
/// the independent caster within 1e-5.
fn check_point_lit(name: &str) {
    let path = scene_path(name);
    let scene = Scene::load(&path).unwrap();
    assert!(
        scene.lights.iter().all(|l| l.samples == 1),
        "{name} has area lights"
    );
    let img = independent::render(&scene);
    let film = phongref_render(&path, &RenderOptions::default());
    let rendered = compare(&format!("{name} (phongref)"), &film, &img, &|_, _| 1e-5);
    let filed = compare(&format!("{name} (golden)"), &golden(name), &img, &|_, _| {
        1e-5
    });
    eprintln!("{name}: phongref: {rendered}; golden: {filed}");
}

/// The comparison fails on a 2e-5 error in one interior pixel, and on a
/// NaN or an infinity anywhere, on either side.
#[test]
fn comparison_catches_small_errors_and_nan() {
    let path = scene_path("single_sphere");
    let img = independent::render(&Scene::load(&path).unwrap());
    let film = phongref_render(&path, &RenderOptions::default());
    let fails = |film: &Film, img: &Image| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            compare("perturbed", film, img, &|_, _| 1e-5)
        }))
        .is_err()
    };
    assert!(!fails(&film, &img));
    let (i, j) = (64, 64);
    assert!(img.interior(i, j) && img.at(i, j).covered);
    let at = 3 * (j * film.width + i) as usize + 1;
    for bad in [film.rgb[at] + 2e-5, f32::NAN, f32::INFINITY] {
        let mut wrong = film.clone();
        wrong.rgb[at] = bad;
        assert!(fails(&wrong, &img), "{bad} passed");
    }
    // A NaN outside the interior pixels fails too.
    let edge = img.pixels.iter().position(|p| !p.interior).unwrap();
    let mut wrong = film.clone();
    wrong.rgb[3 * edge] = f32::NAN;
    assert!(fails(&wrong, &img));
    // So does a NaN on the independent side.
    let mut nan = independent::render(&Scene::load(&path).unwrap());
    nan.pixels[(j * img.width + i) as usize].rgb.y = f64::NAN;
    assert!(fails(&film, &nan));
}

#[test]
fn coefficients_matches_independent_caster() {
    check_point_lit("coefficients");
}

#[test]
fn highlight_blinn_matches_independent_caster() {
    check_point_lit("highlight_blinn");
}

#[test]
fn highlight_phong_matches_independent_caster() {
    check_point_lit("highlight_phong");
}

/// The cube of `reference/meshes/two_tone.obj`, read by the caster's own
/// OBJ/MTL reader and intersected by its own Moller-Trumbore test.
#[test]
fn obj_materials_matches_independent_caster() {
    check_point_lit("obj_materials");
}

#[test]
fn report_default_matches_independent_caster() {
    check_point_lit("report_default");
}

#[test]
fn single_sphere_matches_independent_caster() {
    check_point_lit("single_sphere");
}

#[test]
fn spotlight_matches_independent_caster() {
    check_point_lit("spotlight");
}

#[test]
fn three_spheres_matches_independent_caster() {
    check_point_lit("three_spheres");
}

/// Confidence parameter of the area-light bound: the bound fails with
/// probability at most DELTA per pixel channel.
const DELTA: f64 = 1e-12;
/// Strata straddling an outline, per k of a k x k stratification.
const STRADDLE_PER_K: f64 = 8.0;
/// How much the integrand varies over one of k strata across, in units of
/// its range over the whole light divided by k.
const BETA: f64 = 2.0;

/// The tolerance for phongref's area-light estimate at `samples[l]` points
/// per area light l, against the converged value, for one channel:
/// 1e-5 plus
///
///   t = z sqrt(sum_l (S_l M_l^2 [l partly seen] + BETA^2 R_l^2) / N_l^2),
///
/// the Hoeffding bound at confidence 1 - DELTA, z = sqrt(ln(2/DELTA)/2) =
/// 3.76. Derivation: phongref estimates light l with N_l = k^2 points, one
/// uniform in each cell of a k x k stratification (jittered by a hash:
/// independent). The error (1/N) sum_j (c(x_j) - mean_j c) is a sum of
/// independent zero-mean terms, term j within an interval as wide as the
/// range osc_j of the contribution c over cell j, so by Hoeffding
/// |error| <= z sqrt(sum_j osc_j^2) / N. Two kinds of cell:
///
/// * cells an outline crosses (where the light stops reaching: a shadow's
///   edge, the horizon N.L = 0), only when the light is partly seen: there
///   osc_j <= M, the largest contribution of one point of the light. A
///   convex outline (a sphere's or a plane's shadow on a flat light) crosses
///   at most 4k + 4 cells of a k x k grid, the horizon (a line) at most 2k;
///   S = 8k (capped at N) covers both, with room for the disk's and the
///   sphere's curved maps.
/// * every cell: the contribution is smooth on the scale of the light
///   (attenuation, N.L, a highlight wider than the light), so over a cell,
///   1/k of the light across, it varies by at most BETA = 2 times R/k, R its
///   range over the points that reach; N cells give BETA^2 R^2 (in sum: the
///   sphere light's longer cells at its poles are few).
///
/// M and R come from the independent quadrature. At N = 4096 (k = 64): t =
/// 0.021 M for a light partly seen (about 1.3/k M), 0.0018 R for one fully
/// seen (about 7.5/k^2 R). The lights are sampled independently, so their
/// variances add. The independent quadrature's own error is checked to be
/// under a tenth of t by [`area_quadrature_is_converged`] (measured: 0.034
/// of t). Measured on `every_light` at 4096 samples: the largest error is
/// 4.3e-5, 0.19 of the bound, on the 9494 interior pixels where each area
/// light is fully seen or unseen, and 1.5e-3, 0.17 of the bound, on the 2921
/// in a penumbra: a margin of 5, not orders of magnitude.
fn area_tolerance(p: &Pixel, channel: usize, samples: &[u32]) -> f64 {
    let z = (2.0 / DELTA).ln().sqrt() / 2f64.sqrt();
    let var: f64 = p
        .area
        .iter()
        .zip(samples)
        .map(|(a, &n)| {
            let n = n as f64;
            let straddle = (STRADDLE_PER_K * n.sqrt()).min(n);
            let (m, r) = (a.max[channel], a.max[channel] - a.min[channel]);
            let edge = if a.reach == Reach::Partial {
                straddle * m * m
            } else {
                0.0
            };
            let smooth = if a.reach == Reach::None {
                0.0
            } else {
                BETA * BETA * r * r
            };
            (edge + smooth) / (n * n)
        })
        .sum();
    1e-5 + z * var.sqrt()
}

/// The area-light samples of `every_light.toml`'s comparison render.
const AREA_SAMPLES: u32 = 4096;

/// `every_light` (rect, disk and sphere lights besides a point, a
/// directional and a spot): phongref at 4096 samples per area light against
/// the independent quadrature, within [`area_tolerance`]; and the golden
/// file (16, 9 and 16 samples, compared with phongref's own render in
/// tests/golden.rs) against the quadrature within the same bound at its own
/// sample counts, a far looser one.
#[test]
fn every_light_converges_to_independent_quadrature() {
    let path = scene_path("every_light");
    let scene = Scene::load(&path).unwrap();
    let img = independent::render(&scene);
    let options = RenderOptions {
        light_samples: Some(AREA_SAMPLES),
        ..RenderOptions::default()
    };
    let film = phongref_render(&path, &options);
    let n = vec![AREA_SAMPLES; 3];
    let converged = compare("every_light (4096 samples)", &film, &img, &|p, k| {
        area_tolerance(p, k, &n)
    });
    let own: Vec<u32> = scene
        .lights
        .iter()
        .filter(|l| l.samples > 1)
        .map(|l| l.samples)
        .collect();
    assert_eq!(own, [16, 9, 16]);
    let filed = compare(
        "every_light (golden)",
        &golden("every_light"),
        &img,
        &|p, k| area_tolerance(p, k, &own),
    );
    eprintln!("every_light: phongref at {AREA_SAMPLES}: {converged}; golden: {filed}");
    // The bound is not loose by orders of magnitude.
    assert!(converged.max_ratio > 0.05, "{converged}");
    penumbra_split(&film, &img, &n);
}

/// Prints the largest error and error / tolerance on interior pixels with
/// every area light fully seen or unseen, and in penumbrae, and requires
/// the penumbrae to have been compared.
fn penumbra_split(film: &Film, img: &Image, samples: &[u32]) {
    let mut worst = [(0usize, 0.0f64, 0.0f64); 2];
    for j in 0..img.height {
        for i in 0..img.width {
            let p = img.at(i, j);
            if !(p.interior && p.covered) {
                continue;
            }
            let partial = p.area.iter().any(|a| a.reach == Reach::Partial);
            let w = &mut worst[partial as usize];
            w.0 += 1;
            for k in 0..3 {
                let e = (film.pixel(i, j)[k] as f64 - p.rgb[k]).abs();
                w.1 = w.1.max(e);
                w.2 = w.2.max(e / area_tolerance(p, k, samples));
            }
        }
    }
    for (w, what) in worst.iter().zip(["fully seen", "penumbra"]) {
        eprintln!(
            "every_light, {what}: {} pixels, max error {:.2e} ({:.3} of the tolerance)",
            w.0, w.1, w.2
        );
    }
    assert!(worst[1].0 > 1000, "penumbrae compared: {}", worst[1].0);
}

/// The independent quadrature is converged well below the area tolerance:
/// twice as fine in every direction (rows, coarse samples, Gauss pieces,
/// refinement), it moves no value by more than a tenth of the tolerance at
/// 4096 samples (on every third pixel each way, to keep the test short).
#[test]
fn area_quadrature_is_converged() {
    let scene = Scene::load(&scene_path("every_light")).unwrap();
    let coarse = independent::Caster::new(&scene, Quadrature::DEFAULT);
    let fine = independent::Caster::new(&scene, Quadrature::DEFAULT.finer());
    let n = vec![AREA_SAMPLES; 3];
    let (mut partial, mut worst) = (0, 0.0f64);
    for j in (0..scene.camera.height).step_by(3) {
        for i in (0..scene.camera.width).step_by(3) {
            let (a, b) = (coarse.pixel(i, j), fine.pixel(i, j));
            partial += a.area.iter().any(|x| x.reach == Reach::Partial) as u32;
            for k in 0..3 {
                let tol = 0.1 * area_tolerance(&a, k, &n);
                assert!(
                    approx::abs_diff_eq!(a.rgb[k], b.rgb[k], epsilon = tol),
                    "({i}, {j}) channel {k}: {} against {} at twice the resolution",
                    a.rgb[k],
                    b.rgb[k]
                );
                worst = worst.max((a.rgb[k] - b.rgb[k]).abs() / tol);
            }
        }
    }
    eprintln!("quadrature: worst change / (tolerance / 10) = {worst}");
    assert!(partial > 100, "the penumbrae were sampled: {partial}");
}
