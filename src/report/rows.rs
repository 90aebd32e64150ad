//! The report's records: the errors of an image, the tessellation levels,
//! one row per mode and level, the reference's rows, the series of the
//! plots and the [`Report`] itself, as `report.json` holds them.

use serde::Serialize;

use crate::error::Result;
use crate::film::{Film, Repairs};
use crate::oracle::{self, Metrics};
use crate::scene::Scene;

use super::sweep::Timing;
use super::{Config, GpuNote};

/// Errors of an image against a reference.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Errors {
    /// Root-mean-square error over every channel of every pixel.
    pub rmse: f64,
    /// Mean absolute error.
    pub mae: f64,
    /// Largest channel difference.
    pub max_abs: f64,
    /// Peak SNR in dB (peak 1); `None` when the images are identical.
    pub psnr: Option<f64>,
    /// Mean LDR-FLIP.
    pub flip_mean: f64,
    /// Pixels with a channel difference over 1e-3.
    pub over_1e3: u64,
}

impl From<&Metrics> for Errors {
    fn from(m: &Metrics) -> Errors {
        Errors {
            rmse: m.rmse,
            mae: m.mae,
            max_abs: m.max_abs,
            psnr: m.psnr.is_finite().then_some(m.psnr),
            flip_mean: m.flip_mean,
            over_1e3: m.over_fail,
        }
    }
}

/// Measures `image` against `reference` over every pixel.
pub fn errors(reference: &Film, image: &Film) -> Result<Errors> {
    let thresholds = oracle::Thresholds {
        idiff: Some(oracle::IdiffThresholds {
            fail: 1e-3,
            ..oracle::IdiffThresholds::default()
        }),
        limits: Vec::new(),
    };
    let m = oracle::compare(
        reference,
        image,
        &oracle::Options::with_thresholds(thresholds),
    )?;
    Ok(Errors::from(&m))
}

/// One level: a tessellation of the analytic shapes and, in a scene with
/// OBJ meshes, a level of detail of each mesh.
#[derive(Clone, Debug, Serialize)]
pub struct Level {
    /// uv stacks of every sphere (slices are twice that).
    pub stacks: u32,
    /// Quads per side of every plane's grid.
    pub plane_grid: u32,
    /// Triangles of the scene's spheres.
    pub sphere_triangles: u64,
    /// Fraction of each OBJ mesh's triangles kept (`None`: no mesh).
    pub lod_ratio: Option<f64>,
    /// Triangles of the scene's OBJ meshes at this level.
    pub mesh_triangles: u64,
    /// True when the simplifier stopped short of a mesh's target
    /// ([`super::lod::Level::stalled`]).
    pub lod_stalled: bool,
    /// All triangles drawn.
    pub triangles: u64,
}

impl Level {
    /// `uv 16x32`, `meshes 25% (918 triangles)`, or both.
    pub fn label(&self) -> String {
        let uv = format!("uv {}x{}", self.stacks, 2 * self.stacks);
        match self.lod_ratio {
            None => uv,
            Some(r) => {
                let stalled = if self.lod_stalled { ", stalled" } else { "" };
                let meshes = format!(
                    "meshes {}% ({} triangles{stalled})",
                    fmt_percent(r),
                    self.mesh_triangles
                );
                if self.triangles > self.mesh_triangles {
                    format!("{uv}; {meshes}")
                } else {
                    meshes
                }
            }
        }
    }
}

/// A percentage with as many digits as it needs (`50`, `12.5`, `0.78`).
fn fmt_percent(r: f64) -> String {
    let p = 100.0 * r;
    if (p - p.round()).abs() < 1e-9 {
        format!("{}", p.round())
    } else {
        format!("{:.3}", p).trim_end_matches('0').to_string()
    }
}

/// How the mesh levels were made, for the report's record.
#[derive(Clone, Debug, Serialize)]
pub struct LodInfo {
    /// The simplifier and its settings.
    pub simplifier: String,
    /// The fractions of each mesh's triangles, coarsest first.
    pub ratios: Vec<f64>,
    /// The fewest triangles a level keeps.
    pub floor: usize,
    /// Per mesh object: its index in the scene and its real triangle count
    /// per ratio.
    pub meshes: Vec<(usize, Vec<usize>)>,
    /// Wall time of all simplifications, seconds.
    pub simplify_s: f64,
}

/// One renderer at one tessellation level.
#[derive(Clone, Debug, Serialize)]
pub struct ModeRow {
    /// `flat`, `gouraud`, `phong` or `raycast_mesh`.
    pub renderer: String,
    /// Index into [`Report::levels`].
    pub level: usize,
    /// uv stacks of the level.
    pub stacks: u32,
    /// Fraction of each OBJ mesh's triangles at the level (`None`: no mesh).
    pub lod_ratio: Option<f64>,
    /// Triangles of the spheres.
    pub sphere_triangles: u64,
    /// All triangles.
    pub triangles: u64,
    /// Render time.
    pub time: Timing,
    /// Against the analytic reference, no shadows.
    pub vs_analytic: Errors,
    /// Against the ray cast of the same mesh (`None` for the ray cast).
    pub vs_mesh: Option<Errors>,
    /// The image (PNG), relative to the report folder.
    pub image: String,
    /// Heatmap against the analytic reference.
    pub heatmap_analytic: String,
    /// Heatmap against the mesh ray cast.
    pub heatmap_mesh: Option<String>,
}

/// The reference's own rows.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceRows {
    /// Samples per area light in the reference renders (`None`: the
    /// scene's own; only area lights have a count).
    pub light_samples: Option<u32>,
    /// The analytic ray cast without shadows (reference a).
    pub no_shadows: Timing,
    /// The analytic ray cast with the scene's shadows.
    pub shadows: Timing,
    /// The reference with shadows against the one without.
    pub shadows_left_out: Errors,
    /// The f32 evaluation of the reference (with shadows).
    pub f32_time: Timing,
    /// f32 against f64, both with shadows.
    pub f32_vs_f64: Errors,
}

/// One point of a convergence series.
#[derive(Clone, Debug, Serialize)]
pub struct SeriesPoint {
    /// Samples (per pixel, or per area light).
    pub samples: u32,
    /// Render time.
    pub time: Timing,
    /// Against the series' reference.
    pub errors: Errors,
    /// The image (PNG).
    pub image: String,
}

/// A convergence series.
#[derive(Clone, Debug, Serialize)]
pub struct Series {
    /// `spp` or `light_samples`.
    pub name: String,
    /// What varies, in words.
    pub description: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Samples of the reference.
    pub reference_samples: u32,
    /// Its render time (one run).
    pub reference_time: Timing,
    /// The points, samples increasing.
    pub points: Vec<SeriesPoint>,
    /// Least-squares slope of ln RMSE against ln samples.
    pub slope: f64,
}

/// The scene reported on.
#[derive(Clone, Debug, Serialize)]
pub struct SceneInfo {
    /// Its name (the output folder's).
    pub name: String,
    /// Its file (`reference/report_default.toml` for the built-in one).
    pub file: String,
    /// Its copy in the report folder, if the text could be read.
    pub copy: Option<String>,
    /// SHA-256 of its text.
    pub sha256: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The specular model.
    pub model: String,
    /// Number of lights.
    pub lights: usize,
    /// Number of objects.
    pub objects: usize,
}

/// Everything a report measured.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// phongref's version.
    pub version: String,
    /// The scene.
    pub scene: SceneInfo,
    /// Worker threads every render ran on.
    pub threads: usize,
    /// `release` or `debug`.
    pub build: String,
    /// The sweep.
    pub config: Config,
    /// How times are taken, in words.
    pub timing: String,
    /// The levels (tessellation, and mesh levels of detail).
    pub levels: Vec<Level>,
    /// How the mesh levels were made (`None`: the scene has no OBJ mesh).
    pub lod: Option<LodInfo>,
    /// Each renderer at each level: flat, gouraud, phong, then wgpu_flat,
    /// wgpu_gouraud, wgpu_phong when there is a GPU, then the mesh ray
    /// cast, level by level.
    pub modes: Vec<ModeRow>,
    /// The GPU of the wgpu rows, or why there are none.
    pub gpu: GpuNote,
    /// The reference's rows.
    pub reference: ReferenceRows,
    /// Samples-per-pixel series.
    pub spp: Series,
    /// Area-light-samples series.
    pub light_samples: Series,
    /// What the values of every image in the report needed (NaN, overflow),
    /// summed over the images.
    pub repairs: Repairs,
    /// Files written, relative to the report folder.
    pub files: Vec<String>,
    /// Wall time of the whole report, seconds.
    pub total_s: f64,
}

impl Report {
    /// The row of `renderer` at level `level`.
    pub fn row(&self, renderer: &str, level: usize) -> Option<&ModeRow> {
        self.modes
            .iter()
            .find(|r| r.renderer == renderer && r.level == level)
    }
}

impl SceneInfo {
    pub(super) fn of(scene: &Scene, name: &str, copy: Option<String>) -> SceneInfo {
        SceneInfo {
            name: name.to_string(),
            file: scene.file.display().to_string(),
            copy,
            sha256: scene.sha256.clone(),
            width: scene.camera.width,
            height: scene.camera.height,
            model: format!("{:?}", scene.render.model).to_lowercase(),
            lights: scene.lights.len(),
            objects: scene.objects.len(),
        }
    }
}
