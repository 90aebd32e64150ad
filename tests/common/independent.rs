//! An independent ray caster for the golden tests, written from the
//! contract (docs/scene-format.md) alone.
//!
//! (One file of about 1,000 lines, on purpose: a test greps it as a whole
//! for uses of phongref, so everything independent lives here.)
//!
//! From phongref it reads only the parsed scene's numbers (camera, render
//! settings, lights, materials, analytic shapes); the camera rays, the
//! intersections, the lighting equation, the shadow rays, the area-light
//! quadrature (its own: rows by the midpoint rule, Gauss-Legendre along
//! them between the points where a light's visibility changes) and the
//! OBJ/MTL reading are all written here. `tests/independent_goldens.rs`
//! greps this file and fails on any path into phongref outside an
//! allow-list of scene-data types, so nothing of the renderer's own code
//! path can creep in.
//!
//! Per pixel it returns, besides the colour, an object id and a shadow state
//! (which point-like lights reach the point), and whether points half a
//! pixel around share both: there the colour is smooth, away from every
//! discontinuity, and two correct renderers agree to rounding.

use std::collections::HashMap;
use std::path::Path;

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use phongref::light::Emitter;
use phongref::light::Light;
use phongref::lighting::Material;
use phongref::lighting::Model;
use phongref::real::V3;
use phongref::scene::Scene;
use phongref::scene::Shape;

/// The resolution of the area-light quadrature.
#[derive(Clone, Copy, Debug)]
pub struct Quadrature {
    /// Rows (midpoint rule across rows).
    pub rows: usize,
    /// Coarse samples along a row, between which the points where the light
    /// starts or stops reaching are found by bisection.
    pub coarse: usize,
    /// 4-point Gauss-Legendre pieces per unit length of a row.
    pub pieces: f64,
    /// Into how many rows a row next to a shadow outline's tangent is split.
    pub refine: usize,
}

impl Quadrature {
    /// What the golden tests use.
    pub const DEFAULT: Quadrature = Quadrature {
        rows: 64,
        coarse: 24,
        pieces: 4.0,
        refine: 16,
    };
    /// Twice as fine in every direction.
    pub fn finer(self) -> Quadrature {
        Quadrature {
            rows: 2 * self.rows,
            coarse: 2 * self.coarse,
            pieces: 2.0 * self.pieces,
            refine: 2 * self.refine,
        }
    }
}

/// How far, in pixels, the neighbours probed for [`Pixel::interior`] are:
/// the corners and edge midpoints of the pixel's own square. Whole pixels
/// (the neighbouring pixel centres) would leave too few pixels to compare:
/// 83 to 96 % of the covered ones in the reference scenes, under the
/// required 90 % in five; half a pixel leaves 90 to 98 %, and is still some
/// 1e6 times the distance rounding moves an edge.
pub const NEIGHBOUR: f64 = 0.5;
/// Relative offset of a shadow ray's origin along the geometric normal.
const SHADOW_EPS: f64 = 1e-9;

/// A surface's coefficients.
#[derive(Clone, Copy, Debug)]
struct Mat {
    ka: DVec3,
    kd: DVec3,
    ks: DVec3,
    shininess: f64,
    emission: DVec3,
}

/// The contract's material for faces with none: OpenGL's default.
const GL_DEFAULT: Mat = Mat {
    ka: DVec3::splat(0.2),
    kd: DVec3::splat(0.8),
    ks: DVec3::ZERO,
    shininess: 0.0,
    emission: DVec3::ZERO,
};

fn v(a: V3<f64>) -> DVec3 {
    DVec3::new(a.x, a.y, a.z)
}

fn mat(m: &Material<f64>) -> Mat {
    Mat {
        ka: v(m.ka),
        kd: v(m.kd),
        ks: v(m.ks),
        shininess: m.shininess,
        emission: v(m.emission),
    }
}

/// World-space geometry.
#[derive(Clone, Copy, Debug)]
enum Surface {
    Sphere {
        c: DVec3,
        r: f64,
    },
    Plane {
        c: DVec3,
        n: DVec3,
        u: DVec3,
        v: DVec3,
        half: [f64; 2],
    },
    Triangle {
        a: DVec3,
        b: DVec3,
        c: DVec3,
    },
}

impl Surface {
    /// The nearest hit with t in [t0, t1]: its t and the unit normal of the
    /// front side (outside, the side the plane normal points to, or the
    /// side from which the corners run counter-clockwise).
    fn hit(&self, o: DVec3, d: DVec3, t0: f64, t1: f64) -> Option<(f64, DVec3)> {
        let inside = |t: f64| (t0..=t1).contains(&t);
        match *self {
            Surface::Sphere { c, r } => {
                let oc = o - c;
                let b = oc.dot(d);
                let disc = b * b - (oc.length_squared() - r * r);
                if disc < 0.0 {
                    return None;
                }
                let t = [-b - disc.sqrt(), -b + disc.sqrt()]
                    .into_iter()
                    .find(|&t| inside(t))?;
                Some((t, (o + d * t - c) / r))
            }
            Surface::Plane { c, n, u, v, half } => {
                if n.dot(d) == 0.0 {
                    return None;
                }
                let t = (c - o).dot(n) / n.dot(d);
                let q = o + d * t - c;
                let on = q.dot(u).abs() <= half[0] && q.dot(v).abs() <= half[1];
                (inside(t) && on).then_some((t, n))
            }
            Surface::Triangle { a, b, c } => moller_trumbore(o, d, a, b, c)
                .filter(|&t| inside(t))
                .map(|t| (t, (b - a).cross(c - a).normalize())),
        }
    }
}

/// Moller and Trumbore's ray-triangle test; the ray parameter of the hit.
fn moller_trumbore(o: DVec3, d: DVec3, a: DVec3, b: DVec3, c: DVec3) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let pv = d.cross(e2);
    let det = e1.dot(pv);
    if det == 0.0 {
        return None;
    }
    let tv = o - a;
    let s = tv.dot(pv) / det;
    let qv = tv.cross(e1);
    let w = d.dot(qv) / det;
    (s >= 0.0 && w >= 0.0 && s + w <= 1.0).then(|| e2.dot(qv) / det)
}

/// A surface with its material and the id of the smooth piece it is
/// part of (an analytic shape, or one polygon of a mesh).
struct Prim {
    surface: Surface,
    mat: Mat,
    id: u32,
}

/// A light: `color` times the factor of its kind.
#[derive(Clone, Copy, Debug)]
enum Lamp {
    Point {
        p: DVec3,
        att: [f64; 3],
        /// Unit axis, cos(cutoff) (`None` = no cone), exponent.
        cone: Option<(DVec3, Option<f64>, f64)>,
    },
    Directional {
        to_light: DVec3,
    },
    Area {
        shape: AreaShape,
        att: [f64; 3],
    },
}

/// An area light's surface, and how the quadrature sweeps it: rows
/// (midpoint rule) of a coordinate x in [0, 1] (Gauss-Legendre between the
/// points where visibility changes). Each parametrisation below is uniform
/// in area, with the density in x given by [`AreaShape::density`].
#[derive(Clone, Copy, Debug)]
enum AreaShape {
    /// Rows of constant t of corner + x edge_u + t edge_v.
    Rect { corner: DVec3, eu: DVec3, ev: DVec3 },
    /// Radial rows at angle theta: c + x r (cos theta u + sin theta v), area
    /// density 2x.
    Disk {
        c: DVec3,
        u: DVec3,
        v: DVec3,
        r: f64,
    },
    /// Rows of constant height h in [-1, 1] along world y (Archimedes: area is
    /// uniform in h), x the azimuth: a pole on the y axis.
    Ball { c: DVec3, r: f64 },
}

impl AreaShape {
    /// The point at x on the row at y, both in [0, 1].
    fn at(&self, y: f64, x: f64) -> DVec3 {
        match *self {
            AreaShape::Rect { corner, eu, ev } => corner + eu * x + ev * y,
            AreaShape::Disk { c, u, v, r } => {
                let (s, co) = (std::f64::consts::TAU * y).sin_cos();
                c + (u * co + v * s) * (x * r)
            }
            AreaShape::Ball { c, r } => {
                let h = 2.0 * y - 1.0;
                let rho = (1.0 - h * h).sqrt();
                let (s, co) = (std::f64::consts::TAU * x).sin_cos();
                c + DVec3::new(rho * co, h, rho * s) * r
            }
        }
    }
    /// Whether y = 0 and y = 1 are the same row (the disk's angle).
    fn periodic_rows(&self) -> bool {
        matches!(self, AreaShape::Disk { .. })
    }
    fn density(&self, x: f64) -> f64 {
        match self {
            AreaShape::Disk { .. } => 2.0 * x,
            _ => 1.0,
        }
    }
}

/// The scene, resolved into this module's own types.
struct World {
    prims: Vec<Prim>,
    lamps: Vec<(Lamp, DVec3)>,
    model: Model,
    shadows: bool,
    two_sided: bool,
    ambient: DVec3,
    background: DVec3,
    quadrature: Quadrature,
}

/// How much of an area light reaches a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reach {
    /// No point of the light (occluded, or N.L <= 0 everywhere).
    None,
    /// Every point of the light.
    All,
    /// Some points, not others: the integrand has a discontinuity.
    Partial,
}

/// One area light at one pixel.
#[derive(Clone, Copy, Debug)]
pub struct AreaPixel {
    /// Which points of the light reach the shading point.
    pub reach: Reach,
    /// The largest contribution of one point of the light, per channel.
    pub max: DVec3,
    /// The smallest contribution of a point of the light that reaches.
    pub min: DVec3,
}

/// One pixel of the independent image.
#[derive(Clone, Debug)]
pub struct Pixel {
    /// The colour (the background where nothing is hit).
    pub rgb: DVec3,
    /// Whether the camera ray hits anything.
    pub covered: bool,
    /// The smooth piece hit, and whether from its back; `u32::MAX` for none.
    pub id: u32,
    /// A bit per point-like light (bit k for light k): whether it reaches
    /// the point (unshadowed, inside its cone, N.L > 0). Area lights have no
    /// bit: their converged value is continuous across their penumbrae.
    pub state: u64,
    /// Per area light (in scene order), what reaches the point.
    pub area: Vec<AreaPixel>,
    /// Whether the 8 image points [`NEIGHBOUR`] pixel away (left, right, up,
    /// down and diagonally) hit the same piece with the same state: the
    /// pixel's value is then a smooth function near its centre.
    pub interior: bool,
}

/// The independent image, row-major from the top left.
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels.
    pub pixels: Vec<Pixel>,
}

impl Image {
    /// The pixel at column i, row j.
    pub fn at(&self, i: u32, j: u32) -> &Pixel {
        &self.pixels[(j * self.width + i) as usize]
    }
    /// See [`Pixel::interior`].
    pub fn interior(&self, i: u32, j: u32) -> bool {
        self.at(i, j).interior
    }
}

/// Renders the scene (one sample per pixel, at the pixel centres).
pub fn render(scene: &Scene) -> Image {
    render_with(scene, Quadrature::DEFAULT)
}

/// [`render`] with the area-light quadrature at another resolution.
pub fn render_with(scene: &Scene, quadrature: Quadrature) -> Image {
    let caster = Caster::new(scene, quadrature);
    let c = &scene.camera;
    let pixels = (0..c.height)
        .into_par_iter()
        .flat_map_iter(|j| (0..c.width).map(move |i| (i, j)))
        .map(|(i, j)| caster.pixel(i, j))
        .collect();
    Image {
        width: c.width,
        height: c.height,
        pixels,
    }
}

/// The scene made ready to cast, pixel by pixel.
pub struct Caster<'a> {
    scene: &'a Scene,
    world: World,
}

impl<'a> Caster<'a> {
    /// Resolves the scene into the caster's own geometry and lights.
    pub fn new(scene: &'a Scene, quadrature: Quadrature) -> Self {
        assert_eq!(
            scene.render.samples_per_pixel, 1,
            "the independent caster renders pixel centres only"
        );
        let world = world(scene, quadrature);
        Caster { scene, world }
    }
    /// Pixel (i, j).
    pub fn pixel(&self, i: u32, j: u32) -> Pixel {
        self.world.pixel(self.scene, i, j)
    }
}

/// The primary ray through the image point (x, y), in pixels from the top
/// left (pixel (i, j)'s centre is (i + 0.5, j + 0.5)): its unit direction and
/// the t range of the view-space depth range [near, far].
fn camera_ray(scene: &Scene, px: f64, py: f64) -> (DVec3, f64, f64) {
    let c = &scene.camera;
    let f = (c.look_at - c.eye).normalize();
    let r = f.cross(c.up).normalize();
    let u = r.cross(f);
    let t = (c.fov_y.to_radians() / 2.0).tan();
    let (w, h) = (c.width as f64, c.height as f64);
    let x = 2.0 * px / w - 1.0;
    let y = 1.0 - 2.0 * py / h;
    let d = (f + r * (x * t * w / h) + u * (y * t)).normalize();
    (d, c.near / d.dot(f), c.far / d.dot(f))
}

fn world(scene: &Scene, quadrature: Quadrature) -> World {
    let r = &scene.render;
    let raw = raw_tables(&scene.file, "light");
    World {
        prims: prims(scene),
        lamps: scene.lights.iter().zip(&raw).map(lamp).collect(),
        model: r.model,
        shadows: r.shadows,
        two_sided: r.two_sided,
        ambient: v(r.ambient),
        background: v(r.background),
        quadrature,
    }
}

/// A light in the caster's terms. What the loader derives rather than
/// copies (unit directions, a spot's cos(cutoff), a disk's frame) is
/// derived here from the file's own numbers.
fn lamp((l, raw): (&Light<f64>, &toml::Table)) -> (Lamp, DVec3) {
    let att = l.attenuation.k;
    let area = |shape| Lamp::Area { shape, att };
    let direction = || DVec3::from(numbers(raw, "direction", [0.0; 3])).normalize();
    let lamp = match l.emitter {
        Emitter::Point { position } => Lamp::Point {
            p: v(position),
            att,
            cone: l.cone.map(|c| {
                let cutoff = number(raw, "cutoff").unwrap_or(180.0);
                let cos = (cutoff != 180.0).then(|| cutoff.to_radians().cos());
                (direction(), cos, c.exponent)
            }),
        },
        Emitter::Directional { .. } => Lamp::Directional {
            to_light: -direction(),
        },
        Emitter::Rect {
            corner,
            edge_u,
            edge_v,
        } => area(AreaShape::Rect {
            corner: v(corner),
            eu: v(edge_u),
            ev: v(edge_v),
        }),
        Emitter::Disk { center, radius, .. } => {
            let (u, w) = disk_frame(DVec3::from(numbers(raw, "normal", [0.0; 3])));
            area(AreaShape::Disk {
                c: v(center),
                u,
                v: w,
                r: radius,
            })
        }
        Emitter::Sphere { center, radius } => area(AreaShape::Ball {
            c: v(center),
            r: radius,
        }),
    };
    (lamp, v(l.color))
}

/// Two unit vectors spanning the plane normal to `n`.
fn disk_frame(n: DVec3) -> (DVec3, DVec3) {
    let n = n.normalize();
    let a = if n.x.abs() < 0.5 { DVec3::X } else { DVec3::Y };
    let u = n.cross(a).normalize();
    (u, n.cross(u))
}

/// Every object as surfaces. Analytic shapes must have no transform (the
/// contract leaves a transformed plane's u/v frame open); meshes are read
/// here from the OBJ/MTL files the scene file names.
fn prims(scene: &Scene) -> Vec<Prim> {
    let raw = raw_tables(&scene.file, "object");
    let mut out = Vec::new();
    for (k, o) in scene.objects.iter().enumerate() {
        let given = o.material.map(|m| mat(&scene.materials[m as usize]));
        let next = out.len() as u32;
        let surface = match &o.shape {
            Shape::Sphere { center, radius, .. } => Surface::Sphere {
                c: *center,
                r: *radius,
            },
            Shape::Plane {
                center,
                normal,
                size,
            } => plane(*center, *normal, *size),
            Shape::Mesh(_) => {
                assert!(!o.smooth, "the independent caster shades meshes flat only");
                out.extend(mesh(&scene.file, &raw[k], given, next));
                continue;
            }
        };
        assert!(
            ["translate", "rotate", "scale"]
                .iter()
                .all(|key| raw[k].get(*key).is_none()),
            "the independent caster takes untransformed analytic shapes only"
        );
        out.push(Prim {
            surface,
            mat: given.unwrap_or(GL_DEFAULT),
            id: next,
        });
    }
    out
}

/// The plane's frame per the contract: u = normalize(X - (X.n) n), X the
/// world +x axis or +z when |n.X| > 0.999; v = n x u.
fn plane(c: DVec3, normal: DVec3, size: [f64; 2]) -> Surface {
    let n = normal.normalize();
    let x = if n.x.abs() > 0.999 {
        DVec3::Z
    } else {
        DVec3::X
    };
    let u = (x - n * x.dot(n)).normalize();
    Surface::Plane {
        c,
        n,
        u,
        v: n.cross(u),
        half: [size[0] / 2.0, size[1] / 2.0],
    }
}

/// The `[[key]]` tables of the scene file (in file order, as the parsed
/// scene's lists), read here with toml.
fn raw_tables(file: &Path, key: &str) -> Vec<toml::Table> {
    let text = std::fs::read_to_string(file).unwrap();
    let table: toml::Table = text.parse().unwrap();
    let tables = table.get(key).and_then(|o| o.as_array());
    tables
        .map(|a| a.iter().map(|o| o.as_table().unwrap().clone()).collect())
        .unwrap_or_default()
}

fn as_number(x: &toml::Value) -> Option<f64> {
    x.as_float().or(x.as_integer().map(|i| i as f64))
}

fn number(raw: &toml::Table, key: &str) -> Option<f64> {
    raw.get(key).map(|x| as_number(x).unwrap())
}

/// Three numbers, or one number for all three (a uniform scale).
fn numbers(raw: &toml::Table, key: &str, default: [f64; 3]) -> [f64; 3] {
    match raw.get(key) {
        None => default,
        Some(toml::Value::Array(a)) => [0, 1, 2].map(|k| as_number(&a[k]).unwrap()),
        Some(x) => [as_number(x).unwrap(); 3],
    }
}

/// The contract's transform p -> T + Rz Ry Rx S p (right-handed rotations,
/// degrees, column vectors), written out here.
fn transform(raw: &toml::Table) -> impl Fn(DVec3) -> DVec3 {
    let t = DVec3::from(numbers(raw, "translate", [0.0; 3]));
    let [ax, ay, az] = numbers(raw, "rotate", [0.0; 3]).map(f64::to_radians);
    let s = DVec3::from(numbers(raw, "scale", [1.0; 3]));
    let (sx, cx) = ax.sin_cos();
    let (sy, cy) = ay.sin_cos();
    let (sz, cz) = az.sin_cos();
    // Columns of each matrix.
    let rx = DMat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, cx, sx, 0.0, -sx, cx]);
    let ry = DMat3::from_cols_array(&[cy, 0.0, -sy, 0.0, 1.0, 0.0, sy, 0.0, cy]);
    let rz = DMat3::from_cols_array(&[cz, sz, 0.0, -sz, cz, 0.0, 0.0, 0.0, 1.0]);
    let m = rz * ry * rx * DMat3::from_diagonal(s);
    move |p| t + m * p
}

/// A flat-shaded OBJ mesh, fan-triangulated, with its MTL materials (`given`
/// overrides them); one id per OBJ polygon, from `first` (unique: the next
/// object's id is `first` plus the triangle count).
fn mesh(scene_file: &Path, raw: &toml::Table, given: Option<Mat>, first: u32) -> Vec<Prim> {
    let dir = scene_file.parent().unwrap();
    let path = dir.join(raw["mesh"].as_str().unwrap());
    let text = std::fs::read_to_string(&path).unwrap();
    let to_world = transform(raw);
    let (mut positions, mut mtl, mut current) = (Vec::new(), HashMap::new(), None);
    let mut out = Vec::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first().copied() {
            Some("v") => positions.push(to_world(DVec3::from(
                [1, 2, 3].map(|k| w[k].parse::<f64>().unwrap()),
            ))),
            Some("mtllib") => mtl = read_mtl(&path.parent().unwrap().join(w[1])),
            Some("usemtl") => current = Some(mtl[w[1]]),
            Some("f") => {
                let corner = |s: &str| {
                    let i: i64 = s.split('/').next().unwrap().parse().unwrap();
                    let k = if i < 0 {
                        positions.len() as i64 + i
                    } else {
                        i - 1
                    };
                    positions[k as usize]
                };
                let c: Vec<DVec3> = w[1..].iter().map(|s| corner(s)).collect();
                let id = first + out.len() as u32;
                let m = given.or(current).unwrap_or(GL_DEFAULT);
                out.push((c, m, id));
            }
            _ => {}
        }
    }
    out.into_iter()
        .flat_map(|(c, mat, id)| {
            (1..c.len() - 1).map(move |k| Prim {
                surface: Surface::Triangle {
                    a: c[0],
                    b: c[k],
                    c: c[k + 1],
                },
                mat,
                id,
            })
        })
        .collect()
}

/// Ka, Kd, Ks, Ns and Ke of every `newmtl` (missing ones 0; one number
/// means all three channels).
fn read_mtl(path: &Path) -> HashMap<String, Mat> {
    let text = std::fs::read_to_string(path).unwrap();
    let zero = Mat {
        ka: DVec3::ZERO,
        kd: DVec3::ZERO,
        ks: DVec3::ZERO,
        shininess: 0.0,
        emission: DVec3::ZERO,
    };
    let mut out: HashMap<String, Mat> = HashMap::new();
    let mut name = String::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let rgb = || {
            let x: Vec<f64> = w[1..].iter().map(|s| s.parse().unwrap()).collect();
            DVec3::from([0, 1, 2].map(|k| x[k.min(x.len() - 1)]))
        };
        let Some(key) = w.first().copied() else {
            continue;
        };
        if key == "newmtl" {
            name = w[1].to_string();
            out.insert(name.clone(), zero);
            continue;
        }
        let Some(m) = out.get_mut(&name) else {
            continue;
        };
        match key {
            "Ka" => m.ka = rgb(),
            "Kd" => m.kd = rgb(),
            "Ks" => m.ks = rgb(),
            "Ke" => m.emission = rgb(),
            "Ns" => m.shininess = w[1].parse().unwrap(),
            _ => {}
        }
    }
    out
}

/// A shading point.
struct Shade {
    p: DVec3,
    /// Unit geometric normal of the front side.
    ng: DVec3,
    /// Unit shading normal (negated on back hits when two-sided).
    n: DVec3,
    /// Unit vector toward the eye.
    view: DVec3,
    mat: Mat,
}

/// `f_att = 1 / (k0 + k1 d + k2 d^2)`.
fn attenuation(k: [f64; 3], d: f64) -> f64 {
    1.0 / (k[0] + k[1] * d + k[2] * d * d)
}

/// `f_spot`: cos(phi)^a inside the cone (edge inside, 0^0 = 1), 0 outside,
/// 1 without a cone.
fn spot(cone: Option<(DVec3, Option<f64>, f64)>, to_light: DVec3) -> f64 {
    let Some((axis, Some(cos_cutoff), exponent)) = cone else {
        return 1.0;
    };
    let cos_phi = (-to_light).dot(axis);
    if cos_phi >= cos_cutoff {
        cos_phi.powf(exponent)
    } else {
        0.0
    }
}

impl World {
    fn pixel(&self, scene: &Scene, i: u32, j: u32) -> Pixel {
        let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
        let (rgb, covered, id, state, area) = match self.hit(scene, x, y) {
            None => (self.background, false, u32::MAX, 0, Vec::new()),
            Some((s, id)) => {
                let (rgb, state, area) = self.lights(&s, true);
                (rgb, true, id, state, area)
            }
        };
        let probe = |dx: f64, dy: f64| {
            let (x, y) = (x + dx * NEIGHBOUR, y + dy * NEIGHBOUR);
            self.hit(scene, x, y)
                .map_or((u32::MAX, 0), |(s, id)| (id, self.lights(&s, false).1))
        };
        let ring = [
            (-1., -1.),
            (0., -1.),
            (1., -1.),
            (-1., 0.),
            (1., 0.),
            (-1., 1.),
            (0., 1.),
            (1., 1.),
        ];
        let interior = ring.iter().all(|&(dx, dy)| probe(dx, dy) == (id, state));
        Pixel {
            rgb,
            covered,
            id,
            state,
            area,
            interior,
        }
    }

    /// What the camera ray through image point (x, y) hits: the shading
    /// point and the id of the piece (twice the prim id, plus 1 from the
    /// back).
    fn hit(&self, scene: &Scene, x: f64, y: f64) -> Option<(Shade, u32)> {
        let eye = scene.camera.eye;
        let (d, t0, t1) = camera_ray(scene, x, y);
        let (t, ng, k) = self.nearest(eye, d, t0, t1)?;
        let back = ng.dot(d) > 0.0;
        let prim = &self.prims[k];
        let s = Shade {
            p: eye + d * t,
            ng,
            n: if back && self.two_sided { -ng } else { ng },
            view: -d,
            mat: prim.mat,
        };
        Some((s, prim.id * 2 + back as u32))
    }

    /// The nearest hit in [t0, t1]: t, front normal, primitive index.
    fn nearest(&self, o: DVec3, d: DVec3, t0: f64, t1: f64) -> Option<(f64, DVec3, usize)> {
        let mut best: Option<(f64, DVec3, usize)> = None;
        for (k, p) in self.prims.iter().enumerate() {
            let far = best.map_or(t1, |b| b.0);
            if let Some((t, n)) = p.surface.hit(o, d, t0, far) {
                best = Some((t, n, k));
            }
        }
        best
    }

    /// Whether nothing lies between the shading point and a light at
    /// distance `dist` along unit `l`. The origin is pushed off the surface
    /// along the geometric normal, to the light's side, by a relative
    /// epsilon.
    fn visible(&self, s: &Shade, l: DVec3, dist: f64) -> bool {
        if !self.shadows {
            return true;
        }
        let eps = SHADOW_EPS * (1.0 + s.p.abs().max_element());
        let o = s.p + s.ng * eps.copysign(s.ng.dot(l));
        let far = if dist.is_finite() { dist - eps } else { dist };
        !self
            .prims
            .iter()
            .any(|p| p.surface.hit(o, l, 0.0, far).is_some())
    }

    /// kd max(0, N.L) + spec for a unit light direction; `None` where
    /// N.L <= 0 (no diffuse, and the contract's spec = 0).
    fn brdf(&self, s: &Shade, l: DVec3) -> Option<DVec3> {
        let nl = s.n.dot(l);
        if nl <= 0.0 {
            return None;
        }
        let cos = match self.model {
            Model::Blinn => s.n.dot((l + s.view).normalize()),
            Model::Phong => (2.0 * nl * s.n - l).dot(s.view),
        };
        Some(s.mat.kd * nl + s.mat.ks * cos.max(0.0).powf(s.mat.shininess))
    }

    /// What a point light of colour `color` at `q` adds, if it reaches.
    fn point_light(&self, s: &Shade, q: DVec3, att: [f64; 3], color: DVec3) -> Option<DVec3> {
        let dist = (q - s.p).length();
        let l = (q - s.p) / dist;
        let f = self.brdf(s, l)?;
        self.visible(s, l, dist)
            .then(|| color * f * attenuation(att, dist))
    }

    /// The lit colour, the shadow state (a bit per point-like light that
    /// reaches) and the area-light data; area lights are skipped unless
    /// `area`.
    fn lights(&self, s: &Shade, with_area: bool) -> (DVec3, u64, Vec<AreaPixel>) {
        let mut rgb = s.mat.emission + s.mat.ka * self.ambient;
        let (mut state, mut area) = (0u64, Vec::new());
        for (k, &(lamp, color)) in self.lamps.iter().enumerate() {
            let (c, bits) = match lamp {
                Lamp::Point { p, att, cone } => {
                    let l = (p - s.p).normalize();
                    let f = spot(cone, l);
                    let c = (f > 0.0)
                        .then(|| self.point_light(s, p, att, color * f))
                        .flatten();
                    (c.unwrap_or(DVec3::ZERO), c.is_some() as u64)
                }
                Lamp::Directional { to_light } => {
                    let c = self
                        .brdf(s, to_light)
                        .filter(|_| self.visible(s, to_light, f64::INFINITY))
                        .map(|f| color * f);
                    (c.unwrap_or(DVec3::ZERO), c.is_some() as u64)
                }
                Lamp::Area { .. } if !with_area => (DVec3::ZERO, 0),
                Lamp::Area { shape, att } => {
                    let (c, a) = self.area_light(s, shape, att, color);
                    area.push(a);
                    (c, 0)
                }
            };
            rgb += c;
            state |= bits << k;
        }
        (rgb, state, area)
    }

    /// The average over the light's surface of a point light there.
    fn area_light(
        &self,
        s: &Shade,
        shape: AreaShape,
        att: [f64; 3],
        color: DVec3,
    ) -> (DVec3, AreaPixel) {
        let mut acc = Row {
            max: DVec3::ZERO,
            min: DVec3::INFINITY,
            on: false,
            off: false,
        };
        let q = self.quadrature;
        let mut row = |y: f64| {
            let f = |x: f64| self.point_light(s, shape.at(y, x), att, color);
            acc.integrate(&f, &|x| shape.density(x), q)
        };
        let sum = across_rows(&mut row, q, shape.periodic_rows());
        let reach = match (acc.on, acc.off) {
            (true, false) => Reach::All,
            (false, _) => Reach::None,
            (true, true) => Reach::Partial,
        };
        let pixel = AreaPixel {
            reach,
            max: acc.max,
            min: acc.min,
        };
        (sum, pixel)
    }
}

/// The integral over y in [0, 1] of `row(y)` (which returns the row's
/// integral and how many times the light starts or stops reaching along
/// it): the midpoint rule on `q.rows` cells, each cell next to a change of
/// that count split into `q.refine` cells. The row integral has a
/// square-root singularity where a row becomes tangent to a shadow's
/// outline, the midpoint rule's worst case (error O(h^1.5)); refining
/// there costs a few rows and gains a factor refine^1.5.
fn across_rows(row: &mut dyn FnMut(f64) -> (DVec3, usize), q: Quadrature, periodic: bool) -> DVec3 {
    let m = q.rows;
    let h = 1.0 / m as f64;
    let coarse: Vec<(DVec3, usize)> = (0..m).map(|j| row((j as f64 + 0.5) * h)).collect();
    let neighbour = |j: usize, step: isize| {
        let k = j as isize + step;
        match (periodic, (0..m as isize).contains(&k)) {
            (_, true) => Some(coarse[k as usize].1),
            (true, false) => Some(coarse[k.rem_euclid(m as isize) as usize].1),
            (false, false) => None,
        }
    };
    let mut sum = DVec3::ZERO;
    for (j, &(value, cuts)) in coarse.iter().enumerate() {
        let change = [-1, 1]
            .iter()
            .any(|&step| neighbour(j, step).is_some_and(|c| c != cuts));
        if !change {
            sum += value * h;
            continue;
        }
        let r = q.refine;
        for k in 0..r {
            let y = (j as f64 + (k as f64 + 0.5) / r as f64) * h;
            sum += row(y).0 * (h / r as f64);
        }
    }
    sum
}

/// Gauss-Legendre, 4 points on [-1, 1]: (node, weight).
const GAUSS4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// What the rows of one area light have seen.
struct Row {
    max: DVec3,
    min: DVec3,
    /// Some point reached, some point did not.
    on: bool,
    off: bool,
}

impl Row {
    /// The integral over x in [0, 1] of `f(x) density(x)` (f is `None`
    /// where the light does not reach), and the number of points where `f`
    /// turns on or off. Those are found by bisection between `q.coarse`
    /// samples, and each piece where it is on is integrated by composite
    /// Gauss-Legendre, so the discontinuities cost no accuracy along the row.
    fn integrate(
        &mut self,
        f: &dyn Fn(f64) -> Option<DVec3>,
        density: &dyn Fn(f64) -> f64,
        q: Quadrature,
    ) -> (DVec3, usize) {
        let x = |k: usize| k as f64 / q.coarse as f64;
        let on: Vec<bool> = (0..=q.coarse).map(|k| f(x(k)).is_some()).collect();
        let mut cuts = vec![0.0];
        for k in 0..q.coarse {
            if on[k] != on[k + 1] {
                cuts.push(bisect(f, x(k), x(k + 1), on[k]));
            }
        }
        let changes = cuts.len() - 1;
        cuts.push(1.0);
        self.off |= on.contains(&false);
        let mut sum = DVec3::ZERO;
        for w in cuts.windows(2) {
            if f(0.5 * (w[0] + w[1])).is_some() {
                sum += self.gauss(f, density, w[0], w[1], q.pieces);
            }
        }
        (sum, changes)
    }

    fn gauss(
        &mut self,
        f: &dyn Fn(f64) -> Option<DVec3>,
        density: &dyn Fn(f64) -> f64,
        a: f64,
        b: f64,
        per_unit: f64,
    ) -> DVec3 {
        let pieces = ((b - a) * per_unit).ceil().max(1.0);
        let h = (b - a) / pieces;
        let mut sum = DVec3::ZERO;
        for k in 0..pieces as usize {
            let mid = a + h * (k as f64 + 0.5);
            for (node, weight) in GAUSS4 {
                let x = mid + 0.5 * h * node;
                match f(x) {
                    Some(c) => {
                        self.on = true;
                        self.max = self.max.max(c);
                        self.min = self.min.min(c);
                        sum += c * (density(x) * weight * 0.5 * h);
                    }
                    None => self.off = true,
                }
            }
        }
        sum
    }
}

/// The point in [lo, hi] where `f` changes from reaching (`on_lo`) or not.
fn bisect(f: &dyn Fn(f64) -> Option<DVec3>, mut lo: f64, mut hi: f64, on_lo: bool) -> f64 {
    for _ in 0..48 {
        let mid = 0.5 * (lo + hi);
        if f(mid).is_some() == on_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
