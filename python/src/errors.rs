//! phongref's errors as Python exceptions.
//!
//! | `phongref::Error` | Python |
//! |---|---|
//! | `Input` (a scene, mesh or image that cannot be used) | `SceneError` from the scene loaders, `InputError` elsewhere; both `ValueError`s with `file`, `line`, `key` and `message` |
//! | `Usage` (an argument out of its range) | `ValueError` |
//! | `Io` | `OSError` (its errno subclass: `FileNotFoundError`, ...) with `filename` |
//! | `Memory` (work that cannot fit, refused before it allocates) | `MemoryError` |
//! | `Cancelled` (Ctrl-C: the token [`crate::interrupt::run`] sets) | `KeyboardInterrupt` |
//! | `Gpu`, `Internal` | `RuntimeError` |
//!
//! Under abi3 an exception class with fields cannot be a `#[pyclass]`, so
//! the classes come from `create_exception!` and the location is set on
//! each instance as attributes.

use std::path::Path;

use pyo3::exceptions::{
    PyKeyboardInterrupt, PyMemoryError, PyOSError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;

pyo3::create_exception!(
    phongref,
    InputError,
    PyValueError,
    "An input phongref cannot use: a scene, mesh or image file, or scene text. \
     `file`, `line` and `key` say where (each None when unknown), `message` what."
);
pyo3::create_exception!(
    phongref,
    SceneError,
    InputError,
    "A scene (or a mesh it names) that phongref cannot use; see InputError."
);

/// Which loader failed: it picks the class of an input error.
#[derive(Clone, Copy)]
pub enum Origin {
    /// Loading or parsing a scene.
    Scene,
    /// Anything else: images, masks.
    Other,
}

/// The Python exception for `e`.
pub fn to_py(py: Python<'_>, e: phongref::Error, origin: Origin) -> PyErr {
    match e {
        phongref::Error::Input {
            ref at,
            ref message,
        } => {
            let err = match origin {
                Origin::Scene => SceneError::new_err(e.to_string()),
                Origin::Other => InputError::new_err(e.to_string()),
            };
            let value = err.value(py);
            let file = at.file.as_deref().map(|f| f.display().to_string());
            let located = value
                .setattr("file", file)
                .and_then(|()| value.setattr("line", at.line))
                .and_then(|()| value.setattr("key", at.key.as_deref()))
                .and_then(|()| value.setattr("message", message.as_str()));
            match located {
                Ok(()) => err,
                Err(failed) => failed,
            }
        }
        phongref::Error::Io {
            ref path,
            ref source,
        } => os_error(path, source),
        phongref::Error::Usage(message) => PyValueError::new_err(message),
        phongref::Error::Memory(_) => PyMemoryError::new_err(e.to_string()),
        phongref::Error::Cancelled => PyKeyboardInterrupt::new_err(e.to_string()),
        phongref::Error::Gpu(_) | phongref::Error::Internal(_) => {
            PyRuntimeError::new_err(e.to_string())
        }
    }
}

/// `OSError(errno, strerror, filename)`, which Python turns into the
/// errno's subclass; an error without an errno keeps its words.
fn os_error(path: &Path, source: &std::io::Error) -> PyErr {
    let filename = path.display().to_string();
    let words = source.to_string();
    match source.raw_os_error() {
        Some(errno) => {
            // Rust appends " (os error N)"; Python prints the errno itself.
            let words = match words.rfind(" (os error ") {
                Some(i) => words[..i].to_string(),
                None => words,
            };
            PyOSError::new_err((errno, words, filename))
        }
        None => PyOSError::new_err(format!("{filename}: {words}")),
    }
}

/// `ValueError(message)`: for arguments this package checks itself.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}
