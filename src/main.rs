//! The `phongref` command line: a thin layer over the library.

#![deny(unsafe_code)]

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use phongref::error::{Error, Result};
use phongref::film::Film;
use phongref::geometry::Geometry;
use phongref::oracle;
use phongref::pipeline::{exr_attributes, Prepared};
use phongref::raster::{Mode, RasterStats, Rasterizer};
use phongref::raycast::{Precision, RenderOptions};
use phongref::scene::Scene;
use phongref::scene::Terminator;

#[derive(Parser)]
#[command(
    name = "phongref",
    version,
    about = "Reference ray caster for the Phong and Blinn-Phong models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
    /// Benchmark BVH traversal on a mesh (the workloads of BVH_BENCH.md).
    BvhBench(BenchArgs),
}

#[derive(Args)]
struct ReportArgs {
    /// The scene file (default: the built-in sphere on a plane,
    /// reference/report_default.toml).
    scene: Option<PathBuf>,
    /// Output folder (default out/report/<scene>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Trimmed sweeps (for tests and CI).
    #[arg(long)]
    quick: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print the scene plan of the reference render before the sweeps.
    #[arg(long)]
    explain: bool,
}

#[derive(Args)]
struct CompareArgs {
    /// The reference image (.exr, or .png read as value/255).
    reference: PathBuf,
    /// The image to judge, the same size.
    image: PathBuf,
    /// Decode PNG inputs with the sRGB curve (EXRs are always linear).
    #[arg(long)]
    srgb: bool,
    /// idiff -fail: per-channel failure threshold (default 1e-6 once any
    /// idiff option is given).
    #[arg(long, value_name = "VAL")]
    fail: Option<f64>,
    /// idiff -failpercent: share of pixels allowed over --fail (default 0).
    #[arg(long, value_name = "PERCENT")]
    failpercent: Option<f64>,
    /// idiff -hardfail: fail if any pixel's error exceeds this (default inf).
    #[arg(long, value_name = "VAL")]
    hardfail: Option<f64>,
    /// idiff -allowfailures: this many pixels may fail by any amount.
    #[arg(long, value_name = "N")]
    allowfailures: Option<u64>,
    /// idiff -warn: per-channel warning threshold (default 1e-6).
    #[arg(long, value_name = "VAL")]
    warn: Option<f64>,
    /// idiff -warnpercent: share of pixels allowed over --warn (default 0).
    #[arg(long, value_name = "PERCENT")]
    warnpercent: Option<f64>,
    /// idiff -hardwarn: warn if any pixel's error exceeds this (default inf).
    #[arg(long, value_name = "VAL")]
    hardwarn: Option<f64>,
    /// Fail when an error metric exceeds VALUE: rmse, mae, max_abs,
    /// mean_rel, flip_mean (repeatable).
    #[arg(long = "fail-above", value_name = "METRIC=VALUE")]
    fail_above: Vec<String>,
    /// Fail when psnr is below VALUE dB.
    #[arg(long = "fail-below", value_name = "psnr=VALUE")]
    fail_below: Vec<String>,
    /// Compare only pixels the reference covers (its EXR A channel > 0), or,
    /// with FILE, pixels where the mask image is white (R >= 0.5). A bare
    /// --mask goes after the two images.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = "")]
    mask: Option<std::ffi::OsString>,
    /// Write a heatmap of the per-pixel error (magma, with a scale bar).
    #[arg(long, value_name = "OUT.png")]
    heatmap: Option<PathBuf>,
    /// The error at the top of the heatmap's scale (default: the largest).
    #[arg(long, value_name = "VAL")]
    heatmap_max: Option<f64>,
    /// FLIP's pixels per degree of visual angle.
    #[arg(long, value_name = "PPD", default_value_t = 67.0)]
    flip_ppd: f32,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct SceneArgs {
    /// The scene file (.toml or .json).
    scene: PathBuf,
    /// Print JSON (the only format; accepted for clarity).
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct BenchArgs {
    /// The mesh (.obj; polygons are fan-triangulated).
    mesh: PathBuf,
    /// Print one JSON object per backend (an array when several), measured
    /// on --threads threads.
    #[arg(long)]
    json: bool,
    /// Threads of the multi-threaded figures (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Backends, separated by commas (cwbvh, accel-f64, obvhs-cwbvh, bvh2,
    /// bvh-crate, embree), or `all`.
    #[arg(long, default_value = "all")]
    backend: String,
    /// Repetitions of each workload; the median counts.
    #[arg(long, default_value_t = 3)]
    reps: usize,
}

/// Output and threading options shared by the image-producing commands.
#[derive(Args)]
struct OutputArgs {
    /// EXR output (default out/<scene>.exr).
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
    /// PNG output (default out/<scene>.png when -o is not given).
    #[arg(long)]
    png: Option<PathBuf>,
    /// Encode the PNG with the sRGB transfer curve (the EXR stays linear).
    #[arg(long)]
    srgb: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct RenderArgs {
    /// The scene file (.toml or .json).
    scene: PathBuf,
    #[command(flatten)]
    out: OutputArgs,
    /// Trace no shadow rays.
    #[arg(long)]
    no_shadows: bool,
    /// Ray-cast the rasterizer's tessellation of analytic spheres.
    #[arg(long)]
    tessellate: bool,
    /// Samples per pixel, a square k*k (overrides the scene).
    #[arg(long)]
    spp: Option<u32>,
    /// Samples per area light (overrides the scene).
    #[arg(long)]
    light_samples: Option<u32>,
    /// Precision of the lighting evaluation: f64 (the reference) or f32.
    #[arg(long, value_enum, default_value = "f64")]
    precision: PrecisionArg,
    /// Shadow-terminator method, overriding `render.terminator`: `hanika`
    /// lifts shadow-ray origins of smooth-shaded triangles; `none` is the
    /// contract's plain shadow ray.
    #[arg(long, value_enum)]
    terminator: Option<TerminatorArg>,
    /// Print the scene plan: what the render keeps, leaves out, and why.
    #[arg(long)]
    explain: bool,
    /// Ignore the scene plan: every term and shadow ray (same image, slower).
    #[arg(long)]
    general: bool,
    /// Trace each ray on its own, not in packets (same image, slower).
    #[arg(long)]
    single_rays: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum TerminatorArg {
    None,
    Hanika,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum PrecisionArg {
    F64,
    F32,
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

/// The command line with idiff's `-name` options spelt `--name`.
fn arguments() -> Vec<std::ffi::OsString> {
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

#[derive(Args)]
struct RasterArgs {
    /// The scene file (.toml or .json).
    scene: PathBuf,
    /// The shading mode.
    #[arg(long, value_enum)]
    mode: Mode,
    #[command(flatten)]
    out: OutputArgs,
    /// Draw the frame N times after loading; the summary gives the median.
    #[arg(long, default_value_t = 1)]
    repeat: u32,
    /// Print the scene plan: what the rasterizer keeps, leaves out, and why.
    #[arg(long)]
    explain: bool,
}

fn main() -> ExitCode {
    // Like other Unix filters, end quietly when the reader of stdout goes
    // away (`phongref ... | head`) instead of panicking in println!.
    // A file-size limit (`ulimit -f`) would kill the process mid-write with
    // SIGXFSZ; ignored, the write fails with EFBIG instead, which is an I/O
    // error like any other: the temporary file is removed, exit status 2.
    phongref::os::restore_default_sigpipe();
    phongref::os::ignore_sigxfsz();
    let cli = Cli::parse_from(arguments());
    let result = match cli.command {
        Command::Render(args) => render(args).map(|()| ExitCode::SUCCESS),
        Command::Compare(args) => compare(args),
        Command::Scene(args) => scene(args).map(|()| ExitCode::SUCCESS),
        Command::Raster(args) => raster(args).map(|()| ExitCode::SUCCESS),
        Command::Report(args) => report(args).map(|()| ExitCode::SUCCESS),
        Command::BvhBench(args) => bvh_bench(args).map(|agree| {
            if agree {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("phongref: error: {e}");
            ExitCode::from(2)
        }
    }
}

/// A progress bar on stderr that appears only once a job has run for a
/// second, and never when stderr is not a terminal.
struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: AtomicBool,
}

impl Progress {
    fn new(total: u64) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent}% eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Progress {
            bar,
            start: Instant::now(),
            shown: AtomicBool::new(false),
        }
    }
    fn inc(&self, n: u64) {
        if self.start.elapsed().as_secs_f64() > 1.0 && !self.shown.swap(true, Ordering::Relaxed) {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.bar.inc(n);
    }
    fn grow_total(&self, total: u64) {
        self.bar.set_length(total);
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Runs `f` on a pool of `threads` workers (all cores by default).
fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> Result<(T, usize)> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(Error::Usage("--threads must be at least 1".into()));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| Error::Usage(format!("cannot start threads: {e}")))?;
    let n = pool.current_num_threads();
    Ok((pool.install(f), n))
}

/// Where the EXR and PNG go: `-o`/`--png`, or `out/<scene><suffix>.{exr,png}`.
fn outputs(scene: &Path, out: &OutputArgs, suffix: &str) -> Result<(PathBuf, Option<PathBuf>)> {
    let stem = scene
        .file_stem()
        .unwrap_or_default()
        .to_string_lossy()
        .to_string()
        + suffix;
    let (exr, png) = match &out.output {
        Some(o) => (o.clone(), out.png.clone()),
        None => (
            PathBuf::from("out").join(format!("{stem}.exr")),
            Some(
                out.png
                    .clone()
                    .unwrap_or_else(|| PathBuf::from("out").join(format!("{stem}.png"))),
            ),
        ),
    };
    for p in std::iter::once(&exr).chain(png.iter()) {
        phongref::film::check_output(p)?;
        not_an_input(p, std::iter::once(scene))?;
    }
    Ok((exr, png))
}

/// Prints a plan: on stdout, or on stderr when stdout carries JSON.
fn explain(text: &str, json: bool) {
    if json {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
}

/// Refuses an output path that names one of the inputs.
fn not_an_input<'a>(output: &Path, inputs: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    for input in inputs {
        if same_file(output, input) {
            return Err(Error::Usage(format!(
                "{}: the output would overwrite the input {}",
                output.display(),
                input.display()
            )));
        }
    }
    Ok(())
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

fn render(args: RenderArgs) -> Result<()> {
    let precision = match args.precision {
        PrecisionArg::F64 => Precision::F64,
        PrecisionArg::F32 => Precision::F32,
    };
    let (exr, png) = outputs(&args.scene, &args.out, "")?;
    let options = RenderOptions {
        precision,
        no_shadows: args.no_shadows,
        light_samples: args.light_samples,
        samples_per_pixel: args.spp,
        terminator: args.terminator.map(|t| match t {
            TerminatorArg::None => Terminator::None,
            TerminatorArg::Hanika => Terminator::Hanika,
        }),
        general: args.general,
        single_rays: args.single_rays,
    };
    if let Some(spp) = args.spp {
        if spp == 0 || phongref::sampling::exact_sqrt(spp).is_none() {
            return Err(Error::Usage("--spp must be a square k*k >= 1".into()));
        }
    }
    let ((prepared, film, stats, render_s), threads) =
        with_threads(args.out.threads, || -> Result<_> {
            let prepared = Prepared::load(&args.scene, args.tessellate)?;
            for out in std::iter::once(&exr).chain(png.iter()) {
                not_an_input(out, prepared.scene.input_files())?;
            }
            if args.explain {
                let plan =
                    phongref::raycast::plan_for(&prepared.scene, &prepared.geometry, &options);
                explain(&plan.explain(), args.out.json);
            }
            let cam = &prepared.scene.camera;
            let progress = Progress::new(cam.width as u64 * cam.height as u64);
            let start = Instant::now();
            let (film, stats) = prepared.render(&options, &|n| progress.inc(n));
            progress.finish();
            Ok((prepared, film, stats, start.elapsed().as_secs_f64()))
        })
        .and_then(|(r, n)| r.map(|r| (r, n)))?;
    let described = format!(
        "render tessellate={} {}",
        args.tessellate,
        options.describe(&prepared.scene)
    );
    film.write_exr(&exr, &exr_attributes(&prepared.scene, &described))?;
    if let Some(png) = &png {
        film.write_png(png, args.out.srgb)?;
    }
    let rays = stats.primary_rays + stats.shadow_rays;
    let mrays = rays as f64 / render_s.max(1e-9) / 1e6;
    warn_repairs(&stats.repairs);
    if args.out.json {
        println!(
            "{}",
            serde_json::json!({
                "load_s": prepared.load_s,
                "build_s": prepared.build_s,
                "render_s": render_s,
                "primary_rays": stats.primary_rays,
                "shadow_rays": stats.shadow_rays,
                "mrays": mrays,
                "threads": threads,
                "nan_values": stats.repairs.nan_values,
                "saturated_values": stats.repairs.saturated_values,
            })
        );
    } else {
        println!(
            "{}: {}x{} in {:.3} s (load {:.3} s, build {:.3} s), {} primary + {} shadow rays, {:.2} Mrays/s, {} threads",
            exr.display(),
            film.width,
            film.height,
            render_s,
            prepared.load_s,
            prepared.build_s,
            stats.primary_rays,
            stats.shadow_rays,
            mrays,
            threads
        );
    }
    Ok(())
}

/// Warns on stderr when the lighting equation produced NaN.
fn warn_repairs(repairs: &phongref::film::Repairs) {
    if let Some(warning) = repairs.warning() {
        eprintln!("phongref: warning: {warning}");
    }
}

/// The idiff thresholds asked for, if any idiff option was given.
fn idiff_thresholds(a: &CompareArgs) -> Option<oracle::IdiffThresholds> {
    let given = a.fail.is_some()
        || a.failpercent.is_some()
        || a.hardfail.is_some()
        || a.allowfailures.is_some()
        || a.warn.is_some()
        || a.warnpercent.is_some()
        || a.hardwarn.is_some();
    let d = oracle::IdiffThresholds::default();
    given.then(|| oracle::IdiffThresholds {
        fail: a.fail.unwrap_or(d.fail),
        fail_percent: a.failpercent.unwrap_or(d.fail_percent),
        hard_fail: a.hardfail.unwrap_or(d.hard_fail),
        warn: a.warn.unwrap_or(d.warn),
        warn_percent: a.warnpercent.unwrap_or(d.warn_percent),
        hard_warn: a.hardwarn.unwrap_or(d.hard_warn),
        allow_failures: a.allowfailures.unwrap_or(d.allow_failures),
    })
}

fn compare_options(a: &CompareArgs, reference: &Film) -> Result<oracle::Options> {
    let mut limits = Vec::new();
    for spec in &a.fail_above {
        limits.push(oracle::Limit::parse(spec, false)?);
    }
    for spec in &a.fail_below {
        limits.push(oracle::Limit::parse(spec, true)?);
    }
    let mask = match &a.mask {
        None => oracle::Mask::All,
        Some(p) if p.is_empty() => oracle::Mask::ReferenceCoverage,
        Some(p) => {
            let p = Path::new(p);
            let mask = oracle::read_image(p, false)?;
            oracle::check_same_size(reference, &name(&a.reference), &mask, &name(p))?;
            oracle::Mask::Image(mask)
        }
    };
    Ok(oracle::Options {
        mask,
        thresholds: oracle::Thresholds {
            idiff: idiff_thresholds(a),
            limits,
        },
        flip_ppd: a.flip_ppd,
    })
}

fn name(p: &Path) -> String {
    p.display().to_string()
}

fn compare(a: CompareArgs) -> Result<ExitCode> {
    if let Some(h) = &a.heatmap {
        phongref::film::check_output(h)?;
    }
    if let Some(v) = a.heatmap_max.filter(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(Error::Usage(format!("--heatmap-max must be > 0, not {v}")));
    }
    let reference = oracle::read_image(&a.reference, a.srgb)?;
    let image = oracle::read_image(&a.image, a.srgb)?;
    oracle::check_same_size(&reference, &name(&a.reference), &image, &name(&a.image))?;
    let options = compare_options(&a, &reference)?;
    let metrics = oracle::compare(&reference, &image, &options)?;
    if let Some(h) = &a.heatmap {
        oracle::write_heatmap(h, &reference, &image, &options.mask, a.heatmap_max)?;
    }
    if a.json {
        emit(&format!("{}\n", oracle::json(&metrics)))?;
    } else {
        emit(&oracle::report(
            &metrics,
            &name(&a.reference),
            &name(&a.image),
        ))?;
    }
    Ok(match metrics.verdict {
        oracle::Verdict::Failure => ExitCode::from(1),
        _ => ExitCode::SUCCESS,
    })
}

fn scene(a: SceneArgs) -> Result<()> {
    let scene = phongref::scene::Scene::load(&a.scene)?;
    emit(&phongref::export::pretty(&phongref::export::scene_json(
        &scene,
    )))
}

/// Writes `text` to stdout; a closed pipe (`| head`) is not an error.
fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(Error::io(Path::new("<stdout>"), e))
        }
        _ => Ok(()),
    }
}

/// What `raster` measured.
struct RasterRun {
    scene: Scene,
    film: phongref::film::Film,
    stats: RasterStats,
    load_s: f64,
    frame_ms: f64,
}

fn raster(args: RasterArgs) -> Result<()> {
    let suffix = format!("-{}", args.mode);
    let (exr, png) = outputs(&args.scene, &args.out, &suffix)?;
    if args.repeat == 0 {
        return Err(Error::Usage("--repeat must be at least 1".into()));
    }
    let (run, threads) = with_threads(args.out.threads, || raster_frames(&args, &exr, &png))
        .and_then(|(r, n)| r.map(|r| (r, n)))?;
    let described = format!(
        "raster mode={} two_sided={} precision=f32 shadows=false",
        args.mode, run.scene.render.two_sided
    );
    run.film
        .write_exr(&exr, &exr_attributes(&run.scene, &described))?;
    if let Some(png) = &png {
        run.film.write_png(png, args.out.srgb)?;
    }
    warn_repairs(&run.stats.repairs);
    if args.out.json {
        println!(
            "{}",
            serde_json::json!({
                "mode": args.mode.name(),
                "triangles": run.stats.triangles,
                "pixels_shaded": run.stats.pixels_shaded,
                "load_s": run.load_s,
                "frame_ms": run.frame_ms,
                "threads": threads,
                "nan_values": run.stats.repairs.nan_values,
                "saturated_values": run.stats.repairs.saturated_values,
            })
        );
    } else {
        println!(
            "{}: {}x{} {} in {:.3} ms (median of {}, load {:.3} s), {} triangles ({} drawn, {} clipped), {} pixels shaded, {} evaluations, {} threads",
            exr.display(),
            run.film.width,
            run.film.height,
            args.mode,
            run.frame_ms,
            args.repeat,
            run.load_s,
            run.stats.triangles,
            run.stats.drawn,
            run.stats.clipped,
            run.stats.pixels_shaded,
            run.stats.evaluations,
            threads
        );
    }
    Ok(())
}

/// Loads the scene (timed as `load_s`: file, geometry and the rasterizer's
/// vertex buffer) and draws `--repeat` frames, timing each.
fn raster_frames(args: &RasterArgs, exr: &Path, png: &Option<PathBuf>) -> Result<RasterRun> {
    let start = Instant::now();
    let scene = Scene::load(&args.scene)?;
    for out in std::iter::once(exr).chain(png.as_deref()) {
        not_an_input(out, scene.input_files())?;
    }
    let geometry = Geometry::build(&scene, true);
    let rasterizer = Rasterizer::new(&scene, &geometry);
    if args.explain {
        explain(&rasterizer.plan().explain(), args.out.json);
    }
    let load_s = start.elapsed().as_secs_f64();
    let progress = Progress::new(args.repeat as u64);
    let mut times = Vec::with_capacity(args.repeat as usize);
    let mut film = phongref::film::Film::new(0, 0);
    let mut stats = RasterStats::default();
    for _ in 0..args.repeat {
        let start = Instant::now();
        stats = rasterizer.draw_into(args.mode, &mut film);
        times.push(start.elapsed().as_secs_f64() * 1e3);
        progress.inc(1);
    }
    progress.finish();
    drop(rasterizer);
    Ok(RasterRun {
        scene,
        film,
        stats,
        load_s,
        frame_ms: median(&mut times),
    })
}

/// The median (mean of the middle two for an even count); 0 when empty.
fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    match xs.len() {
        0 => 0.0,
        n if n % 2 == 1 => xs[n / 2],
        n => 0.5 * (xs[n / 2 - 1] + xs[n / 2]),
    }
}

fn report(args: ReportArgs) -> Result<()> {
    use phongref::report;
    let (scene, name) = match &args.scene {
        Some(path) => (
            Scene::load(path)?,
            path.file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string(),
        ),
        None => (report::default_scene()?, report::DEFAULT_NAME.to_string()),
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| report::default_dir(&name));
    if dir.is_file() {
        return Err(Error::Usage(format!(
            "{}: is a file, not an output folder",
            dir.display()
        )));
    }
    if args.explain {
        let geometry = Geometry::build(&scene, false);
        let plan = phongref::plan::Plan::new(
            &scene,
            &geometry,
            scene.render.shadows,
            scene.render.samples_per_pixel,
        );
        explain(&plan.explain(), false);
    }
    let config = report::Config::new(args.quick);
    let (result, _) = with_threads(args.threads, || {
        let progress = Progress::new(1);
        progress.grow_total(report::planned_work(&scene, &config));
        let result = report::run(&scene, &name, &config, &dir, &|n| progress.inc(n));
        progress.finish();
        result
    })?;
    let r = result?;
    print!("{}", report::summary_text(&r, &dir));
    Ok(())
}

/// Runs the benchmark; false if the backends' hit counts disagree.
fn bvh_bench(args: BenchArgs) -> Result<bool> {
    use phongref::bvhbench;
    let names = bvhbench::resolve(&args.backend)?;
    let threads = match args.threads {
        Some(0) => return Err(Error::Usage("--threads must be at least 1".into())),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let mesh = bvhbench::Mesh::load_obj(&args.mesh)?;
    let single = !args.json && threads > 1;
    let rows = bvhbench::run(&mesh, &names, threads, single, args.reps, |what| {
        if !args.json {
            eprintln!("phongref: bvh-bench: {what} ...");
        }
    })?;
    let agree = bvhbench::check(&rows).iter().all(|&(_, ok)| ok);
    if args.json {
        let reports: Vec<_> = rows.iter().map(|r| r.report()).collect();
        let value = if reports.len() == 1 {
            serde_json::to_value(&reports[0])
        } else {
            serde_json::to_value(&reports)
        };
        println!("{}", value.map_err(|e| Error::Usage(e.to_string()))?);
    } else {
        print!("{}", bvhbench::table(&rows));
    }
    if !agree {
        eprintln!(
            "phongref: bvh-bench: hit counts disagree beyond the tolerances (1e-4, 1e-3, 1e-3)"
        );
    }
    Ok(agree)
}
