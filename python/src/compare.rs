//! `phongref.compare`: the oracle, `phongref compare --json` as a dict.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::errors::{to_py, value_error, Origin};
use crate::image::ImageArg;
use crate::interrupt;
use crate::json::{self, NonFinite};
use phongref::oracle::{self, IdiffOptions, Limit, Mask};

/// Compares `image` with `reference` (each a path to an EXR or PNG, or an
/// (H, W, 3|4) array; the same size) as `phongref compare --json` does and
/// returns its object as a dict, key for key and value for value, except
/// that a non-finite metric (the infinite PSNR of identical images) is a
/// float, not a string. Its keys: rmse, mae, max_abs, max_at (x, y,
/// channel, reference, image), psnr, mean_rel, flip_mean, pixels,
/// over_fail, over_warn, verdict ("PASS", "WARNING" or "FAILURE").
///
/// `mask`: None (every pixel), "coverage" (pixels the reference covers),
/// "interior" or "interior=N" (away from edges; the reference must be an
/// EXR rendered with `--aov depth,prim`), or a mask image (path or array:
/// white is compared). `srgb` decodes PNG inputs with the sRGB curve.
/// idiff's thresholds: `fail`, `failpercent`, `hardfail`, `allowfailures`,
/// `warn`, `warnpercent`, `hardwarn`. Metric limits: `fail_above` (a dict
/// such as {"rmse": 0.01}, or "METRIC=VALUE" strings) and `fail_below`
/// ({"psnr": 40}). `flip_ppd`: FLIP's pixels per degree. `heatmap`: a PNG
/// path for the per-pixel error map, scaled to `heatmap_max` (default:
/// the largest error); it may not be one of the images or the mask
/// (through whatever link: ValueError).
///
/// The verdict is in the dict; nothing is raised for a FAILURE. Bad
/// arguments raise ValueError, unreadable images InputError or OSError.
#[pyfunction]
#[pyo3(signature = (reference, image, *, mask=None, srgb=false, fail=None, failpercent=None, hardfail=None, allowfailures=None, warn=None, warnpercent=None, hardwarn=None, fail_above=None, fail_below=None, flip_ppd=67.0, heatmap=None, heatmap_max=None))]
#[allow(clippy::too_many_arguments)] // Python's keywords, as the CLI's flags
pub fn compare<'py>(
    py: Python<'py>,
    reference: ImageArg<'py>,
    image: ImageArg<'py>,
    mask: Option<Bound<'py, PyAny>>,
    srgb: bool,
    fail: Option<f64>,
    failpercent: Option<f64>,
    hardfail: Option<f64>,
    allowfailures: Option<u64>,
    warn: Option<f64>,
    warnpercent: Option<f64>,
    hardwarn: Option<f64>,
    fail_above: Option<Bound<'py, PyAny>>,
    fail_below: Option<Bound<'py, PyAny>>,
    flip_ppd: f32,
    heatmap: Option<PathBuf>,
    heatmap_max: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    if let Some(h) = &heatmap {
        let mut inputs: Vec<&Path> = [&reference, &image]
            .iter()
            .filter_map(|a| a.path())
            .collect();
        let mask_file = mask.as_ref().and_then(mask_path);
        inputs.extend(mask_file.as_deref());
        phongref::film::check_output(h)
            .and_then(|()| phongref::film::not_an_input(h, inputs))
            .map_err(|e| to_py(py, e, Origin::Other))?;
    }
    if let Some(v) = heatmap_max.filter(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(value_error(format!("heatmap_max must be > 0, not {v}")));
    }
    let reference = reference.film(py, srgb, "reference")?;
    let image = image.film(py, srgb, "image")?;
    let mut broken_by = limits(fail_above.as_ref(), false)?;
    broken_by.extend(limits(fail_below.as_ref(), true)?);
    let options = oracle::Options {
        mask: mask_arg(py, mask.as_ref())?,
        thresholds: oracle::Thresholds {
            idiff: IdiffOptions {
                fail,
                fail_percent: failpercent,
                hard_fail: hardfail,
                warn,
                warn_percent: warnpercent,
                hard_warn: hardwarn,
                allow_failures: allowfailures,
            }
            .thresholds(),
            limits: broken_by,
        },
        flip_ppd,
    };
    let metrics = interrupt::run(py, move |_| {
        let metrics = oracle::compare(&reference, &image, &options)?;
        if let Some(h) = &heatmap {
            oracle::write_heatmap(h, &reference, &image, &options.mask, heatmap_max)?;
        }
        Ok(metrics)
    })?
    .map_err(|e| to_py(py, e, Origin::Other))?;
    json::to_py(py, &oracle::json(&metrics), NonFinite::Floats)
}

/// The file a `mask` argument names, if it names one (not a mask word).
fn mask_path(mask: &Bound<'_, PyAny>) -> Option<PathBuf> {
    let path: PathBuf = mask.extract().ok()?;
    let word = path.to_str().unwrap_or_default();
    (word != "coverage" && Mask::interior_named(word).is_none()).then_some(path)
}

/// The `mask` argument: see [`compare`].
fn mask_arg(py: Python<'_>, mask: Option<&Bound<'_, PyAny>>) -> PyResult<Mask> {
    let Some(mask) = mask else {
        return Ok(Mask::All);
    };
    if mask.is_instance_of::<PyString>() {
        let word: String = mask.extract()?;
        if word == "coverage" {
            return Ok(Mask::ReferenceCoverage);
        }
        if let Some(interior) = Mask::interior_named(&word) {
            return interior.map_err(|e| value_error(format!("mask {e}")));
        }
    }
    let film = mask.extract::<ImageArg<'_>>()?.film(py, false, "mask")?;
    Ok(Mask::Image(film))
}

/// `fail_above` or `fail_below`: a dict of metric to value, one
/// "METRIC=VALUE" string or a sequence of them.
fn limits(given: Option<&Bound<'_, PyAny>>, below: bool) -> PyResult<Vec<Limit>> {
    let Some(given) = given else {
        return Ok(Vec::new());
    };
    let specs: Vec<String> = if let Ok(dict) = given.cast::<PyDict>() {
        let mut specs = Vec::new();
        for (metric, value) in dict.iter() {
            let (metric, value): (String, f64) = (metric.extract()?, value.extract()?);
            // Rust prints the shortest decimal that parses back to `value`.
            specs.push(format!("{metric}={value}"));
        }
        specs
    } else if let Ok(one) = given.extract::<String>() {
        vec![one]
    } else {
        given.extract()?
    };
    let (name, other) = if below {
        ("fail_below", "fail_above")
    } else {
        ("fail_above", "fail_below")
    };
    specs
        .iter()
        .map(|spec| {
            Limit::parse(spec, below).map_err(|e| {
                let hint = match Limit::parse(spec, !below) {
                    Ok(_) => format!(": give it as {other}"),
                    Err(_) => String::new(),
                };
                value_error(format!("{name} {spec}: {e}{hint}"))
            })
        })
        .collect()
}
