//! The scene file schema: exactly the keys of docs/scene-format.md, as serde
//! types. Unknown keys are rejected here; values are checked in
//! `scene/validate.rs`.
//!
//! Lights and objects are flat records (every key optional) rather than
//! tagged enums, so that the parser can name an unknown key and its line;
//! which keys each `kind` or `shape` takes is checked afterwards.

use serde::Deserialize;

/// A whole scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// `[camera]`, required.
    pub camera: CameraDef,
    /// `[render]`.
    #[serde(default)]
    pub render: RenderDef,
    /// `[[light]]`.
    #[serde(default)]
    pub light: Vec<LightDef>,
    /// `[[material]]`.
    #[serde(default)]
    pub material: Vec<MaterialDef>,
    /// `[[object]]`.
    #[serde(default)]
    pub object: Vec<ObjectDef>,
}

/// `[camera]`: every key required.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct CameraDef {
    pub eye: [f64; 3],
    pub look_at: [f64; 3],
    pub up: [f64; 3],
    pub fov_y: f64,
    pub width: u32,
    pub height: u32,
    pub near: f64,
    pub far: f64,
}

/// `[render]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(missing_docs)]
pub struct RenderDef {
    pub model: crate::lighting::Model,
    pub shadows: bool,
    pub samples_per_pixel: u32,
    pub two_sided: bool,
    pub ambient: [f64; 3],
    pub background: [f64; 3],
    /// phongref's addition: the opt-in shadow-terminator method.
    pub terminator: crate::scene::Terminator,
}

impl Default for RenderDef {
    fn default() -> Self {
        RenderDef {
            model: crate::lighting::Model::Blinn,
            shadows: true,
            samples_per_pixel: 1,
            two_sided: true,
            ambient: [0.0; 3],
            background: [0.0; 3],
            terminator: crate::scene::Terminator::None,
        }
    }
}

/// The `kind` of a light.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
#[allow(missing_docs)]
pub enum LightKind {
    Point,
    Directional,
    Spot,
    Rect,
    Disk,
    Sphere,
}

/// `[[light]]`: the union of every kind's keys.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct LightDef {
    pub kind: LightKind,
    pub color: Option<[f64; 3]>,
    pub position: Option<[f64; 3]>,
    pub direction: Option<[f64; 3]>,
    pub attenuation: Option<[f64; 3]>,
    pub cutoff: Option<f64>,
    pub exponent: Option<f64>,
    pub corner: Option<[f64; 3]>,
    pub edge_u: Option<[f64; 3]>,
    pub edge_v: Option<[f64; 3]>,
    pub center: Option<[f64; 3]>,
    pub normal: Option<[f64; 3]>,
    pub radius: Option<f64>,
    pub samples: Option<u32>,
}

/// `[[material]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct MaterialDef {
    pub name: String,
    #[serde(default)]
    pub ka: [f64; 3],
    #[serde(default)]
    pub kd: [f64; 3],
    #[serde(default)]
    pub ks: [f64; 3],
    #[serde(default)]
    pub shininess: f64,
    #[serde(default)]
    pub emission: [f64; 3],
}

/// The analytic `shape` of an object.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
#[allow(missing_docs)]
pub enum ShapeKind {
    Sphere,
    Plane,
}

/// `scale`: one number or one per axis.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(untagged)]
#[allow(missing_docs)]
pub enum ScaleDef {
    Uniform(f64),
    PerAxis([f64; 3]),
}

/// The `kind` of a sphere tessellation.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
#[allow(missing_docs)]
pub enum TessellationKind {
    Uv,
    Ico,
}

/// `tessellation = { kind = "uv", stacks, slices }` or `{ kind = "ico", subdivisions }`.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct TessellationDef {
    pub kind: TessellationKind,
    pub stacks: Option<u32>,
    pub slices: Option<u32>,
    pub subdivisions: Option<u32>,
}

/// `[[object]]`: a mesh or an analytic shape, with its transform.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ObjectDef {
    pub mesh: Option<String>,
    pub shape: Option<ShapeKind>,
    pub material: Option<String>,
    pub smooth: Option<bool>,
    pub translate: Option<[f64; 3]>,
    pub rotate: Option<[f64; 3]>,
    pub scale: Option<ScaleDef>,
    pub center: Option<[f64; 3]>,
    pub radius: Option<f64>,
    pub normal: Option<[f64; 3]>,
    pub size: Option<[f64; 2]>,
    pub tessellation: Option<TessellationDef>,
}
