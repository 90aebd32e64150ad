//! `phongref compare`: an image against a reference, idiff's way.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use phongref::corpus::compare_dir::{self, Case, DirOptions, Pair};
use phongref::corpus::junit;
use phongref::film::Film;
use phongref::oracle;
use phongref::{Error, Result};

use super::args::CompareArgs;
use super::output;
use super::progress::SceneProgress;

/// Compares, writes the heatmap if asked, prints the report or JSON; exit 1
/// on FAILURE.
pub fn run(a: CompareArgs) -> Result<ExitCode> {
    if let Some(code) = folders(&a)? {
        return Ok(code);
    }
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
    let options = options(&a, Some(&reference))?;
    let metrics = oracle::compare(&reference, &image, &options)?;
    if let Some(h) = &a.heatmap {
        // A signal during the write removes its temporary file.
        super::cancel_token();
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

/// The comparison options the flags ask for; a mask image needs the
/// `reference` it must match (there is none for folders).
fn options(a: &CompareArgs, reference: Option<&Film>) -> Result<oracle::Options> {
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
            let reference = reference.ok_or_else(|| {
                Error::Usage(format!(
                    "--mask {}: a mask image fits one size; folders take --mask or --mask interior[=N]",
                    p.display()
                ))
            })?;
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

/// With two folders, compares them and returns the exit code; with two
/// files, refuses the folder-only flags and returns `None`.
fn folders(a: &CompareArgs) -> Result<Option<ExitCode>> {
    match (a.reference.is_dir(), a.image.is_dir()) {
        (true, true) => compare_folders(a).map(Some),
        (false, false) => {
            let flag = [
                ("--junit", a.junit.is_some()),
                ("--heatmap-dir", a.heatmap_dir.is_some()),
            ]
            .into_iter()
            .find(|(_, given)| *given);
            match flag {
                Some((flag, _)) => Err(Error::Usage(format!(
                    "{flag} is for comparing two folders; for two images use --json or --heatmap"
                ))),
                None => Ok(None),
            }
        }
        _ => {
            let (dir, file) = if a.reference.is_dir() {
                (&a.reference, &a.image)
            } else {
                (&a.image, &a.reference)
            };
            Err(Error::Usage(format!(
                "{} is a folder but {} is not: compare two images or two folders",
                dir.display(),
                file.display()
            )))
        }
    }
}

/// Every image of the image folder against its reference: a line each and
/// the summary table (or one JSON object), the JUnit file and heatmaps if
/// asked; exit 1 if any fails.
fn compare_folders(a: &CompareArgs) -> Result<ExitCode> {
    if a.heatmap.is_some() {
        return Err(Error::Usage(
            "--heatmap is for two images; folders take --heatmap-dir DIR".into(),
        ));
    }
    if let Some(v) = a.heatmap_max.filter(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(Error::Usage(format!("--heatmap-max must be > 0, not {v}")));
    }
    check_heatmap_dir(a)?;
    let exclude: Vec<_> = a.heatmap_dir.iter().cloned().collect();
    let pairs = compare_dir::pairs(&a.reference, &a.image, &exclude)?;
    let o = DirOptions {
        compare: options(a, None)?,
        srgb: a.srgb,
        heatmap_dir: a.heatmap_dir.clone(),
        heatmap_max: a.heatmap_max,
    };
    check_folder_outputs(a, &pairs)?;
    let cancel = super::cancel_token();
    let mut progress = SceneProgress::new(pairs.len(), a.json);
    let mut cases = Vec::with_capacity(pairs.len());
    for pair in &pairs {
        cancel.check()?;
        progress.start(&pair.name);
        let case = compare_dir::compare_pair(pair, &a.reference, &a.image, &o);
        progress.done(&case.name, &case.verdict().to_string(), case.failed());
        if !a.json {
            progress.suspend(|| output::emit(&format!("{}\n", case.line())))?;
        }
        cases.push(case);
    }
    progress.finish();
    cancel.check()?;
    if let Some(path) = &a.junit {
        junit::write_junit(path, &cases)?;
    }
    if a.json {
        output::emit(&format!("{}\n", compare_dir::json(&cases)))?;
    } else {
        output::emit(&compare_dir::summary(&cases))?;
    }
    Ok(if cases.iter().any(Case::failed) {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Refuses a heatmap folder that is one of the compared folders (a
/// heatmap folder is not searched for images), by the library's rule of
/// outputs and inputs (the same folder through any link).
fn check_heatmap_dir(a: &CompareArgs) -> Result<()> {
    let Some(dir) = a.heatmap_dir.as_deref() else {
        return Ok(());
    };
    let folders = phongref::film::Inputs::new([a.reference.as_path(), a.image.as_path()]);
    if folders.find(dir).is_some() {
        return Err(Error::Usage(format!(
            "--heatmap-dir {}: the heatmaps would go among the images compared",
            dir.display()
        )));
    }
    Ok(())
}

/// Refuses a JUnit file or heatmap that would overwrite one of the images.
fn check_folder_outputs(a: &CompareArgs, pairs: &[Pair]) -> Result<()> {
    let mut outputs: Vec<PathBuf> = a.junit.iter().cloned().collect();
    if let Some(dir) = &a.heatmap_dir {
        outputs.extend(pairs.iter().map(|p| dir.join(format!("{}.png", p.name))));
    }
    // One look-up per file: a corpus has thousands.
    let inputs = phongref::film::Inputs::new(
        pairs
            .iter()
            .flat_map(|p| p.reference.iter().chain(p.image.iter()))
            .map(PathBuf::as_path),
    );
    for out in &outputs {
        phongref::film::check_output(out)?;
        inputs.check(out)?;
    }
    Ok(())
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
