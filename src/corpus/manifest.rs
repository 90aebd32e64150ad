//! The manifest of a rendered corpus, `DIR/manifest.json`: for every scene
//! its outputs, the SHA-256 of every file it read, the render statistics
//! or the error; for the whole run the phongref build and the settings.
//! What a later run needs to skip unchanged scenes, and what
//! [`merge`] joins when shards rendered a corpus.
//!
//! Paths of outputs are relative to the manifest's folder; paths of scenes
//! and their inputs are as the renderer was given them (relative to its
//! working folder, or absolute).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::identity::Build;
use super::shard::Shard;
use crate::error::{Error, Result};
use crate::pipeline::RenderSummary;
use crate::raycast::{Precision, RenderOptions};
use crate::scene::Terminator;

/// The manifest of an unsharded run (a shard writes
/// [`Shard::manifest_name`]).
pub const MANIFEST: &str = "manifest.json";

/// The version of the schema below; a manifest of another is refused.
pub const MANIFEST_VERSION: u32 = 1;

/// The keys of [`RenderSummary`] that vary from run to run; the rest of a
/// manifest is a function of the corpus, the build and the settings.
pub const TIMING_KEYS: [&str; 4] = ["load_s", "build_s", "render_s", "mrays"];

/// A manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_VERSION`].
    pub manifest_version: u32,
    /// The phongref that rendered every scene listed.
    pub phongref: Build,
    /// The settings every scene was rendered with.
    pub settings: Settings,
    /// The shard this manifest covers; absent for a whole corpus.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// One entry a scene, sorted by name.
    pub scenes: Vec<Entry>,
}

/// The options that decide a corpus's outputs (not `--threads`, which
/// changes no bit of them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// `--tessellate`.
    pub tessellate: bool,
    /// `--no-shadows`.
    pub no_shadows: bool,
    /// `--spp`, when given.
    pub spp: Option<u32>,
    /// `--light-samples`, when given.
    pub light_samples: Option<u32>,
    /// `--precision`.
    pub precision: Precision,
    /// `--terminator`, when given.
    pub terminator: Option<Terminator>,
    /// `--general`.
    pub general: bool,
    /// `--single-rays`.
    pub single_rays: bool,
    /// `--aov`, by name.
    pub aovs: Vec<String>,
    /// `--pngs`: a PNG beside every EXR.
    pub pngs: bool,
    /// `--srgb`: the PNGs sRGB-encoded.
    pub srgb: bool,
}

impl Settings {
    /// The settings of a render with `options`.
    pub fn new(options: &RenderOptions, tessellate: bool, pngs: bool, srgb: bool) -> Settings {
        Settings {
            tessellate,
            no_shadows: options.no_shadows,
            spp: options.samples_per_pixel,
            light_samples: options.light_samples,
            precision: options.precision,
            terminator: options.terminator,
            general: options.general,
            single_rays: options.single_rays,
            aovs: options.aovs.names().into_iter().map(String::from).collect(),
            pngs,
            srgb,
        }
    }
}

/// One scene of a manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Its name in the corpus (`sub/a.toml`), unique.
    pub name: String,
    /// The scene file as found.
    pub scene: String,
    /// The scene file, then every mesh and MTL file it read, each once.
    pub inputs: Vec<FileHash>,
    /// The files written, relative to the manifest's folder: the EXR, then
    /// the PNG. Empty when the render failed.
    pub outputs: Vec<OutputFile>,
    /// `phongref render --json`'s statistics; absent when it failed.
    pub stats: Option<RenderSummary>,
    /// Why the render failed; absent when it did not.
    pub error: Option<String>,
}

/// An input file and its SHA-256 (absent when it does not exist or cannot
/// be read: a scene may name an MTL file that is not there).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileHash {
    /// The file.
    pub file: String,
    /// Lower-case hex.
    pub sha256: Option<String>,
}

/// A file written.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct OutputFile {
    /// Relative to the manifest's folder, `/`-separated.
    pub file: String,
    /// Its size.
    pub bytes: u64,
    /// Lower-case hex.
    pub sha256: String,
}

impl Manifest {
    /// Reads and checks a manifest.
    pub fn read(path: &Path) -> Result<Manifest> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let manifest: Manifest = serde_json::from_str(&text)
            .map_err(|e| Error::at_line(path, e.line(), format!("not a phongref manifest: {e}")))?;
        if manifest.manifest_version != MANIFEST_VERSION {
            return Err(Error::in_file(
                path,
                format!(
                    "manifest version {} is not {MANIFEST_VERSION}, the version this phongref reads",
                    manifest.manifest_version
                ),
            ));
        }
        Ok(manifest)
    }

    /// Writes the manifest as indented JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Internal(format!("manifest encoding: {e}")))?;
        crate::film::write_atomic(path, |w| {
            use std::io::Write;
            w.write_all(text.as_bytes())?;
            w.write_all(b"\n")
        })
    }

    /// The entry named `name`.
    pub fn entry(&self, name: &str) -> Option<&Entry> {
        self.scenes.iter().find(|e| e.name == name)
    }

    /// The entries whose render failed.
    pub fn failed(&self) -> impl Iterator<Item = &Entry> {
        self.scenes.iter().filter(|e| e.error.is_some())
    }
}

/// Joins the manifests of the shards of one corpus (or of disjoint
/// corpora) into one, as a single run would have written it: one build and
/// settings, no scene twice, every shard of a sharded run exactly once.
pub fn merge(manifests: &[(PathBuf, Manifest)]) -> Result<Manifest> {
    let Some((first_path, first)) = manifests.first() else {
        return Err(Error::Usage(
            "manifest merge needs at least one manifest".into(),
        ));
    };
    for (path, m) in manifests {
        same_run(first_path, first, path, m)?;
    }
    check_shards(manifests)?;
    let mut by_name: BTreeMap<&str, (&Path, &Entry)> = BTreeMap::new();
    let mut outputs: BTreeMap<&str, &Path> = BTreeMap::new();
    for (path, m) in manifests {
        for entry in &m.scenes {
            if let Some((other, _)) = by_name.insert(&entry.name, (path, entry)) {
                return Err(twice(&format!("scene {}", entry.name), other, path));
            }
            for out in &entry.outputs {
                if let Some(other) = outputs.insert(&out.file, path) {
                    return Err(twice(&format!("output {}", out.file), other, path));
                }
            }
        }
    }
    Ok(Manifest {
        manifest_version: MANIFEST_VERSION,
        phongref: first.phongref.clone(),
        settings: first.settings.clone(),
        shard: None,
        scenes: by_name.into_values().map(|(_, e)| e.clone()).collect(),
    })
}

/// Refuses to merge runs of different builds or settings.
fn same_run(a_path: &Path, a: &Manifest, b_path: &Path, b: &Manifest) -> Result<()> {
    let differ = |what: &str, x: String, y: String| {
        Error::Usage(format!(
            "{} and {} were rendered with different {what} ({x} and {y}): render both with one",
            a_path.display(),
            b_path.display()
        ))
    };
    if a.phongref != b.phongref {
        return Err(differ(
            "phongref builds",
            a.phongref.build.clone(),
            b.phongref.build.clone(),
        ));
    }
    if a.settings != b.settings {
        let json = |s: &Settings| serde_json::to_string(s).unwrap_or_default();
        return Err(differ("settings", json(&a.settings), json(&b.settings)));
    }
    Ok(())
}

/// Shards of one count, each once, none missing; or no shards at all.
fn check_shards(manifests: &[(PathBuf, Manifest)]) -> Result<()> {
    let sharded: Vec<(&Path, Shard)> = manifests
        .iter()
        .filter_map(|(p, m)| m.shard.map(|s| (p.as_path(), s)))
        .collect();
    let Some(&(first_path, first)) = sharded.first() else {
        return Ok(());
    };
    if sharded.len() != manifests.len() {
        let (whole, _) = manifests
            .iter()
            .find(|(_, m)| m.shard.is_none())
            .expect("one");
        return Err(Error::Usage(format!(
            "{} is shard {first} but {} is a whole corpus: merge the shards of one run",
            first_path.display(),
            whole.display()
        )));
    }
    let mut seen: BTreeMap<u32, &Path> = BTreeMap::new();
    for (path, shard) in &sharded {
        if shard.count != first.count {
            return Err(Error::Usage(format!(
                "{} is shard {first} but {} is shard {shard}: merge the shards of one run",
                first_path.display(),
                path.display()
            )));
        }
        if let Some(other) = seen.insert(shard.index, path) {
            return Err(twice(&format!("shard {shard}"), other, path));
        }
    }
    let missing: BTreeSet<u32> = (0..first.count).filter(|k| !seen.contains_key(k)).collect();
    if let Some(k) = missing.first() {
        return Err(Error::Usage(format!(
            "shard {k}/{} is missing ({} of {} shards given)",
            first.count,
            seen.len(),
            first.count
        )));
    }
    Ok(())
}

fn twice(what: &str, a: &Path, b: &Path) -> Error {
    Error::Usage(format!(
        "{what} is in both {} and {}",
        a.display(),
        b.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(name: &str) -> Entry {
        Entry {
            name: name.into(),
            scene: format!("corpus/{name}"),
            inputs: vec![FileHash {
                file: format!("corpus/{name}"),
                sha256: Some("00".into()),
            }],
            outputs: vec![OutputFile {
                file: name.replace(".toml", ".exr"),
                bytes: 1,
                sha256: "11".into(),
            }],
            stats: None,
            error: None,
        }
    }

    fn manifest(shard: Option<(u32, u32)>, names: &[&str]) -> Manifest {
        Manifest {
            manifest_version: MANIFEST_VERSION,
            phongref: Build {
                version: "0.1.0".into(),
                build: "git:ab".into(),
                commit: Some("ab".into()),
                dirty: false,
            },
            settings: Settings::new(&RenderOptions::default(), false, true, false),
            shard: shard.map(|(index, count)| Shard { index, count }),
            scenes: names.iter().map(|n| entry(n)).collect(),
        }
    }

    fn named(ms: Vec<Manifest>) -> Vec<(PathBuf, Manifest)> {
        ms.into_iter()
            .enumerate()
            .map(|(i, m)| (PathBuf::from(format!("m{i}.json")), m))
            .collect()
    }

    #[test]
    fn shards_merge_into_the_sorted_whole() {
        let shards = named(vec![
            manifest(Some((1, 2)), &["b.toml", "d.toml"]),
            manifest(Some((0, 2)), &["a.toml", "c.toml"]),
        ]);
        let whole = manifest(None, &["a.toml", "b.toml", "c.toml", "d.toml"]);
        assert_eq!(merge(&shards).unwrap(), whole);
    }

    #[test]
    fn merge_refuses_what_one_run_could_not_write() {
        let err = |ms: Vec<Manifest>| merge(&named(ms)).unwrap_err().to_string();
        let e = err(vec![
            manifest(Some((0, 3)), &["a.toml"]),
            manifest(Some((2, 3)), &[]),
        ]);
        assert!(e.contains("shard 1/3 is missing"), "{e}");
        let e = err(vec![
            manifest(Some((0, 2)), &[]),
            manifest(Some((0, 2)), &[]),
        ]);
        assert!(
            e.contains("shard 0/2 is in both m0.json and m1.json"),
            "{e}"
        );
        let e = err(vec![
            manifest(Some((0, 2)), &[]),
            manifest(Some((1, 3)), &[]),
        ]);
        assert!(e.contains("is shard 1/3"), "{e}");
        let e = err(vec![manifest(Some((0, 1)), &[]), manifest(None, &[])]);
        assert!(e.contains("whole corpus"), "{e}");
        let e = err(vec![
            manifest(None, &["a.toml"]),
            manifest(None, &["a.toml"]),
        ]);
        assert!(e.contains("scene a.toml is in both"), "{e}");
        let mut other = manifest(None, &["b.toml"]);
        other.phongref.build = "git:cd".into();
        let e = err(vec![manifest(None, &["a.toml"]), other]);
        assert!(
            e.contains("different phongref builds (git:ab and git:cd)"),
            "{e}"
        );
        let mut other = manifest(None, &["b.toml"]);
        other.settings.no_shadows = true;
        let e = err(vec![manifest(None, &["a.toml"]), other]);
        assert!(e.contains("different settings"), "{e}");
        assert!(merge(&[]).is_err());
    }

    #[test]
    fn a_manifest_reads_back_and_bad_ones_are_named() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join(MANIFEST);
        let m = manifest(Some((0, 1)), &["a.toml"]);
        m.write(&path).unwrap();
        assert_eq!(Manifest::read(&path).unwrap(), m);
        std::fs::write(&path, "{\n  \"manifest_version\": 1,\n  \"scenes\": 3\n}").unwrap();
        let e = Manifest::read(&path).unwrap_err().to_string();
        assert!(
            e.contains("manifest.json:3: not a phongref manifest"),
            "{e}"
        );
        let mut future = serde_json::to_value(&m).unwrap();
        future["manifest_version"] = 2.into();
        std::fs::write(&path, future.to_string()).unwrap();
        let e = Manifest::read(&path).unwrap_err().to_string();
        assert!(e.contains("manifest version 2 is not 1"), "{e}");
    }
}
