//! Where a command's output goes: the default image paths, the rule that an
//! output never overwrites an input, stdout that tolerates a closed pipe,
//! and the progress bar on stderr.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use phongref::film::{Film, Repairs};
use phongref::scene::Scene;
use phongref::{Error, Result};

use super::args::OutputArgs;

/// Where the EXR and PNG go: `-o`/`--png`, or `out/<scene><suffix>.{exr,png}`.
pub fn image_paths(
    scene: &Path,
    out: &OutputArgs,
    suffix: &str,
) -> Result<(PathBuf, Option<PathBuf>)> {
    let stem = scene
        .file_stem()
        .unwrap_or_default()
        .to_string_lossy()
        .to_string()
        + suffix;
    let (exr, png) = match &out.output {
        Some(o) => (o.clone(), out.png.clone()),
        None => (
            PathBuf::from("out").join(format!("{stem}.exr")),
            Some(
                out.png
                    .clone()
                    .unwrap_or_else(|| PathBuf::from("out").join(format!("{stem}.png"))),
            ),
        ),
    };
    for p in std::iter::once(&exr).chain(png.iter()) {
        phongref::film::check_output(p)?;
        not_an_input(p, std::iter::once(scene))?;
    }
    Ok((exr, png))
}

/// Refuses an output path that names one of the inputs.
pub fn not_an_input<'a>(output: &Path, inputs: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    for input in inputs {
        if same_file(output, input) {
            return Err(Error::Usage(format!(
                "{}: the output would overwrite the input {}",
                output.display(),
                input.display()
            )));
        }
    }
    Ok(())
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Prints a plan: on stdout, or on stderr when stdout carries JSON.
pub fn explain(text: &str, json: bool) {
    if json {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
}

/// Writes `text` to stdout; a closed pipe (`| head`) is not an error.
pub fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(Error::io(Path::new("<stdout>"), e))
        }
        _ => Ok(()),
    }
}

/// Writes a command's image ([`phongref::pipeline::write_images`]), then
/// the warning when its values needed repairs.
pub fn write_images(
    film: &Film,
    repairs: &Repairs,
    scene: &Scene,
    described: &str,
    paths: (&Path, Option<&Path>),
    srgb: bool,
) -> Result<()> {
    phongref::pipeline::write_images(film, scene, described, paths, srgb)?;
    warn_repairs(repairs);
    Ok(())
}

/// Warns on stderr when the lighting equation produced NaN.
pub fn warn_repairs(repairs: &Repairs) {
    if let Some(warning) = repairs.warning() {
        eprintln!("phongref: warning: {warning}");
    }
}

/// A progress bar on stderr that appears only once a job has run for a
/// second, and never when stderr is not a terminal.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: AtomicBool,
}

impl Progress {
    /// A bar for `total` units of work.
    pub fn new(total: u64) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent}% eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Progress {
            bar,
            start: Instant::now(),
            shown: AtomicBool::new(false),
        }
    }

    /// `n` more units done.
    pub fn inc(&self, n: u64) {
        if self.start.elapsed().as_secs_f64() > 1.0 && !self.shown.swap(true, Ordering::Relaxed) {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.bar.inc(n);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
