//! Scenes: the file format of docs/scene-format.md, parsed, validated and
//! resolved into plain typed values that everything after can trust.
//!
//! [`Scene::load`] reads a `.toml` (or `.json`) file, rejects unknown keys
//! and out-of-range values with the file, line and key, loads the OBJ meshes
//! it names and resolves materials.

pub(crate) mod locate;
mod obj;
pub(crate) mod schema;
pub mod shapes;
mod validate;

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use sha2::{Digest, Sha256};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::light::Light;
use crate::lighting::{Material, Model};
use crate::real::V3;

pub(crate) use obj::load_mesh;
pub use obj::{area_weighted_normals, TriMesh, NO_MATERIAL};
pub use validate::{MAX_COORDINATE, MAX_PIXELS};

/// Where shadow rays of smooth-shaded triangles start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Terminator {
    /// At the hit point (the contract's plain shadow ray).
    #[default]
    None,
    /// At the hit point lifted onto the smooth surface the vertex normals
    /// imply (Hanika, "Hacking the Shadow Terminator", Ray Tracing Gems II,
    /// ch. 4): removes the faceted shadow band near the terminator of coarse
    /// smooth-shaded meshes.
    Hanika,
}

/// The `[render]` settings, defaults applied.
#[derive(Clone, Debug, PartialEq)]
pub struct Render {
    /// The specular model.
    pub model: Model,
    /// Trace shadow rays (ray caster only).
    pub shadows: bool,
    /// Samples per pixel: 1, or k*k for a k x k stratified grid.
    pub samples_per_pixel: u32,
    /// Shade back faces with the negated shading normal.
    pub two_sided: bool,
    /// The scene's ambient light `I_a`.
    pub ambient: V3<f64>,
    /// The colour of pixels that hit nothing.
    pub background: V3<f64>,
    /// The shadow-terminator method (`render.terminator`, default none).
    pub terminator: Terminator,
}

/// How an analytic sphere is turned into triangles for the rasterizer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tessellation {
    /// Latitude-longitude grid: `stacks` bands, `slices` segments.
    Uv {
        /// Bands from pole to pole (>= 2).
        stacks: u32,
        /// Segments around the axis (>= 3).
        slices: u32,
    },
    /// Subdivided icosahedron.
    Ico {
        /// Subdivision levels (0 = the icosahedron).
        subdivisions: u32,
    },
}

impl Tessellation {
    /// The tessellation used when an object names none: uv, 32 x 64.
    pub const DEFAULT: Tessellation = Tessellation::Uv {
        stacks: 32,
        slices: 64,
    };
}

/// An object's shape, in object space.
#[derive(Clone, Debug)]
pub enum Shape {
    /// A triangle mesh from an OBJ file.
    Mesh(TriMesh),
    /// An analytic sphere (exact in the ray caster).
    Sphere {
        /// Centre.
        center: DVec3,
        /// Radius (> 0).
        radius: f64,
        /// How the rasterizer tessellates it.
        tessellation: Tessellation,
    },
    /// A finite rectangle.
    Plane {
        /// Centre.
        center: DVec3,
        /// Unit normal (front side).
        normal: DVec3,
        /// Width and height along the plane's u and v axes.
        size: [f64; 2],
    },
}

/// Object-to-world transform: `p -> T + Rz Ry Rx S p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// The linear part `R S`.
    pub linear: DMat3,
    /// The translation `T`.
    pub translate: DVec3,
    /// The normal matrix, the inverse transpose of `R S`.
    pub normal: DMat3,
}

impl Transform {
    /// Builds the transform from translation, rotation in degrees about X,
    /// Y, Z (applied in that order) and per-axis scale (non-zero).
    pub fn new(translate: DVec3, rotate_deg: DVec3, scale: DVec3) -> Self {
        let r = DMat3::from_rotation_z(rotate_deg.z.to_radians())
            * DMat3::from_rotation_y(rotate_deg.y.to_radians())
            * DMat3::from_rotation_x(rotate_deg.x.to_radians());
        let linear = r * DMat3::from_diagonal(scale);
        // (R S)^-T = R S^-1 for a rotation R: exact, no general inverse.
        let normal = r * DMat3::from_diagonal(scale.recip());
        Transform {
            linear,
            translate,
            normal,
        }
    }
    /// The identity.
    pub fn identity() -> Self {
        Self::new(DVec3::ZERO, DVec3::ZERO, DVec3::ONE)
    }
    /// Transforms a point.
    pub fn point(&self, p: DVec3) -> DVec3 {
        self.translate + self.linear * p
    }
    /// Transforms a normal (not normalised).
    pub fn normal(&self, n: DVec3) -> DVec3 {
        self.normal * n
    }
}

/// One `[[object]]`.
#[derive(Clone, Debug)]
pub struct Object {
    /// The geometry, in object space.
    pub shape: Shape,
    /// Object to world.
    pub transform: Transform,
    /// Interpolated vertex normals (`true`) or face normals.
    pub smooth: bool,
    /// The material index for every face, or `None` to use the mesh's own.
    pub material: Option<u32>,
}

/// A validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The scene file it came from.
    pub file: PathBuf,
    /// SHA-256 of the scene file's bytes, hex.
    pub sha256: String,
    /// The camera.
    pub camera: Camera,
    /// Render settings.
    pub render: Render,
    /// All lights, in file order.
    pub lights: Vec<Light<f64>>,
    /// All materials: the `[[material]]` table in order, then each mesh's
    /// MTL materials, then (last) the OpenGL default.
    pub materials: Vec<Material<f64>>,
    /// Names of `materials`, same order.
    pub material_names: Vec<String>,
    /// All objects, in file order.
    pub objects: Vec<Object>,
    /// Every file the scene reads besides itself (its OBJ meshes).
    pub mesh_files: Vec<PathBuf>,
    /// Every MTL file its meshes name (`mtllib`), in the order read; one
    /// that is missing is listed too (its faces get the default material,
    /// and creating it would change the render).
    pub material_files: Vec<PathBuf>,
}

/// The bytes of `path` if it is a regular file (or a link to one): a
/// device or a pipe named as a scene or mesh (`/dev/zero`) would otherwise
/// be read forever.
pub(crate) fn read_regular(path: &Path) -> std::io::Result<Vec<u8>> {
    if !std::fs::metadata(path)?.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    std::fs::read(path)
}

impl Scene {
    /// Reads, parses and validates a scene file (`.toml` or `.json`), with
    /// the meshes it names.
    pub fn load(file: &Path) -> Result<Scene> {
        let bytes = read_regular(file).map_err(|e| Error::io(file, e))?;
        let src = String::from_utf8(bytes)
            .map_err(|_| Error::in_file(file, "the scene file is not valid UTF-8"))?;
        Self::from_source(file, &src)
    }

    /// Parses and validates scene text as if read from `file` (whose
    /// extension picks TOML or JSON and whose folder anchors mesh paths).
    pub fn from_source(file: &Path, src: &str) -> Result<Scene> {
        let is_json = file
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let def = if is_json {
            parse_json(file, src)?
        } else {
            parse_toml(file, src)?
        };
        let mut scene = validate::resolve(file, src, is_json, def)?;
        scene.sha256 = hex(&Sha256::digest(src.as_bytes()));
        Ok(scene)
    }

    /// How many of the values an f32 evaluation takes from the scene (light
    /// colours, attenuations and spot exponents, material coefficients and
    /// shininess, the ambient light) lie beyond f32's range: each is held at
    /// `f32::MAX` there ([`crate::real::Real::saturating`]), and counted
    /// with the image's saturated values.
    pub(crate) fn values_beyond_f32(&self) -> u64 {
        let mut values: Vec<f64> = self.render.ambient.to_f64().to_vec();
        for l in &self.lights {
            values.extend(l.color.to_f64());
            values.extend(l.attenuation.k);
            values.extend(l.cone.map(|c| c.exponent));
        }
        for m in &self.materials {
            for c in [m.ka, m.kd, m.ks, m.emission] {
                values.extend(c.to_f64());
            }
            values.push(m.shininess);
        }
        values
            .iter()
            .filter(|v| v.abs() > f64::from(f32::MAX))
            .count() as u64
    }

    /// The scene file, every mesh it reads and every MTL file those name:
    /// what an output must not overwrite, and what a corpus manifest
    /// hashes.
    pub fn input_files(&self) -> impl Iterator<Item = &Path> {
        std::iter::once(self.file.as_path())
            .chain(self.mesh_files.iter().map(PathBuf::as_path))
            .chain(self.material_files.iter().map(PathBuf::as_path))
    }

    /// The index of the OpenGL default material (always present, last).
    pub fn default_material(&self) -> u32 {
        (self.materials.len() - 1) as u32
    }
}

/// Lower-case hexadecimal, two digits a byte (how SHA-256 digests are
/// written).
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn parse_toml(file: &Path, src: &str) -> Result<schema::SceneFile> {
    toml::from_str(src).map_err(|e| {
        let line = e.span().map(|s| locate::line_of(src, s.start));
        let message = e.message().trim().to_string();
        match line {
            Some(line) => Error::at_line(file, line, message),
            None => Error::in_file(file, message),
        }
    })
}

fn parse_json(file: &Path, src: &str) -> Result<schema::SceneFile> {
    serde_json::from_str(src).map_err(|e| {
        let message = e.to_string();
        // serde_json appends " at line L column C"; keep the message clean.
        let message = match message.rfind(" at line ") {
            Some(i) => message[..i].to_string(),
            None => message,
        };
        Error::at_line(file, e.line().max(1), message)
    })
}
