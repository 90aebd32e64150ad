//! The rasterizer against the ray caster and against values computed here
//! independently: coverage, the fill rule, clipping, the three shading
//! modes, area-light sampling and determinism.

use std::path::Path;

use approx::{abs_diff_eq, assert_abs_diff_eq, assert_relative_eq};
use glam::DVec3;
use phongref::film::Film;
use phongref::geometry::Geometry;
use phongref::lighting::{shade, Environment, ShadingPoint};
use phongref::pipeline::Prepared;
use phongref::raster::{light_sample_uv, Mode, Rasterizer};
use phongref::raycast::RenderOptions;
use phongref::real::V3;
use phongref::scene::Scene;

use crate::common;

use common::{
    directional, disk, json_run, material, mesh, phongref_in, plane, point, rect, sorted_keys,
    sphere, spot, stderr, temp_folder, SceneText,
};

fn scene(src: &str) -> Scene {
    Scene::from_source(Path::new("x.toml"), src).expect("valid scene")
}

/// A scene whose meshes live in a temporary folder: `(name, obj text)`.
fn scene_with_meshes(src: &str, meshes: &[(&str, &str)]) -> (Scene, tempfile::TempDir) {
    let dir = temp_folder(meshes);
    let s = Scene::from_source(&dir.path().join("x.toml"), src).expect("valid scene");
    (s, dir)
}

fn raster(scene: &Scene, mode: Mode) -> Film {
    let g = Geometry::build(scene, true);
    Rasterizer::new(scene, &g).draw(mode).0
}

/// `render --tessellate --no-shadows`.
fn ray_cast(scene: &Scene) -> Film {
    let prepared = Prepared::from_scene(scene.clone(), true, 0.0);
    let options = RenderOptions {
        no_shadows: true,
        ..RenderOptions::default()
    };
    prepared.render(&options, &|_| {}).0
}

fn on_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
        .install(f)
}

/// The camera's frame and `tan(fov_y / 2)`, from the contract's formulas.
struct Proj {
    eye: DVec3,
    f: DVec3,
    r: DVec3,
    u: DVec3,
    t: f64,
    w: f64,
    h: f64,
    near: f64,
    far: f64,
}

impl Proj {
    fn new(s: &Scene) -> Proj {
        let c = &s.camera;
        let f = (c.look_at - c.eye).normalize();
        let r = f.cross(c.up).normalize();
        Proj {
            eye: c.eye,
            f,
            r,
            u: r.cross(f),
            t: (c.fov_y.to_radians() / 2.0).tan(),
            w: c.width as f64,
            h: c.height as f64,
            near: c.near,
            far: c.far,
        }
    }
    /// The unit direction of the ray through pixel (i, j)'s centre.
    fn dir(&self, i: u32, j: u32) -> DVec3 {
        let x = 2.0 * (i as f64 + 0.5) / self.w - 1.0;
        let y = 1.0 - 2.0 * (j as f64 + 0.5) / self.h;
        (self.f + self.r * (x * self.t * self.w / self.h) + self.u * (y * self.t)).normalize()
    }
    /// Image position (pixels, y down) of a point in front of the eye.
    fn screen(&self, p: DVec3) -> [f64; 2] {
        let q = p - self.eye;
        let d = q.dot(self.f);
        let x = q.dot(self.r) / (d * self.t * self.w / self.h);
        let y = q.dot(self.u) / (d * self.t);
        [(x + 1.0) * self.w / 2.0, (1.0 - y) * self.h / 2.0]
    }
    /// The part of a triangle with view depth in [near, far].
    fn clip(&self, tri: &[DVec3; 3]) -> Vec<DVec3> {
        let mut poly = tri.to_vec();
        for (plane, keep_below) in [(self.near, false), (self.far, true)] {
            let depth = |p: &DVec3| (*p - self.eye).dot(self.f) - plane;
            let inside = |p: &DVec3| {
                if keep_below {
                    depth(p) <= 0.0
                } else {
                    depth(p) >= 0.0
                }
            };
            let mut out = Vec::new();
            for k in 0..poly.len() {
                let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                if inside(&a) {
                    out.push(a);
                }
                if inside(&a) != inside(&b) {
                    let t = depth(&a) / (depth(&a) - depth(&b));
                    out.push(a + (b - a) * t);
                }
            }
            poly = out;
        }
        poly
    }
}

/// Per pixel, the distance in pixels from its centre to the nearest edge of
/// any triangle's visible (near/far clipped) outline.
fn edge_distances(s: &Scene) -> Vec<f64> {
    let pr = Proj::new(s);
    let (w, h) = (s.camera.width as i64, s.camera.height as i64);
    let mut dist = vec![f64::INFINITY; (w * h) as usize];
    for tri in &Geometry::build(s, true).triangles {
        let poly: Vec<[f64; 2]> = pr.clip(&tri.p).iter().map(|&p| pr.screen(p)).collect();
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            let lo = |i: usize| (a[i].min(b[i]) - 1.0).floor().max(0.0) as i64;
            let hi = |i: usize, n: i64| ((a[i].max(b[i]) + 1.0).ceil() as i64).min(n - 1);
            for y in lo(1)..=hi(1, h) {
                for x in lo(0)..=hi(0, w) {
                    let d = segment_distance([x as f64 + 0.5, y as f64 + 0.5], a, b);
                    let slot = &mut dist[(y * w + x) as usize];
                    *slot = slot.min(d);
                }
            }
        }
    }
    dist
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// Asserts the coverage masks agree except within 1e-4 px of an edge;
/// returns the number of covered pixels.
fn assert_same_coverage(s: &Scene, a: &Film, b: &Film) -> usize {
    let dist = edge_distances(s);
    let mut covered = 0;
    for (i, (&x, &y)) in a.alpha.iter().zip(&b.alpha).enumerate() {
        assert!(x == 0.0 || x == 1.0);
        if x != y {
            assert!(
                dist[i] < 1e-4,
                "pixel ({}, {}): coverage {x} vs {y}, {} px from an edge",
                i as u32 % a.width,
                i as u32 / a.width,
                dist[i]
            );
        }
        covered += (x == 1.0) as usize;
    }
    covered
}

/// How two films differ on the pixels both cover.
struct Agreement {
    /// Pixels compared.
    pixels: usize,
    /// The largest channel difference.
    max: f64,
    /// The RMS channel difference.
    rms: f64,
}

/// Asserts every pixel both films cover agrees within `tol` per channel;
/// returns how many were compared and how far they differ.
fn assert_close_where_both_cover(a: &Film, b: &Film, tol: f32) -> Agreement {
    let (mut pixels, mut max, mut sq) = (0, 0.0f64, 0.0f64);
    for i in 0..a.alpha.len() {
        if a.alpha[i] == 1.0 && b.alpha[i] == 1.0 {
            pixels += 1;
            for c in 0..3 {
                let (x, y) = (a.rgb[3 * i + c], b.rgb[3 * i + c]);
                assert!(
                    abs_diff_eq!(x, y, epsilon = tol),
                    "pixel ({}, {}) channel {c}: {x} vs {y}",
                    i as u32 % a.width,
                    i as u32 / a.width
                );
                let d = f64::from(x) - f64::from(y);
                max = max.max(d.abs());
                sq += d * d;
            }
        }
    }
    let rms = (sq / (3 * pixels.max(1)) as f64).sqrt();
    Agreement { pixels, max, rms }
}

/// Spheres (both tessellations), a floor, and a card seen from behind.
fn objects_scene(render: &str) -> String {
    SceneText::new()
        .camera([0.3, 1.2, 6.0], [0.0, 0.2, 0.0], 40.0, 96, 72)
        .render(render)
        .render("ambient = [0.1, 0.1, 0.1]")
        .render("background = [0.05, 0.1, 0.2]")
        .light(
            point([3.0, 5.0, 4.0])
                .color([0.9, 0.85, 0.8])
                .attenuation([1.0, 0.05, 0.01]),
        )
        .light(directional([-0.3, -1.0, -0.4]).color([0.3, 0.3, 0.35]))
        .light(
            spot([-2.0, 4.0, 2.0], [0.4, -1.0, -0.3], 35.0)
                .exponent(6.0)
                .color([0.8, 0.6, 0.4]),
        )
        .material(
            material("shiny")
                .ka([0.2, 0.1, 0.1])
                .kd([0.6, 0.2, 0.2])
                .ks([0.6, 0.6, 0.6])
                .shininess(40.0),
        )
        .material(
            material("matte")
                .ka([0.1, 0.2, 0.1])
                .kd([0.3, 0.6, 0.3])
                .ks([0.2, 0.2, 0.2])
                .shininess(8.0)
                .emission([0.02, 0.0, 0.03]),
        )
        .object(
            sphere()
                .center([-1.0, 0.6, 0.0])
                .radius(0.7)
                .ico(2)
                .material("shiny"),
        )
        .object(
            sphere()
                .center([0.9, 0.5, 0.4])
                .radius(0.55)
                .uv(8, 14)
                .material("matte"),
        )
        .object(
            plane()
                .center([0.0, -0.1, 0.0])
                .normal([0.0, 1.0, 0.0])
                .size([5.0, 4.0])
                .material("matte"),
        )
        .object(
            plane()
                .center([0.2, 1.2, -1.2])
                .normal([0.3, -0.2, -1.0])
                .size([1.5, 1.0])
                .material("shiny"),
        )
        .build()
}

/// A background of -0 is stored as +0 by the ray caster (whose pixels are
/// sums starting at +0) and by every raster mode alike.
#[test]
fn a_negative_zero_background_is_stored_as_positive_zero_everywhere() {
    let s = scene(
        &SceneText::new()
            .camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 40.0, 32, 24)
            .render("background = [-0.0, -0.0, -0.0]")
            .light(directional([-0.3, -1.0, -0.4]))
            .material(material("m"))
            .object(
                sphere()
                    .center([0.0, 0.0, 0.0])
                    .radius(0.5)
                    .ico(2)
                    .material("m"),
            )
            .build(),
    );
    let films = Mode::ALL.map(|mode| (format!("{mode:?}"), raster(&s, mode)));
    let reference = ("ray caster".to_string(), ray_cast(&s));
    for (name, film) in films.iter().chain([&reference]) {
        let background: Vec<u32> = (0..film.alpha.len())
            .filter(|&i| film.alpha[i] == 0.0)
            .flat_map(|i| film.rgb[3 * i..3 * i + 3].iter().map(|c| c.to_bits()))
            .collect();
        assert!(
            background.len() > 300,
            "{name}: {} background values",
            background.len()
        );
        assert!(
            background.iter().all(|&b| b == 0),
            "{name}: a background bit pattern is not +0"
        );
    }
}

#[test]
fn coverage_matches_the_ray_casters_hit_mask() {
    let s = scene(&objects_scene("model = \"blinn\""));
    let reference = ray_cast(&s);
    let bg = [0.05f32, 0.1, 0.2];
    for mode in Mode::ALL {
        let film = raster(&s, mode);
        let covered = assert_same_coverage(&s, &film, &reference);
        assert!(covered > 2000, "{covered} covered pixels");
        for i in 0..film.alpha.len() {
            if film.alpha[i] == 0.0 {
                assert_eq!(&film.rgb[3 * i..3 * i + 3], &bg, "background");
            }
        }
    }
}

/// An OBJ grid of `n x n` quads over [x0, x1] x [y0, y1] at z = 0, each
/// split along alternating diagonals, with vertex (i, j) moved by
/// `jitter(i, j)`.
fn grid_obj(n: usize, lo: f64, hi: f64, jitter: impl Fn(usize, usize) -> [f64; 2]) -> String {
    let mut obj = String::new();
    let step = (hi - lo) / n as f64;
    for j in 0..=n {
        for i in 0..=n {
            let [dx, dy] = jitter(i, j);
            let x = lo + i as f64 * step + dx;
            let y = lo + j as f64 * step + dy;
            obj += &format!("v {x:?} {y:?} 0\n");
        }
    }
    let id = |i: usize, j: usize| j * (n + 1) + i + 1;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                obj += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
            } else {
                obj += &format!("f {a} {b} {d}\nf {b} {c} {d}\n");
            }
        }
    }
    obj
}

fn grid_scene(eye: [f64; 3]) -> String {
    SceneText::new()
        .camera(eye, [0.0, 0.0, 0.0], 90.0, 64, 64)
        .light(directional([0.0, 0.0, -1.0]).color([1.0, 1.0, 1.0]))
        .object(mesh("grid.obj"))
        .build()
}

#[test]
fn a_grid_tiling_the_screen_covers_every_pixel_exactly_once() {
    // Seen head-on from z = 10 with fov 90, x = (i - 31.5) * 0.3125 is the
    // centre of pixel column i: the aligned grid puts its vertices on pixel
    // centres (to rounding) and its edges through rows of them, the worst
    // case for a fill rule. The jittered one has edges in every direction.
    let aligned = grid_obj(18, -35.5 * 0.3125, 36.5 * 0.3125, |_, _| [0.0, 0.0]);
    let jittered = grid_obj(40, -20.0, 20.0, |i, j| {
        let h = ((i * 7919 + j * 104_729) % 1000) as f64 / 1000.0 - 0.5;
        let g = ((i * 15_485_863 + j * 32_452_843) % 997) as f64 / 997.0 - 0.5;
        if i == 0 || j == 0 || i == 40 || j == 40 {
            [0.0, 0.0]
        } else {
            [0.35 * h, 0.35 * g]
        }
    });
    for (case, (obj, eye)) in [
        (aligned, [0.0, 0.0, 10.0]),
        (jittered.clone(), [0.0, 0.0, 10.0]),
        // Oblique, from behind the grid: back faces, perspective.
        (jittered, [2.0, -1.5, -6.0]),
    ]
    .into_iter()
    .enumerate()
    {
        let (s, _dir) = scene_with_meshes(&grid_scene(eye), &[("grid.obj", &obj)]);
        let g = Geometry::build(&s, true);
        let r = Rasterizer::new(&s, &g);
        let counts = r.fragment_counts();
        for (i, &c) in counts.iter().enumerate() {
            assert_eq!(
                c,
                1,
                "case {case}: ({}, {}) covered {c} times",
                i % 64,
                i / 64
            );
        }
        let (film, stats) = r.draw(Mode::Flat);
        assert!(film.alpha.iter().all(|&a| a == 1.0));
        assert_eq!(stats.fragments, 64 * 64);
        assert_eq!(stats.pixels_shaded, 64 * 64);
    }
}

/// Phong mode against the ray cast of the same triangles: every channel
/// within 1e-4, and the largest and RMS differences docs/rendering.md
/// states (f32 rounding), each within a factor of 2 either way
/// (max_relative = 0.5 is the band [x / 2, 2 x]).
#[test]
fn phong_mode_equals_the_tessellated_ray_cast_without_shadows() {
    for (render, stated_max, stated_rms) in [
        ("model = \"blinn\"\ntwo_sided = true", 2.3e-6, 9.8e-8),
        ("model = \"phong\"\ntwo_sided = true", 1.2e-6, 8.2e-8),
        ("model = \"blinn\"\ntwo_sided = false", 2.3e-6, 8.5e-8),
    ] {
        let s = scene(&objects_scene(render));
        let film = raster(&s, Mode::Phong);
        let reference = ray_cast(&s);
        let agreement = assert_close_where_both_cover(&film, &reference, 1e-4);
        assert!(
            agreement.pixels > 2000,
            "{} pixels compared",
            agreement.pixels
        );
        assert_relative_eq!(agreement.max, stated_max, max_relative = 0.5);
        assert_relative_eq!(agreement.rms, stated_rms, max_relative = 0.5);
    }
}

/// The lighting equation in f32 at `p` with unit normal `n`, as the
/// contract states it for the rasterizer (no shadows).
fn light_f32(s: &Scene, p: DVec3, n: DVec3, material: u32) -> [f32; 3] {
    let lights: Vec<_> = s.lights.iter().map(|l| l.cast::<f32>()).collect();
    let env = Environment {
        lights: &lights,
        ambient: s.render.ambient.cast(),
        model: s.render.model,
    };
    let sp = ShadingPoint {
        p: V3::from_dvec(p),
        n: V3::from_dvec(n),
        v: V3::from_dvec((s.camera.eye - p).normalize()),
    };
    let m = s.materials[material as usize].cast::<f32>();
    let c = shade(
        &sp,
        &m,
        &env,
        |li, k| light_sample_uv(li, k, lights[li].samples).map(|x| x as f32),
        |_, _, _| 1.0,
    );
    [c.x, c.y, c.z]
}

/// Möller-Trumbore: `(t, barycentrics)` of a ray and a triangle's plane.
fn ray_plane(o: DVec3, d: DVec3, p: &[DVec3; 3]) -> (f64, [f64; 3]) {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let q = d.cross(e2);
    let det = e1.dot(q);
    let s = o - p[0];
    let u = s.dot(q) / det;
    let r = s.cross(e1);
    let v = d.dot(r) / det;
    (e2.dot(r) / det, [1.0 - u - v, u, v])
}

/// The front-most triangle whose plane the pixel's ray meets inside it, by
/// brute force, with the ray's unit direction.
fn hit(s: &Scene, g: &Geometry, i: u32, j: u32) -> Option<(usize, [f64; 3], DVec3)> {
    let pr = Proj::new(s);
    let d = pr.dir(i, j);
    let mut best: Option<(f64, usize, [f64; 3])> = None;
    for (k, tri) in g.triangles.iter().enumerate() {
        let (t, b) = ray_plane(pr.eye, d, &tri.p);
        let depth = t * d.dot(pr.f);
        let inside = b.iter().all(|&x| x >= 0.0) && depth >= pr.near && depth <= pr.far;
        if inside && best.is_none_or(|(bt, _, _)| t < bt) {
            best = Some((t, k, b));
        }
    }
    best.map(|(_, k, b)| (k, b, d))
}

#[test]
fn flat_pixels_hold_the_colour_of_their_triangles_centroid() {
    for two_sided in [true, false] {
        let s = scene(&objects_scene(&format!("two_sided = {two_sided}")));
        let g = Geometry::build(&s, true);
        let film = Rasterizer::new(&s, &g).draw(Mode::Flat).0;
        let dist = edge_distances(&s);
        let (mut checked, mut back) = (0, 0);
        for j in 0..s.camera.height {
            for i in 0..s.camera.width {
                let px = (j * s.camera.width + i) as usize;
                if dist[px] < 1e-3 || film.alpha[px] == 0.0 {
                    continue;
                }
                let (k, _, d) = hit(&s, &g, i, j).expect("a covered pixel has a hit");
                let tri = &g.triangles[k];
                let ng = tri.cross().normalize();
                let is_back = ng.dot(d) > 0.0;
                let n = if is_back && two_sided { -ng } else { ng };
                let centroid = (tri.p[0] + tri.p[1] + tri.p[2]) / 3.0;
                let want = light_f32(&s, centroid, n, tri.material);
                let got = film.pixel(i, j);
                for c in 0..3 {
                    assert!(
                        abs_diff_eq!(got[c], want[c], epsilon = 1e-6),
                        "({i}, {j}): {got:?} vs {want:?}"
                    );
                }
                checked += 1;
                back += is_back as usize;
            }
        }
        assert!(checked > 2000 && back > 50, "{checked} pixels, {back} back");
    }
}

/// A fan of four triangles around a vertex at the origin, which a camera on
/// the z axis sees at the exact centre of the middle pixel of a 65 x 65
/// image; normals per vertex, the centre one tilted.
fn fan_scene() -> (Scene, tempfile::TempDir) {
    let obj = "v 0 0 0\nv 1.5 -1.2 0.3\nv 1.3 1.4 -0.2\nv -1.6 1.1 0.4\nv -1.2 -1.5 -0.3\n\
               vn 0.3 0.2 1\nvn 0.8 -0.6 0.5\nvn 0.5 0.7 0.6\nvn -0.7 0.4 0.6\nvn -0.4 -0.8 0.5\n\
               f 1//1 2//2 3//3\nf 1//1 3//3 4//4\nf 1//1 4//4 5//5\nf 1//1 5//5 2//2\n"
        .to_string();
    let src = SceneText::new()
        .camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0, 65, 65)
        .render("ambient = [0.1, 0.1, 0.1]")
        .light(
            point([2.0, 3.0, 4.0])
                .color([0.9, 0.9, 0.8])
                .attenuation([1.0, 0.0, 0.02]),
        )
        .light(
            spot([-1.0, -2.0, 3.0], [0.3, 0.6, -1.0], 40.0)
                .exponent(3.0)
                .color([0.4, 0.3, 0.6]),
        )
        .material(
            material("m")
                .ka([0.2, 0.2, 0.2])
                .kd([0.5, 0.4, 0.3])
                .ks([0.5, 0.5, 0.5])
                .shininess(25.0),
        )
        .object(mesh("fan.obj").material("m"))
        .build();
    scene_with_meshes(&src, &[("fan.obj", &obj)])
}

#[test]
fn gouraud_pixel_on_a_vertex_holds_the_vertex_evaluation() {
    let (s, _dir) = fan_scene();
    let g = Geometry::build(&s, true);
    let r = Rasterizer::new(&s, &g);
    // The vertex at the pixel centre lies on four triangles and eight
    // edges: the fill rule gives it to exactly one.
    assert_eq!(r.fragment_counts()[32 * 65 + 32], 1);
    let film = r.draw(Mode::Gouraud).0;
    let tri = &g.triangles[0];
    assert_eq!(tri.p[0], DVec3::ZERO);
    let want = light_f32(&s, DVec3::ZERO, tri.n[0].normalize(), tri.material);
    assert_eq!(film.pixel(32, 32), want);
    // Phong shading agrees there too: both evaluate at the vertex.
    let phong = r.draw(Mode::Phong).0;
    for (got, want) in phong.pixel(32, 32).iter().zip(want) {
        assert_abs_diff_eq!(*got, want, epsilon = 1e-6);
    }
}

#[test]
fn gouraud_reproduces_a_linear_colour_field_perspective_correctly() {
    // One large triangle at a steep angle: its vertex colours define a
    // field linear in world position, which every pixel must sample at the
    // point its ray hits (screen-linear weights would be far off).
    let obj = "v -3 -1 1\nv 3 -1 1\nv 0 -1 -30\nvn -0.5 1 0.2\nvn 0.6 1 0\nvn 0 1 -0.8\n\
               f 1//1 2//2 3//3\n"
        .to_string();
    let src = SceneText::new()
        .camera([0.0, 0.5, 3.0], [0.0, -0.5, -5.0], 60.0, 80, 60)
        .light(
            point([1.0, 2.0, -4.0])
                .color([1.0, 0.8, 0.6])
                .attenuation([1.0, 0.1, 0.0]),
        )
        .material(
            material("m")
                .kd([0.7, 0.7, 0.7])
                .ks([0.4, 0.4, 0.4])
                .shininess(10.0),
        )
        .object(mesh("t.obj").material("m"))
        .build();
    let (s, _dir) = scene_with_meshes(&src, &[("t.obj", &obj)]);
    let g = Geometry::build(&s, true);
    let film = Rasterizer::new(&s, &g).draw(Mode::Gouraud).0;
    let tri = &g.triangles[0];
    let vc: Vec<[f32; 3]> = (0..3)
        .map(|k| light_f32(&s, tri.p[k], tri.n[k].normalize(), tri.material))
        .collect();
    let pr = Proj::new(&s);
    let sv: Vec<[f64; 2]> = tri.p.iter().map(|&p| pr.screen(p)).collect();
    let dist = edge_distances(&s);
    let (mut checked, mut max_affine_error) = (0, 0.0f64);
    for j in 0..60u32 {
        for i in 0..80u32 {
            let px = (j * 80 + i) as usize;
            if film.alpha[px] == 0.0 || dist[px] < 1e-4 {
                continue;
            }
            let (_, b) = ray_plane(pr.eye, pr.dir(i, j), &tri.p);
            let got = film.pixel(i, j);
            let p = [i as f64 + 0.5, j as f64 + 0.5];
            let affine = screen_weights(&sv, p);
            for c in 0..3 {
                let want: f64 = (0..3).map(|k| b[k] * vc[k][c] as f64).sum();
                assert!(
                    abs_diff_eq!(got[c] as f64, want, epsilon = 2e-6),
                    "({i}, {j}) {got:?}"
                );
                let flat: f64 = (0..3).map(|k| affine[k] * vc[k][c] as f64).sum();
                max_affine_error = max_affine_error.max((flat - want).abs());
            }
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked}");
    assert!(
        max_affine_error > 0.02,
        "the test needs perspective to matter"
    );
}

/// Screen-space barycentrics (what a non-perspective-correct rasterizer
/// would use).
fn screen_weights(v: &[[f64; 2]], p: [f64; 2]) -> [f64; 3] {
    let area = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let total = area(v[0], v[1], v[2]);
    [
        area(p, v[1], v[2]) / total,
        area(v[0], p, v[2]) / total,
        area(v[0], v[1], p) / total,
    ]
}

#[test]
fn triangles_crossing_the_near_and_far_planes_render_without_wrap_around_or_holes() {
    // A floor reaching behind the eye (vertices with w < 0) and past the
    // far plane, and a card crossing the near plane beside the eye.
    let src = SceneText::new()
        .camera([0.0, 1.0, 0.0], [0.0, 0.6, -4.0], 70.0, 90, 60)
        .near_far(0.5, 30.0)
        .render("ambient = [0.2, 0.2, 0.2]")
        .render("background = [0.0, 0.0, 1.0]")
        .light(
            point([0.0, 3.0, -3.0])
                .color([1.0, 1.0, 1.0])
                .attenuation([1.0, 0.0, 0.05]),
        )
        .material(
            material("m")
                .kd([0.6, 0.6, 0.6])
                .ks([0.3, 0.3, 0.3])
                .shininess(12.0),
        )
        .object(
            plane()
                .center([0.0, 0.0, 0.0])
                .normal([0.0, 1.0, 0.0])
                .size([200.0, 200.0])
                .material("m"),
        )
        .object(
            plane()
                .center([0.45, 1.0, -0.3])
                .normal([1.0, 0.0, 0.2])
                .size([1.5, 1.0])
                .material("m"),
        )
        .build();
    let s = scene(&src);
    let reference = ray_cast(&s);
    let film = raster(&s, Mode::Phong);
    assert!(Geometry::build(&s, true)
        .triangles
        .iter()
        .any(|t| t
            .p
            .iter()
            .any(|&p| (p - s.camera.eye).dot(DVec3::NEG_Z) < 0.0)));
    let covered = assert_same_coverage(&s, &film, &reference);
    assert!(covered > 1500, "{covered}");
    // No wrap-around: above the far plane's horizon cut nothing is drawn;
    // no holes: every pixel whose ray meets the floor within [near, far]
    // is covered.
    let pr = Proj::new(&s);
    let dist = edge_distances(&s);
    for j in 0..60 {
        for i in 0..90 {
            let d = pr.dir(i, j);
            let t = -pr.eye.y / d.y;
            let depth = t * d.dot(pr.f);
            let px = (j * 90 + i) as usize;
            let floor = t > 0.0 && depth >= pr.near && depth <= pr.far;
            if floor && dist[px] > 1e-4 {
                assert_eq!(film.alpha[px], 1.0, "hole at ({i}, {j})");
            }
            if !floor && i < 30 {
                // The card is on the right: the left third shows only floor.
                assert_eq!(film.alpha[px], 0.0, "wrap-around at ({i}, {j})");
            }
        }
    }
    assert_close_where_both_cover(&film, &reference, 1e-4);
}

#[test]
fn area_lights_use_one_fixed_sample_set_for_every_point() {
    let src = SceneText::new()
        .camera([0.0, 2.0, 4.0], [0.0, 0.0, 0.0], 50.0, 40, 30)
        .light(
            rect([-1.0, 2.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0])
                .color([1.0, 1.0, 1.0])
                .samples(9),
        )
        .light(
            disk([1.0, 1.5, 1.0], [0.0, -1.0, 0.0], 0.5)
                .color([0.5, 0.4, 0.3])
                .samples(5),
        )
        .material(
            material("m")
                .kd([0.6, 0.6, 0.6])
                .ks([0.5, 0.5, 0.5])
                .shininess(20.0),
        )
        .object(
            plane()
                .center([0.0, 0.0, 0.0])
                .normal([0.0, 1.0, 0.0])
                .size([6.0, 6.0])
                .material("m"),
        )
        .build();
    let s = scene(&src);
    let g = Geometry::build(&s, true);
    let film = Rasterizer::new(&s, &g).draw(Mode::Phong).0;
    let mut checked = 0;
    for j in 0..30 {
        for i in 0..40 {
            if film.alpha[(j * 40 + i) as usize] == 0.0 {
                continue;
            }
            let (k, b, _) = hit(&s, &g, i, j).expect("hit");
            let tri = &g.triangles[k];
            let p = tri.p[0] * b[0] + tri.p[1] * b[1] + tri.p[2] * b[2];
            let want = light_f32(&s, p, DVec3::Y, tri.material);
            let got = film.pixel(i, j);
            for c in 0..3 {
                assert!(
                    abs_diff_eq!(got[c], want[c], epsilon = 1e-5),
                    "({i}, {j}) {got:?} {want:?}"
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 500);
}

#[test]
fn frames_have_the_same_bits_on_one_and_two_threads() {
    let s = scene(&objects_scene("model = \"phong\""));
    let g = Geometry::build(&s, true);
    let r = Rasterizer::new(&s, &g);
    for mode in Mode::ALL {
        let (a, sa) = on_pool(1, || r.draw(mode));
        let (b, sb) = on_pool(2, || r.draw(mode));
        assert_eq!(sa, sb);
        let bits = |f: &Film| f.rgb.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b), "{mode}");
        assert_eq!(a.alpha, b.alpha);
    }
}

#[test]
fn reused_buffers_give_the_same_frame() {
    let s = scene(&objects_scene("model = \"blinn\""));
    let g = Geometry::build(&s, true);
    let r = Rasterizer::new(&s, &g);
    let (first, stats) = r.draw(Mode::Gouraud);
    // A film of another size and stale contents is resized and rewritten.
    let mut film = Film::new(3, 2);
    film.rgb.fill(7.0);
    for mode in [Mode::Phong, Mode::Gouraud] {
        let again = r.draw_into(mode, &mut film);
        if mode == Mode::Gouraud {
            assert_eq!(again, stats);
        }
    }
    assert_eq!(film, first);
}

#[test]
fn a_stale_film_of_the_right_size_is_rewritten() {
    // Every pixel is stored once a frame, the background only where no
    // triangle covers it: nothing of what the film held may survive.
    let s = scene(&objects_scene("model = \"phong\""));
    let g = Geometry::build(&s, true);
    let r = Rasterizer::new(&s, &g);
    for mode in Mode::ALL {
        let (fresh, stats) = r.draw(mode);
        let uncovered = fresh.alpha.iter().filter(|&&a| a == 0.0).count();
        assert!(uncovered > 0 && stats.pixels_shaded > 0, "{mode}");
        let mut film = fresh.clone();
        film.rgb.fill(7.0);
        film.alpha.fill(0.5);
        assert_eq!(r.draw_into(mode, &mut film), stats);
        assert_eq!(film, fresh, "{mode}");
    }
}

#[test]
fn the_raster_command_writes_images_and_one_json_object() {
    let dir = temp_folder(&[("s.toml", &objects_scene("model = \"blinn\""))]);
    let args = [
        "raster", "s.toml", "--mode", "phong", "--repeat", "3", "--json",
    ];
    let (obj, _) = json_run(dir.path(), &args);
    let want = [
        "frame_ms",
        "load_s",
        "mode",
        "nan_values",
        "pixels_shaded",
        "saturated_values",
        "threads",
        "triangles",
    ];
    assert_eq!(sorted_keys(&obj), want);
    assert_eq!(obj["mode"], "phong");
    assert_eq!(obj["nan_values"].as_u64(), Some(0));
    assert_eq!(obj["saturated_values"].as_u64(), Some(0));
    let film = Film::read_exr(&dir.path().join("out/s-phong.exr")).expect("the EXR");
    let covered = film.alpha.iter().filter(|&&a| a == 1.0).count() as u64;
    assert_eq!(obj["pixels_shaded"].as_u64(), Some(covered));
    assert!(dir.path().join("out/s-phong.png").is_file());
    // Bad input is an error with exit code 2, never a panic.
    for args in [
        vec!["raster", "s.toml", "--mode", "phong", "--repeat", "0"],
        vec!["raster", "s.toml", "--mode", "phong", "--threads", "0"],
        vec!["raster", "missing.toml", "--mode", "flat"],
    ] {
        let out = phongref_in(dir.path(), &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains("error"));
    }
}

#[test]
fn a_vertex_beyond_f64_after_transform_is_refused_before_drawing() {
    // Finite in the file, infinite once scaled: the scene loader refuses it
    // (geometry must lie within +-1e15), so no renderer ever sees it.
    let obj = "v -0.1 -0.1 0\nv 0.1 -0.1 0\nv 0 0.1 0\nv 1e308 1e308 0\nf 1 2 3\nf 2 4 3\n";
    let src = SceneText::new()
        .camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 40.0, 32, 32)
        .object(mesh("t.obj").scale(10.0))
        .build();
    let dir = temp_folder(&[("t.obj", obj)]);
    let e = Scene::from_source(&dir.path().join("x.toml"), &src)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("x.toml:12: `object[0]`: the object reaches inf from the origin"),
        "{e}"
    );
}

/// `render --json`: exactly the documented keys, with the ray counts of the
/// render and its NaN and saturation counts.
#[test]
fn render_json_has_the_documented_keys() {
    let dir = temp_folder(&[("s.toml", &objects_scene("model = \"blinn\""))]);
    let (obj, out) = json_run(dir.path(), &["render", "s.toml", "--json"]);
    let want = [
        "build_s",
        "load_s",
        "mrays",
        "nan_values",
        "primary_rays",
        "render_s",
        "saturated_values",
        "shadow_rays",
        "threads",
    ];
    assert_eq!(sorted_keys(&obj), want);
    let film = Film::read_exr(&dir.path().join("out/s.exr")).expect("the EXR");
    let pixels = (film.width * film.height) as u64;
    assert_eq!(obj["primary_rays"].as_u64(), Some(pixels));
    assert_eq!(obj["nan_values"].as_u64(), Some(0));
    assert_eq!(obj["saturated_values"].as_u64(), Some(0));
    assert!(stderr(&out).is_empty(), "no warning");
}

/// A colour beyond f32 (a finite ambient term whose f32 product
/// overflows) is held at `f32::MAX` and counted once per pixel and
/// channel, in `flat` (one colour for a run of pixels) as in `phong` (one
/// evaluation per pixel).
#[test]
fn an_overflowing_colour_is_counted_once_per_pixel_and_channel() {
    let src = SceneText::new()
        .camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0, 64, 48)
        .render("ambient = [10.0, 10.0, 10.0]")
        .light(directional([0.0, 0.0, 1.0]).color([0.5, 0.5, 0.5]))
        .material(material("hot").ka([3e38, 3e38, 3e38]).kd([0.5, 0.5, 0.5]))
        .object(
            sphere()
                .center([0.0, 0.0, 0.0])
                .radius(1.2)
                .ico(2)
                .material("hot"),
        )
        .build();
    let s = scene(&src);
    let g = Geometry::build(&s, true);
    for mode in [Mode::Flat, Mode::Phong] {
        let (film, stats) = Rasterizer::new(&s, &g).draw(mode);
        let covered = film.alpha.iter().filter(|&&a| a == 1.0).count() as u64;
        assert!(covered > 500, "{covered} pixels covered");
        assert_eq!(stats.pixels_shaded, covered);
        assert_eq!(stats.repairs.saturated_values, 3 * covered, "{mode:?}");
        assert_eq!(stats.repairs.nan_values, 0);
        for (rgb, &a) in film.rgb.chunks_exact(3).zip(&film.alpha) {
            if a == 1.0 {
                assert_eq!(rgb, [f32::MAX; 3]);
            }
        }
    }
}
