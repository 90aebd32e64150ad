//! Property test: random scenes through every renderer, with exact
//! invariants.
//!
//! (One file of about 2,000 lines, on purpose: the scene model, its
//! generators, the files written from it and the checks are one test and
//! are read together; the sections are marked.)
//!
//! Each case is a random scene file, with random OBJ/MTL files written
//! beside it in a temporary folder, loaded with `Scene::from_source`.
//! The scenes cover:
//!
//! - values from 1e-30 to 1e30 (0, both extremes, every decade between and
//!   the ordinary range) in every field the schema lets reach them: `ka`,
//!   `kd`, `ks`, `emission`, `shininess` (and the MTL's Ka, Kd, Ks, Ke,
//!   Ns), `ambient`, `background` (either sign), light `color`,
//!   `attenuation`, spot `exponent`, light positions, area-light edges and
//!   radii, the lengths of directions, normals, `vn` and `up`, `near` and
//!   `far`, object `scale` and `rotate`. Geometry and the camera respect
//!   the loader's 1e15 coordinate limit: a scene's length unit is 10^k for
//!   k in -30..=13, its middle up to 10^6 units (at most 1e13) from the
//!   origin, sphere radii down to 1e-30 units, and an object scale of 1e-30
//!   to 1e30 is undone by the object-space size;
//! - analytic spheres (also tessellated: uv, ico and the default 32 x 64),
//!   planes, and OBJ meshes of 1 to 4 triangles and quads (degenerate ones
//!   included) with `vn` on every corner, on none or on all but the first
//!   face (zero-length normals included), with and without an MTL of 1 or 2
//!   materials with optional Ka, Kd, Ks, Ns, Ke (1- and 3-number colours);
//!   the object `material` override, the MTL's materials and OpenGL's
//!   default; `smooth` on, off and unset;
//! - `translate`, `rotate` and uniform, non-uniform, mirroring and
//!   flattening scales (uniform only on spheres);
//! - point, directional, spot (cutoff 0.001 to 90, and 180), rect, disk and
//!   sphere lights, with attenuation, 1 to 4 or the default 16 samples;
//!   0 to 3 lights;
//! - both models, `two_sided` on and off, `shadows` on and off,
//!   `samples_per_pixel` 1 and 4, the Hanika terminator, fov 0.001 to 179,
//!   a near plane that can cut objects, a far plane that can hide them;
//! - the ray caster in f64 and f32, analytic and tessellated, and the
//!   rasterizer's flat, Gouraud and Phong modes, on images of 8x6 to 16x12.
//!
//! One scene in twelve carries one deliberate error (an object beyond 1e15,
//! a zero radius, `up` zero or parallel to the view, zero attenuation, a
//! non-uniform sphere scale, a spot cutoff of 95, 2 samples per pixel, an
//! eye beyond 1e15, a negative or NaN coefficient, a face index out of
//! range, a malformed MTL line, a zero direction or scale, parallel rect
//! edges) and must be refused with an error that names it; every other
//! scene must load. Nothing may panic.
//!
//! Every frame of every renderer must have `repairs.nan_values == 0` (NaNs
//! are counted before the film writes them as 0) and coverage in [0, 1], a
//! whole number of samples per pixel. And, exactly:
//!
//! - (a) the scene with `kd = ks = 0` in every material and MTL material,
//!   one sample per pixel, and the scene's `[[material]]` where OpenGL's
//!   default would apply: every covered pixel equals `emission + ka * I_a`
//!   of one of the scene's materials, bit for bit, computed in f64 and
//!   rounded to f32 for the f64 ray caster, in f32 for the f32 ray caster
//!   and the rasterizer, saturated at `f32::MAX` as the film stores it;
//!   every uncovered pixel equals the background (as a number: -0 = +0);
//! - (b) `render.shadows = false` renders bit-identically to the same scene
//!   with shadows on rendered with `RenderOptions { no_shadows: true, .. }`,
//!   and traces no shadow ray (f64 and f32, analytic and tessellated);
//! - (c) 1 and 2 rayon threads give the same bits and the same counts in
//!   every ray-cast and rasterized frame (the BVH is built on that pool).
//!
//! After the run it asserts that at least 80 % of the generated scenes
//! loaded and at least 30 % of those cover a pixel, and (from 200 cases on)
//! that every feature in `FEATURES` occurred, and prints the figures.
//! 512 cases by default, `PHONGREF_PROPTEST_CASES=n` for n. A failure is
//! minimised, printed as its scene and mesh files, and its seed kept in
//! `proptest_scenes.proptest-regressions`.
//!
//! The scene unit goes down to 1e-30 and spheres far smaller than the
//! scene are tessellated as finely as any: both give many triangles equal
//! (padded, f32) boxes or f32 box areas that underflow, which once made the
//! BVH a chain deeper than the traversal stack (a panic; the build now
//! falls back to a depth-bounded median split there, `accel/wide/median.rs`).

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::DVec3;
use phongref::film::{Film, Repairs};
use phongref::geometry::Geometry;
use phongref::pipeline::Prepared;
use phongref::raster::{Mode, RasterStats, Rasterizer};
use phongref::raycast::{Precision, RenderOptions, RenderStats};
use phongref::scene::Scene;
use proptest::collection::vec;
use proptest::option;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, TestCaseError, TestError, TestRunner};

type S<T> = BoxedStrategy<T>;

// ---------------------------------------------------------------------------
// The scene description the strategies generate.

/// A generated scene: everything its TOML and mesh files say.
#[derive(Clone, Debug)]
struct Case {
    camera: Camera,
    render: Render,
    /// The one `[[material]]`, named `m`.
    material: Material,
    lights: Vec<Light>,
    objects: Vec<Object>,
    /// The deliberate error this scene carries, if any.
    invalid: Option<Invalid>,
}

#[derive(Clone, Copy, Debug)]
struct Camera {
    eye: DVec3,
    look_at: DVec3,
    up: DVec3,
    fov_y: f64,
    width: u32,
    height: u32,
    near: f64,
    far: f64,
}

#[derive(Clone, Debug)]
struct Render {
    model: Option<&'static str>,
    shadows: Option<bool>,
    spp: Option<u32>,
    two_sided: Option<bool>,
    ambient: Option<[f64; 3]>,
    background: Option<[f64; 3]>,
    hanika: bool,
}

#[derive(Clone, Copy, Debug)]
struct Material {
    ka: [f64; 3],
    kd: [f64; 3],
    ks: [f64; 3],
    shininess: f64,
    emission: [f64; 3],
}

#[derive(Clone, Debug)]
struct Light {
    kind: LightKind,
    color: Option<[f64; 3]>,
    attenuation: Option<[f64; 3]>,
    samples: Option<u32>,
}

#[derive(Clone, Debug)]
enum LightKind {
    Point {
        position: DVec3,
    },
    Directional {
        direction: DVec3,
    },
    Spot {
        position: DVec3,
        direction: DVec3,
        cutoff: Option<f64>,
        exponent: Option<f64>,
    },
    Rect {
        corner: DVec3,
        edge_u: DVec3,
        edge_v: DVec3,
    },
    Disk {
        center: DVec3,
        normal: DVec3,
        radius: f64,
    },
    Sphere {
        center: DVec3,
        radius: f64,
    },
}

#[derive(Clone, Debug)]
struct Object {
    shape: Shape,
    translate: Option<DVec3>,
    rotate: Option<[f64; 3]>,
    scale: Scale,
    smooth: Option<bool>,
    /// `material = "m"`.
    material: bool,
}

#[derive(Clone, Copy, Debug)]
enum Scale {
    Omitted,
    Uniform(f64),
    PerAxis([f64; 3]),
}

#[derive(Clone, Debug)]
enum Shape {
    Sphere {
        center: DVec3,
        radius: f64,
        tessellation: Option<Tessellation>,
    },
    Plane {
        center: DVec3,
        normal: DVec3,
        size: [f64; 2],
    },
    Mesh(Mesh),
}

#[derive(Clone, Copy, Debug)]
enum Tessellation {
    Uv(u32, u32),
    Ico(u32),
}

impl Tessellation {
    fn toml(self) -> String {
        match self {
            Tessellation::Uv(a, b) => format!("{{ kind = \"uv\", stacks = {a}, slices = {b} }}"),
            Tessellation::Ico(n) => format!("{{ kind = \"ico\", subdivisions = {n} }}"),
        }
    }
}

#[derive(Clone, Debug)]
struct Mesh {
    positions: Vec<DVec3>,
    /// One per position, used by the corners that name a normal.
    normals: Vec<DVec3>,
    corner_normals: Corners,
    /// Position indices (0-based), 3 or 4 per face.
    faces: Vec<Vec<usize>>,
    /// The MTL's materials; empty for no MTL. The first half of the faces
    /// use the first, the rest the last.
    mtl: Vec<MtlMaterial>,
    /// A line appended to the OBJ or the MTL (the deliberate errors).
    extra_obj: Option<&'static str>,
    extra_mtl: Option<&'static str>,
}

/// Which face corners carry a `vn`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Corners {
    None,
    All,
    /// Every face but the first.
    AllButFirstFace,
}

#[derive(Clone, Copy, Debug)]
struct MtlMaterial {
    ka: Option<MtlColor>,
    kd: Option<MtlColor>,
    ks: Option<MtlColor>,
    ke: Option<MtlColor>,
    ns: Option<f64>,
}

/// An MTL colour, written as one number when `single` (all three equal).
#[derive(Clone, Copy, Debug)]
struct MtlColor {
    value: [f64; 3],
    single: bool,
}

impl MtlColor {
    fn get(c: Option<MtlColor>) -> [f64; 3] {
        c.map_or([0.0; 3], |c| c.value)
    }
}

/// The deliberate errors, each refused by the loader with the given text in
/// its message.
#[derive(Clone, Copy, Debug)]
enum Invalid {
    FarObject,
    ZeroRadius,
    ZeroUp,
    ParallelUp,
    ZeroAttenuation,
    SquashedSphere,
    WideSpot,
    NonSquareSpp,
    FarEye,
    NegativeColor,
    NanCoefficient,
    BadFaceIndex,
    BadMtlLine,
    ZeroDirection,
    ZeroScale,
    ParallelEdges,
}

impl Invalid {
    const ALL: [Invalid; 16] = [
        Invalid::FarObject,
        Invalid::ZeroRadius,
        Invalid::ZeroUp,
        Invalid::ParallelUp,
        Invalid::ZeroAttenuation,
        Invalid::SquashedSphere,
        Invalid::WideSpot,
        Invalid::NonSquareSpp,
        Invalid::FarEye,
        Invalid::NegativeColor,
        Invalid::NanCoefficient,
        Invalid::BadFaceIndex,
        Invalid::BadMtlLine,
        Invalid::ZeroDirection,
        Invalid::ZeroScale,
        Invalid::ParallelEdges,
    ];

    /// What the error message must name.
    fn named(self) -> &'static str {
        match self {
            Invalid::FarObject => "reaches",
            Invalid::ZeroRadius => "radius",
            Invalid::ZeroUp | Invalid::ParallelUp => "camera.up",
            Invalid::ZeroAttenuation => "attenuation",
            Invalid::SquashedSphere | Invalid::ZeroScale => "scale",
            Invalid::WideSpot => "cutoff",
            Invalid::NonSquareSpp => "samples_per_pixel",
            Invalid::FarEye => "camera.eye",
            Invalid::NegativeColor => "kd",
            Invalid::NanCoefficient => "ks",
            Invalid::BadFaceIndex => "index 99",
            Invalid::BadMtlLine => ".mtl:",
            Invalid::ZeroDirection => "direction",
            Invalid::ParallelEdges => "edge_v",
        }
    }
}

// ---------------------------------------------------------------------------
// Strategies: numbers.

/// `m * 10^e` for `e` in `lo..=hi`, held within [1e-30, 1e30].
fn decade(lo: i32, hi: i32) -> S<f64> {
    (lo..=hi, 1.0..10.0f64)
        .prop_map(|(e, m)| (m * 10f64.powi(e)).clamp(1e-30, 1e30))
        .boxed()
}

/// 0 to 1e30: zero, both extremes, the ordinary range and every decade.
fn magnitude() -> S<f64> {
    prop_oneof![
        2 => Just(0.0),
        1 => Just(1e-30),
        1 => Just(1e30),
        4 => 0.0..2.0f64,
        3 => decade(-30, 30),
    ]
    .boxed()
}

fn signed(s: S<f64>) -> S<f64> {
    (s, any::<bool>())
        .prop_map(|(x, neg)| if neg { -x } else { x })
        .boxed()
}

fn color() -> S<[f64; 3]> {
    (magnitude(), magnitude(), magnitude())
        .prop_map(|(a, b, c)| [a, b, c])
        .boxed()
}

fn shininess() -> S<f64> {
    prop_oneof![
        Just(0.0),
        Just(1e-30),
        0.0..200.0f64,
        Just(1e6),
        Just(1e30),
        decade(-30, 30),
    ]
    .boxed()
}

/// A point of the cube [-r, r]^3.
fn local(r: f64) -> S<DVec3> {
    (-r..r, -r..r, -r..r)
        .prop_map(|(x, y, z)| DVec3::new(x, y, z))
        .boxed()
}

/// Uniform on the unit sphere.
fn unit() -> S<DVec3> {
    (-1.0..1.0f64, 0.0..std::f64::consts::TAU)
        .prop_map(|(z, phi)| {
            let r = (1.0 - z * z).sqrt();
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .boxed()
}

/// A non-zero vector of length 1e-30 to 1e30 (mostly 1).
fn direction() -> S<DVec3> {
    let exponent = prop_oneof![4 => Just(0), 1 => -30i32..=30];
    (unit(), exponent)
        .prop_map(|(d, e)| d * 10f64.powi(e))
        .boxed()
}

// ---------------------------------------------------------------------------
// Strategies: the scene.

/// The scene's length unit and centre in world space.
#[derive(Clone, Copy, Debug)]
struct Frame {
    unit: f64,
    center: DVec3,
}

impl Frame {
    fn at(&self, local: DVec3) -> DVec3 {
        self.center + local * self.unit
    }
}

fn frame() -> S<Frame> {
    let smallest = -30;
    let exponent = prop_oneof![
        6 => Just(0),
        2 => -2i32..=2,
        1 => Just(smallest),
        1 => smallest..=-3,
        1 => 3i32..=13,
    ];
    let offset = prop_oneof![3 => Just(0.0), 1 => (1i32..=6).prop_map(|k| 10f64.powi(k))];
    (exponent, local(2.0), unit(), offset)
        .prop_map(|(e, l, d, offset)| {
            let unit = 10f64.powi(e);
            // At most 1e13 from the origin: the eye stays within 1e15.
            let offset = offset.min(1e13 / unit);
            Frame {
                unit,
                center: (l + d * offset) * unit,
            }
        })
        .boxed()
}

/// `up` of length 1e-30 to 1e30, never parallel to the view.
fn up_vector(forward: DVec3, raw: DVec3, exponent: i32) -> DVec3 {
    let ok = raw.length() > 0.1 && forward.cross(raw.normalize()).length() > 0.2;
    let up = if ok {
        raw
    } else {
        forward.any_orthonormal_vector()
    };
    up * 10f64.powi(exponent)
}

fn camera(f: Frame) -> S<Camera> {
    let u = f.unit;
    let fov = prop_oneof![1 => Just(0.001), 1 => Just(179.0), 6 => 15.0..100.0f64];
    let near = prop_oneof![4 => Just(1e-3 * u), 1 => Just(2.0 * u), 1 => Just(1e-30)];
    let far = prop_oneof![4 => Just(1e3 * u), 1 => Just(6.0 * u), 1 => Just(1e30)];
    let up_exp = prop_oneof![4 => Just(0), 1 => -30i32..=30];
    (
        (unit(), 1.5..8.0f64, local(0.3)),
        (local(1.0), up_exp, fov),
        (8u32..=16, 6u32..=12, near, far),
    )
        .prop_map(
            move |((d, dist, jitter), (up, e, fov_y), (w, h, near, far))| {
                let look_at = f.at(jitter);
                let eye = look_at + d * (dist * u);
                let forward = (look_at - eye).normalize();
                Camera {
                    eye,
                    look_at,
                    up: up_vector(forward, up, e),
                    fov_y,
                    width: w,
                    height: h,
                    near,
                    far,
                }
            },
        )
        .boxed()
}

fn render() -> S<Render> {
    let model = prop_oneof![Just(None), Just(Some("blinn")), Just(Some("phong"))];
    let spp = prop_oneof![Just(None), Just(Some(1)), Just(Some(4))];
    (
        (model, option::of(any::<bool>()), spp),
        (option::of(any::<bool>()), option::weighted(0.8, color())),
        option::weighted(
            0.7,
            (
                signed(magnitude()),
                signed(magnitude()),
                signed(magnitude()),
            ),
        ),
        prop::bool::weighted(0.1),
    )
        .prop_map(
            |((model, shadows, spp), (two_sided, ambient), background, hanika)| Render {
                model,
                shadows,
                spp,
                two_sided,
                ambient,
                background: background.map(|(r, g, b)| [r, g, b]),
                hanika,
            },
        )
        .boxed()
}

fn material() -> S<Material> {
    let emission = prop_oneof![Just([0.0; 3]), color()];
    (color(), color(), color(), shininess(), emission)
        .prop_map(|(ka, kd, ks, shininess, emission)| Material {
            ka,
            kd,
            ks,
            shininess,
            emission,
        })
        .boxed()
}

/// Near the scene mostly; sometimes anywhere up to 1e30 (lights are not
/// geometry: the coordinate limit does not apply).
fn light_position(f: Frame) -> S<DVec3> {
    prop_oneof![
        6 => local(4.0).prop_map(move |l| f.at(l)),
        1 => (unit(), decade(0, 30)).prop_map(|(d, m)| d * m),
    ]
    .boxed()
}

/// A length in scene units, sometimes 1e-30 or 1e30 absolute.
fn length(f: Frame) -> S<f64> {
    let u = f.unit;
    prop_oneof![
        6 => (0.05..2.0f64).prop_map(move |x| x * u),
        1 => Just(1e-30),
        1 => Just(1e30),
        1 => decade(-30, 30),
    ]
    .boxed()
}

/// Toward the scene mostly, else anywhere.
fn aim(f: Frame, from: DVec3) -> S<DVec3> {
    prop_oneof![
        2 => local(0.5).prop_map(move |l| {
            let d = f.at(l) - from;
            if d.length() > 0.0 { d } else { DVec3::Y }
        }),
        1 => direction(),
    ]
    .boxed()
}

fn spot(f: Frame) -> S<LightKind> {
    let cutoff = option::of(prop_oneof![
        Just(90.0),
        Just(180.0),
        Just(0.001),
        1.0..90.0f64
    ]);
    let exponent = option::of(prop_oneof![
        Just(0.0),
        Just(1.0),
        Just(1e4),
        Just(1e30),
        Just(1e-30),
        0.0..64.0f64
    ]);
    light_position(f)
        .prop_flat_map(move |p| (Just(p), aim(f, p), cutoff.clone(), exponent.clone()))
        .prop_map(|(position, direction, cutoff, exponent)| LightKind::Spot {
            position,
            direction,
            cutoff,
            exponent,
        })
        .boxed()
}

fn rect(f: Frame) -> S<LightKind> {
    (
        light_position(f),
        unit(),
        length(f),
        length(f),
        -1.0..1.0f64,
    )
        .prop_map(|(corner, n, lu, lv, skew)| {
            let (a, b) = n.any_orthonormal_pair();
            LightKind::Rect {
                corner,
                edge_u: a * lu,
                edge_v: (b + a * skew) * lv,
            }
        })
        .boxed()
}

fn light_kind(f: Frame) -> S<LightKind> {
    prop_oneof![
        light_position(f).prop_map(|position| LightKind::Point { position }),
        direction().prop_map(|direction| LightKind::Directional { direction }),
        spot(f),
        rect(f),
        (light_position(f), direction(), length(f)).prop_map(|(center, normal, radius)| {
            LightKind::Disk {
                center,
                normal,
                radius,
            }
        }),
        (light_position(f), length(f))
            .prop_map(|(center, radius)| LightKind::Sphere { center, radius }),
    ]
    .boxed()
}

/// Attenuation coefficients, not all zero.
fn attenuation() -> S<[f64; 3]> {
    (magnitude(), magnitude(), magnitude())
        .prop_map(|(a, b, c)| {
            if a == 0.0 && b == 0.0 && c == 0.0 {
                [1.0, 0.0, 0.0]
            } else {
                [a, b, c]
            }
        })
        .boxed()
}

fn light(f: Frame) -> S<Light> {
    let samples = prop_oneof![1 => Just(None), 6 => (1u32..=4).prop_map(Some)];
    (
        light_kind(f),
        option::weighted(0.8, color()),
        option::weighted(0.8, attenuation()),
        samples,
    )
        .prop_map(|(kind, color, attenuation, samples)| Light {
            kind,
            color,
            attenuation,
            samples,
        })
        .boxed()
}

/// Where an object is and how it is scaled: world position, rotation, and
/// the scale `s * axes` whose `s` the object-space size undoes.
#[derive(Clone, Copy, Debug)]
struct Placement {
    translate: DVec3,
    rotate: Option<[f64; 3]>,
    s: f64,
    axes: [f64; 3],
    per_axis: bool,
}

impl Placement {
    /// Object-space size of one scene unit.
    fn size(&self, f: Frame) -> f64 {
        f.unit / self.s
    }

    fn scale(&self) -> Scale {
        let s = self.axes.map(|a| a * self.s);
        if self.per_axis {
            Scale::PerAxis(s)
        } else if self.s == 1.0 {
            Scale::Omitted
        } else {
            Scale::Uniform(self.s)
        }
    }
}

fn placement(f: Frame, spread: f64, uniform: bool) -> S<Placement> {
    let s = prop_oneof![
        6 => Just(1.0),
        1 => Just(1e30),
        1 => Just(1e-30),
        2 => decade(-12, 12),
    ];
    let angle = -360.0..360.0f64;
    let rotate = prop_oneof![
        3 => Just(None),
        4 => (angle.clone(), angle.clone(), angle).prop_map(|(x, y, z)| Some([x, y, z])),
        1 => Just(Some([1e30, -1e-30, 90.0])),
    ];
    let axes = if uniform {
        Just([1.0; 3]).boxed()
    } else {
        prop_oneof![
            4 => Just([1.0; 3]),
            2 => (0.25..4.0f64, 0.25..4.0f64, 0.25..4.0f64).prop_map(|(a, b, c)| [a, b, c]),
            1 => Just([1.0, 1.0, -1.0]),
            1 => Just([1.0, 1e-6, 1.0]),
        ]
        .boxed()
    };
    (local(spread), rotate, s, axes, any::<bool>())
        .prop_map(move |(l, rotate, s, axes, per_axis)| Placement {
            translate: f.at(l),
            rotate,
            s,
            axes,
            per_axis: per_axis || axes != [1.0; 3],
        })
        .boxed()
}

fn object(p: Placement, shape: Shape, smooth: Option<bool>, material: bool) -> Object {
    Object {
        shape,
        translate: Some(p.translate),
        rotate: p.rotate,
        scale: p.scale(),
        smooth,
        material,
    }
}

fn sphere(f: Frame, spread: f64) -> S<Object> {
    let tessellation = prop_oneof![
        1 => Just(None),
        3 => (2u32..=6, 3u32..=8).prop_map(|(a, b)| Some(Tessellation::Uv(a, b))),
        3 => (0u32..=2).prop_map(|n| Some(Tessellation::Ico(n))),
    ];
    let radius = prop_oneof![8 => 0.2..1.5f64, 1 => Just(1e-30), 1 => Just(1e-12)];
    (
        placement(f, spread, true),
        local(0.3),
        radius,
        tessellation,
        option::of(any::<bool>()),
        prop::bool::weighted(0.6),
    )
        .prop_map(move |(p, c, r, tessellation, smooth, m)| {
            let shape = Shape::Sphere {
                center: c * p.size(f),
                radius: r * p.size(f),
                tessellation,
            };
            object(p, shape, smooth, m)
        })
        .boxed()
}

fn plane(f: Frame, spread: f64) -> S<Object> {
    (
        placement(f, spread, false),
        (local(0.3), direction()),
        (0.5..4.0f64, 0.5..4.0f64),
        option::of(any::<bool>()),
        prop::bool::weighted(0.6),
    )
        .prop_map(move |(p, (c, normal), (w, h), smooth, m)| {
            let shape = Shape::Plane {
                center: c * p.size(f),
                normal,
                size: [w * p.size(f), h * p.size(f)],
            };
            object(p, shape, smooth, m)
        })
        .boxed()
}

fn mtl_color() -> S<Option<MtlColor>> {
    option::weighted(
        0.8,
        (color(), any::<bool>()).prop_map(|(c, single)| MtlColor {
            value: if single { [c[0]; 3] } else { c },
            single,
        }),
    )
    .boxed()
}

fn mtl_material() -> S<MtlMaterial> {
    (
        mtl_color(),
        mtl_color(),
        mtl_color(),
        mtl_color(),
        option::weighted(0.8, shininess()),
    )
        .prop_map(|(ka, kd, ks, ke, ns)| MtlMaterial { ka, kd, ks, ke, ns })
        .boxed()
}

fn mesh_shape(size: f64) -> S<Mesh> {
    let face = prop_oneof![vec(0usize..64, 3), vec(0usize..64, 4)];
    let normal = prop_oneof![9 => direction(), 1 => Just(DVec3::ZERO)];
    let corners = prop_oneof![
        Just(Corners::None),
        Just(Corners::All),
        Just(Corners::AllButFirstFace)
    ];
    let mtl = prop_oneof![Just(Vec::new()), vec(mtl_material(), 1..=2)];
    (
        vec(local(1.0), 3..=6),
        vec(normal, 6),
        corners,
        vec(face, 1..=4),
        mtl,
    )
        .prop_map(move |(positions, normals, corner_normals, faces, mtl)| {
            let n = positions.len();
            Mesh {
                positions: positions.iter().map(|p| *p * size).collect(),
                normals,
                corner_normals,
                faces: faces
                    .into_iter()
                    .map(|f| f.into_iter().map(|i| i % n).collect())
                    .collect(),
                mtl,
                extra_obj: None,
                extra_mtl: None,
            }
        })
        .boxed()
}

fn mesh(f: Frame, spread: f64) -> S<Object> {
    (
        placement(f, spread, false),
        option::of(any::<bool>()),
        prop::bool::weighted(0.3),
    )
        .prop_flat_map(move |(p, smooth, m)| {
            mesh_shape(p.size(f)).prop_map(move |mesh| object(p, Shape::Mesh(mesh), smooth, m))
        })
        .boxed()
}

fn any_object(f: Frame, spread: f64) -> S<Object> {
    prop_oneof![sphere(f, spread), plane(f, spread), mesh(f, spread)].boxed()
}

/// 1 to 4 objects, the first near the middle of the view.
fn objects(f: Frame) -> S<Vec<Object>> {
    (any_object(f, 0.2), vec(any_object(f, 1.5), 0..=3))
        .prop_map(|(first, mut rest)| {
            rest.insert(0, first);
            rest
        })
        .boxed()
}

fn invalid() -> S<Option<Invalid>> {
    prop_oneof![
        11 => Just(None),
        1 => proptest::sample::select(Invalid::ALL.to_vec()).prop_map(Some),
    ]
    .boxed()
}

fn case() -> S<Case> {
    frame()
        .prop_flat_map(|f| {
            let lights = prop_oneof![1 => Just(Vec::new()), 6 => vec(light(f), 1..=3)];
            (
                camera(f),
                render(),
                material(),
                lights,
                objects(f),
                invalid(),
            )
        })
        .prop_map(|(camera, render, material, lights, objects, invalid)| {
            let mut case = Case {
                camera,
                render,
                material,
                lights,
                objects,
                invalid,
            };
            if let Some(how) = invalid {
                case.break_with(how);
            }
            case
        })
        .boxed()
}

// ---------------------------------------------------------------------------
// Variants of a case.

fn unit_sphere(translate: DVec3, scale: Scale, radius: f64) -> Object {
    Object {
        shape: Shape::Sphere {
            center: DVec3::ZERO,
            radius,
            tessellation: None,
        },
        translate: Some(translate),
        rotate: None,
        scale,
        smooth: None,
        material: true,
    }
}

fn triangle_mesh(extra_obj: Option<&'static str>, extra_mtl: Option<&'static str>) -> Object {
    let mesh = Mesh {
        positions: vec![DVec3::ZERO, DVec3::X, DVec3::Y],
        normals: Vec::new(),
        corner_normals: Corners::None,
        faces: vec![vec![0, 1, 2]],
        mtl: if extra_mtl.is_some() {
            vec![MtlMaterial {
                ka: None,
                kd: None,
                ks: None,
                ke: None,
                ns: None,
            }]
        } else {
            Vec::new()
        },
        extra_obj,
        extra_mtl,
    };
    Object {
        shape: Shape::Mesh(mesh),
        translate: None,
        rotate: None,
        scale: Scale::Omitted,
        smooth: None,
        material: false,
    }
}

fn point_light(attenuation: [f64; 3]) -> Light {
    Light {
        kind: LightKind::Point {
            position: DVec3::ONE,
        },
        color: None,
        attenuation: Some(attenuation),
        samples: None,
    }
}

impl Case {
    /// Gives the scene the deliberate error `how`.
    fn break_with(&mut self, how: Invalid) {
        let (objects, lights) = (&mut self.objects, &mut self.lights);
        match how {
            Invalid::FarObject => {
                objects.push(unit_sphere(DVec3::new(2e15, 0.0, 0.0), Scale::Omitted, 1.0))
            }
            Invalid::ZeroRadius => objects.push(unit_sphere(DVec3::ZERO, Scale::Omitted, 0.0)),
            Invalid::ZeroUp => self.camera.up = DVec3::ZERO,
            Invalid::ParallelUp => {
                // Along an axis: the cross product is exactly zero.
                self.camera.eye = self.camera.look_at + DVec3::Z;
                self.camera.up = DVec3::new(0.0, 0.0, 7.0);
            }
            Invalid::ZeroAttenuation => lights.push(point_light([0.0; 3])),
            Invalid::SquashedSphere => objects.push(unit_sphere(
                DVec3::ZERO,
                Scale::PerAxis([1.0, 2.0, 1.0]),
                1.0,
            )),
            Invalid::WideSpot => lights.push(Light {
                kind: LightKind::Spot {
                    position: DVec3::ONE,
                    direction: DVec3::NEG_Y,
                    cutoff: Some(95.0),
                    exponent: None,
                },
                ..point_light([1.0, 0.0, 0.0])
            }),
            Invalid::NonSquareSpp => self.render.spp = Some(2),
            Invalid::FarEye => self.camera.eye = DVec3::new(2e15, 0.0, 0.0),
            Invalid::NegativeColor => self.material.kd[0] = -1e-30,
            Invalid::NanCoefficient => self.material.ks[1] = f64::NAN,
            Invalid::BadFaceIndex => objects.push(triangle_mesh(Some("f 1 2 99"), None)),
            Invalid::BadMtlLine => objects.push(triangle_mesh(None, Some("Kd 1 2"))),
            Invalid::ZeroDirection => lights.push(Light {
                kind: LightKind::Directional {
                    direction: DVec3::ZERO,
                },
                color: None,
                attenuation: None,
                samples: None,
            }),
            Invalid::ZeroScale => objects.push(Object {
                scale: Scale::PerAxis([1.0, 0.0, 1.0]),
                ..triangle_mesh(None, None)
            }),
            Invalid::ParallelEdges => lights.push(Light {
                kind: LightKind::Rect {
                    corner: DVec3::ONE,
                    edge_u: DVec3::new(0.3, 0.7, 0.1),
                    // Doubling is exact: the cross product is exactly zero.
                    edge_v: DVec3::new(0.3, 0.7, 0.1) * 2.0,
                },
                ..point_light([1.0, 0.0, 0.0])
            }),
        }
    }

    fn with_shadows(&self, on: bool) -> Case {
        let mut case = self.clone();
        case.render.shadows = Some(on);
        case
    }

    /// The scene with `kd = ks = 0` everywhere, one sample per pixel, and
    /// the scene's material where OpenGL's default (kd 0.8) would apply.
    fn unlit(&self) -> Case {
        let mut case = self.clone();
        case.material.kd = [0.0; 3];
        case.material.ks = [0.0; 3];
        case.render.spp = Some(1);
        let zero = |c: Option<MtlColor>| {
            c.map(|c| MtlColor {
                value: [0.0; 3],
                ..c
            })
        };
        for o in &mut case.objects {
            let has_mtl = matches!(&o.shape, Shape::Mesh(m) if !m.mtl.is_empty());
            o.material |= !has_mtl;
            if let Shape::Mesh(m) = &mut o.shape {
                for mm in &mut m.mtl {
                    mm.kd = zero(mm.kd);
                    mm.ks = zero(mm.ks);
                }
            }
        }
        case
    }

    /// `(emission, ka)` of every material some face can show.
    fn shown_materials(&self) -> Vec<([f64; 3], [f64; 3])> {
        let mut out = Vec::new();
        for o in &self.objects {
            match &o.shape {
                Shape::Mesh(m) if !o.material => out.extend(
                    m.mtl
                        .iter()
                        .map(|mm| (MtlColor::get(mm.ke), MtlColor::get(mm.ka))),
                ),
                _ => out.push((self.material.emission, self.material.ka)),
            }
        }
        out
    }
}

// ---------------------------------------------------------------------------
// Writing the files.

fn num(x: f64) -> String {
    if x.is_nan() {
        "nan".to_string()
    } else {
        format!("{x:?}")
    }
}

fn arr(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]))
}

fn dv(v: DVec3) -> String {
    arr(v.to_array())
}

/// Appends `key = value` lines.
fn keys(out: &mut String, pairs: &[(&str, Option<String>)]) {
    for (k, v) in pairs {
        if let Some(v) = v {
            let _ = writeln!(out, "{k} = {v}");
        }
    }
}

fn camera_toml(c: &Camera, out: &mut String) {
    out.push_str("[camera]\n");
    keys(
        out,
        &[
            ("eye", Some(dv(c.eye))),
            ("look_at", Some(dv(c.look_at))),
            ("up", Some(dv(c.up))),
            ("fov_y", Some(num(c.fov_y))),
            ("width", Some(c.width.to_string())),
            ("height", Some(c.height.to_string())),
            ("near", Some(num(c.near))),
            ("far", Some(num(c.far))),
        ],
    );
}

fn render_toml(r: &Render, out: &mut String) {
    out.push_str("\n[render]\n");
    keys(
        out,
        &[
            ("model", r.model.map(|m| format!("\"{m}\""))),
            ("shadows", r.shadows.map(|b| b.to_string())),
            ("samples_per_pixel", r.spp.map(|n| n.to_string())),
            ("two_sided", r.two_sided.map(|b| b.to_string())),
            ("ambient", r.ambient.map(arr)),
            ("background", r.background.map(arr)),
            ("terminator", r.hanika.then(|| "\"hanika\"".to_string())),
        ],
    );
}

fn material_toml(m: &Material, out: &mut String) {
    out.push_str("\n[[material]]\nname = \"m\"\n");
    keys(
        out,
        &[
            ("ka", Some(arr(m.ka))),
            ("kd", Some(arr(m.kd))),
            ("ks", Some(arr(m.ks))),
            ("shininess", Some(num(m.shininess))),
            ("emission", Some(arr(m.emission))),
        ],
    );
}

fn light_toml(l: &Light, out: &mut String) {
    let p = |v: &DVec3| Some(dv(*v));
    let (kind, fields, area) = match &l.kind {
        LightKind::Point { position } => ("point", vec![("position", p(position))], false),
        LightKind::Directional { direction } => {
            ("directional", vec![("direction", p(direction))], false)
        }
        LightKind::Spot {
            position,
            direction,
            cutoff,
            exponent,
        } => (
            "spot",
            vec![
                ("position", p(position)),
                ("direction", p(direction)),
                ("cutoff", cutoff.map(num)),
                ("exponent", exponent.map(num)),
            ],
            false,
        ),
        LightKind::Rect {
            corner,
            edge_u,
            edge_v,
        } => (
            "rect",
            vec![
                ("corner", p(corner)),
                ("edge_u", p(edge_u)),
                ("edge_v", p(edge_v)),
            ],
            true,
        ),
        LightKind::Disk {
            center,
            normal,
            radius,
        } => (
            "disk",
            vec![
                ("center", p(center)),
                ("normal", p(normal)),
                ("radius", Some(num(*radius))),
            ],
            true,
        ),
        LightKind::Sphere { center, radius } => (
            "sphere",
            vec![("center", p(center)), ("radius", Some(num(*radius)))],
            true,
        ),
    };
    let _ = writeln!(out, "\n[[light]]\nkind = \"{kind}\"");
    keys(out, &fields);
    let directional = matches!(l.kind, LightKind::Directional { .. });
    keys(
        out,
        &[
            ("color", l.color.map(arr)),
            (
                "attenuation",
                l.attenuation.filter(|_| !directional).map(arr),
            ),
            ("samples", l.samples.filter(|_| area).map(|n| n.to_string())),
        ],
    );
}

fn object_toml(o: &Object, index: usize, out: &mut String) {
    out.push_str("\n[[object]]\n");
    let fields = match &o.shape {
        Shape::Sphere {
            center,
            radius,
            tessellation,
        } => vec![
            ("shape", Some("\"sphere\"".to_string())),
            ("center", Some(dv(*center))),
            ("radius", Some(num(*radius))),
            ("tessellation", tessellation.map(Tessellation::toml)),
        ],
        Shape::Plane {
            center,
            normal,
            size,
        } => vec![
            ("shape", Some("\"plane\"".to_string())),
            ("center", Some(dv(*center))),
            ("normal", Some(dv(*normal))),
            (
                "size",
                Some(format!("[{}, {}]", num(size[0]), num(size[1]))),
            ),
        ],
        Shape::Mesh(_) => vec![("mesh", Some(format!("\"mesh{index}.obj\"")))],
    };
    keys(out, &fields);
    let scale = match o.scale {
        Scale::Omitted => None,
        Scale::Uniform(s) => Some(num(s)),
        Scale::PerAxis(s) => Some(arr(s)),
    };
    keys(
        out,
        &[
            ("translate", o.translate.map(dv)),
            ("rotate", o.rotate.map(arr)),
            ("scale", scale),
            ("smooth", o.smooth.map(|b| b.to_string())),
            ("material", o.material.then(|| "\"m\"".to_string())),
        ],
    );
}

fn scene_toml(case: &Case) -> String {
    let mut out = String::new();
    camera_toml(&case.camera, &mut out);
    render_toml(&case.render, &mut out);
    material_toml(&case.material, &mut out);
    for l in &case.lights {
        light_toml(l, &mut out);
    }
    for (i, o) in case.objects.iter().enumerate() {
        object_toml(o, i, &mut out);
    }
    out
}

fn face_line(mesh: &Mesh, index: usize, face: &[usize]) -> String {
    let with_normals = match mesh.corner_normals {
        Corners::None => false,
        Corners::All => true,
        Corners::AllButFirstFace => index > 0,
    };
    let corners: Vec<String> = face
        .iter()
        .map(|&i| {
            if with_normals {
                format!("{0}//{0}", i + 1)
            } else {
                (i + 1).to_string()
            }
        })
        .collect();
    format!("f {}\n", corners.join(" "))
}

fn obj_text(mesh: &Mesh, index: usize) -> String {
    let mut out = String::new();
    if !mesh.mtl.is_empty() {
        let _ = writeln!(out, "mtllib mesh{index}.mtl");
    }
    let xyz = |v: &DVec3| format!("{} {} {}", num(v.x), num(v.y), num(v.z));
    for p in &mesh.positions {
        let _ = writeln!(out, "v {}", xyz(p));
    }
    if mesh.corner_normals != Corners::None {
        for n in &mesh.normals[..mesh.positions.len()] {
            let _ = writeln!(out, "vn {}", xyz(n));
        }
    }
    let half = mesh.faces.len().div_ceil(2);
    for (k, face) in mesh.faces.iter().enumerate() {
        if !mesh.mtl.is_empty() && (k == 0 || k == half) {
            let m = if k == 0 { 0 } else { mesh.mtl.len() - 1 };
            let _ = writeln!(out, "usemtl mat{index}_{m}");
        }
        out.push_str(&face_line(mesh, k, face));
    }
    if let Some(line) = mesh.extra_obj {
        let _ = writeln!(out, "{line}");
    }
    out
}

fn mtl_text(mesh: &Mesh, index: usize) -> String {
    let mut out = String::new();
    for (k, m) in mesh.mtl.iter().enumerate() {
        let _ = writeln!(out, "newmtl mat{index}_{k}");
        for (key, c) in [("Ka", m.ka), ("Kd", m.kd), ("Ks", m.ks), ("Ke", m.ke)] {
            match c {
                Some(c) if c.single => {
                    let _ = writeln!(out, "{key} {}", num(c.value[0]));
                }
                Some(c) => {
                    let [r, g, b] = c.value.map(num);
                    let _ = writeln!(out, "{key} {r} {g} {b}");
                }
                None => {}
            }
        }
        if let Some(ns) = m.ns {
            let _ = writeln!(out, "Ns {}", num(ns));
        }
    }
    if let Some(line) = mesh.extra_mtl {
        let _ = writeln!(out, "{line}");
    }
    out
}

/// A case written to disk: the scene file and its meshes.
struct Written {
    path: PathBuf,
    files: Vec<(String, String)>,
}

impl std::fmt::Display for Written {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (name, text) in &self.files {
            writeln!(f, "--- {name}\n{text}")?;
        }
        Ok(())
    }
}

/// The scene file and the mesh files of a case, by name.
fn case_files(case: &Case) -> Vec<(String, String)> {
    let mut files = vec![("scene.toml".to_string(), scene_toml(case))];
    for (i, o) in case.objects.iter().enumerate() {
        if let Shape::Mesh(m) = &o.shape {
            files.push((format!("mesh{i}.obj"), obj_text(m, i)));
            if !m.mtl.is_empty() {
                files.push((format!("mesh{i}.mtl"), mtl_text(m, i)));
            }
        }
    }
    files
}

fn write_case(case: &Case, dir: &Path) -> Result<Written, TestCaseError> {
    let files = case_files(case);
    let io = |e: std::io::Error| TestCaseError::fail(format!("cannot write the case: {e}"));
    std::fs::create_dir_all(dir).map_err(io)?;
    for (name, text) in &files {
        std::fs::write(dir.join(name), text).map_err(io)?;
    }
    Ok(Written {
        path: dir.join("scene.toml"),
        files,
    })
}

fn load(w: &Written) -> phongref::Result<Scene> {
    Scene::from_source(&w.path, &w.files[0].1)
}

/// Writes and loads a case that must be accepted.
fn load_valid(case: &Case, dir: &Path) -> Result<(Scene, Written), TestCaseError> {
    let w = write_case(case, dir)?;
    match load(&w) {
        Ok(scene) => Ok((scene, w)),
        Err(e) => Err(TestCaseError::fail(format!(
            "a valid scene was refused: {e}\n{w}"
        ))),
    }
}

// ---------------------------------------------------------------------------
// Rendering.

/// The arithmetic a frame's lighting ran in.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Arith {
    F64,
    F32,
}

#[derive(Debug, PartialEq)]
enum Stats {
    Cast(RenderStats),
    Raster(RasterStats),
}

/// One frame of one renderer.
struct Image {
    what: String,
    arith: Arith,
    film: Film,
    stats: Stats,
}

impl Image {
    fn repairs(&self) -> &Repairs {
        match &self.stats {
            Stats::Cast(s) => &s.repairs,
            Stats::Raster(s) => &s.repairs,
        }
    }

    fn samples(&self, spp: u32) -> u32 {
        match self.stats {
            Stats::Cast(_) => spp,
            Stats::Raster(_) => 1,
        }
    }

    fn bits(&self) -> (Vec<u32>, Vec<u32>) {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect();
        (bits(&self.film.rgb), bits(&self.film.alpha))
    }
}

/// The ray caster's frames: analytic and tessellated, f64 and f32.
fn ray_casts(scene: &Scene, no_shadows: bool) -> Vec<Image> {
    let mut out = Vec::new();
    for tessellate in [false, true] {
        let prepared = Prepared::from_scene(scene.clone(), tessellate, 0.0);
        for (precision, arith) in [(Precision::F64, Arith::F64), (Precision::F32, Arith::F32)] {
            let options = RenderOptions {
                precision,
                no_shadows,
                ..RenderOptions::default()
            };
            let (film, stats) = prepared.render(&options, &|_| {});
            out.push(Image {
                what: format!(
                    "render tessellate={tessellate} {precision:?} no_shadows={no_shadows}"
                ),
                arith,
                film,
                stats: Stats::Cast(stats),
            });
        }
    }
    out
}

/// The rasterizer's frames in its three modes.
fn rasters(scene: &Scene) -> Vec<Image> {
    let rasterizer = Rasterizer::new(scene, &Geometry::build(scene, true));
    Mode::ALL
        .iter()
        .map(|&mode| {
            let (film, stats) = rasterizer.draw(mode);
            Image {
                what: format!("raster {mode}"),
                arith: Arith::F32,
                film,
                stats: Stats::Raster(stats),
            }
        })
        .collect()
}

fn every_image(scene: &Scene) -> Vec<Image> {
    let mut out = ray_casts(scene, false);
    out.extend(rasters(scene));
    out
}

struct Pools {
    one: rayon::ThreadPool,
    two: rayon::ThreadPool,
}

impl Pools {
    fn new() -> Pools {
        let pool = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("a thread pool")
        };
        Pools {
            one: pool(1),
            two: pool(2),
        }
    }
}

// ---------------------------------------------------------------------------
// The checks.

/// No NaN was stored; coverage is a whole number of samples in [0, 1].
fn check_image(im: &Image, spp: u32, w: &Written) -> Result<(), TestCaseError> {
    let r = im.repairs();
    prop_assert_eq!(
        r.nan_values,
        0,
        "{}: {} NaN channel values, the first at {:?}\n{}",
        im.what,
        r.nan_values,
        r.first_nan,
        w
    );
    let n = im.samples(spp) as f32;
    for &a in &im.film.alpha {
        prop_assert!(
            (0.0..=1.0).contains(&a) && (a * n).fract() == 0.0,
            "{}: coverage {} at {} samples per pixel\n{}",
            im.what,
            a,
            n,
            w
        );
    }
    Ok(())
}

/// The same bits and counts.
fn same_images(a: &[Image], b: &[Image], why: &str, w: &Written) -> Result<(), TestCaseError> {
    prop_assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        prop_assert!(
            x.bits() == y.bits(),
            "{why}: {} and {} differ\n{w}",
            x.what,
            y.what
        );
        prop_assert_eq!(
            &x.stats,
            &y.stats,
            "{}: {} and {}\n{}",
            why,
            x.what,
            y.what,
            w
        );
    }
    Ok(())
}

/// How the film stores a value: `±f32::MAX` beyond f32's range.
fn stored(v: f64) -> f32 {
    if v.abs() > f32::MAX as f64 {
        v.clamp(-f32::MAX as f64, f32::MAX as f64) as f32
    } else {
        v as f32
    }
}

/// `emission + ka * I_a` as each arithmetic computes and stores it.
fn unlit_value(em: [f64; 3], ka: [f64; 3], ambient: [f64; 3], arith: Arith) -> [f32; 3] {
    std::array::from_fn(|i| match arith {
        Arith::F64 => stored(em[i] + ka[i] * ambient[i]),
        Arith::F32 => {
            let v = em[i] as f32 + ka[i] as f32 * ambient[i] as f32;
            stored(v as f64)
        }
    })
}

/// (a): covered pixels show `emission + ka * I_a` of a material, bit for
/// bit; uncovered ones the background. Returns the pixels checked.
fn check_unlit(case: &Case, images: &[Image], w: &Written) -> Result<u64, TestCaseError> {
    let ambient = case.render.ambient.unwrap_or([0.0; 3]);
    let background = case.render.background.unwrap_or([0.0; 3]).map(stored);
    let materials = case.shown_materials();
    let mut checked = 0;
    for im in images {
        let allowed: Vec<[u32; 3]> = materials
            .iter()
            .map(|&(em, ka)| unlit_value(em, ka, ambient, im.arith).map(f32::to_bits))
            .collect();
        for (px, &a) in im.film.alpha.iter().enumerate() {
            let rgb: [f32; 3] = std::array::from_fn(|c| im.film.rgb[3 * px + c]);
            if a == 1.0 {
                prop_assert!(
                    allowed.contains(&rgb.map(f32::to_bits)),
                    "{}: unlit pixel {} is {:?}, not emission + ka * I_a of any of {:?}\n{}",
                    im.what,
                    px,
                    rgb,
                    materials,
                    w
                );
            } else {
                prop_assert!(
                    a == 0.0 && rgb == background,
                    "{}: uncovered pixel {} (coverage {}) is {:?}, not the background {:?}\n{}",
                    im.what,
                    px,
                    a,
                    rgb,
                    background,
                    w
                );
            }
            checked += 1;
        }
    }
    Ok(checked)
}

/// (b): `shadows = false` in the file is `no_shadows` on the command line,
/// and traces no shadow ray.
fn check_shadows_off(case: &Case, dir: &Path, pools: &Pools) -> Result<(), TestCaseError> {
    let (on, _) = load_valid(&case.with_shadows(true), &dir.join("on"))?;
    let (off, w) = load_valid(&case.with_shadows(false), &dir.join("off"))?;
    let (a, b) = pools
        .two
        .install(|| (ray_casts(&on, true), ray_casts(&off, false)));
    for im in a.iter().chain(&b) {
        check_image(im, case.render.spp.unwrap_or(1), &w)?;
        if let Stats::Cast(s) = &im.stats {
            prop_assert_eq!(s.shadow_rays, 0, "{}: shadow rays\n{}", im.what, w);
        }
    }
    same_images(&a, &b, "shadows = false against --no-shadows", &w)
}

/// Everything asked of a scene the loader accepted; true if it covers a
/// pixel.
fn check_accepted(case: &Case, dir: &Path, pools: &Pools) -> Result<(bool, u64), TestCaseError> {
    let (scene, w) = load_valid(case, &dir.join("base"))?;
    let two = pools.two.install(|| every_image(&scene));
    let one = pools.one.install(|| every_image(&scene));
    let spp = case.render.spp.unwrap_or(1);
    for im in &two {
        check_image(im, spp, &w)?;
    }
    same_images(&one, &two, "1 against 2 threads", &w)?;
    let covers = two[0].film.alpha.iter().any(|&a| a > 0.0);
    check_shadows_off(case, dir, pools)?;
    let unlit = case.unlit();
    let (scene, w) = load_valid(&unlit, &dir.join("unlit"))?;
    let images = pools.two.install(|| every_image(&scene));
    for im in &images {
        check_image(im, 1, &w)?;
    }
    let checked = check_unlit(&unlit, &images, &w)?;
    Ok((covers, checked))
}

/// A scene with a deliberate error is refused, naming it.
fn check_refused(case: &Case, how: Invalid, dir: &Path) -> Result<(), TestCaseError> {
    let w = write_case(case, dir)?;
    match load(&w) {
        Ok(_) => Err(TestCaseError::fail(format!(
            "a scene with {how:?} was accepted\n{w}"
        ))),
        Err(e) => {
            let message = e.to_string();
            prop_assert!(
                message.contains(how.named()),
                "{:?}: the error `{}` does not name `{}`\n{}",
                how,
                message,
                how.named(),
                w
            );
            Ok(())
        }
    }
}

// ---------------------------------------------------------------------------
// The run and its totals.

#[derive(Default)]
struct Tally {
    cases: u64,
    accepted: u64,
    refused: u64,
    covering: u64,
    unlit_pixels: u64,
    features: BTreeMap<&'static str, u64>,
}

/// The features of a case, for the totals.
fn features(case: &Case, text: &str) -> Vec<&'static str> {
    let mut out = Vec::new();
    let mut add = |yes: bool, name| {
        if yes {
            out.push(name)
        }
    };
    let r = &case.render;
    add(r.model == Some("phong"), "model phong");
    add(r.model != Some("phong"), "model blinn");
    add(r.two_sided == Some(false), "two_sided off");
    add(r.two_sided != Some(false), "two_sided on");
    add(r.shadows == Some(false), "shadows off");
    add(r.shadows != Some(false), "shadows on");
    add(r.spp == Some(4), "4 samples per pixel");
    add(r.spp != Some(4), "1 sample per pixel");
    add(r.hanika, "hanika terminator");
    add(case.material.emission != [0.0; 3], "emission");
    add(numbers(text).any(|x| x.abs() >= 1e29), "a value >= 1e29");
    add(
        numbers(text).any(|x| x != 0.0 && x.abs() <= 1e-29),
        "a value <= 1e-29",
    );
    for l in &case.lights {
        out.push(light_feature(l));
        if l.attenuation.is_some() && !matches!(l.kind, LightKind::Directional { .. }) {
            out.push("light attenuation");
        }
    }
    for o in &case.objects {
        out.extend(object_features(o));
    }
    out
}

fn numbers(text: &str) -> impl Iterator<Item = f64> + '_ {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-'))
        .filter_map(|w| w.parse::<f64>().ok())
}

fn light_feature(l: &Light) -> &'static str {
    match l.kind {
        LightKind::Point { .. } => "point light",
        LightKind::Directional { .. } => "directional light",
        LightKind::Spot { .. } => "spot light",
        LightKind::Rect { .. } => "rect light",
        LightKind::Disk { .. } => "disk light",
        LightKind::Sphere { .. } => "sphere light",
    }
}

fn object_features(o: &Object) -> Vec<&'static str> {
    let mut out = vec![match &o.shape {
        Shape::Sphere { .. } => "sphere",
        Shape::Plane { .. } => "plane",
        Shape::Mesh(_) => "mesh",
    }];
    if let Shape::Mesh(m) = &o.shape {
        out.push(match m.corner_normals {
            Corners::None => "mesh without vn",
            Corners::All => "mesh with vn",
            Corners::AllButFirstFace => "mesh with some vn",
        });
        if m.faces.iter().any(|f| f.len() == 4) {
            out.push("quad");
        }
        if !m.mtl.is_empty() {
            out.push("mtl");
        }
        if m.mtl
            .iter()
            .any(|mm| mm.ke.is_some_and(|c| c.value != [0.0; 3]))
        {
            out.push("mtl Ke");
        }
    }
    if o.rotate.is_some() {
        out.push("rotate");
    }
    match o.scale {
        Scale::Omitted => {}
        Scale::Uniform(_) => out.push("uniform scale"),
        Scale::PerAxis(s) if s[0] == s[1] && s[1] == s[2] => out.push("uniform scale"),
        Scale::PerAxis(s) if s.iter().any(|&x| x < 0.0) => out.push("mirroring scale"),
        Scale::PerAxis(_) => out.push("non-uniform scale"),
    }
    if o.translate.is_some() {
        out.push("translate");
    }
    if o.material {
        out.push("material override");
    }
    out
}

/// Runs one case and adds it to the totals.
fn run_case(case: &Case, pools: &Pools, tally: &RefCell<Tally>) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().map_err(|e| TestCaseError::fail(e.to_string()))?;
    tally.borrow_mut().cases += 1;
    if let Some(how) = case.invalid {
        check_refused(case, how, dir.path())?;
        tally.borrow_mut().refused += 1;
        return Ok(());
    }
    let (covers, checked) = check_accepted(case, dir.path(), pools)?;
    let mut t = tally.borrow_mut();
    t.accepted += 1;
    t.covering += covers as u64;
    t.unlit_pixels += checked;
    for f in features(case, &scene_toml(case)) {
        *t.features.entry(f).or_default() += 1;
    }
    Ok(())
}

/// Every feature the module documentation promises.
const FEATURES: &[&str] = &[
    "model phong",
    "model blinn",
    "two_sided off",
    "two_sided on",
    "shadows off",
    "shadows on",
    "4 samples per pixel",
    "1 sample per pixel",
    "hanika terminator",
    "emission",
    "a value >= 1e29",
    "a value <= 1e-29",
    "point light",
    "directional light",
    "spot light",
    "rect light",
    "disk light",
    "sphere light",
    "light attenuation",
    "sphere",
    "plane",
    "mesh",
    "mesh without vn",
    "mesh with vn",
    "mesh with some vn",
    "quad",
    "mtl",
    "mtl Ke",
    "rotate",
    "uniform scale",
    "non-uniform scale",
    "mirroring scale",
    "translate",
    "material override",
];

fn cases() -> u32 {
    std::env::var("PHONGREF_PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(512)
}

fn report(t: &Tally) {
    let pct = |a: u64, b: u64| 100.0 * a as f64 / b.max(1) as f64;
    eprintln!(
        "proptest_scenes: {} scenes, {} accepted ({:.1} %), {} refused as intended, \
         {} of the accepted cover pixels ({:.1} %), {} unlit pixels checked exactly",
        t.cases,
        t.accepted,
        pct(t.accepted, t.cases),
        t.refused,
        t.covering,
        pct(t.covering, t.accepted),
        t.unlit_pixels
    );
    let list: Vec<String> = t.features.iter().map(|(k, v)| format!("{k} {v}")).collect();
    eprintln!(
        "proptest_scenes: features in accepted scenes: {}",
        list.join(", ")
    );
}

#[test]
fn random_scenes_keep_the_invariants() {
    let cases = cases();
    let config = Config {
        cases,
        max_shrink_iters: 4096,
        max_shrink_time: 120_000,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/proptest_scenes.proptest-regressions"
        )))),
        ..Config::default()
    };
    let pools = Pools::new();
    let tally = RefCell::new(Tally::default());
    let result = TestRunner::new(config).run(&case(), |case| run_case(&case, &pools, &tally));
    let t = tally.into_inner();
    report(&t);
    match result {
        Ok(()) => {}
        Err(TestError::Fail(why, case)) => {
            let w = Written {
                path: PathBuf::new(),
                files: case_files(&case),
            };
            panic!("{why}\nthe minimal failing scene:\n{w}");
        }
        Err(e) => panic!("{e}"),
    }
    assert!(
        t.accepted * 5 >= t.cases * 4,
        "only {} of {} scenes loaded",
        t.accepted,
        t.cases
    );
    assert!(
        t.covering * 10 >= t.accepted * 3,
        "only {} of {} accepted scenes cover a pixel",
        t.covering,
        t.accepted
    );
    if cases >= 200 {
        for f in FEATURES {
            assert!(t.features.contains_key(f), "no accepted scene had {f}");
        }
    }
}
