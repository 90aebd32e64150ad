//! `phongref raster --backend wgpu`: the scene drawn by a GPU in one
//! shading mode, timed, written like the CPU rasterizer's frames.

use phongref::{Error, Result};

use super::args::RasterArgs;

/// Without the `gpu` feature: the error that says so.
#[cfg(not(feature = "gpu"))]
pub fn run(_args: RasterArgs) -> Result<()> {
    Err(Error::Gpu(phongref::gpu::NOT_BUILT.into()))
}

/// Draws the frames on the GPU, writes the EXR (and PNG) and prints the
/// summary.
#[cfg(feature = "gpu")]
pub fn run(args: RasterArgs) -> Result<()> {
    use std::time::Instant;

    use phongref::geometry::Geometry;
    use phongref::gpu::{Gpu, GpuRasterizer};
    use phongref::raster::Mode;
    use phongref::scene::Scene;

    use super::output::{self, Progress};

    let mode: Mode = args.mode.into();
    let (exr, png) = output::image_paths(&args.scene, &args.out, &format!("-wgpu-{mode}"))?;
    if args.repeat == 0 {
        return Err(Error::Usage("--repeat must be at least 1".into()));
    }
    if args.explain {
        return Err(Error::Usage(
            "--explain shows the CPU rasterizer's plan; the wgpu shaders evaluate every term"
                .into(),
        ));
    }
    let threads = super::args::threads(args.out.threads)?;
    let start = Instant::now();
    let (loaded, threads) = phongref::threads::with_threads(threads, || {
        let scene = Scene::load(&args.scene)?;
        phongref::budget::Estimate::raster_gpu(&scene).check()?;
        for out in std::iter::once(exr.as_path()).chain(png.as_deref()) {
            output::not_an_input(out, scene.input_files())?;
        }
        let geometry = Geometry::build(&scene, true);
        Ok::<_, Error>((scene, geometry))
    })?;
    let (scene, geometry) = loaded?;
    let gpu = Gpu::new(args.adapter.as_deref())?;
    let rasterizer = GpuRasterizer::new(&gpu, &scene, &geometry)?;
    drop(geometry);
    let cancel = super::cancel_token();
    rasterizer.prepare(mode)?;
    let load_s = start.elapsed().as_secs_f64();
    let progress = Progress::new(args.repeat as u64);
    let frames = rasterizer.draw_timed_cancellable(mode, args.repeat, &|| progress.inc(1), cancel);
    progress.finish();
    let frames = frames?;
    let info = gpu.info();
    let described = format!(
        "raster backend=wgpu adapter={:?} mode={mode} two_sided={} precision=f32 shadows=false",
        info.name, scene.render.two_sided
    );
    let paths = (exr.as_path(), png.as_deref());
    output::write_images(
        &frames.film,
        &frames.stats.repairs,
        &scene,
        &described,
        paths,
        args.out.srgb,
    )?;
    if args.out.json {
        println!("{}", json(mode, &frames, load_s, threads, info));
    } else {
        let s = &frames.stats;
        println!(
            "{}: {}x{} {mode} on wgpu, {}, in {:.3} ms (median of {}, {}; load {load_s:.3} s), {} triangles, {} pixels shaded",
            exr.display(),
            frames.film.width,
            frames.film.height,
            info.label(),
            frames.frame_ms,
            args.repeat,
            frames.timing.name(),
            s.triangles,
            s.pixels_shaded,
        );
    }
    Ok(())
}

/// `raster --backend wgpu --json`: the CPU backend's keys, with the
/// backend, the adapter and how frames were timed.
#[cfg(feature = "gpu")]
fn json(
    mode: phongref::raster::Mode,
    frames: &phongref::gpu::GpuFrames,
    load_s: f64,
    threads: usize,
    adapter: &phongref::gpu::AdapterInfo,
) -> serde_json::Value {
    let s = &frames.stats;
    serde_json::json!({
        "mode": mode.name(),
        "triangles": s.triangles,
        "pixels_shaded": s.pixels_shaded,
        "load_s": load_s,
        "frame_ms": frames.frame_ms,
        "frame_timing": frames.timing.name(),
        "threads": threads,
        "nan_values": s.repairs.nan_values,
        "saturated_values": s.repairs.saturated_values,
        "backend": "wgpu",
        "adapter": adapter,
    })
}
