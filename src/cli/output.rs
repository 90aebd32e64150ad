//! Where a command's output goes: the default image paths (checked by the
//! library's rule that an output never overwrites an input,
//! `phongref::film::not_an_input`), stdout that tolerates a closed pipe,
//! and progress on stderr (a bar on a terminal, lines elsewhere, and the
//! estimate of a long render).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use phongref::budget::Estimate;
use phongref::film::{Film, Repairs};
use phongref::pipeline::Prepared;
use phongref::raycast::RenderOptions;
use phongref::scene::Scene;
use phongref::{Error, Result};

use super::args::OutputArgs;

pub use phongref::film::not_an_input;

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

/// Progress on stderr: on a terminal, a bar that appears once a job has
/// run for a second; elsewhere (a log, a pipe, CI), a line every
/// [`LINE_EVERY`] seconds once the job has run that long.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: AtomicBool,
    lines: Option<Lines>,
}

/// Seconds between progress lines on a stderr that is not a terminal.
pub const LINE_EVERY: u64 = 5;

/// The thread that prints progress lines, and how to stop it.
struct Lines {
    stop: Arc<(Mutex<bool>, Condvar)>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Progress {
    /// Progress of `total` units of work.
    pub fn new(total: u64) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent}% eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        let lines = (!std::io::stderr().is_terminal()).then(|| Lines::start(bar.clone()));
        Progress {
            bar,
            start: Instant::now(),
            shown: AtomicBool::new(false),
            lines,
        }
    }

    /// `n` more units done.
    pub fn inc(&self, n: u64) {
        if self.lines.is_none()
            && self.start.elapsed().as_secs_f64() > 1.0
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.bar.inc(n);
    }

    /// Removes the bar (or stops the lines).
    pub fn finish(&self) {
        self.bar.finish_and_clear();
        if let Some(lines) = &self.lines {
            lines.stop();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(mut lines) = self.lines.take() {
            lines.stop();
            if let Some(t) = lines.thread.take() {
                let _ = t.join();
            }
        }
    }
}

impl Lines {
    fn start(bar: ProgressBar) -> Lines {
        let stop = Arc::new((Mutex::new(false), Condvar::new()));
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let start = Instant::now();
            let (lock, wake) = &*flag;
            let mut stopped = lock.lock().unwrap_or_else(|e| e.into_inner());
            loop {
                let every = std::time::Duration::from_secs(LINE_EVERY);
                let (guard, _) = wake
                    .wait_timeout(stopped, every)
                    .unwrap_or_else(|e| e.into_inner());
                stopped = guard;
                if *stopped {
                    return;
                }
                eprintln!("{}", progress_line(&bar, start.elapsed().as_secs_f64()));
            }
        });
        Lines {
            stop,
            thread: Some(thread),
        }
    }

    fn stop(&self) {
        let (lock, wake) = &*self.stop;
        *lock.lock().unwrap_or_else(|e| e.into_inner()) = true;
        wake.notify_all();
    }
}

/// `phongref: progress: 42.0% (32256 of 76800) after 0:00:10, about
/// 0:00:14 left`.
fn progress_line(bar: &ProgressBar, elapsed: f64) -> String {
    let (done, total) = (bar.position(), bar.length().unwrap_or(0).max(1));
    let share = done as f64 / total as f64;
    let left = if done > 0 {
        format!(", about {} left", clock(elapsed * (1.0 - share) / share))
    } else {
        String::new()
    };
    format!(
        "phongref: progress: {:.1}% ({done} of {total}) after {}{left}",
        100.0 * share,
        clock(elapsed)
    )
}

/// `h:mm:ss`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// What `render` says before it starts: with `--explain`, the memory
/// estimate (on stdout with the plan, or stderr under `--json`); and on
/// stderr, when the render is long
/// ([`phongref::pipeline::LONG_RENDER_WORK`]), its work and time at the
/// rate a probe measures.
pub fn before_render(
    prepared: &Prepared,
    options: &RenderOptions,
    tessellate: bool,
    (explain_memory, json): (bool, bool),
) -> Result<()> {
    let threads = rayon::current_num_threads();
    if explain_memory {
        let estimate = Estimate::render(&prepared.scene, tessellate, options, threads);
        explain_estimate(&estimate, json);
    }
    let work = prepared.estimate_work(options, super::cancel_token())?;
    if work.is_long() {
        eprintln!("phongref: {}", work.describe(threads));
    }
    Ok(())
}

/// `memory: estimated ...; ... available` for `--explain`.
pub fn explain_estimate(estimate: &Estimate, json: bool) {
    let available = phongref::budget::available();
    explain(
        &format!(
            "memory: estimated {} = {} bytes; {} available ({})\n",
            estimate.describe(),
            estimate.peak(),
            phongref::budget::human(available.bytes),
            available.limit
        ),
        json,
    );
}

/// `memory: peak resident ...` for `--explain`, once the work is done.
pub fn explain_peak(json: bool) {
    if let Some(bytes) = phongref::budget::peak_resident() {
        let human = phongref::budget::human(bytes);
        explain(
            &format!("memory: peak resident {human} = {bytes} bytes\n"),
            json,
        );
    }
}
