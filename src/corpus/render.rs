//! Rendering a corpus: every scene found, one EXR (and PNG) each under the
//! output folder, incrementally, and the manifest.
//!
//! A scene is skipped when the previous manifest lists it as rendered by
//! this build with these settings from inputs whose SHA-256 are unchanged,
//! and its outputs are still there at their recorded sizes. Everything
//! else is rendered; a scene that fails is recorded with its error and
//! does not stop the others.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use sha2::{Digest, Sha256};

use super::discover::{self, Found};
use super::identity::Build;
use super::manifest::{
    Entry, FileHash, Manifest, OutputFile, Settings, MANIFEST, MANIFEST_VERSION,
};
use super::shard::Shard;
use crate::cancel::Cancel;
use crate::error::{Error, Result};
use crate::pipeline::{render_description, write_images, Prepared, RenderSummary};
use crate::raycast::RenderOptions;
use crate::scene::Scene;

/// The extensions of scene files in a folder.
pub const SCENE_EXTENSIONS: [&str; 2] = ["toml", "json"];

/// A corpus render: where, how, which part.
#[derive(Clone, Debug)]
pub struct Job {
    /// The output folder.
    pub out_dir: PathBuf,
    /// The render options of every scene.
    pub options: RenderOptions,
    /// Ray-cast the rasterizer's tessellation of spheres.
    pub tessellate: bool,
    /// A PNG beside every EXR.
    pub pngs: bool,
    /// The PNGs sRGB-encoded.
    pub srgb: bool,
    /// Render every scene, whatever the previous manifest says.
    pub force: bool,
    /// Only this shard of the corpus.
    pub shard: Option<Shard>,
    /// Stops the run soon after it is set: the scene under way is given
    /// up, and [`Job::run`] returns [`Error::Cancelled`] without writing
    /// the manifest (the outputs already written stay; the previous
    /// manifest, untouched, still describes what it listed).
    pub cancel: Cancel,
}

/// What happened to one scene.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Rendered and written.
    Rendered,
    /// Unchanged since the previous manifest: not rendered.
    Skipped,
    /// Not rendered, for this reason.
    Failed(String),
}

/// Progress of a run, for a progress bar or log lines.
pub enum Event<'a> {
    /// Scene `index` (from 0) of `total` begins.
    Start {
        /// Its place in this run.
        index: usize,
        /// Scenes in this run.
        total: usize,
        /// Its name.
        name: &'a str,
    },
    /// Scene `index` of `total` is done.
    Done {
        /// Its place in this run.
        index: usize,
        /// Scenes in this run.
        total: usize,
        /// Its name.
        name: &'a str,
        /// What happened.
        outcome: &'a Outcome,
        /// Seconds it took (checking, or loading, rendering and writing).
        seconds: f64,
    },
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct Run {
    /// The manifest written.
    pub manifest: Manifest,
    /// Where.
    pub manifest_path: PathBuf,
    /// Each scene's name and outcome, in order.
    pub outcomes: Vec<(String, Outcome)>,
}

/// Checks an output path before it is written (the command line refuses
/// one that would overwrite one of the scene's inputs).
pub type Guard<'a> = &'a dyn Fn(&Path, &Scene) -> Result<()>;

impl Job {
    /// The manifest this run writes: [`MANIFEST`], or the shard's own.
    pub fn manifest_path(&self) -> PathBuf {
        let name = self
            .shard
            .map_or(MANIFEST.to_string(), |s| s.manifest_name());
        self.out_dir.join(name)
    }

    /// The settings the manifest records.
    pub fn settings(&self) -> Settings {
        Settings::new(&self.options, self.tessellate, self.pngs, self.srgb)
    }

    /// The scenes under `inputs` this run renders: all of them, sorted,
    /// checked for outputs that collide, then this shard's part. The output
    /// folder is not searched.
    pub fn scenes(&self, inputs: &[PathBuf]) -> Result<Vec<Found>> {
        let all = discover::discover(
            inputs,
            &SCENE_EXTENSIONS,
            std::slice::from_ref(&self.out_dir),
        )?;
        if all.is_empty() {
            let list: Vec<String> = inputs.iter().map(|p| p.display().to_string()).collect();
            return Err(Error::Usage(format!(
                "no scene (*.toml, *.json) in {}",
                list.join(", ")
            )));
        }
        discover::check_stems(&all)?;
        Ok(match self.shard {
            Some(shard) => shard.select(all),
            None => all,
        })
    }

    /// The manifest a run can reuse entries from: none with `--force`; else
    /// this run's own, or (for a shard that has none) the whole corpus's.
    pub fn previous(&self) -> Result<Option<Manifest>> {
        if self.force {
            return Ok(None);
        }
        for path in [self.manifest_path(), self.out_dir.join(MANIFEST)] {
            if path.exists() {
                return Manifest::read(&path).map(Some);
            }
        }
        Ok(None)
    }

    /// Renders `scenes` (from [`Job::scenes`]), skipping the unchanged
    /// ones, reports each on `progress`, and writes the manifest. An error
    /// is returned only for what stops the whole run (the manifest cannot
    /// be written, or [`Job::cancel`] was set: [`Error::Cancelled`]); a
    /// scene's failure is its [`Outcome`].
    pub fn run(
        &self,
        scenes: &[Found],
        build: &Build,
        guard: Guard,
        progress: &mut dyn FnMut(Event),
    ) -> Result<Run> {
        let previous = self.previous()?;
        let settings = self.settings();
        let reusable = previous
            .filter(|m| m.phongref == *build && m.settings == settings)
            .map(|m| m.scenes)
            .unwrap_or_default();
        let reusable: HashMap<&str, &Entry> =
            reusable.iter().map(|e| (e.name.as_str(), e)).collect();
        let hashes = Hashes::default();
        let total = scenes.len();
        let mut entries = Vec::with_capacity(total);
        let mut outcomes = Vec::with_capacity(total);
        for (index, found) in scenes.iter().enumerate() {
            let name = found.name.as_str();
            progress(Event::Start { index, total, name });
            let start = Instant::now();
            let old = reusable
                .get(name)
                .filter(|e| self.unchanged(e, found, &hashes));
            let (entry, outcome) = match old {
                Some(&old) => (old.clone(), Outcome::Skipped),
                None => self.render_entry(found, &hashes, guard)?,
            };
            let seconds = start.elapsed().as_secs_f64();
            progress(Event::Done {
                index,
                total,
                name,
                outcome: &outcome,
                seconds,
            });
            entries.push(entry);
            outcomes.push((found.name.clone(), outcome));
        }
        let manifest = Manifest {
            manifest_version: MANIFEST_VERSION,
            phongref: build.clone(),
            settings,
            shard: self.shard,
            scenes: entries,
        };
        let manifest_path = self.manifest_path();
        manifest.write(&manifest_path)?;
        Ok(Run {
            manifest,
            manifest_path,
            outcomes,
        })
    }

    /// The outputs of `found`, relative to the output folder: the EXR, then
    /// the PNG.
    fn outputs(&self, found: &Found) -> Vec<String> {
        let mut out = vec![format!("{}.exr", found.stem)];
        if self.pngs {
            out.push(format!("{}.png", found.stem));
        }
        out
    }

    /// Whether `old` describes what rendering `found` now would write.
    fn unchanged(&self, old: &Entry, found: &Found, hashes: &Hashes) -> bool {
        let outputs: Vec<&str> = old.outputs.iter().map(|o| o.file.as_str()).collect();
        old.error.is_none()
            && old.scene == found.path.display().to_string()
            && outputs == self.outputs(found)
            && !old.inputs.is_empty()
            && old
                .inputs
                .iter()
                .all(|i| hashes.of(Path::new(&i.file)) == i.sha256)
            && old.outputs.iter().all(|o| {
                std::fs::metadata(self.out_dir.join(&o.file)).is_ok_and(|m| m.len() == o.bytes)
            })
    }

    /// Renders one scene into its entry; a failure is an entry too, but
    /// cancellation stops the run.
    fn render_entry(
        &self,
        found: &Found,
        hashes: &Hashes,
        guard: Guard,
    ) -> Result<(Entry, Outcome)> {
        match self.render(found, hashes, guard) {
            Ok(entry) => Ok((entry, Outcome::Rendered)),
            Err(Error::Cancelled) => Err(Error::Cancelled),
            Err(e) => {
                let message = e.to_string();
                let entry = Entry {
                    name: found.name.clone(),
                    scene: found.path.display().to_string(),
                    inputs: vec![hashes.file(&found.path)],
                    outputs: Vec::new(),
                    stats: None,
                    error: Some(message.clone()),
                };
                Ok((entry, Outcome::Failed(message)))
            }
        }
    }

    /// Loads, renders and writes one scene, as `phongref render` does:
    /// refused before it is built if it cannot fit in memory
    /// ([`Prepared::load_for`]), cancellable through [`Job::cancel`].
    fn render(&self, found: &Found, hashes: &Hashes, guard: Guard) -> Result<Entry> {
        self.cancel.check()?;
        let prepared = Prepared::load_for(&found.path, self.tessellate, &self.options)?;
        let scene = &prepared.scene;
        let files: Vec<PathBuf> = self
            .outputs(found)
            .iter()
            .map(|o| self.out_dir.join(o))
            .collect();
        for file in &files {
            crate::film::check_output(file)?;
            guard(file, scene)?;
        }
        let inputs = input_hashes(scene, hashes);
        let start = Instant::now();
        let (film, stats) = prepared.render_cancellable(&self.options, &|_| {}, &self.cancel)?;
        let render_s = start.elapsed().as_secs_f64();
        let described = render_description(self.tessellate, &self.options, scene);
        let paths = (files[0].as_path(), files.get(1).map(PathBuf::as_path));
        write_images(&film, scene, &described, paths, self.srgb)?;
        let outputs = self
            .outputs(found)
            .into_iter()
            .zip(&files)
            .map(|(name, path)| output_file(name, path))
            .collect::<Result<_>>()?;
        Ok(Entry {
            name: found.name.clone(),
            scene: found.path.display().to_string(),
            inputs,
            outputs,
            stats: Some(RenderSummary::new(
                &prepared,
                &stats,
                render_s,
                rayon::current_num_threads(),
            )),
            error: None,
        })
    }
}

/// The scene's inputs, each once, the scene first. The scene's own hash is
/// the one of the text it was loaded from.
fn input_hashes(scene: &Scene, hashes: &Hashes) -> Vec<FileHash> {
    let mut seen = Vec::new();
    let mut out = vec![FileHash {
        file: scene.file.display().to_string(),
        sha256: Some(scene.sha256.clone()),
    }];
    for file in scene.input_files().skip(1) {
        if !seen.contains(&file) {
            seen.push(file);
            out.push(hashes.file(file));
        }
    }
    out
}

/// A written file's record.
fn output_file(name: String, path: &Path) -> Result<OutputFile> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(OutputFile {
        file: name,
        bytes: bytes.len() as u64,
        sha256: sha256(&bytes),
    })
}

fn sha256(bytes: &[u8]) -> String {
    crate::scene::hex(&Sha256::digest(bytes))
}

/// The SHA-256 of files, each read once a run (meshes shared by many
/// scenes).
#[derive(Default)]
struct Hashes {
    known: RefCell<HashMap<PathBuf, Option<String>>>,
}

impl Hashes {
    /// The SHA-256 of `path`, or `None` if it cannot be read.
    fn of(&self, path: &Path) -> Option<String> {
        if let Some(h) = self.known.borrow().get(path) {
            return h.clone();
        }
        let h = std::fs::read(path).ok().map(|b| sha256(&b));
        self.known
            .borrow_mut()
            .insert(path.to_path_buf(), h.clone());
        h
    }

    /// `path` with its hash.
    fn file(&self, path: &Path) -> FileHash {
        FileHash {
            file: path.display().to_string(),
            sha256: self.of(path),
        }
    }
}

impl Run {
    /// The names of the scenes with this outcome.
    fn named(&self, keep: impl Fn(&Outcome) -> bool) -> Vec<&str> {
        self.outcomes
            .iter()
            .filter(|(_, o)| keep(o))
            .map(|(n, _)| n.as_str())
            .collect()
    }

    /// The failed scenes with their errors.
    pub fn failures(&self) -> Vec<(&str, &str)> {
        self.outcomes
            .iter()
            .filter_map(|(n, o)| match o {
                Outcome::Failed(e) => Some((n.as_str(), e.as_str())),
                _ => None,
            })
            .collect()
    }

    /// `{"manifest", "scenes", "rendered": [names], "skipped": [names],
    /// "failed": [{"scene", "error"}]}`.
    pub fn json(&self) -> serde_json::Value {
        let failed: Vec<serde_json::Value> = self
            .failures()
            .into_iter()
            .map(|(scene, error)| serde_json::json!({ "scene": scene, "error": error }))
            .collect();
        serde_json::json!({
            "manifest": self.manifest_path.display().to_string(),
            "scenes": self.outcomes.len(),
            "rendered": self.named(|o| *o == Outcome::Rendered),
            "skipped": self.named(|o| *o == Outcome::Skipped),
            "failed": failed,
        })
    }

    /// `40 scenes: 38 rendered, 1 skipped (unchanged), 1 failed; manifest
    /// out/manifest.json`, then a line per failure.
    pub fn text(&self) -> String {
        let failures = self.failures();
        let mut out = format!(
            "{}: {} rendered, {} skipped (unchanged), {} failed; manifest {}\n",
            super::count(self.outcomes.len(), "scene"),
            self.named(|o| *o == Outcome::Rendered).len(),
            self.named(|o| *o == Outcome::Skipped).len(),
            failures.len(),
            self.manifest_path.display()
        );
        for (scene, error) in failures {
            out += &format!("failed: {scene}: {error}\n");
        }
        out
    }
}
