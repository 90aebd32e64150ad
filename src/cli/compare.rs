//! `phongref compare`: an image against a reference, idiff's way.

use std::path::Path;
use std::process::ExitCode;

use phongref::film::Film;
use phongref::oracle;
use phongref::{Error, Result};

use super::args::CompareArgs;
use super::output;

/// Compares, writes the heatmap if asked, prints the report or JSON; exit 1
/// on FAILURE.
pub fn run(a: CompareArgs) -> Result<ExitCode> {
    if let Some(h) = &a.heatmap {
        phongref::film::check_output(h)?;
        let mask = a.mask.as_deref().map(Path::new);
        let inputs = [Some(a.reference.as_path()), Some(a.image.as_path()), mask];
        output::not_an_input(h, inputs.into_iter().flatten())?;
    }
    if let Some(v) = a.heatmap_max.filter(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(Error::Usage(format!("--heatmap-max must be > 0, not {v}")));
    }
    let images = [
        (a.reference.as_path(), oracle::declared_size(&a.reference)?),
        (a.image.as_path(), oracle::declared_size(&a.image)?),
    ];
    phongref::budget::Estimate::compare(&images).check()?;
    let reference = oracle::read_image(&a.reference, a.srgb)?;
    let image = oracle::read_image(&a.image, a.srgb)?;
    oracle::check_same_size(&reference, &name(&a.reference), &image, &name(&a.image))?;
    let options = options(&a, &reference)?;
    let metrics = oracle::compare(&reference, &image, &options)?;
    if let Some(h) = &a.heatmap {
        oracle::write_heatmap(h, &reference, &image, &options.mask, a.heatmap_max)?;
    }
    if a.json {
        output::emit(&format!("{}\n", oracle::json(&metrics)))?;
    } else {
        let text = oracle::report(&metrics, &name(&a.reference), &name(&a.image));
        output::emit(&text)?;
    }
    Ok(match metrics.verdict {
        oracle::Verdict::Failure => ExitCode::from(1),
        _ => ExitCode::SUCCESS,
    })
}

/// The idiff thresholds asked for, if any idiff option was given.
fn idiff_thresholds(a: &CompareArgs) -> Option<oracle::IdiffThresholds> {
    let given = a.fail.is_some()
        || a.failpercent.is_some()
        || a.hardfail.is_some()
        || a.allowfailures.is_some()
        || a.warn.is_some()
        || a.warnpercent.is_some()
        || a.hardwarn.is_some();
    let d = oracle::IdiffThresholds::default();
    given.then(|| oracle::IdiffThresholds {
        fail: a.fail.unwrap_or(d.fail),
        fail_percent: a.failpercent.unwrap_or(d.fail_percent),
        hard_fail: a.hardfail.unwrap_or(d.hard_fail),
        warn: a.warn.unwrap_or(d.warn),
        warn_percent: a.warnpercent.unwrap_or(d.warn_percent),
        hard_warn: a.hardwarn.unwrap_or(d.hard_warn),
        allow_failures: a.allowfailures.unwrap_or(d.allow_failures),
    })
}

fn options(a: &CompareArgs, reference: &Film) -> Result<oracle::Options> {
    let mut limits = Vec::new();
    for spec in &a.fail_above {
        limits.push(limit(spec, false)?);
    }
    for spec in &a.fail_below {
        limits.push(limit(spec, true)?);
    }
    let mask = match &a.mask {
        None => oracle::Mask::All,
        Some(p) if p.is_empty() => oracle::Mask::ReferenceCoverage,
        Some(p) if p == "interior" => oracle::Mask::Interior(1),
        Some(p) if p.to_string_lossy().starts_with("interior=") => {
            let n = p.to_string_lossy()["interior=".len()..].to_string();
            let n = n.parse().map_err(|_| {
                Error::Usage(format!("--mask interior=N: `{n}` is not a whole number"))
            })?;
            oracle::Mask::Interior(n)
        }
        Some(p) => {
            let p = Path::new(p);
            let mask = oracle::read_image(p, false)?;
            oracle::check_same_size(reference, &name(&a.reference), &mask, &name(p))?;
            oracle::Mask::Image(mask)
        }
    };
    Ok(oracle::Options {
        mask,
        thresholds: oracle::Thresholds {
            idiff: idiff_thresholds(a),
            limits,
        },
        flip_ppd: a.flip_ppd,
    })
}

/// `--fail-above SPEC` or `--fail-below SPEC`; an error names the flag and,
/// when the limit belongs to the other one, says so.
fn limit(spec: &str, below: bool) -> Result<oracle::Limit> {
    let (flag, other) = if below {
        ("--fail-below", "--fail-above")
    } else {
        ("--fail-above", "--fail-below")
    };
    oracle::Limit::parse(spec, below).map_err(|e| {
        let hint = match oracle::Limit::parse(spec, !below) {
            Ok(_) => format!(": use {other} {spec}"),
            Err(_) => String::new(),
        };
        Error::Usage(format!("{flag} {spec}: {e}{hint}"))
    })
}

fn name(p: &Path) -> String {
    p.display().to_string()
}
