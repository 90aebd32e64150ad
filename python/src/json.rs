//! The library's JSON values (what the command line prints with `--json`)
//! as Python objects: objects as dicts in the same key order, arrays as
//! lists, integers as ints, other numbers as floats.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::IntoPyObjectExt;
use serde_json::Value;

/// How the strings `"inf"`, `"-inf"` and `"nan"` are taken.
#[derive(Clone, Copy)]
pub enum NonFinite {
    /// As strings: the value as the command line prints it.
    Strings,
    /// As the floats they stand for. The comparison's JSON writes
    /// non-finite metrics so (JSON has no such numbers); only its number
    /// fields can hold these words.
    Floats,
}

/// `value` as a Python object.
pub fn to_py<'py>(py: Python<'py>, value: &Value, words: NonFinite) -> PyResult<Bound<'py, PyAny>> {
    match value {
        Value::Null => Ok(py.None().into_bound(py)),
        Value::Bool(b) => b.into_bound_py_any(py),
        Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.into_bound_py_any(py),
            (None, Some(i), _) => i.into_bound_py_any(py),
            (None, None, f) => f.unwrap_or(f64::NAN).into_bound_py_any(py),
        },
        Value::String(s) => match (words, non_finite(s)) {
            (NonFinite::Floats, Some(f)) => f.into_bound_py_any(py),
            _ => s.into_bound_py_any(py),
        },
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_py(py, item, words)?)?;
            }
            Ok(list.into_any())
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, to_py(py, v, words)?)?;
            }
            Ok(dict.into_any())
        }
    }
}

/// The float a JSON non-finite word stands for.
fn non_finite(s: &str) -> Option<f64> {
    match s {
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        "nan" => Some(f64::NAN),
        _ => None,
    }
}
