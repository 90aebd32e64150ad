//! From the parsed schema to a [`Scene`]: every range check of
//! docs/scene-format.md, defaults applied, names resolved, meshes loaded.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::DVec3;

use super::locate::{path_string, toml_line, Step};
use super::schema::*;
use super::{obj, Object, Render, Scene, Shape, Tessellation, Transform};
use crate::camera::Camera;
use crate::error::{Error, Location, Result};
use crate::light::{Attenuation, Cone, Emitter, Light};
use crate::lighting::Material;
use crate::real::V3;

/// The largest image accepted, in pixels; larger ones are refused before any
/// buffer is allocated (16384 x 16384).
pub const MAX_PIXELS: u64 = 1 << 28;

/// The largest coordinate magnitude of the camera and of any geometry in
/// world space. The BVH is single precision: beyond about 1e19 its box
/// surface areas overflow f32, and well before that f32 cannot place a
/// primitive; 1e15 leaves margin for both.
pub const MAX_COORDINATE: f64 = 1e15;

/// Default samples for an area light.
const AREA_SAMPLES: u32 = 16;

/// Two directions whose angle has a sine below this count as parallel.
/// Coordinates written in decimal carry rounding errors near 1e-16
/// relative, so an exact test would let that noise decide, say, a
/// camera's roll; 1e-6 (0.2 arc seconds) is far above that noise and far
/// below any angle a scene means.
pub const PARALLEL_SIN: f64 = 1e-6;

/// Where a value came from, for error messages.
struct Ctx<'a> {
    file: &'a Path,
    src: &'a str,
    is_json: bool,
}

impl Ctx<'_> {
    fn err(&self, path: &[Step], message: impl Into<String>) -> Error {
        let line = if self.is_json {
            None
        } else {
            toml_line(self.src, path)
        };
        Error::Input {
            at: Location {
                file: Some(self.file.to_path_buf()),
                line,
                key: Some(path_string(path)),
            },
            message: message.into(),
        }
    }
}

fn key(k: &str) -> Step {
    Step::Key(k.to_string())
}

fn at(table: &str, index: usize, k: &str) -> Vec<Step> {
    vec![key(table), Step::Index(index), key(k)]
}

fn finite(ctx: &Ctx, path: &[Step], v: &[f64]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ctx.err(path, "must be finite (no nan or inf)"))
    }
}

fn non_negative(ctx: &Ctx, path: &[Step], v: &[f64]) -> Result<()> {
    finite(ctx, path, v)?;
    if v.iter().all(|&x| x >= 0.0) {
        Ok(())
    } else {
        Err(ctx.err(path, "must be >= 0"))
    }
}

/// The unit vector along any finite non-zero `v`, subnormal ones included
/// (scaled by its largest component first, so its length cannot
/// underflow).
fn direction_of(v: DVec3) -> Option<DVec3> {
    let m = v.abs().max_element();
    (m > 0.0 && m.is_finite()).then(|| (v / m).normalize())
}

/// Refuses `b` (at `path`) if it is zero or within [`PARALLEL_SIN`] of
/// parallel to `a` (`what` names `a` in the message).
fn not_parallel(ctx: &Ctx, path: &[Step], a: DVec3, b: DVec3, what: &str) -> Result<()> {
    let (Some(a), Some(b)) = (direction_of(a), direction_of(b)) else {
        return Err(ctx.err(path, format!("must be non-zero and not parallel to {what}")));
    };
    let sin = a.cross(b).length();
    if sin < PARALLEL_SIN {
        return Err(ctx.err(
            path,
            format!(
                "must not be parallel to {what}: the sine of the angle between them is \
                 {sin:.1e}, below {PARALLEL_SIN:e}"
            ),
        ));
    }
    Ok(())
}

fn unit(ctx: &Ctx, path: &[Step], v: [f64; 3]) -> Result<DVec3> {
    finite(ctx, path, &v)?;
    DVec3::from(v)
        .try_normalize()
        .ok_or_else(|| ctx.err(path, "must be a non-zero vector"))
}

/// Resolves the parsed file into a scene.
pub(super) fn resolve(file: &Path, src: &str, is_json: bool, def: SceneFile) -> Result<Scene> {
    let ctx = Ctx { file, src, is_json };
    let camera = camera(&ctx, &def.camera)?;
    let render = render(&ctx, &def.render)?;
    let lights = def
        .light
        .iter()
        .enumerate()
        .map(|(i, l)| light(&ctx, i, l))
        .collect::<Result<Vec<_>>>()?;
    let mut materials = Vec::new();
    let mut material_names = Vec::new();
    let mut by_name = HashMap::new();
    for (i, m) in def.material.iter().enumerate() {
        let mat = material(&ctx, i, m)?;
        if by_name
            .insert(m.name.clone(), materials.len() as u32)
            .is_some()
        {
            return Err(ctx.err(
                &at("material", i, "name"),
                format!("material `{}` is defined twice", m.name),
            ));
        }
        materials.push(mat);
        material_names.push(m.name.clone());
    }
    let mut objects = Vec::new();
    let mut material_files = Vec::new();
    for (i, o) in def.object.iter().enumerate() {
        objects.push(object(
            &ctx,
            i,
            o,
            &by_name,
            &mut materials,
            &mut material_names,
            &mut material_files,
        )?);
    }
    materials.push(Material::opengl_default());
    material_names.push("(OpenGL default)".to_string());
    Ok(Scene {
        file: file.to_path_buf(),
        sha256: String::new(),
        camera,
        render,
        lights,
        materials,
        material_names,
        mesh_files: def
            .object
            .iter()
            .filter_map(|o| o.mesh.as_ref())
            .map(|m| file.parent().unwrap_or(Path::new(".")).join(m))
            .collect(),
        material_files,
        objects,
    })
}

fn camera(ctx: &Ctx, c: &CameraDef) -> Result<Camera> {
    let p = |k: &str| vec![key("camera"), key(k)];
    for (k, v) in [("eye", c.eye), ("look_at", c.look_at), ("up", c.up)] {
        finite(ctx, &p(k), &v)?;
    }
    for (k, v) in [("fov_y", c.fov_y), ("near", c.near), ("far", c.far)] {
        finite(ctx, &p(k), &[v])?;
    }
    if !(c.fov_y > 0.0 && c.fov_y < 180.0) {
        return Err(ctx.err(&p("fov_y"), "must be in (0, 180) degrees"));
    }
    if c.width == 0 {
        return Err(ctx.err(&p("width"), "must be at least 1"));
    }
    if c.height == 0 {
        return Err(ctx.err(&p("height"), "must be at least 1"));
    }
    if c.width as u64 * c.height as u64 > MAX_PIXELS {
        return Err(ctx.err(
            &p("width"),
            format!(
                "{} x {} pixels exceeds the limit of {MAX_PIXELS} pixels",
                c.width, c.height
            ),
        ));
    }
    if c.near <= 0.0 {
        return Err(ctx.err(&p("near"), "must be > 0"));
    }
    if c.far <= c.near {
        return Err(ctx.err(&p("far"), "must be greater than near"));
    }
    for (k, v) in [("eye", c.eye), ("look_at", c.look_at)] {
        if v.iter().any(|x| x.abs() > MAX_COORDINATE) {
            return Err(ctx.err(
                &p(k),
                format!("coordinates must lie within +-{MAX_COORDINATE:e}"),
            ));
        }
    }
    let forward = DVec3::from(c.look_at) - DVec3::from(c.eye);
    if forward == DVec3::ZERO {
        return Err(ctx.err(&p("look_at"), "must differ from eye"));
    }
    // The camera normalizes in plain f64: a difference of subnormal length
    // would give it no direction.
    let Some(forward) = forward.try_normalize() else {
        return Err(ctx.err(
            &p("look_at"),
            "must be farther from eye: their distance underflows f64",
        ));
    };
    let up = DVec3::from(c.up);
    not_parallel(ctx, &p("up"), forward, up, "the view direction")?;
    if forward.cross(up).try_normalize().is_none() {
        return Err(ctx.err(&p("up"), "is too small: its length underflows f64"));
    }
    Ok(Camera {
        eye: c.eye.into(),
        look_at: c.look_at.into(),
        up: c.up.into(),
        fov_y: c.fov_y,
        width: c.width,
        height: c.height,
        near: c.near,
        far: c.far,
    })
}

fn render(ctx: &Ctx, r: &RenderDef) -> Result<Render> {
    let p = |k: &str| vec![key("render"), key(k)];
    if r.samples_per_pixel == 0 || crate::sampling::exact_sqrt(r.samples_per_pixel).is_none() {
        return Err(ctx.err(
            &p("samples_per_pixel"),
            "must be a square k*k >= 1 (1, 4, 9, 16, ...)",
        ));
    }
    non_negative(ctx, &p("ambient"), &r.ambient)?;
    finite(ctx, &p("background"), &r.background)?;
    Ok(Render {
        model: r.model,
        shadows: r.shadows,
        samples_per_pixel: r.samples_per_pixel,
        two_sided: r.two_sided,
        ambient: V3::of(r.ambient),
        // `+ 0.0` makes a -0 background +0: the ray caster's pixels are
        // sums that start at +0, the rasterizer's copies of the colour, and
        // both must store the same bits.
        background: V3::of(r.background.map(|c| c + 0.0)),
        terminator: r.terminator,
    })
}

/// The keys each light kind takes, beyond `kind` and `color`.
fn light_keys(kind: LightKind) -> &'static [&'static str] {
    match kind {
        LightKind::Point => &["position", "attenuation"],
        LightKind::Directional => &["direction"],
        LightKind::Spot => &["position", "direction", "cutoff", "exponent", "attenuation"],
        LightKind::Rect => &["corner", "edge_u", "edge_v", "attenuation", "samples"],
        LightKind::Disk => &["center", "normal", "radius", "attenuation", "samples"],
        LightKind::Sphere => &["center", "radius", "attenuation", "samples"],
    }
}

fn light(ctx: &Ctx, i: usize, l: &LightDef) -> Result<Light<f64>> {
    let p = |k: &str| at("light", i, k);
    let present = [
        ("position", l.position.is_some()),
        ("direction", l.direction.is_some()),
        ("attenuation", l.attenuation.is_some()),
        ("cutoff", l.cutoff.is_some()),
        ("exponent", l.exponent.is_some()),
        ("corner", l.corner.is_some()),
        ("edge_u", l.edge_u.is_some()),
        ("edge_v", l.edge_v.is_some()),
        ("center", l.center.is_some()),
        ("normal", l.normal.is_some()),
        ("radius", l.radius.is_some()),
        ("samples", l.samples.is_some()),
    ];
    let allowed = light_keys(l.kind);
    for (k, is_set) in present {
        if is_set && !allowed.contains(&k) {
            return Err(ctx.err(
                &p(k),
                format!("is not a key of a {:?} light", l.kind).to_lowercase(),
            ));
        }
    }
    let need3 = |k: &str, v: Option<[f64; 3]>| -> Result<[f64; 3]> {
        let v = v.ok_or_else(|| {
            ctx.err(
                &p(k),
                format!("is required for a {:?} light", l.kind).to_lowercase(),
            )
        })?;
        finite(ctx, &p(k), &v)?;
        Ok(v)
    };
    let color = l.color.unwrap_or([1.0; 3]);
    non_negative(ctx, &p("color"), &color)?;
    let k = l.attenuation.unwrap_or([1.0, 0.0, 0.0]);
    non_negative(ctx, &p("attenuation"), &k)?;
    if k.iter().all(|&x| x == 0.0) {
        return Err(ctx.err(&p("attenuation"), "coefficients must not all be zero"));
    }
    let samples = l.samples.unwrap_or(AREA_SAMPLES);
    if samples == 0 {
        return Err(ctx.err(&p("samples"), "must be at least 1"));
    }
    let positive = |k: &str, v: Option<f64>| -> Result<f64> {
        let v = v.ok_or_else(|| {
            ctx.err(
                &p(k),
                format!("is required for a {:?} light", l.kind).to_lowercase(),
            )
        })?;
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(ctx.err(&p(k), "must be a finite number > 0"))
        }
    };
    let mut cone = None;
    let emitter = match l.kind {
        LightKind::Point => Emitter::Point {
            position: V3::of(need3("position", l.position)?),
        },
        LightKind::Directional => {
            let d = unit(ctx, &p("direction"), need3("direction", l.direction)?)?;
            Emitter::Directional {
                to_light: V3::from_dvec(-d),
            }
        }
        LightKind::Spot => {
            let axis = unit(ctx, &p("direction"), need3("direction", l.direction)?)?;
            let cutoff = l.cutoff.unwrap_or(180.0);
            if !(cutoff == 180.0 || (cutoff > 0.0 && cutoff <= 90.0)) {
                return Err(ctx.err(
                    &p("cutoff"),
                    "must be in (0, 90] degrees, or 180 for no cone",
                ));
            }
            let exponent = l.exponent.unwrap_or(0.0);
            non_negative(ctx, &p("exponent"), &[exponent])?;
            cone = Some(Cone {
                axis: V3::from_dvec(axis),
                cos_cutoff: cos_cutoff(cutoff),
                exponent,
            });
            Emitter::Point {
                position: V3::of(need3("position", l.position)?),
            }
        }
        LightKind::Rect => {
            let corner = need3("corner", l.corner)?;
            let eu = need3("edge_u", l.edge_u)?;
            let ev = need3("edge_v", l.edge_v)?;
            not_parallel(
                ctx,
                &p("edge_v"),
                DVec3::from(eu),
                DVec3::from(ev),
                "edge_u",
            )?;
            Emitter::Rect {
                corner: V3::of(corner),
                edge_u: V3::of(eu),
                edge_v: V3::of(ev),
            }
        }
        LightKind::Disk => {
            let n = unit(ctx, &p("normal"), need3("normal", l.normal)?)?;
            let (u, v) = n.any_orthonormal_pair();
            Emitter::Disk {
                center: V3::of(need3("center", l.center)?),
                u: V3::from_dvec(u),
                v: V3::from_dvec(v),
                radius: positive("radius", l.radius)?,
            }
        }
        LightKind::Sphere => Emitter::Sphere {
            center: V3::of(need3("center", l.center)?),
            radius: positive("radius", l.radius)?,
        },
    };
    let light = Light {
        emitter,
        color: V3::of(color),
        attenuation: Attenuation { k },
        cone,
        samples: 1,
    };
    Ok(Light {
        samples: if light.is_area() { samples } else { 1 },
        ..light
    })
}

/// `cos(cutoff)`, exact at 90 degrees (where `cos` of the rounded radian
/// value would be 6e-17, not 0).
fn cos_cutoff(cutoff_deg: f64) -> Option<f64> {
    if cutoff_deg == 180.0 {
        None
    } else if cutoff_deg == 90.0 {
        Some(0.0)
    } else {
        Some(cutoff_deg.to_radians().cos())
    }
}

fn material(ctx: &Ctx, i: usize, m: &MaterialDef) -> Result<Material<f64>> {
    let p = |k: &str| at("material", i, k);
    for (k, v) in [
        ("ka", m.ka),
        ("kd", m.kd),
        ("ks", m.ks),
        ("emission", m.emission),
    ] {
        non_negative(ctx, &p(k), &v)?;
    }
    non_negative(ctx, &p("shininess"), &[m.shininess])?;
    Ok(Material {
        ka: V3::of(m.ka),
        kd: V3::of(m.kd),
        ks: V3::of(m.ks),
        shininess: m.shininess,
        emission: V3::of(m.emission),
    })
}

fn object(
    ctx: &Ctx,
    i: usize,
    o: &ObjectDef,
    by_name: &HashMap<String, u32>,
    materials: &mut Vec<Material<f64>>,
    names: &mut Vec<String>,
    mtl_files: &mut Vec<PathBuf>,
) -> Result<Object> {
    let p = |k: &str| at("object", i, k);
    let transform = transform(ctx, i, o)?;
    let material = match &o.material {
        None => None,
        Some(name) => Some(*by_name.get(name).ok_or_else(|| {
            ctx.err(&p("material"), format!("no [[material]] is named `{name}`"))
        })?),
    };
    let smooth = o.smooth.unwrap_or(true);
    let allowed: &[&str] = match (&o.mesh, o.shape) {
        (Some(_), None) => &[],
        (None, Some(ShapeKind::Sphere)) => &["center", "radius", "tessellation"],
        (None, Some(ShapeKind::Plane)) => &["center", "normal", "size"],
        (Some(_), Some(_)) => {
            return Err(ctx.err(
                &p("shape"),
                "an object has either `mesh` or `shape`, not both",
            ))
        }
        (None, None) => {
            return Err(ctx.err(
                &[key("object"), Step::Index(i)],
                "an object needs `mesh` or `shape`",
            ))
        }
    };
    let present = [
        ("center", o.center.is_some()),
        ("radius", o.radius.is_some()),
        ("normal", o.normal.is_some()),
        ("size", o.size.is_some()),
        ("tessellation", o.tessellation.is_some()),
    ];
    for (k, is_set) in present {
        if is_set && !allowed.contains(&k) {
            let what = match o.shape {
                Some(s) => format!("a {s:?} object").to_lowercase(),
                None => "a mesh object".to_string(),
            };
            return Err(ctx.err(&p(k), format!("is not a key of {what}")));
        }
    }
    let shape = match (&o.mesh, o.shape) {
        (Some(mesh), _) => {
            let dir = ctx.file.parent().unwrap_or(Path::new("."));
            let path = dir.join(mesh);
            Shape::Mesh(obj::load(&path, materials, names, mtl_files)?)
        }
        (None, Some(ShapeKind::Sphere)) => {
            let center = o.center.unwrap_or([0.0; 3]);
            finite(ctx, &p("center"), &center)?;
            let radius = o.radius.unwrap_or(1.0);
            if !(radius.is_finite() && radius > 0.0) {
                return Err(ctx.err(&p("radius"), "must be a finite number > 0"));
            }
            Shape::Sphere {
                center: center.into(),
                radius,
                tessellation: tessellation(ctx, i, o.tessellation)?,
            }
        }
        (None, _) => {
            let center = o.center.unwrap_or([0.0; 3]);
            finite(ctx, &p("center"), &center)?;
            let normal = unit(ctx, &p("normal"), o.normal.unwrap_or([0.0, 1.0, 0.0]))?;
            let size = o.size.unwrap_or([1.0, 1.0]);
            if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
                return Err(ctx.err(&p("size"), "must be two finite numbers > 0"));
            }
            Shape::Plane {
                center: center.into(),
                normal,
                size,
            }
        }
    };
    if let Shape::Sphere { .. } = shape {
        let s = transform.linear.x_axis.length();
        let uniform = [
            transform.linear.y_axis.length(),
            transform.linear.z_axis.length(),
        ]
        .iter()
        .all(|&t| (t - s).abs() <= 1e-12 * s);
        if !uniform {
            return Err(ctx.err(&p("scale"), "an analytic sphere takes a uniform scale only"));
        }
    }
    let object = Object {
        shape,
        transform,
        smooth,
        material,
    };
    let reach = world_reach(&object);
    // NaN-safe: a NaN reach (impossible after the finiteness checks) fails.
    if reach.is_nan() || reach > MAX_COORDINATE {
        return Err(ctx.err(
            &[key("object"), Step::Index(i)],
            format!("the object reaches {reach:.3e} from the origin; geometry must lie within +-{MAX_COORDINATE:e}"),
        ));
    }
    Ok(object)
}

/// The largest world-space coordinate magnitude an object can reach
/// (its object-space bounding box transformed, corners included).
fn world_reach(object: &Object) -> f64 {
    let (lo, hi) = match &object.shape {
        Shape::Mesh(m) => m.positions.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        ),
        Shape::Sphere { center, radius, .. } => (*center - *radius, *center + *radius),
        Shape::Plane { center, size, .. } => {
            let r = size[0].max(size[1]);
            (*center - r, *center + r)
        }
    };
    let mut reach: f64 = 0.0;
    for k in 0..8 {
        let corner = DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        reach = reach.max(object.transform.point(corner).abs().max_element());
    }
    reach
}

fn transform(ctx: &Ctx, i: usize, o: &ObjectDef) -> Result<Transform> {
    let p = |k: &str| at("object", i, k);
    let t = o.translate.unwrap_or([0.0; 3]);
    finite(ctx, &p("translate"), &t)?;
    let r = o.rotate.unwrap_or([0.0; 3]);
    finite(ctx, &p("rotate"), &r)?;
    let s = match o.scale {
        None => [1.0; 3],
        Some(ScaleDef::Uniform(s)) => [s; 3],
        Some(ScaleDef::PerAxis(s)) => s,
    };
    finite(ctx, &p("scale"), &s)?;
    if s.contains(&0.0) {
        return Err(ctx.err(&p("scale"), "must not be zero on any axis"));
    }
    Ok(Transform::new(t.into(), r.into(), s.into()))
}

fn tessellation(ctx: &Ctx, i: usize, t: Option<TessellationDef>) -> Result<Tessellation> {
    let p = |k: &str| vec![key("object"), Step::Index(i), key("tessellation"), key(k)];
    let Some(t) = t else {
        return Ok(Tessellation::DEFAULT);
    };
    match t.kind {
        TessellationKind::Uv => {
            if t.subdivisions.is_some() {
                return Err(ctx.err(
                    &p("subdivisions"),
                    "is a key of an ico tessellation, not uv",
                ));
            }
            let stacks = t.stacks.unwrap_or(32);
            let slices = t.slices.unwrap_or(64);
            if !(2..=4096).contains(&stacks) {
                return Err(ctx.err(&p("stacks"), "must be in 2..=4096"));
            }
            if !(3..=8192).contains(&slices) {
                return Err(ctx.err(&p("slices"), "must be in 3..=8192"));
            }
            Ok(Tessellation::Uv { stacks, slices })
        }
        TessellationKind::Ico => {
            if t.stacks.is_some() || t.slices.is_some() {
                let k = if t.stacks.is_some() {
                    "stacks"
                } else {
                    "slices"
                };
                return Err(ctx.err(&p(k), "is a key of a uv tessellation, not ico"));
            }
            let subdivisions = t.subdivisions.unwrap_or(3);
            if subdivisions > 9 {
                return Err(ctx.err(
                    &p("subdivisions"),
                    "must be at most 9 (5 million triangles)",
                ));
            }
            Ok(Tessellation::Ico { subdivisions })
        }
    }
}
