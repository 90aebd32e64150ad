//! The command line's flags, parsed by clap: nothing here runs a command.
//!
//! Each command's arguments are one struct; the options shared by the
//! commands that write images are [`OutputArgs`].

use std::ffi::OsString;
use std::num::NonZeroUsize;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// `phongref`: its subcommands.
#[derive(Parser)]
#[command(
    name = "phongref",
    version,
    about = "Reference ray caster for the Phong and Blinn-Phong models"
)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// Ray-cast a scene into a float EXR (the reference) and a PNG.
    Render(RenderArgs),
    /// Measure how far an image is from a reference (idiff-compatible
    /// thresholds; exit 0 PASS/WARNING, 1 FAILURE, 2 bad input).
    Compare(CompareArgs),
    /// Print the resolved scene: matrices, lights, materials, objects.
    Scene(SceneArgs),
    /// Rasterize a scene in a shading mode (flat, gouraud, phong).
    Raster(RasterArgs),
    /// Sweep shading modes and tessellations against the reference: error
    /// against run time, tables, plots, images and an HTML page.
    Report(ReportArgs),
    /// Benchmark BVH traversal on a mesh (the workloads of docs/bvh-bench.md).
    BvhBench(BenchArgs),
    /// Write a shading mode's vertex and fragment shaders (WGSL, or GLSL
    /// 430 core), the lighting equation included (docs/gpu.md).
    Shader(ShaderArgs),
    /// Work with the manifests of corpus renders (docs/corpus.md).
    Manifest(ManifestArgs),
}

/// `phongref report`.
#[derive(Args)]
pub struct ReportArgs {
    /// The scene file (default: the built-in sphere on a plane,
    /// reference/report_default.toml).
    pub scene: Option<PathBuf>,
    /// Output folder (default out/report/<scene>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Trimmed sweeps (for tests and CI).
    #[arg(long)]
    pub quick: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the scene plan of the reference render before the sweeps.
    #[arg(long)]
    pub explain: bool,
    /// Levels of detail of OBJ meshes: fractions of each mesh's triangles,
    /// e.g. 1,0.5,0.25 (default: halvings down to --lod-floor).
    #[arg(long, value_name = "R,R,...", value_delimiter = ',')]
    pub lod_ratios: Option<Vec<f64>>,
    /// The fewest triangles a mesh level keeps.
    #[arg(long, value_name = "N", default_value_t = phongref::report::lod::DEFAULT_FLOOR)]
    pub lod_floor: usize,
}

/// `phongref compare`.
#[derive(Args)]
pub struct CompareArgs {
    /// The reference image (.exr, or .png read as value/255), or a folder
    /// of them.
    pub reference: PathBuf,
    /// The image to judge, the same size; or, for a reference folder, the
    /// folder of images of the same relative names.
    pub image: PathBuf,
    /// Folders: write the results as JUnit XML (a test case per image).
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Folders: write a heatmap per image, DIR/<name>.png.
    #[arg(long, value_name = "DIR", conflicts_with = "heatmap")]
    pub heatmap_dir: Option<PathBuf>,
    /// Decode PNG inputs with the sRGB curve (EXRs are always linear).
    #[arg(long)]
    pub srgb: bool,
    /// idiff -fail: per-channel failure threshold (default 1e-6 once any
    /// idiff option is given).
    #[arg(long, value_name = "VAL")]
    pub fail: Option<f64>,
    /// idiff -failpercent: share of pixels allowed over --fail (default 0).
    #[arg(long, value_name = "PERCENT")]
    pub failpercent: Option<f64>,
    /// idiff -hardfail: fail if any pixel's error exceeds this (default inf).
    #[arg(long, value_name = "VAL")]
    pub hardfail: Option<f64>,
    /// idiff -allowfailures: this many pixels may fail by any amount.
    #[arg(long, value_name = "N")]
    pub allowfailures: Option<u64>,
    /// idiff -warn: per-channel warning threshold (default 1e-6).
    #[arg(long, value_name = "VAL")]
    pub warn: Option<f64>,
    /// idiff -warnpercent: share of pixels allowed over --warn (default 0).
    #[arg(long, value_name = "PERCENT")]
    pub warnpercent: Option<f64>,
    /// idiff -hardwarn: warn if any pixel's error exceeds this (default inf).
    #[arg(long, value_name = "VAL")]
    pub hardwarn: Option<f64>,
    /// Fail when an error metric exceeds VALUE: rmse, mae, max_abs,
    /// mean_rel, flip_mean (repeatable).
    #[arg(long = "fail-above", value_name = "METRIC=VALUE")]
    pub fail_above: Vec<String>,
    /// Fail when psnr is below VALUE dB.
    #[arg(long = "fail-below", value_name = "psnr=VALUE")]
    pub fail_below: Vec<String>,
    /// Compare only pixels the reference covers (its EXR A channel > 0);
    /// with `interior[=N]`, only those farther than N pixels (default 1)
    /// from an edge between surfaces, a depth discontinuity or an uncovered
    /// pixel (the reference needs `render --aov depth,prim`); with FILE,
    /// pixels where the mask image is white (R >= 0.5). A bare --mask goes
    /// after the two images.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = "")]
    pub mask: Option<OsString>,
    /// Write a heatmap of the per-pixel error (magma, with a scale bar).
    #[arg(long, value_name = "OUT.png")]
    pub heatmap: Option<PathBuf>,
    /// The error at the top of the heatmap's scale (default: the largest).
    #[arg(long, value_name = "VAL")]
    pub heatmap_max: Option<f64>,
    /// FLIP's pixels per degree of visual angle.
    #[arg(long, value_name = "PPD", default_value_t = 67.0)]
    pub flip_ppd: f32,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    pub json: bool,
}

/// `phongref scene`.
#[derive(Args)]
pub struct SceneArgs {
    /// The scene file (.toml or .json).
    pub scene: PathBuf,
    /// Print JSON (the only format; accepted for clarity).
    #[arg(long)]
    pub json: bool,
}

/// `phongref bvh-bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// The mesh (.obj; polygons are fan-triangulated).
    pub mesh: PathBuf,
    /// Print one JSON object per backend (an array when several), measured
    /// on --threads threads.
    #[arg(long)]
    pub json: bool,
    /// Threads of the multi-threaded figures (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Backends, separated by commas (cwbvh, accel-f64, obvhs-cwbvh, bvh2,
    /// bvh-crate, embree), or `all`.
    #[arg(long, default_value = "all")]
    pub backend: String,
    /// Repetitions of each workload; the median counts.
    #[arg(long, default_value_t = 3)]
    pub reps: usize,
}

/// Output and threading options shared by the image-producing commands.
#[derive(Args)]
pub struct OutputArgs {
    /// EXR output (default out/<scene>.exr).
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// PNG output (default out/<scene>.png when -o is not given).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Encode the PNG with the sRGB transfer curve (the EXR stays linear).
    #[arg(long)]
    pub srgb: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// `phongref render`.
#[derive(Args)]
pub struct RenderArgs {
    /// The scene file (.toml or .json); with --out-dir, any number of
    /// scene files and folders (searched recursively for *.toml and
    /// *.json).
    #[arg(required = true, value_name = "SCENE_OR_DIR")]
    pub scenes: Vec<PathBuf>,
    /// Where the images go, threads, JSON.
    #[command(flatten)]
    pub out: OutputArgs,
    /// Corpus options: the output folder, PNGs, --force, --shard.
    #[command(flatten)]
    pub corpus: CorpusArgs,
    /// Trace no shadow rays.
    #[arg(long)]
    pub no_shadows: bool,
    /// Ray-cast the rasterizer's tessellation of analytic spheres.
    #[arg(long)]
    pub tessellate: bool,
    /// Samples per pixel, a square k*k (overrides the scene).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Samples per area light (overrides the scene).
    #[arg(long)]
    pub light_samples: Option<u32>,
    /// Precision of the lighting evaluation: f64 (the reference) or f32.
    #[arg(long, value_enum, default_value = "f64")]
    pub precision: PrecisionArg,
    /// Shadow-terminator method, overriding `render.terminator`: `hanika`
    /// lifts shadow-ray origins of smooth-shaded triangles; `none` is the
    /// contract's plain shadow ray.
    #[arg(long, value_enum)]
    pub terminator: Option<TerminatorArg>,
    /// Print the scene plan: what the render keeps, leaves out, and why.
    #[arg(long)]
    pub explain: bool,
    /// Ignore the scene plan: every term and shadow ray (same image, slower).
    #[arg(long)]
    pub general: bool,
    /// Trace each ray on its own, not in packets (same image, slower).
    #[arg(long)]
    pub single_rays: bool,
    /// Extra EXR channels, comma-separated: depth (Z), normal (N.X, N.Y,
    /// N.Z), prim (prim.id, prim.surface).
    #[arg(long, value_name = "LIST")]
    pub aov: Option<String>,
}

/// `phongref render SCENE_OR_DIR... --out-dir DIR`: a corpus.
#[derive(Args)]
pub struct CorpusArgs {
    /// Render a corpus into DIR: one EXR per scene at its path relative to
    /// the folder it was found in, and DIR/manifest.json.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["output", "png", "explain"])]
    pub out_dir: Option<PathBuf>,
    /// With --out-dir: a PNG beside every EXR.
    #[arg(long, requires = "out_dir")]
    pub pngs: bool,
    /// With --out-dir: render every scene, also those unchanged since the
    /// manifest was written.
    #[arg(long, requires = "out_dir")]
    pub force: bool,
    /// With --out-dir: render only the K-th of N slices of the sorted scene
    /// list (K from 0, as JOB_COMPLETION_INDEX); the manifest is then
    /// DIR/manifest.K-of-N.json.
    #[arg(long, value_name = "K/N", requires = "out_dir")]
    pub shard: Option<String>,
}

/// `phongref manifest`.
#[derive(Args)]
pub struct ManifestArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: ManifestCommand,
}

/// `phongref manifest ...`.
#[derive(Subcommand)]
pub enum ManifestCommand {
    /// Join the manifests of the shards of a corpus render into the one an
    /// unsharded render writes.
    Merge(MergeArgs),
}

/// `phongref manifest merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// The shards' manifests (manifest.K-of-N.json).
    #[arg(required = true, value_name = "MANIFEST")]
    pub manifests: Vec<PathBuf>,
    /// The merged manifest (the shards' outputs belong beside it).
    #[arg(short = 'o', long = "output", value_name = "MANIFEST")]
    pub output: PathBuf,
}

/// `phongref raster`.
#[derive(Args)]
pub struct RasterArgs {
    /// The scene file (.toml or .json).
    pub scene: PathBuf,
    /// The shading mode.
    #[arg(long, value_enum)]
    pub mode: ModeArg,
    /// Where the images go, threads, JSON.
    #[command(flatten)]
    pub out: OutputArgs,
    /// Draw the frame N times after loading; the summary gives the median.
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// Print the scene plan: what the rasterizer keeps, leaves out, and why.
    #[arg(long)]
    pub explain: bool,
    /// Where to draw: the CPU rasterizer, or a GPU through wgpu
    /// (docs/gpu.md).
    #[arg(long, value_enum, default_value = "cpu")]
    pub backend: BackendArg,
    /// With --backend wgpu: the first adapter whose name contains NAME
    /// (case-insensitive; default: WGPU_ADAPTER_NAME, else wgpu's choice).
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
}

/// `raster --backend`.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// The CPU rasterizer.
    Cpu,
    /// A GPU through wgpu.
    Wgpu,
}

/// `phongref shader`.
#[derive(Args)]
pub struct ShaderArgs {
    /// The shading language.
    #[arg(long, value_enum)]
    pub lang: LangArg,
    /// The shading mode (default: all three).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// The folder the files go to: <mode>.wgsl, or <mode>.vert and
    /// <mode>.frag.
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub out: PathBuf,
}

/// `shader --lang`.
#[derive(Clone, Copy, ValueEnum)]
pub enum LangArg {
    /// WGSL, as phongref runs it.
    Wgsl,
    /// GLSL 430 core, translated from the WGSL by naga.
    Glsl,
}

/// `--terminator`.
#[derive(Clone, Copy, ValueEnum)]
pub enum TerminatorArg {
    /// The contract's plain shadow ray.
    None,
    /// Hanika's lift onto the vertex normals' tangent planes.
    Hanika,
}

/// `--precision`.
#[derive(Clone, Copy, ValueEnum)]
pub enum PrecisionArg {
    /// The reference.
    F64,
    /// As a shader evaluates it.
    F32,
}

/// `--mode`.
#[derive(Clone, Copy, ValueEnum)]
pub enum ModeArg {
    /// One evaluation per triangle.
    Flat,
    /// One evaluation per vertex, colours interpolated.
    Gouraud,
    /// One evaluation per pixel.
    Phong,
}

impl From<ModeArg> for phongref::raster::Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::Flat => Self::Flat,
            ModeArg::Gouraud => Self::Gouraud,
            ModeArg::Phong => Self::Phong,
        }
    }
}

impl From<PrecisionArg> for phongref::raycast::Precision {
    fn from(p: PrecisionArg) -> Self {
        match p {
            PrecisionArg::F64 => Self::F64,
            PrecisionArg::F32 => Self::F32,
        }
    }
}

impl From<TerminatorArg> for phongref::scene::Terminator {
    fn from(t: TerminatorArg) -> Self {
        match t {
            TerminatorArg::None => Self::None,
            TerminatorArg::Hanika => Self::Hanika,
        }
    }
}

/// `--threads N` checked: at least 1.
pub fn threads(n: Option<usize>) -> phongref::Result<Option<NonZeroUsize>> {
    match n {
        None => Ok(None),
        Some(n) => NonZeroUsize::new(n)
            .map(Some)
            .ok_or_else(|| phongref::Error::Usage("--threads must be at least 1".into())),
    }
}

/// idiff's single-dash spellings (`-fail 0.01`), accepted as `--fail`.
const IDIFF_OPTIONS: [&str; 7] = [
    "fail",
    "failpercent",
    "hardfail",
    "allowfailures",
    "warn",
    "warnpercent",
    "hardwarn",
];

/// The process's arguments with idiff's `-name` options spelt `--name`.
pub fn arguments() -> Vec<OsString> {
    let mut done = false;
    std::env::args_os()
        .map(|arg| {
            done |= arg == "--";
            let Some(s) = arg.to_str().filter(|_| !done) else {
                return arg;
            };
            let name = s.strip_prefix('-').unwrap_or_default();
            let bare = name.split('=').next().unwrap_or_default();
            if !name.starts_with('-') && IDIFF_OPTIONS.contains(&bare) {
                format!("-{s}").into()
            } else {
                arg
            }
        })
        .collect()
}
