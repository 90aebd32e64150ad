//! Stiff and extreme cases: each with the behaviour phongref defines, in
//! f64 against independent evaluations and in f32 with its error measured.

use crate::common;

use common::{directional, material, mesh, plane, point, sphere, spot, SceneText};

use approx::{abs_diff_eq, assert_abs_diff_eq, assert_relative_eq};
use glam::DVec3;
use phongref::accel::{Accel, Ray64};
use phongref::film::Film;
use phongref::geometry::Geometry;
use phongref::light::{Attenuation, Cone, Emitter, Light};
use phongref::lighting::{direct, specular_factor, Material, Model};
use phongref::pipeline::Prepared;
use phongref::raycast::{Precision, RenderOptions, RenderStats};
use phongref::real::{v3, Real, V3};
use phongref::scene::{shapes, Object, Scene, Shape, Tessellation, Transform};

/// True when the lighting equation produced no NaN anywhere in the render:
/// counted before the film's repair turns a NaN into 0, so this can fail.
fn nan_free(r: &Rendered) -> bool {
    r.stats.repairs.nan_values == 0
}

/// A render with its statistics; reads as its film.
struct Rendered {
    film: Film,
    stats: RenderStats,
}

impl std::ops::Deref for Rendered {
    type Target = Film;
    fn deref(&self) -> &Film {
        &self.film
    }
}

fn render_with(scene: Scene, options: &RenderOptions) -> Rendered {
    let (film, stats) = Prepared::from_scene(scene, false, 0.0).render(options, &|_| {});
    Rendered { film, stats }
}

fn render_both(src: &str) -> (Rendered, Rendered) {
    let scene = common::scene(src);
    let f64_ = render_with(scene.clone(), &RenderOptions::default());
    let opts = RenderOptions {
        precision: Precision::F32,
        ..RenderOptions::default()
    };
    (f64_, render_with(scene, &opts))
}

/// A unit normal N = +z, the view V and light L at angles a and -a from it
/// in the xz plane: Blinn's H = N exactly and N.H = 1; Phong's R.V =
/// cos(2a). Half-angle b instead: V at angle 2b, L at 0, so N.H = cos(b).
fn vectors<R: Real>(b: f64) -> (V3<R>, V3<R>, V3<R>) {
    let n = v3(0.0, 0.0, 1.0);
    let l = v3(0.0, 0.0, 1.0);
    let v = v3((2.0 * b).sin(), 0.0, (2.0 * b).cos());
    (
        V3::of([n.x, n.y, n.z]),
        V3::of([l.x, l.y, l.z]),
        V3::of([v.x, v.y, v.z]),
    )
}

/// cos(b)^n from the half angle, without forming cos(b) (which would round
/// to 1 for small b): exp(n ln(1 - 2 sin^2(b/2))), accurate to a few ulps.
fn exact_cos_pow(b: f64, n: f64) -> f64 {
    let s = (b / 2.0).sin();
    (n * (-2.0 * s * s).ln_1p()).exp()
}

/// The relative errors docs/numerics.md states, at the highlight's half
/// maximum: `(n, f64, f32)`. A single evaluation's rounding, so the margin
/// is a factor of 3 either way (max_relative = 2/3 is the band
/// [x / 3, 3 x]); where the figure is a last-bit error (n = 1 in f64, and
/// f32 up to n = 1), whose size the platform's libm decides, it is an
/// upper bound of 3 x only.
const SHININESS_ERRORS: [(f64, f64, f64); 4] = [
    (1.0, 2.9e-16, 4.7e-8),
    (1e4, 5.2e-13, 2.1e-4),
    (1e6, 4.6e-11, 2.2e-2),
    (1e9, 9.2e-9, 1.0),
];

#[test]
fn huge_and_tiny_shininess_is_finite_and_matches_high_precision() {
    for n in [0.0f64, 1e-6, 1.0, 1e4, 1e6, 1e9] {
        // The half angle where cos^n is about 1/2: the steepest, most
        // rounding-sensitive part of the highlight (and b = 0.3 for small n).
        let b = if n >= 1.0 {
            (2.0 * 0.693 / n).sqrt()
        } else {
            0.3
        };
        let exact = exact_cos_pow(b, n);
        let (nn, l, v) = vectors::<f64>(b);
        let got = specular_factor(Model::Blinn, nn, v, l, 1.0, n);
        // Conditioning: cos(b) carries ~2 ulps of rounding from the vectors,
        // which the power multiplies by n.
        let bound = (n.max(1.0) * 4.0 * f64::EPSILON) * exact + 1e-15;
        assert_abs_diff_eq!(got, exact, epsilon = bound);
        let (nn, l, v) = vectors::<f32>(b);
        let got32 = specular_factor(Model::Blinn, nn, v, l, 1.0, n as f32) as f64;
        assert!(got32.is_finite() && (0.0..=1.0).contains(&got32));
        let (err64, err32) = ((got - exact).abs() / exact, (got32 - exact).abs() / exact);
        let Some(&(_, stated64, stated32)) = SHININESS_ERRORS.iter().find(|s| s.0 == n) else {
            continue;
        };
        if n <= 1.0 {
            assert!(err64 <= 3.0 * stated64, "n = {n}: f64 error {err64:.1e}");
            assert!(err32 <= 3.0 * stated32, "n = {n}: f32 error {err32:.1e}");
        } else {
            assert_relative_eq!(err64, stated64, max_relative = 2.0 / 3.0);
            assert_relative_eq!(err32, stated32, max_relative = 2.0 / 3.0);
        }
    }
    // Rendered: every shininess, both precisions, finite everywhere.
    for n in ["0.0", "1e-6", "1.0", "1e4", "1e6", "1e9"] {
        let src = include_str!("../reference/single_sphere.toml")
            .replace("shininess = 32.0", &format!("shininess = {n}"));
        let (a, b) = render_both(&src);
        assert!(nan_free(&a) && nan_free(&b), "n = {n}");
    }
}

#[test]
fn grazing_light_and_view_both_signs() {
    let m = Material {
        ka: V3::zero(),
        kd: V3::splat(0.5),
        ks: V3::splat(0.5),
        shininess: 10.0,
        emission: V3::zero(),
    };
    let n = v3(0.0, 0.0, 1.0);
    for eps in [1e-7, 1e-8, 1e-12, 0.0, -1e-12, -1e-8, -1e-7] {
        let l = v3((1.0f64 - eps * eps).sqrt(), 0.0, eps);
        let inc = phongref::light::Incident {
            intensity: V3::splat(1.0),
            dir: l,
            dist: 1.0,
        };
        for model in [Model::Blinn, Model::Phong] {
            // Grazing view too: V within 1e-7 of the tangent plane.
            let v = v3(-(1.0f64 - 1e-14).sqrt(), 0.0, 1e-7);
            let c = direct(&m, model, n, v, &inc);
            assert!(c.is_finite());
            if eps <= 0.0 {
                assert!(c.is_zero(), "N.L = {eps}: no light, no highlight");
            } else {
                // Diffuse kd N.L, plus a specular that is finite and >= 0.
                assert!(c.x >= 0.5 * eps * (1.0 - 1e-9), "{c:?}");
                assert!(c.x <= 0.5 * eps + 0.5);
            }
        }
    }
    // Phong's R.V within 1e-7 of zero, both signs: max(0, .)^n, finite.
    for rv in [1e-7, -1e-7] {
        let l = v3(0.6f64, 0.0, 0.8);
        let r = v3(-0.6, 0.0, 0.8); // R = 2 (N.L) N - L
        let perp = v3(0.8, 0.0, 0.6); // unit, orthogonal to R
        let v = (perp + r * rv).try_normalize().unwrap();
        let s = specular_factor(Model::Phong, n, v, l, 0.8, 3.0);
        assert!(s.is_finite());
        if rv < 0.0 {
            assert_eq!(s, 0.0);
        } else {
            assert!(s <= 1e-20);
        }
    }
}

fn point_light(position: [f64; 3], k: [f64; 3]) -> Light<f64> {
    Light {
        emitter: Emitter::Point {
            position: V3::of(position),
        },
        color: V3::splat(1.0),
        attenuation: Attenuation { k },
        cone: None,
        samples: 1,
    }
}

#[test]
fn light_touching_the_surface_is_finite_with_k0_zero() {
    let p = V3::of([1.0, 2.0, 3.0]);
    for d in [0.0, 1e-300, 1e-12, 1e-9, 1e-6] {
        let light = point_light([1.0, 2.0, 3.0 + d], [0.0, 0.0, 1.0]);
        let inc = light.incident(p, [0.0; 2]);
        assert!(inc.intensity.is_finite());
        if d == 0.0 {
            assert!(inc.dir.is_zero(), "no direction at d = 0");
        } else {
            // f_att = 1 / max(d^2, 1e-12), d as the coordinates hold it.
            let d = (3.0 + d) - 3.0;
            let expect = 1.0 / (d * d).max(1e-12);
            assert_relative_eq!(inc.intensity.x, expect, max_relative = 1e-12);
        }
        let light32: Light<f32> = light.cast();
        let inc32 = light32.incident(p.cast(), [0.0; 2]);
        assert!(inc32.intensity.is_finite());
    }
    // In a render: a point light lying on a plane, k0 = 0.
    let src = SceneText::new()
        .camera([0.0, 3.0, 3.0], [0.0, 0.0, 0.0], 50.0, 31, 31)
        .light(point([0.0, 0.0, 0.0]).attenuation([0.0, 0.0, 1.0]))
        .light(spot([0.5, 0.0, 0.5], [0.0, -1.0, 0.0], 90.0).attenuation([0.0, 1.0, 0.0]))
        .object(plane().size([4.0, 4.0]))
        .build();
    let (a, b) = render_both(&src);
    assert!(nan_free(&a) && nan_free(&b));
}

#[test]
fn halfway_vector_undefined_and_n_dot_l_zero() {
    let n = v3(0.0f64, 0.0, 1.0);
    let l = v3(0.0, 0.6, 0.8);
    // L = -V: H has no direction; the specular factor is defined as 0.
    assert_eq!(specular_factor(Model::Blinn, n, -l, l, 0.8, 5.0), 0.0);
    assert_eq!(specular_factor(Model::Blinn, n, -l, l, 0.8, 0.0), 0.0);
    // N.L exactly 0: nothing at all.
    let m = Material::opengl_default();
    let inc = phongref::light::Incident {
        intensity: V3::splat(1.0),
        dir: v3(1.0, 0.0, 0.0),
        dist: 1.0,
    };
    assert!(direct(&m, Model::Blinn, n, v3(0.0, 0.0, 1.0), &inc).is_zero());
}

#[test]
fn zero_length_and_cancelling_normals_fall_back_to_the_face_normal() {
    // Triangle 1: all vn zero. Triangle 2: opposite vn at two corners, so
    // the normal interpolates to zero on the edge midpoint between them.
    let obj = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 2 -1 0\nv 3 1 0\nv 4 -1 0\nvn 0 0 0\nvn 0 0 1\nvn 0 0 -1\n\
               f 1//1 2//1 3//1\nf 4//2 6//3 5//2\n";
    let dir = common::temp_folder(&[("z.obj", obj)]);
    let src = SceneText::new()
        .camera([1.5, 0.0, 6.0], [1.5, 0.0, 0.0], 50.0, 41, 21)
        .render("ambient = [0.1, 0.1, 0.1]")
        .light(directional([0.0, 0.0, -1.0]))
        .object(mesh(&dir.path().join("z.obj").display().to_string()))
        .build();
    let (a, b) = render_both(&src);
    assert!(nan_free(&a) && nan_free(&b));
    // Triangle 1 is lit as with its face normal: kd * 1 + ka * Ia.
    let film = &a;
    let centre = film.pixel(13, 11);
    assert_abs_diff_eq!(centre[0], 0.8 + 0.02, epsilon = 1e-6);
}

#[test]
fn spot_exponents_cutoffs_and_the_cone_edge() {
    let cone = |cutoff: Option<f64>, exponent| Cone {
        axis: v3(0.0f64, -1.0, 0.0),
        cos_cutoff: cutoff,
        exponent,
    };
    // A point exactly on the 90-degree edge: cos(phi) = 0 exactly, inside.
    let to_light = v3(-1.0, 0.0, 0.0);
    assert_eq!(
        cone(Some(0.0), 0.0).factor(to_light),
        1.0,
        "0^0 = 1 on the edge"
    );
    assert_eq!(cone(Some(0.0), 2.0).factor(to_light), 0.0);
    // Just outside the 90-degree cone.
    let outside = v3(-1.0, -1e-9, 0.0f64).try_normalize().unwrap();
    assert_eq!(cone(Some(0.0), 0.0).factor(outside), 0.0);
    // Cutoff 180: no cone, exponent ignored (as in OpenGL).
    assert_eq!(cone(None, 1e4).factor(v3(0.0, -1.0, 0.0)), 1.0);
    // Exponent 1e4 near the axis: finite, matches exp(a ln cos phi).
    let phi = 0.01f64;
    let dir = v3(phi.sin(), phi.cos(), 0.0);
    let f = cone(Some(0.5), 1e4).factor(dir);
    let exact = exact_cos_pow(phi, 1e4);
    assert_abs_diff_eq!(f, exact, epsilon = 1e-11);
    // Rendered: cutoff 90 and 180, exponent 0 and 1e4, finite.
    for (cutoff, exponent) in [
        (90.0, 0.0),
        (90.0, 1e4),
        (180.0, 0.0),
        (180.0, 1e4),
        (0.001, 1e4),
    ] {
        let src = SceneText::new()
            .camera([0.0, 3.0, 3.0], [0.0, 0.0, 0.0], 50.0, 21, 21)
            .light(spot([0.0, 1.0, 0.0], [0.0, -1.0, 0.0], cutoff).exponent(exponent))
            .object(plane().size([4.0, 4.0]))
            .build();
        let (a, b) = render_both(&src);
        assert!(
            nan_free(&a) && nan_free(&b),
            "cutoff {cutoff} exponent {exponent}"
        );
    }
}

#[test]
fn extreme_intensities_never_overflow_to_infinity() {
    for colour in ["1e30", "1e-30", "1e300"] {
        let src = include_str!("../reference/three_spheres.toml")
            .replace(
                "color = [1.6, 1.6, 1.5]",
                &format!("color = [{colour}, {colour}, {colour}]"),
            )
            .replace(
                "attenuation = [1.0, 0.05, 0.02]",
                "attenuation = [0.0, 0.0, 1.0]",
            );
        let (a, b) = render_both(&src);
        assert!(nan_free(&a) && nan_free(&b), "colour {colour}");
        if colour == "1e300" {
            // Beyond f32's range: the EXR receives f32::MAX, never
            // infinity, and the render says how often. In f32 the light's
            // colour itself is held at f32::MAX (counted as one saturated
            // value each), so the image is huge but finite.
            assert!(a.stats.repairs.saturated_values > 0);
            assert!(a.rgb.contains(&f32::MAX));
            assert!(b.stats.repairs.saturated_values >= 3);
            assert!(b.rgb.iter().any(|&v| v > 1e37));
        } else {
            assert_eq!(a.stats.repairs.saturated_values, 0, "colour {colour}");
        }
    }
}

/// The three-spheres scene with every length multiplied by `s` and shifted
/// by `t`; attenuation coefficients rescaled so the image is unchanged.
fn transformed_scene(s: f64, t: f64) -> String {
    let f = |x: f64| x * s + t;
    let at = |p: [f64; 3]| p.map(f);
    SceneText::new()
        .camera(at([0.0, 2.5, 7.0]), at([0.0, 0.5, 0.0]), 40.0, 96, 64)
        .near_far(0.1 * s, 100.0 * s)
        .render("ambient = [0.08, 0.08, 0.08]")
        .light(
            point(at([2.0, 5.0, 3.0]))
                .color([1.6, 1.6, 1.5])
                .attenuation([1.0, 0.05 / s, 0.02 / (s * s)]),
        )
        .material(
            material("m")
                .ka([0.3, 0.05, 0.05])
                .kd([0.8, 0.15, 0.1])
                .ks([0.6, 0.6, 0.6])
                .shininess(60.0),
        )
        .object(
            sphere()
                .center(at([-0.5, 0.8, 0.0]))
                .radius(0.8 * s)
                .material("m"),
        )
        .object(
            plane()
                .center(at([0.0, 0.0, 0.0]))
                .normal([0.0, 1.0, 0.0])
                .size([12.0 * s, 12.0 * s])
                .material("m"),
        )
        .object(
            mesh("meshes/two_tone.obj")
                .translate(at([1.2, 0.5, 0.5]))
                .scale(s),
        )
        .build()
}

#[test]
fn far_from_origin_and_rescaled_scenes_agree_and_show_no_acne() {
    let base = common::render(&transformed_scene(1.0, 0.0));
    for (s, t) in [(1.0, 1e5), (1e-4, 0.0), (1e4, 0.0), (1e-4, 1e5 * 1e-4)] {
        let film = common::render(&transformed_scene(s, t));
        assert_eq!(film.alpha, base.alpha, "coverage at scale {s}, offset {t}");
        // Stated tolerance: 1e-5 absolute on every pixel. (A hard shadow
        // edge could in principle flip under rounding; none does here.)
        let off = film
            .rgb
            .chunks(3)
            .zip(base.rgb.chunks(3))
            .filter(|(a, b)| {
                a.iter()
                    .zip(*b)
                    .any(|(x, y)| !abs_diff_eq!(x, y, epsilon = 1e-5))
            })
            .count();
        assert_eq!(
            off, 0,
            "scale {s}, offset {t}: pixels differ by more than 1e-5"
        );
    }
}

#[test]
fn convex_objects_lit_from_outside_show_no_shadow_acne_anywhere() {
    for t in [0.0, 1e5] {
        let src = transformed_scene(1.0, t);
        let shadowed = common::render(&src);
        let free = common::render(&src.replace("[render]", "[render]\nshadows = false"));
        // Only the plane under the sphere and cube can be in shadow; on the
        // sphere and the cube, shadows-on equals shadows-off on every pixel
        // where N.L > 0. Compare the upper image (sky, sphere, cube tops).
        for y in 0..24 {
            for x in 0..96 {
                assert_eq!(
                    shadowed.pixel(x, y),
                    free.pixel(x, y),
                    "acne at ({x}, {y}), offset {t}"
                );
            }
        }
    }
}

/// Rays aimed exactly at every vertex and edge midpoint of closed meshes,
/// from outside and from inside, all hit.
#[test]
fn closed_meshes_are_watertight_at_shared_edges_and_vertices() {
    let meshes = [
        shapes::sphere(DVec3::ZERO, 1.0, Tessellation::Ico { subdivisions: 3 }),
        shapes::sphere(
            DVec3::new(0.1, 0.2, 0.3),
            2.0,
            Tessellation::Uv {
                stacks: 64,
                slices: 128,
            },
        ),
        cube(),
    ];
    for mesh in meshes {
        let scene = mesh_scene(mesh.clone());
        let g = Geometry::build(&scene, true);
        let accel = Accel::build(&g, 10.0);
        let mut targets: Vec<DVec3> = mesh.positions.clone();
        for t in &mesh.indices {
            for k in 0..3 {
                let (a, b) = (
                    mesh.positions[t[k] as usize],
                    mesh.positions[t[(k + 1) % 3] as usize],
                );
                targets.push((a + b) * 0.5);
            }
        }
        let centre = mesh.positions.iter().sum::<DVec3>() / mesh.positions.len() as f64;
        let mut misses = 0;
        for (i, target) in targets.iter().enumerate() {
            // From outside, in front of the target (a silhouette target would
            // only be grazed: not a watertightness question); from inside,
            // anywhere.
            let wobble = DVec3::new((i % 7) as f64, (i % 5) as f64, (i % 3) as f64) * 0.1;
            let outside = *target + (*target - centre).normalize() * 5.0 + wobble;
            let inside = centre + DVec3::new(0.01 * (i % 3) as f64, -0.02, 0.015);
            for origin in [outside, inside] {
                let ray = Ray64::new(origin, (*target - origin).normalize());
                if accel.closest(&g, &ray, 0.0, f64::INFINITY).is_none() {
                    misses += 1;
                    if std::env::var_os("DEBUG").is_some() {
                        let brute = g
                            .triangles
                            .iter()
                            .filter_map(|t| ray.triangle(&t.p, 0.0, f64::INFINITY))
                            .count();
                        eprintln!("miss: mesh {} target {i} {target} from {origin}, brute-force hits {brute}", g.triangles.len());
                    }
                }
            }
        }
        assert_eq!(misses, 0, "{} targets", targets.len());
    }
}

fn cube() -> phongref::scene::TriMesh {
    let mut m = phongref::scene::TriMesh::default();
    for z in [-1.0, 1.0] {
        for y in [-1.0, 1.0] {
            for x in [-1.0, 1.0] {
                m.positions.push(DVec3::new(x, y, z) * 0.7);
            }
        }
    }
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    for q in quads {
        m.indices.push([q[0], q[1], q[2]]);
        m.indices.push([q[0], q[2], q[3]]);
    }
    m.normals = phongref::scene::area_weighted_normals(&m.positions, &m.indices);
    m.normal_indices = m.indices.clone();
    m.materials = vec![phongref::scene::NO_MATERIAL; m.indices.len()];
    m
}

fn mesh_scene(mesh: phongref::scene::TriMesh) -> Scene {
    let mut scene = common::scene(include_str!("../reference/single_sphere.toml"));
    scene.objects = vec![Object {
        shape: Shape::Mesh(mesh),
        transform: Transform::identity(),
        smooth: true,
        material: None,
    }];
    scene
}

#[test]
fn degenerate_triangles_never_hit_and_never_make_nan() {
    let mut m = phongref::scene::TriMesh::default();
    m.positions = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(2.0, 0.0, 0.0), // collinear with the first two
        DVec3::new(0.0, 1.0, 0.0),
    ];
    m.indices = vec![[0, 1, 2], [0, 0, 3], [3, 3, 3]];
    m.normals = phongref::scene::area_weighted_normals(&m.positions, &m.indices);
    m.normal_indices = m.indices.clone();
    m.materials = vec![phongref::scene::NO_MATERIAL; 3];
    let scene = mesh_scene(m);
    let g = Geometry::build(&scene, true);
    let accel = Accel::build(&g, 10.0);
    for target in [
        DVec3::new(0.5, 0.0, 0.0),
        DVec3::new(0.0, 0.5, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(1.5, 0.0, 0.0),
    ] {
        for origin in [
            DVec3::new(0.3, 0.2, 5.0),
            DVec3::new(0.0, 0.0, -3.0),
            DVec3::new(5.0, 0.0, 0.0),
        ] {
            let ray = Ray64::new(origin, (target - origin).normalize());
            assert!(
                accel.closest(&g, &ray, 0.0, f64::INFINITY).is_none(),
                "{target} from {origin}"
            );
        }
    }
    let film = render_with(scene, &RenderOptions::default());
    assert!(nan_free(&film));
    assert!(film.alpha.iter().all(|&a| a == 0.0));
}

#[test]
fn hanika_terminator_removes_the_faceted_shadow_band() {
    // A coarse smooth-shaded sphere, grazed by a directional light; ray-cast
    // as its tessellation. On a convex smooth surface, the only correct
    // shadow is N.L <= 0, which the equation already zeroes: so any pixel
    // where shadows change the image is a terminator artefact.
    let src = include_str!("../reference/single_sphere.toml")
        .replace(
            "radius = 1.0",
            "radius = 1.0\ntessellation = { kind = \"uv\", stacks = 8, slices = 16 }",
        )
        .replace(
            "direction = [-1.0, -1.0, -1.0]",
            "direction = [-1.0, -0.3, 0.2]",
        );
    let scene = common::scene(&src);
    let render = |shadows: bool, terminator| {
        let options = RenderOptions {
            no_shadows: !shadows,
            terminator: Some(terminator),
            ..RenderOptions::default()
        };
        phongref::pipeline::Prepared::from_scene(scene.clone(), true, 0.0)
            .render(&options, &|_| {})
            .0
    };
    use phongref::scene::Terminator;
    let free = render(false, Terminator::None);
    let count = |film: &Film| {
        film.rgb
            .iter()
            .zip(&free.rgb)
            .filter(|(a, b)| !abs_diff_eq!(**a, **b, epsilon = 1e-3))
            .count()
    };
    // The counts docs/numerics.md states, exactly: the coarse sphere shows
    // the artefact in 617 channel values with plain shadow rays, none with
    // the method.
    let plain = count(&render(true, Terminator::None));
    let hanika = count(&render(true, Terminator::Hanika));
    assert_eq!(
        plain, 617,
        "channel values over 1e-3 with plain shadow rays"
    );
    assert_eq!(hanika, 0, "channel values over 1e-3 with the Hanika lift");
}

#[test]
fn camera_inside_objects_behind_and_extreme_fields_of_view() {
    // Inside a sphere: every pixel sees its back face, two-sided lit.
    let inside = include_str!("../reference/single_sphere.toml")
        .replace("eye = [0.0, 0.0, 5.0]", "eye = [0.0, 0.0, 0.5]")
        .replace(
            "[[light]]\nkind = \"directional\"\ndirection = [-1.0, -1.0, -1.0]",
            "[[light]]\nkind = \"point\"\nposition = [0.0, 0.3, 0.0]",
        );
    let (a, b) = render_both(&inside);
    assert!(nan_free(&a) && nan_free(&b));
    assert!(
        a.alpha.iter().all(|&x| x == 1.0),
        "every ray hits the enclosing sphere"
    );
    assert!(
        a.pixel(64, 64)[0] > 0.1,
        "lit from inside: {:?}",
        a.pixel(64, 64)
    );
    // Behind the camera: nothing.
    let behind = include_str!("../reference/single_sphere.toml")
        .replace("look_at = [0.0, 0.0, 0.0]", "look_at = [0.0, 0.0, 10.0]");
    let film = common::render(&behind);
    assert!(film.alpha.iter().all(|&x| x == 0.0));
    // fov 0.001 and 179 degrees (the eye close enough that the sphere
    // still covers the centre pixels at 179).
    for (fov, eye) in [("0.001", "5.0"), ("179.0", "1.01")] {
        let src = include_str!("../reference/single_sphere.toml")
            .replace("fov_y = 30.0", &format!("fov_y = {fov}"))
            .replace("eye = [0.0, 0.0, 5.0]", &format!("eye = [0.0, 0.0, {eye}]"));
        let (a, b) = render_both(&src);
        assert!(nan_free(&a) && nan_free(&b), "fov {fov}");
        assert_eq!(
            a.coverage(64, 64),
            1.0,
            "the centre sees the sphere at fov {fov}"
        );
    }
}

/// f32 against f64, the largest and the RMS channel difference per
/// reference scene, as docs/numerics.md states them: `(scene, max, rms)`.
/// Each within a factor of 2 either way (max_relative = 0.5 is the band
/// [x / 2, 2 x]).
const F32_AGAINST_F64: [(&str, f64, f64); 5] = [
    ("single_sphere", 1.6e-6, 7.9e-8),
    ("three_spheres", 5.5e-6, 6.7e-8),
    ("coefficients", 1.4e-5, 1.3e-7),
    ("every_light", 3.6e-7, 4.7e-8),
    ("report_default", 2.6e-6, 8.5e-8),
];

#[test]
fn f32_against_f64_on_the_reference_scenes() {
    for (name, stated_max, stated_rms) in F32_AGAINST_F64 {
        let src =
            std::fs::read_to_string(common::reference_dir().join(format!("{name}.toml"))).unwrap();
        let (a, b) = render_both(&src);
        let diffs: Vec<f64> = a
            .rgb
            .iter()
            .zip(&b.rgb)
            .map(|(x, y)| (*x as f64 - *y as f64).abs())
            .collect();
        let max = f64::from(common::max_abs_diff(&a.rgb, &b.rgb));
        let rms = (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt();
        // f32 evaluation of the same equation: the rounding of a cosine
        // (~1e-7) times the exponent (up to 200 here).
        assert!(max < 1e-4, "{name}: max {max}");
        assert!(nan_free(&a) && nan_free(&b), "{name}");
        assert_relative_eq!(max, stated_max, max_relative = 0.5);
        assert_relative_eq!(rms, stated_rms, max_relative = 0.5);
    }
}

/// The counts cannot pass by construction: a NaN coefficient (which the
/// loader would refuse, so it is set after loading) makes the equation
/// yield NaN at every lit pixel, and the render counts exactly those, the
/// first in row-major order, and writes 0 there.
#[test]
fn a_nan_from_the_equation_is_counted_where_it_is_stored() {
    use common::{camera_ray, hit_sphere};
    let mut scene = common::scene(include_str!("../reference/single_sphere.toml"));
    scene.materials[0].kd = V3::splat(f64::NAN);
    let rendered = render_with(scene.clone(), &RenderOptions::default());
    // The lit pixels, found independently: the sphere's points facing the
    // directional light (direction -1, -1, -1).
    let (eye, l) = (DVec3::new(0.0, 0.0, 5.0), DVec3::ONE.normalize());
    let mut lit = Vec::new();
    for j in 0..128 {
        for i in 0..128 {
            let d = camera_ray(eye, DVec3::ZERO, DVec3::Y, 30.0, 128, 128, i, j);
            if let Some(t) = hit_sphere(eye, d, DVec3::ZERO, 1.0) {
                if (eye + d * t).normalize().dot(l) > 1e-9 {
                    lit.push((i, j));
                }
            }
        }
    }
    let repairs = rendered.stats.repairs;
    assert!(lit.len() > 1000);
    // Within a pixel or two of the terminator the independent N.L and the
    // renderer's can differ in sign; everywhere else the count is exact.
    let counted = repairs.nan_values as i64;
    assert!(
        (counted - 3 * lit.len() as i64).abs() <= 3 * 4,
        "{counted} NaN values, {} lit pixels",
        lit.len()
    );
    assert_eq!(repairs.first_nan, Some(lit[0]));
    let (x, y) = lit[lit.len() / 2];
    assert_eq!(rendered.pixel(x, y), [0.0; 3], "a NaN is written as 0");
    assert!(repairs.warning().unwrap().contains(&format!(
        "({x0}, {y0})",
        x0 = lit[0].0,
        y0 = lit[0].1
    )));
    // The rasterizer counts its NaNs the same way, per mode.
    let geometry = phongref::geometry::Geometry::build(&scene, true);
    let rasterizer = phongref::raster::Rasterizer::new(&scene, &geometry);
    for mode in phongref::raster::Mode::ALL {
        let (film, stats) = rasterizer.draw(mode);
        assert!(
            stats.repairs.nan_values > 1000,
            "{mode}: {:?}",
            stats.repairs
        );
        assert!(film.rgb.iter().all(|v| v.is_finite()), "{mode}");
    }
}

/// Saturation is counted per stored value: a light of 1e300 overflows f32
/// in every channel of every pixel it lights.
#[test]
fn saturated_values_are_counted_per_channel() {
    let src = include_str!("../reference/single_sphere.toml")
        .replace("color = [1.0, 1.0, 1.0]", "color = [1e300, 1e300, 1e300]");
    let f64_ = render_with(common::scene(&src), &RenderOptions::default());
    let lit = f64_.rgb.chunks(3).filter(|c| c[0] == f32::MAX).count() as u64;
    assert!(lit > 1000);
    assert_eq!(f64_.stats.repairs.saturated_values, 3 * lit);
    assert_eq!(f64_.stats.repairs.nan_values, 0);
}
