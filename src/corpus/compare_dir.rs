//! Comparing a folder of references with a folder of images: every image
//! against the reference of the same relative path and stem, with the
//! thresholds of a single comparison.
//!
//! A stem's file is its EXR when there is one, else its PNG. A stem found
//! on one side only, an image that cannot be read, or two images of
//! different sizes is a failing case naming the file, not an error of the
//! whole comparison: a CI job reports it with the others.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::discover;
use crate::error::{Error, Result};
use crate::film::Film;
use crate::oracle::{self, fmt_g, Metrics, Options, Verdict};

/// The extensions of images in a folder, the preferred first.
pub const IMAGE_EXTENSIONS: [&str; 2] = ["exr", "png"];

/// One stem and its files on each side.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pair {
    /// The relative path without extension (`sub/a`).
    pub name: String,
    /// The reference, if the reference folder has one.
    pub reference: Option<PathBuf>,
    /// The image, if the image folder has one.
    pub image: Option<PathBuf>,
}

/// The pairs of the two folders, sorted by name; folders in `exclude` (a
/// heatmap folder inside one of them) are not searched.
pub fn pairs(reference_dir: &Path, image_dir: &Path, exclude: &[PathBuf]) -> Result<Vec<Pair>> {
    let references = by_stem(reference_dir, exclude)?;
    let images = by_stem(image_dir, exclude)?;
    if references.is_empty() && images.is_empty() {
        return Err(Error::Usage(format!(
            "no image (*.exr, *.png) in {} or {}",
            reference_dir.display(),
            image_dir.display()
        )));
    }
    let mut names: Vec<&String> = references.keys().chain(images.keys()).collect();
    names.sort();
    names.dedup();
    Ok(names
        .into_iter()
        .map(|name| Pair {
            name: name.clone(),
            reference: references.get(name).cloned(),
            image: images.get(name).cloned(),
        })
        .collect())
}

/// Each stem's preferred image under `dir`.
fn by_stem(dir: &Path, exclude: &[PathBuf]) -> Result<BTreeMap<String, PathBuf>> {
    if !dir.is_dir() {
        return Err(Error::Usage(format!("{}: is not a folder", dir.display())));
    }
    let mut out: BTreeMap<String, PathBuf> = BTreeMap::new();
    for found in discover::discover(&[dir.to_path_buf()], &IMAGE_EXTENSIONS, exclude)? {
        let is_exr = found
            .path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        if is_exr || !out.contains_key(&found.stem) {
            out.insert(found.stem, found.path);
        }
    }
    Ok(out)
}

/// How every pair is compared.
#[derive(Clone, Debug)]
pub struct DirOptions {
    /// Mask, thresholds and FLIP, as for one comparison (a mask image is
    /// not: it could fit one size only).
    pub compare: Options,
    /// Decode PNGs with the sRGB curve.
    pub srgb: bool,
    /// Write `DIR/<name>.png`, a heatmap per compared pair.
    pub heatmap_dir: Option<PathBuf>,
    /// The heatmaps' top of scale.
    pub heatmap_max: Option<f64>,
}

/// The result of one pair.
#[derive(Clone, Debug)]
pub struct Case {
    /// The pair's name.
    pub name: String,
    /// The reference (or where it was looked for).
    pub reference: PathBuf,
    /// The image (or where it was looked for).
    pub image: PathBuf,
    /// The heatmap written, if any.
    pub heatmap: Option<PathBuf>,
    /// The metrics, or why there are none (a missing or unreadable file,
    /// sizes that differ).
    pub result: std::result::Result<Metrics, String>,
    /// Seconds the comparison took.
    pub seconds: f64,
}

/// Where a missing file of `name` was looked for: `dir/name.exr`.
fn expected(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.{}", IMAGE_EXTENSIONS[0]))
}

/// Compares one pair, writing its heatmap if asked.
pub fn compare_pair(pair: &Pair, reference_dir: &Path, image_dir: &Path, o: &DirOptions) -> Case {
    let start = Instant::now();
    let reference = pair
        .reference
        .clone()
        .unwrap_or_else(|| expected(reference_dir, &pair.name));
    let image = pair
        .image
        .clone()
        .unwrap_or_else(|| expected(image_dir, &pair.name));
    let heatmap = o
        .heatmap_dir
        .as_ref()
        .map(|d| d.join(format!("{}.png", pair.name)));
    let result = measure(pair, &reference, &image, heatmap.as_deref(), o);
    Case {
        name: pair.name.clone(),
        heatmap: heatmap.filter(|_| result.is_ok()),
        reference,
        image,
        result,
        seconds: start.elapsed().as_secs_f64(),
    }
}

fn measure(
    pair: &Pair,
    reference: &Path,
    image: &Path,
    heatmap: Option<&Path>,
    o: &DirOptions,
) -> std::result::Result<Metrics, String> {
    let missing =
        |which: &str, path: &Path| format!("missing {which}: {} (or .png)", path.display());
    if pair.reference.is_none() {
        return Err(missing("reference", reference));
    }
    if pair.image.is_none() {
        return Err(missing("image", image));
    }
    let cannot_read = |path: &Path, e: Error| format!("cannot read {}: {e}", path.display());
    let size = |path: &Path| oracle::declared_size(path).map_err(|e| cannot_read(path, e));
    // Refused before either is decoded, as a comparison of two files is.
    let images = [(reference, size(reference)?), (image, size(image)?)];
    crate::budget::Estimate::compare(&images)
        .check()
        .map_err(|e| e.to_string())?;
    let read = |path: &Path| -> std::result::Result<Film, String> {
        oracle::read_image(path, o.srgb).map_err(|e| cannot_read(path, e))
    };
    let (r, i) = (read(reference)?, read(image)?);
    let name = |p: &Path| p.display().to_string();
    oracle::check_same_size(&r, &name(reference), &i, &name(image)).map_err(|e| e.to_string())?;
    let metrics = oracle::compare(&r, &i, &o.compare).map_err(|e| e.to_string())?;
    if let Some(h) = heatmap {
        oracle::write_heatmap(h, &r, &i, &o.compare.mask, o.heatmap_max)
            .map_err(|e| format!("cannot write the heatmap: {e}"))?;
    }
    Ok(metrics)
}

impl Case {
    /// The verdict: a case without metrics fails.
    pub fn verdict(&self) -> Verdict {
        self.result.as_ref().map_or(Verdict::Failure, |m| m.verdict)
    }

    /// Whether the case fails (exit status 1).
    pub fn failed(&self) -> bool {
        self.verdict() == Verdict::Failure
    }

    /// The case's line: `FAILURE  sub/a  rmse 0.0123  psnr 38.2  max 0.5
    /// over fail 120 px  flip 0.02`, with a limit that broke or the
    /// reason there are no metrics.
    pub fn line(&self) -> String {
        let tail = match &self.result {
            Err(why) => why.clone(),
            Ok(m) => {
                let mut s = format!(
                    "rmse {}  psnr {}  max {}  over fail {} px  flip {}",
                    fmt_g(m.rmse, 4),
                    fmt_g(m.psnr, 4),
                    fmt_g(m.max_abs, 4),
                    m.over_fail,
                    fmt_g(m.flip_mean, 4)
                );
                for broken in &m.broken {
                    s += &format!("  ({broken})");
                }
                s
            }
        };
        format!("{:<8} {}  {tail}", self.verdict().to_string(), self.name)
    }

    /// The single comparison's report (idiff's lines), or the reason.
    pub fn report(&self) -> String {
        match &self.result {
            Ok(m) => oracle::report(
                m,
                &self.reference.display().to_string(),
                &self.image.display().to_string(),
            ),
            Err(why) => format!("{why}\n"),
        }
    }

    /// The single comparison's `--json` object, or `{"verdict":
    /// "FAILURE", "error": ...}`.
    pub fn json(&self) -> serde_json::Value {
        match &self.result {
            Ok(m) => oracle::json(m),
            Err(why) => serde_json::json!({ "verdict": "FAILURE", "error": why }),
        }
    }
}

/// Every case's `--json` object, keyed by name.
pub fn json(cases: &[Case]) -> serde_json::Value {
    let map: serde_json::Map<String, serde_json::Value> =
        cases.iter().map(|c| (c.name.clone(), c.json())).collect();
    serde_json::Value::Object(map)
}

/// The summary table: cases by verdict, the failing ones without metrics
/// counted apart.
pub fn summary(cases: &[Case]) -> String {
    let count = |v: Verdict| cases.iter().filter(|c| c.verdict() == v).count();
    let unmeasured = cases.iter().filter(|c| c.result.is_err()).count();
    let rows = [
        ("PASS", count(Verdict::Pass).to_string()),
        ("WARNING", count(Verdict::Warning).to_string()),
        (
            "FAILURE",
            format!(
                "{} ({unmeasured} missing or unreadable)",
                count(Verdict::Failure)
            ),
        ),
        ("total", cases.len().to_string()),
    ];
    let mut out = String::from("verdict   cases\n");
    for (name, n) in rows {
        out += &format!("{name:<9} {n}\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn film(v: f32) -> Film {
        let mut f = Film::new(2, 2);
        for y in 0..2 {
            for x in 0..2 {
                f.set(x, y, [v; 3], 1.0);
            }
        }
        f
    }

    #[test]
    fn pairs_prefer_exr_and_list_either_side() {
        let (r, i) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        film(0.5).write_exr(&r.path().join("a.exr"), &[]).unwrap();
        film(0.5).write_png(&r.path().join("a.png"), false).unwrap();
        film(0.5)
            .write_png(&r.path().join("s/b.png"), false)
            .unwrap();
        film(0.5).write_png(&i.path().join("a.png"), false).unwrap();
        film(0.5).write_exr(&i.path().join("c.exr"), &[]).unwrap();
        let p = pairs(r.path(), i.path(), &[]).unwrap();
        let names: Vec<&str> = p.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["a", "c", "s/b"]);
        assert_eq!(
            p[0].reference.as_deref(),
            Some(r.path().join("a.exr").as_path())
        );
        assert_eq!(
            p[0].image.as_deref(),
            Some(i.path().join("a.png").as_path())
        );
        assert_eq!(
            (p[1].reference.is_none(), p[2].image.is_none()),
            (true, true)
        );
        let o = DirOptions {
            compare: Options::with_thresholds(
                oracle::Thresholds::default().limit(oracle::Metric::Rmse, 0.01),
            ),
            srgb: false,
            heatmap_dir: None,
            heatmap_max: None,
        };
        let cases: Vec<Case> = p
            .iter()
            .map(|p| compare_pair(p, r.path(), i.path(), &o))
            .collect();
        // The PNG holds 0.5 as 128/255: within 0.01 of the EXR's 0.5.
        assert_eq!(cases[0].verdict(), Verdict::Pass, "{}", cases[0].line());
        let rmse = cases[0].result.as_ref().unwrap().rmse;
        assert!((rmse - (128.0 / 255.0 - 0.5)).abs() < 1e-6, "{rmse}");
        let missing_ref = cases[1].line();
        assert!(
            missing_ref.starts_with("FAILURE  c  missing reference: "),
            "{missing_ref}"
        );
        assert!(missing_ref.contains(&r.path().join("c.exr").display().to_string()));
        assert!(
            cases[2].line().contains("missing image: "),
            "{}",
            cases[2].line()
        );
        let table = summary(&cases);
        assert!(
            table.contains("PASS      1\n") && table.contains("FAILURE   2 (2 missing"),
            "{table}"
        );
        assert_eq!(json(&cases)["c"]["verdict"], "FAILURE");
    }
}
