//! `phongref raster`: a scene in one shading mode, timed.

use std::time::Instant;

use phongref::geometry::Geometry;
use phongref::raster::{Mode, Rasterizer, TimedFrames};
use phongref::scene::Scene;
use phongref::{Error, Result};

use super::args::{self, BackendArg, RasterArgs};
use super::output::{self, Progress};

/// Draws the frames, writes the EXR (and PNG) and prints the summary; on
/// the GPU with `--backend wgpu`.
pub fn run(args: RasterArgs) -> Result<()> {
    if args.backend == BackendArg::Wgpu {
        return super::raster_gpu::run(args);
    }
    if args.adapter.is_some() {
        return Err(Error::Usage(
            "--adapter chooses a GPU: it needs --backend wgpu".into(),
        ));
    }
    let mode: Mode = args.mode.into();
    let (exr, png) = output::image_paths(&args.scene, &args.out, &format!("-{mode}"))?;
    if args.repeat == 0 {
        return Err(Error::Usage("--repeat must be at least 1".into()));
    }
    let threads = args::threads(args.out.threads)?;
    let ((scene, timed, load_s), threads) = phongref::threads::with_threads(threads, || {
        let start = Instant::now();
        let scene = Scene::load(&args.scene)?;
        let estimate = phongref::budget::Estimate::raster(&scene);
        estimate.check()?;
        for out in std::iter::once(exr.as_path()).chain(png.as_deref()) {
            output::not_an_input(out, scene.input_files())?;
        }
        let geometry = Geometry::build(&scene, true);
        let rasterizer = Rasterizer::new(&scene, &geometry);
        if args.explain {
            output::explain(&rasterizer.plan().explain(), args.out.json);
            output::explain_estimate(&estimate, args.out.json);
        }
        let load_s = start.elapsed().as_secs_f64();
        let progress = Progress::new(args.repeat as u64);
        let cancel = super::cancel_token();
        let timed =
            rasterizer.draw_timed_cancellable(mode, args.repeat, &|| progress.inc(1), cancel);
        progress.finish();
        let timed = timed?;
        drop(rasterizer);
        Ok((scene, timed, load_s))
    })
    .and_then(|(r, n)| r.map(|r| (r, n)))?;
    let described = format!(
        "raster mode={mode} two_sided={} precision=f32 shadows=false",
        scene.render.two_sided
    );
    let paths = (exr.as_path(), png.as_deref());
    output::write_images(
        &timed.film,
        &timed.stats.repairs,
        &scene,
        &described,
        paths,
        args.out.srgb,
    )?;
    if args.explain {
        output::explain_peak(args.out.json);
    }
    if args.out.json {
        println!("{}", json(mode, &timed, load_s, threads));
    } else {
        let s = &timed.stats;
        println!(
            "{}: {}x{} {mode} in {:.3} ms (median of {}, load {load_s:.3} s), {} triangles ({} drawn, {} clipped), {} pixels shaded, {} evaluations, {threads} threads",
            exr.display(),
            timed.film.width,
            timed.film.height,
            timed.frame_ms,
            args.repeat,
            s.triangles,
            s.drawn,
            s.clipped,
            s.pixels_shaded,
            s.evaluations,
        );
    }
    Ok(())
}

/// `raster --json`.
fn json(mode: Mode, timed: &TimedFrames, load_s: f64, threads: usize) -> serde_json::Value {
    let s = &timed.stats;
    serde_json::json!({
        "mode": mode.name(),
        "triangles": s.triangles,
        "pixels_shaded": s.pixels_shaded,
        "load_s": load_s,
        "frame_ms": timed.frame_ms,
        "threads": threads,
        "nan_values": s.repairs.nan_values,
        "saturated_values": s.repairs.saturated_values,
    })
}
