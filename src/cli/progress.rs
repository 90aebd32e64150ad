//! Progress over the scenes of a corpus on stderr: a bar when stderr is a
//! terminal, otherwise one line a scene (what a CI log keeps).

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};
use phongref::corpus::render::{Event, Outcome};

/// A bar or log lines over `total` scenes.
pub struct SceneProgress {
    bar: Option<ProgressBar>,
    lines: bool,
    total: usize,
    done: usize,
}

impl SceneProgress {
    /// Progress over `total` scenes; without a terminal, a line a scene
    /// when `lines` (a command whose stdout has a line a scene needs none).
    pub fn new(total: usize, lines: bool) -> SceneProgress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total as u64);
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {wide_msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        });
        SceneProgress {
            bar,
            lines,
            total,
            done: 0,
        }
    }

    /// A corpus render's event.
    pub fn event(&mut self, event: Event) {
        match event {
            Event::Start { name, .. } => self.start(name),
            Event::Done {
                name,
                outcome,
                seconds,
                ..
            } => {
                let (what, failed) = match outcome {
                    Outcome::Rendered => (format!("rendered in {seconds:.2} s"), false),
                    Outcome::Skipped => ("unchanged, skipped".to_string(), false),
                    Outcome::Failed(e) => (format!("failed: {e}"), true),
                };
                self.done(name, &what, failed);
            }
        }
    }

    /// Work on `name` begins.
    pub fn start(&self, name: &str) {
        if let Some(bar) = &self.bar {
            bar.set_message(name.to_string());
        }
    }

    /// `name` is done: `what` happened. On a terminal only failures are
    /// printed above the bar.
    pub fn done(&mut self, name: &str, what: &str, failed: bool) {
        self.done += 1;
        let line = format!("phongref: [{}/{}] {name}: {what}", self.done, self.total);
        match &self.bar {
            Some(bar) => {
                if failed {
                    bar.println(line);
                }
                bar.inc(1);
            }
            None if self.lines => eprintln!("{line}"),
            None => {}
        }
    }

    /// Runs `f` (which prints) with the bar hidden.
    pub fn suspend<T>(&self, f: impl FnOnce() -> T) -> T {
        match &self.bar {
            Some(bar) => bar.suspend(f),
            None => f(),
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
