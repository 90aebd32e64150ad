//! Images between phongref's `Film` and numpy: arrays of shape (H, W, 4),
//! float32, channels R, G, B and coverage, row 0 the top row; and the
//! image files phongref reads and writes.

use std::path::PathBuf;

use numpy::ndarray::{Array3, ArrayViewD, Ix3};
use numpy::{AllowTypeChange, PyArray3, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::{to_py, value_error, Origin};
use phongref::Film;

/// `film` as an (H, W, 4) float32 array that owns the pixels Rust made:
/// numpy's array is a view of them, not a copy.
pub fn to_array(py: Python<'_>, film: Film) -> Bound<'_, PyArray3<f32>> {
    let (w, h) = (film.width as usize, film.height as usize);
    let mut rgba = Vec::with_capacity(4 * w * h);
    for (rgb, &a) in film.rgb.chunks_exact(3).zip(&film.alpha) {
        rgba.extend_from_slice(rgb);
        rgba.push(a);
    }
    // The length is 4 w h by construction.
    let array =
        Array3::from_shape_vec((h, w, 4), rgba).unwrap_or_else(|_| Array3::zeros((h, w, 4)));
    PyArray3::from_owned_array(py, array)
}

/// An (H, W, 3) or (H, W, 4) array as a film (coverage 1 when there are
/// three channels). `what` names the array in errors.
pub fn from_array(pixels: ArrayViewD<'_, f32>, what: &str) -> PyResult<Film> {
    let shape: Vec<String> = pixels.shape().iter().map(usize::to_string).collect();
    // As Python prints a shape: (2, 2), (5,), ().
    let shape = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.join(", ")),
    };
    let pixels = match pixels.into_dimensionality::<Ix3>() {
        Ok(p) if matches!(p.dim(), (1.., 1.., 3 | 4)) => p,
        _ => {
            return Err(value_error(format!(
            "{what}: expected an array of shape (H, W, 3) or (H, W, 4) with H, W >= 1, not {shape}"
        )))
        }
    };
    let (h, w, c) = pixels.dim();
    let side = |n: usize| {
        u32::try_from(n).map_err(|_| value_error(format!("{what}: {n} pixels is too many")))
    };
    let mut film = Film::new(side(w)?, side(h)?);
    for y in 0..h {
        for x in 0..w {
            let p = |k: usize| pixels[[y, x, k]];
            let coverage = if c == 4 { p(3) } else { 1.0 };
            film.set(x as u32, y as u32, [p(0), p(1), p(2)], coverage);
        }
    }
    Ok(film)
}

/// An image given from Python: a path to an EXR or PNG file, or an array.
pub enum ImageArg<'py> {
    /// A file to read.
    Path(PathBuf),
    /// Pixels, converted to float32 if they are not.
    Array(PyArrayLikeDyn<'py, f32, AllowTypeChange>),
}

impl<'py> FromPyObject<'_, 'py> for ImageArg<'py> {
    type Error = PyErr;

    fn extract(ob: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        if let Ok(path) = ob.extract::<PathBuf>() {
            return Ok(ImageArg::Path(path));
        }
        match ob.extract::<PyArrayLikeDyn<'py, f32, AllowTypeChange>>() {
            Ok(array) => Ok(ImageArg::Array(array)),
            Err(_) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "expected a path or an array of shape (H, W, 3) or (H, W, 4), not {}",
                describe(&ob)
            ))),
        }
    }
}

/// `a 2-d float64 array`, `a str`: what was passed instead of an image.
fn describe(ob: &Borrowed<'_, '_, PyAny>) -> String {
    if let Ok(array) = ob.cast::<numpy::PyUntypedArray>() {
        return format!("a {}-d {} array", array.ndim(), array.dtype());
    }
    match ob.get_type().name() {
        Ok(name) => format!("a {name}"),
        Err(_) => "that".into(),
    }
}

impl ImageArg<'_> {
    /// The file, when one was given.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            ImageArg::Path(path) => Some(path),
            ImageArg::Array(_) => None,
        }
    }

    /// The film: read (`srgb` decodes a PNG's curve) or converted.
    pub fn film(&self, py: Python<'_>, srgb: bool, what: &str) -> PyResult<Film> {
        match self {
            ImageArg::Path(path) => py
                .detach(|| phongref::oracle::read_image(path, srgb))
                .map_err(|e| to_py(py, e, Origin::Other)),
            ImageArg::Array(array) => from_array(array.as_array(), what),
        }
    }
}

/// Reads an image as phongref reads one for `compare`: an EXR (by its
/// extension; linear; coverage from its A channel, 1 without) or a PNG
/// (value / max, sRGB-decoded when `srgb`; coverage 1). Returns an
/// (H, W, 4) float32 array: R, G, B, coverage.
#[pyfunction]
#[pyo3(signature = (path, *, srgb=false))]
pub fn read_image(py: Python<'_>, path: PathBuf, srgb: bool) -> PyResult<Bound<'_, PyArray3<f32>>> {
    let film = ImageArg::Path(path).film(py, srgb, "image")?;
    Ok(to_array(py, film))
}

/// Writes an (H, W, 3) or (H, W, 4) array (converted to float32; coverage
/// 1 when there are three channels) as phongref writes its EXRs: f32
/// channels R, G, B, A, raw linear values. `attributes` become text header
/// attributes. The write is atomic: a failed one leaves no file.
#[pyfunction]
#[pyo3(signature = (path, image, *, attributes=None))]
pub fn write_exr(
    py: Python<'_>,
    path: PathBuf,
    image: PyArrayLikeDyn<'_, f32, AllowTypeChange>,
    attributes: Option<Vec<(String, String)>>,
) -> PyResult<()> {
    let film = from_array(image.as_array(), "image")?;
    let attributes = attributes.unwrap_or_default();
    py.detach(|| film.write_exr(&path, &attributes))
        .map_err(|e| to_py(py, e, Origin::Other))
}

/// Writes the R, G, B channels of an (H, W, 3) or (H, W, 4) array as an
/// 8-bit PNG as phongref writes its PNGs: `floor(255 * clamp(v, 0, 1) +
/// 0.5)`, after the sRGB curve when `srgb`. Atomic like `write_exr`.
#[pyfunction]
#[pyo3(signature = (path, image, *, srgb=false))]
pub fn write_png(
    py: Python<'_>,
    path: PathBuf,
    image: PyArrayLikeDyn<'_, f32, AllowTypeChange>,
    srgb: bool,
) -> PyResult<()> {
    let film = from_array(image.as_array(), "image")?;
    py.detach(|| film.write_png(&path, srgb))
        .map_err(|e| to_py(py, e, Origin::Other))
}
