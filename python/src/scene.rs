//! `phongref.Scene`, `phongref.load_scene`: a validated scene, loaded once
//! and rendered or rasterized as often as wanted.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pyo3::prelude::*;

use crate::errors::{to_py, Origin};
use crate::json::{self, NonFinite};

/// A validated scene (docs/scene-format.md): every default applied, every
/// mesh loaded. Made by `load_scene(path)` or `Scene.from_toml(text)`.
#[pyclass(module = "phongref", frozen)]
pub struct Scene {
    pub(crate) scene: phongref::Scene,
    /// Seconds its loading took (the `load_s` of the render statistics).
    pub(crate) load_s: f64,
}

impl Scene {
    fn load(py: Python<'_>, file: &Path, text: Option<&str>) -> PyResult<Scene> {
        let start = Instant::now();
        let loaded = py.detach(|| match text {
            Some(text) => phongref::Scene::from_source(file, text),
            None => phongref::Scene::load(file),
        });
        let scene = loaded.map_err(|e| to_py(py, e, Origin::Scene))?;
        Ok(Scene {
            scene,
            load_s: start.elapsed().as_secs_f64(),
        })
    }
}

#[pymethods]
impl Scene {
    /// Parses and validates scene TOML. Mesh paths in it are relative to
    /// `base_dir` (default: the current folder); errors name the text as
    /// `<string>` (inside `base_dir` when given).
    #[staticmethod]
    #[pyo3(signature = (text, base_dir=None))]
    fn from_toml(py: Python<'_>, text: &str, base_dir: Option<PathBuf>) -> PyResult<Scene> {
        let file = match base_dir {
            Some(dir) => dir.join("<string>"),
            None => PathBuf::from("<string>"),
        };
        Scene::load(py, &file, Some(text))
    }

    /// The resolved scene as `phongref scene --json` prints it: camera,
    /// viewport, the OpenGL and WebGPU matrices (column-major lists),
    /// render settings, lights, materials, objects, triangles.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = py.detach(|| phongref::export::scene_json(&self.scene));
        json::to_py(py, &value, NonFinite::Strings)
    }

    /// The scene file (`<string>` for text).
    #[getter]
    fn path(&self) -> String {
        self.scene.file.display().to_string()
    }

    /// Image width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.scene.camera.width
    }

    /// Image height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.scene.camera.height
    }

    /// SHA-256 of the scene text, hex.
    #[getter]
    fn sha256(&self) -> &str {
        &self.scene.sha256
    }

    fn __repr__(&self) -> String {
        let s = &self.scene;
        format!(
            "<phongref.Scene {:?} {}x{}, {} lights, {} objects>",
            s.file.display().to_string(),
            s.camera.width,
            s.camera.height,
            s.lights.len(),
            s.objects.len()
        )
    }
}

/// Reads, parses and validates a scene file (`.toml` or `.json`) and the
/// meshes it names. Raises `SceneError` (with `file`, `line`, `key`) for a
/// scene phongref cannot use, `OSError` for a file it cannot read.
#[pyfunction]
pub fn load_scene(py: Python<'_>, path: PathBuf) -> PyResult<Scene> {
    Scene::load(py, &path, None)
}
