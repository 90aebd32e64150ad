//! The `phongref` Python module: the reference renderer, the rasterizer
//! and the oracle of the phongref crate, with numpy arrays for images and
//! dicts for what the command line prints with `--json`.
//!
//! Thin over the library, as the command line is: every value comes from
//! the same library function the command line calls (`export::scene_json`,
//! `pipeline::RenderSummary`, `oracle::json`), so the two cannot diverge.
//! The API, typed, is `phongref.pyi`; docs/python.md describes it.

#![deny(unsafe_code)]

mod compare;
mod errors;
mod image;
mod interrupt;
mod json;
mod render;
mod scene;

use pyo3::prelude::*;

/// phongref: the reference ray caster for the Phong and Blinn-Phong
/// models, its rasterizer and its image oracle. Images are numpy arrays of
/// shape (H, W, 4), float32: R, G, B and coverage, row 0 at the top.
#[pymodule]
#[pyo3(name = "phongref")]
fn phongref_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scene::Scene>()?;
    m.add_function(wrap_pyfunction!(scene::load_scene, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(render::raster, m)?)?;
    m.add_function(wrap_pyfunction!(compare::compare, m)?)?;
    m.add_function(wrap_pyfunction!(image::read_image, m)?)?;
    m.add_function(wrap_pyfunction!(image::write_exr, m)?)?;
    m.add_function(wrap_pyfunction!(image::write_png, m)?)?;
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    Ok(())
}
