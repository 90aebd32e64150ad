//! The `phongref` command line: a thin layer over the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use phongref::error::{Error, Result};
use phongref::pipeline::{exr_attributes, Prepared};
use phongref::raycast::RenderOptions;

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
    /// Benchmark BVH traversal on a mesh (the workloads of BVH_BENCH.md).
    BvhBench(BenchArgs),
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
    /// A backend (cwbvh, accel-f64, obvhs-cwbvh, bvh2, bvh-crate, embree)
    /// or `all`.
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(args).map(|()| true),
        Command::BvhBench(args) => bvh_bench(args),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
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

/// Where the EXR and PNG go: `-o`/`--png`, or `out/<scene>.{exr,png}`.
fn outputs(scene: &Path, out: &OutputArgs) -> Result<(PathBuf, Option<PathBuf>)> {
    let stem = scene
        .file_stem()
        .unwrap_or_default()
        .to_string_lossy()
        .to_string();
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
    let (exr, png) = outputs(&args.scene, &args.out)?;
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
