//! The `phongref` command line: a thin layer over the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use phongref::error::{Error, Result};
use phongref::geometry::Geometry;
use phongref::pipeline::{exr_attributes, Prepared};
use phongref::raster::{Mode, RasterStats, Rasterizer};
use phongref::raycast::RenderOptions;
use phongref::scene::Scene;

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
    /// Rasterize a scene in a shading mode (flat, gouraud, phong).
    Raster(RasterArgs),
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(args),
        Command::Raster(args) => raster(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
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
        if same_file(p, scene) {
            return Err(Error::Usage(format!(
                "{}: the output would overwrite the input scene",
                p.display()
            )));
        }
    }
    Ok((exr, png))
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

fn render(args: RenderArgs) -> Result<()> {
    let (exr, png) = outputs(&args.scene, &args.out, "")?;
    let options = RenderOptions {
        no_shadows: args.no_shadows,
        light_samples: args.light_samples,
        samples_per_pixel: args.spp,
    };
    if let Some(spp) = args.spp {
        let k = (spp as f64).sqrt().round() as u32;
        if spp == 0 || k * k != spp {
            return Err(Error::Usage("--spp must be a square k*k >= 1".into()));
        }
    }
    let ((prepared, film, stats, render_s), threads) =
        with_threads(args.out.threads, || -> Result<_> {
            let prepared = Prepared::load(&args.scene, args.tessellate)?;
            let cam = &prepared.scene.camera;
            let progress = Progress::new(cam.width as u64 * cam.height as u64);
            let start = Instant::now();
            let (film, stats) = prepared.render(&options, &|n| progress.inc(n));
            progress.finish();
            Ok((prepared, film, stats, start.elapsed().as_secs_f64()))
        })
        .and_then(|(r, n)| r.map(|r| (r, n)))?;
    let described = format!(
        "render shadows={} tessellate={} spp={} light_samples={} precision=f64",
        prepared.scene.render.shadows && !args.no_shadows,
        args.tessellate,
        args.spp.unwrap_or(prepared.scene.render.samples_per_pixel),
        args.light_samples
            .map_or("scene".to_string(), |n| n.to_string()),
    );
    film.write_exr(&exr, &exr_attributes(&prepared.scene, &described))?;
    if let Some(png) = &png {
        film.write_png(png, args.out.srgb)?;
    }
    let rays = stats.primary_rays + stats.shadow_rays;
    let mrays = rays as f64 / render_s.max(1e-9) / 1e6;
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
    let (run, threads) = with_threads(args.out.threads, || raster_frames(&args))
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
fn raster_frames(args: &RasterArgs) -> Result<RasterRun> {
    let start = Instant::now();
    let scene = Scene::load(&args.scene)?;
    let geometry = Geometry::build(&scene, true);
    let rasterizer = Rasterizer::new(&scene, &geometry);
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
