//! `phongref.render` (the reference ray cast) and `phongref.raster` (the
//! CPU rasterizer in a shading mode), as arrays.

use std::num::NonZeroUsize;
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;

use crate::errors::{to_py, value_error, Origin};
use crate::image::to_array;
use crate::interrupt;
use crate::json::{self, NonFinite};
use crate::scene::Scene;
use phongref::budget::Estimate;
use phongref::{Cancel, Film, Mode, Precision, Prepared, Rasterizer, RenderOptions};

/// What one render asks for beyond the scene: the command line's render
/// flags.
struct Request {
    scene: phongref::Scene,
    options: RenderOptions,
    tessellate: bool,
    threads: Option<NonZeroUsize>,
    load_s: f64,
}

/// A finished render: the image and `render --json`'s summary.
struct Rendered {
    film: Film,
    summary: serde_json::Value,
}

/// Ray-casts a scene: the reference image, f64 (or f32) lighting, shadow
/// rays, as an (H, W, 4) float32 array of R, G, B and coverage, row 0 the
/// top row; bit for bit the EXR `phongref render` writes.
///
/// `spp` (samples per pixel, a square), `light_samples` (per area light)
/// and `shadows` override the scene's settings; None keeps them.
/// `precision` is "f64" (the reference) or "f32". `threads` is the number
/// of worker threads (None: all cores); the image does not depend on it.
/// `tessellate` ray-casts the rasterizer's triangles instead of exact
/// spheres. With `return_stats`, returns `(image, stats)` where `stats` is
/// the dict `render --json` prints (`render_s`, `primary_rays`,
/// `shadow_rays`, `mrays`, ...).
///
/// The render runs without the GIL; Ctrl-C stops it (between tiles,
/// samples and light samples) and raises KeyboardInterrupt. A render that
/// cannot fit in memory raises MemoryError before anything large is
/// allocated, as `phongref render` refuses it.
#[pyfunction]
#[pyo3(signature = (scene, *, spp=None, light_samples=None, shadows=None, precision="f64", threads=None, tessellate=false, return_stats=false))]
#[allow(clippy::too_many_arguments)] // Python's keywords
pub fn render<'py>(
    py: Python<'py>,
    scene: &Scene,
    spp: Option<i64>,
    light_samples: Option<i64>,
    shadows: Option<bool>,
    precision: &str,
    threads: Option<i64>,
    tessellate: bool,
    return_stats: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let mut chosen = scene.scene.clone();
    if shadows == Some(true) {
        chosen.render.shadows = true;
    }
    let options = RenderOptions {
        precision: parse_precision(precision)?,
        // As `--no-shadows`.
        no_shadows: shadows == Some(false),
        samples_per_pixel: count("spp", spp)?,
        light_samples: count("light_samples", light_samples)?,
        ..RenderOptions::default()
    };
    options.check().map_err(|e| to_py(py, e, Origin::Other))?;
    let request = Request {
        scene: chosen,
        options,
        tessellate,
        threads: thread_count(threads)?,
        load_s: scene.load_s,
    };
    let done = interrupt::run(py, move |cancel| ray_cast(request, cancel))?
        .map_err(|e| to_py(py, e, Origin::Other))?;
    let image = to_array(py, done.film).into_any();
    if return_stats {
        let stats = json::to_py(py, &done.summary, NonFinite::Strings)?;
        (image, stats).into_bound_py_any(py)
    } else {
        Ok(image)
    }
}

/// Builds the BVH and renders, on `request.threads` workers, as `phongref
/// render` does: refused first when it cannot fit in memory
/// (`Error::Memory`), stopped soon after `cancel` is set
/// (`Error::Cancelled`).
fn ray_cast(request: Request, cancel: &Cancel) -> phongref::Result<Rendered> {
    let threads = request.threads;
    let (rendered, threads) = phongref::threads::with_threads(threads, || {
        let workers = rayon::current_num_threads();
        Estimate::render(
            &request.scene,
            request.tessellate,
            &request.options,
            workers,
        )
        .check()?;
        let prepared = Prepared::from_scene(request.scene, request.tessellate, request.load_s);
        let start = Instant::now();
        let (film, stats) = prepared.render_cancellable(&request.options, &|_| {}, cancel)?;
        Ok::<_, phongref::Error>((prepared, film, stats, start.elapsed().as_secs_f64()))
    })?;
    let (prepared, film, stats, render_s) = rendered?;
    let summary =
        phongref::pipeline::RenderSummary::new(&prepared, &stats, render_s, threads).json();
    Ok(Rendered { film, summary })
}

/// Rasterizes a scene in a shading mode ("flat", "gouraud" or "phong")
/// with phongref's CPU rasterizer (`backend="cpu"`, the only one), as an
/// (H, W, 4) float32 array like `render`'s: bit for bit the EXR `phongref
/// raster` writes. Analytic spheres are drawn as their tessellation.
/// Runs without the GIL; Ctrl-C stops it between passes and raises
/// KeyboardInterrupt. Work that cannot fit in memory raises MemoryError
/// before anything large is allocated.
#[pyfunction]
#[pyo3(signature = (scene, mode="phong", backend="cpu", *, threads=None))]
pub fn raster<'py>(
    py: Python<'py>,
    scene: &Scene,
    mode: &str,
    backend: &str,
    threads: Option<i64>,
) -> PyResult<Bound<'py, PyAny>> {
    let mode = parse_mode(mode)?;
    if backend != "cpu" {
        return Err(value_error(format!(
            "backend must be \"cpu\", not {backend:?}"
        )));
    }
    let threads = thread_count(threads)?;
    let scene = scene.scene.clone();
    let (drawn, _) = interrupt::run(py, move |cancel| {
        phongref::threads::with_threads(threads, || {
            Estimate::raster(&scene).check()?;
            let geometry = phongref::geometry::Geometry::build(&scene, true);
            Rasterizer::new(&scene, &geometry).draw_timed_cancellable(mode, 1, &|| {}, cancel)
        })
    })?
    .map_err(|e| to_py(py, e, Origin::Other))?;
    let timed = drawn.map_err(|e| to_py(py, e, Origin::Other))?;
    Ok(to_array(py, timed.film).into_any())
}

fn parse_precision(name: &str) -> PyResult<Precision> {
    match name {
        "f64" => Ok(Precision::F64),
        "f32" => Ok(Precision::F32),
        _ => Err(value_error(format!(
            "precision must be \"f64\" or \"f32\", not {name:?}"
        ))),
    }
}

fn parse_mode(name: &str) -> PyResult<Mode> {
    [Mode::Flat, Mode::Gouraud, Mode::Phong]
        .into_iter()
        .find(|m| m.name() == name)
        .ok_or_else(|| {
            value_error(format!(
                "mode must be \"flat\", \"gouraud\" or \"phong\", not {name:?}"
            ))
        })
}

/// A sample count given from Python: None, or a whole number that fits
/// (the range checks after it are the library's).
fn count(name: &str, n: Option<i64>) -> PyResult<Option<u32>> {
    n.map(|n| {
        u32::try_from(n)
            .map_err(|_| value_error(format!("{name} must be from 1 to {}, not {n}", u32::MAX)))
    })
    .transpose()
}

/// `threads`: None (all cores) or at least 1.
fn thread_count(n: Option<i64>) -> PyResult<Option<NonZeroUsize>> {
    n.map(|n| {
        usize::try_from(n)
            .ok()
            .and_then(NonZeroUsize::new)
            .ok_or_else(|| value_error(format!("threads must be at least 1, not {n}")))
    })
    .transpose()
}
