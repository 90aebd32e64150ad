//! `phongref report`: what each shading mode buys for its run time.
//!
//! [`run`] sweeps a scene and writes the report folder:
//!
//! - every rasterizer mode (flat, gouraud, phong) at each tessellation
//!   level of [`Config::levels`] (spheres as uv spheres, planes as grids;
//!   [`sweep::tessellated`]), and the ray cast of each same mesh;
//! - errors of each against (a) the analytic reference, the exact ray cast
//!   at the pixel centres the rasterizer samples, and (b) the ray cast of
//!   the same mesh, both without shadows (the rasterizer has none): (b)
//!   isolates interpolation error, (a) adds tessellation error;
//! - the error of leaving shadows out and the f32-against-f64 error of the
//!   reference itself, each as its own row;
//! - convergence: error against run time for samples per pixel and for
//!   area-light samples, each against a high-sample reference, with the
//!   fitted slope of log error against log samples.
//!
//! Every render is timed as the median of several runs after a warm-up
//! (the sweep's meter). The folder gets `report.md`, `report.json`,
//! `report.csv`, the plots `error_vs_time.{svg,png}` and
//! `convergence.{svg,png}`, the images and heatmaps, and `index.html`.

mod glyphs;
mod gpu;
pub use gpu::GpuNote;
mod html;
pub mod lod;
pub use html::summary_text;
mod plot;
mod stages;
pub mod sweep;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::cancel::Cancel;
use crate::error::{Error, Result};
use crate::film::{Film, Repairs};
use crate::geometry::Geometry;
use crate::oracle::{self, Mask, Metrics};
use crate::pipeline::{exr_attributes, Prepared};
use crate::raycast::RenderOptions;
use crate::scene::Scene;

use stages::Stages;
use sweep::{Meter, Timing};

/// The built-in default scene (`reference/report_default.toml`).
pub const DEFAULT_SCENE: &str = include_str!("../../reference/report_default.toml");

/// The name the built-in scene is reported under.
pub const DEFAULT_NAME: &str = "report_default";

/// The heatmaps of the shading modes all share this scale: black is 0,
/// pale yellow this error or more.
pub const MODE_HEATMAP_MAX: f64 = 0.1;

/// Parses the built-in default scene.
pub fn default_scene() -> Result<Scene> {
    Scene::from_source(
        Path::new(concat!("reference/", "report_default.toml")),
        DEFAULT_SCENE,
    )
}

/// What to sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    /// Trimmed sweeps (`--quick`, for tests and CI).
    pub quick: bool,
    /// Tessellation levels: uv stacks per level (slices are twice that).
    pub levels: Vec<u32>,
    /// Timed runs after the warm-up, at most.
    pub max_runs: u32,
    /// Samples per pixel of the spp series.
    pub spp_series: Vec<u32>,
    /// Samples per pixel of its reference.
    pub spp_reference: u32,
    /// Samples per area light of the light-sample series.
    pub light_series: Vec<u32>,
    /// Samples per area light of its reference.
    pub light_reference: u32,
    /// The fewest quads per side of a plane's grid.
    pub min_plane_grid: u32,
    /// Pixels of the convergence images (the camera's image scaled down).
    pub convergence_pixels: u32,
    /// Samples per area light of the analytic reference, for scenes that
    /// have area lights (the rasterizer uses the scene's own count).
    pub area_reference_samples: u32,
    /// Fractions of each OBJ mesh's triangles the mesh levels keep
    /// (`None`: halvings down to [`Config::lod_floor`]).
    pub lod_ratios: Option<Vec<f64>>,
    /// The fewest triangles a mesh level keeps (unless the mesh has fewer).
    pub lod_floor: usize,
    /// Draw every mode on the GPU too (wgpu), when an adapter is present.
    pub gpu: bool,
    /// Stops the report soon after it is set ([`run`] then returns
    /// [`crate::Error::Cancelled`]; files already written stay).
    #[serde(skip)]
    pub cancel: Cancel,
}

impl Config {
    /// The full sweep, or the trimmed one with `quick`.
    pub fn new(quick: bool) -> Config {
        if quick {
            Config {
                quick,
                levels: vec![4, 12, 40],
                max_runs: 2,
                min_plane_grid: 8,
                spp_series: vec![1, 4, 16],
                spp_reference: 256,
                light_series: vec![1, 4, 16, 64],
                light_reference: 1024,
                convergence_pixels: 2048,
                area_reference_samples: 256,
                lod_ratios: None,
                lod_floor: lod::DEFAULT_FLOOR,
                gpu: true,
                cancel: Cancel::new(),
            }
        } else {
            Config {
                quick,
                levels: vec![4, 8, 16, 32, 64, 96, 128],
                max_runs: 5,
                min_plane_grid: 8,
                spp_series: vec![1, 4, 16, 64, 256],
                spp_reference: 1024,
                light_series: vec![1, 4, 16, 64, 256, 1024],
                light_reference: 4096,
                convergence_pixels: 8192,
                area_reference_samples: 1024,
                lod_ratios: None,
                lod_floor: lod::DEFAULT_FLOOR,
                gpu: true,
                cancel: Cancel::new(),
            }
        }
    }
}

impl Config {
    /// Planes are drawn as grids of this many quads per side at level
    /// `stacks`: `stacks`, and at least [`Config::min_plane_grid`].
    pub fn plane_grid(&self, stacks: u32) -> u32 {
        stacks.max(self.min_plane_grid).max(1)
    }
}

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
    /// ([`lod::Level::stalled`]).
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

/// The plan of the scene's own render (its shadows and samples), as
/// `--explain` shows it before the sweeps.
pub fn reference_plan(scene: &Scene) -> crate::plan::Plan {
    let geometry = Geometry::build(scene, false);
    crate::raycast::plan_for(scene, &geometry, &RenderOptions::default())
}

/// The default output folder: `out/report/<name>`.
pub fn default_dir(name: &str) -> PathBuf {
    Path::new("out").join("report").join(name)
}

/// Writes files into the report folder and remembers them.
struct Files {
    dir: PathBuf,
    written: Vec<String>,
    scene: Scene,
    /// The report's token: no file is written once it is set.
    cancel: Cancel,
}

impl Files {
    /// The path of `rel` in the folder, remembered; refused if it is one
    /// of the scene's inputs (the scene file or a mesh), or if the report
    /// was cancelled.
    fn path(&mut self, rel: &str) -> Result<PathBuf> {
        self.cancel.check()?;
        let path = self.dir.join(rel);
        crate::film::not_an_input(&path, self.scene.input_files())?;
        self.written.push(rel.to_string());
        Ok(path)
    }
    fn png(&mut self, rel: &str, film: &Film) -> Result<String> {
        film.write_png(&self.path(rel)?, false)?;
        Ok(rel.to_string())
    }
    fn exr(&mut self, rel: &str, film: &Film, options: &str) -> Result<String> {
        let attributes = exr_attributes(&self.scene, options);
        film.write_exr(&self.path(rel)?, &attributes)?;
        Ok(rel.to_string())
    }
    fn heatmap(
        &mut self,
        rel: &str,
        reference: &Film,
        image: &Film,
        max: Option<f64>,
    ) -> Result<String> {
        oracle::write_heatmap(&self.path(rel)?, reference, image, &Mask::All, max)?;
        Ok(rel.to_string())
    }
    fn text(&mut self, rel: &str, text: &str) -> Result<()> {
        let path = self.path(rel)?;
        crate::film::write_atomic(&path, |f| {
            use std::io::Write;
            f.write_all(text.as_bytes())
        })
    }
}

/// The work units [`run`] reports in all, for a progress bar.
pub fn planned_work(scene: &Scene, config: &Config) -> u64 {
    let meter = Meter {
        progress: &|_| {},
        max_runs: config.max_runs,
    };
    let area = reference_light_samples(scene, config);
    let mut total = 0;
    // The analytic references: no shadows, shadows, f32.
    total += 3 * meter.planned(sweep::raycast_cost(scene, 1, area));
    for planned in sweep::level_plan(scene, config) {
        let stacks = planned.stacks;
        let level = sweep::tessellated(scene, stacks, config.plane_grid(stacks));
        total += meter.planned(sweep::raycast_cost(&level, 1, area));
        // The CPU modes, then the GPU's (counted done with or without one).
        total += 6 * meter.planned(sweep::raster_cost(&level));
    }
    let small = sweep::resized(scene, config.convergence_pixels);
    total += sweep::raycast_cost(&small, config.spp_reference, area);
    for &n in &config.spp_series {
        total += meter.planned(sweep::raycast_cost(&small, n, area));
    }
    let (lit, _) = sweep::with_area_light(&small);
    total += sweep::raycast_cost(&lit, 1, Some(config.light_reference));
    for &n in &config.light_series {
        total += meter.planned(sweep::raycast_cost(&lit, 1, Some(n)));
    }
    total
}

/// Area-light samples of the analytic references: the config's count when
/// the scene has area lights.
fn reference_light_samples(scene: &Scene, config: &Config) -> Option<u32> {
    scene
        .lights
        .iter()
        .any(|l| l.is_area())
        .then_some(config.area_reference_samples)
}

/// Ray-casts `prepared` with `options`, reporting progress in work units;
/// also gives what the image's values needed.
fn raycast(
    prepared: &Prepared,
    options: &RenderOptions,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &Cancel,
) -> (Film, Repairs) {
    let spp = options
        .samples_per_pixel
        .unwrap_or(prepared.scene.render.samples_per_pixel);
    let per_pixel =
        u64::from(spp) * (1 + sweep::light_work(&prepared.scene, options.light_samples));
    // Unfinished when cancelled: the next file written refuses then.
    let (film, stats) = prepared.render_until(options, &|n| progress(n * per_pixel), cancel);
    (film, stats.repairs)
}

/// Runs the report on `scene` (named `name`) and writes it into `dir`.
/// Renders run on the current rayon pool; `progress` gets work units, in
/// all [`planned_work`]. Refused with [`Error::Memory`] before anything is
/// built if its estimated peak memory ([`crate::budget::Estimate::report`])
/// exceeds what the process may have.
pub fn run(
    scene: &Scene,
    name: &str,
    config: &Config,
    dir: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Report> {
    let start = Instant::now();
    if config.levels.is_empty() || config.levels.iter().any(|&s| s < 2) {
        return Err(Error::Usage(
            "tessellation levels need at least 2 stacks".into(),
        ));
    }
    if let Some(r) = &config.lod_ratios {
        if r.is_empty() || r.iter().any(|&x| !(x > 0.0 && x <= 1.0)) {
            return Err(Error::Usage(
                "mesh level ratios must be fractions in (0, 1]".into(),
            ));
        }
    }
    crate::budget::Estimate::report(scene, config).check()?;
    let mut stage = Stages {
        scene,
        config,
        area: reference_light_samples(scene, config),
        meter: Meter {
            progress,
            max_runs: config.max_runs,
        },
        files: Files {
            dir: dir.to_path_buf(),
            written: Vec::new(),
            scene: scene.clone(),
            cancel: config.cancel.clone(),
        },
        repairs: Repairs::default(),
        gpu: gpu::GpuRows::open(config.gpu),
    };
    let scene_copy = stage.copy_scene(name)?;
    let (reference, reference_rows) = stage.references()?;
    let (levels, modes, lod) = stage.levels(&reference)?;
    drop(reference);
    let (spp, light_samples) = stage.convergence()?;
    let mut report = Report {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scene: SceneInfo::of(scene, name, scene_copy),
        threads: rayon::current_num_threads(),
        build: if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        }
        .to_string(),
        config: config.clone(),
        timing: timing_text(config),
        levels,
        lod,
        modes,
        gpu: stage.gpu.note.clone(),
        reference: reference_rows,
        spp,
        light_samples,
        repairs: stage.repairs,
        files: Vec::new(),
        total_s: 0.0,
    };
    write_outputs(&mut report, &mut stage.files, start)?;
    Ok(report)
}

/// How times are taken, in words, for the report.
fn timing_text(config: &Config) -> String {
    format!(
        "wall time of the render alone (BVH build and rasterizer set-up excluded), \
         median of {} timed runs after one warm-up run when the warm-up took under \
         10 ms, {} under 0.1 s, else {}; on {} threads",
        3 * config.max_runs,
        config.max_runs,
        config.max_runs.min(3),
        rayon::current_num_threads()
    )
}

/// The plots, then the text outputs, each listing every file written
/// (themselves included).
fn write_outputs(report: &mut Report, files: &mut Files, start: Instant) -> Result<()> {
    plot::write_all(report, files)?;
    for rel in ["report.md", "report.csv", "report.json", "index.html"] {
        files.written.push(rel.to_string());
    }
    report.files = files.written.clone();
    report.total_s = start.elapsed().as_secs_f64();
    files.written.clear();
    files.text("report.md", &html::markdown(report))?;
    files.text("report.csv", &html::csv(report))?;
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| Error::Internal(format!("cannot encode the report: {e}")))?;
    files.text("report.json", &(json + "\n"))?;
    files.text("index.html", &html::page(report))
}

impl SceneInfo {
    fn of(scene: &Scene, name: &str, copy: Option<String>) -> SceneInfo {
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
