//! Finding the files of a corpus and naming their outputs.
//!
//! A folder is searched recursively; each file found is named by its path
//! relative to that folder, a file given by itself by its file name. The
//! name without its extension (the *stem*, `sub/a` for `sub/a.toml`) is
//! where its outputs go, so two files of one stem are refused before
//! anything is written. Hidden entries (`.git`, `.cache`) and excluded
//! folders (the output folder itself) are skipped; links to files are
//! followed, links to folders are not (they could loop).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::film::Inputs;

/// One file of a corpus.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Found {
    /// The file, as the input path joined with its place below it.
    pub path: PathBuf,
    /// Its name relative to the folder it was found in, `/`-separated
    /// (`sub/a.toml`).
    pub name: String,
    /// `name` without the extension (`sub/a`): the outputs' relative path.
    pub stem: String,
}

impl Found {
    /// `dir/<stem>.<extension>`.
    pub fn output(&self, dir: &Path, extension: &str) -> PathBuf {
        dir.join(format!("{}.{extension}", self.stem))
    }
}

/// Every file under `inputs` (folders searched recursively, files taken as
/// they are) whose extension is one of `extensions` (compared without case),
/// sorted by name. Folders in `exclude` are not entered. A missing input
/// or a name that is not UTF-8 is an error; files of one stem are all
/// listed (see [`check_stems`]).
pub fn discover(
    inputs: &[PathBuf],
    extensions: &[&str],
    exclude: &[PathBuf],
) -> Result<Vec<Found>> {
    // Folders by identity (device and inode), as outputs and inputs are
    // told apart: a link to the output folder is the output folder.
    let exclude = Inputs::new(exclude.iter().map(PathBuf::as_path));
    let mut found = Vec::new();
    for input in inputs {
        let meta = std::fs::metadata(input).map_err(|e| Error::io(input, e))?;
        if meta.is_dir() {
            walk(input, Path::new(""), extensions, &exclude, &mut found)?;
        } else {
            let file_name = Path::new(input.file_name().unwrap_or_default());
            found.push(found_at(input.clone(), file_name)?);
        }
    }
    found.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(found)
}

/// Refuses two files that would write the same outputs.
pub fn check_stems(found: &[Found]) -> Result<()> {
    let mut by_stem: BTreeMap<&str, &Found> = BTreeMap::new();
    for f in found {
        if let Some(first) = by_stem.insert(&f.stem, f) {
            return Err(Error::Usage(format!(
                "{} and {} would write the same outputs ({}.*): rename one",
                first.path.display(),
                f.path.display(),
                f.stem
            )));
        }
    }
    Ok(())
}

/// Adds the matching files below `root/rel`.
fn walk(
    root: &Path,
    rel: &Path,
    extensions: &[&str],
    exclude: &Inputs,
    found: &mut Vec<Found>,
) -> Result<()> {
    let dir = root.join(rel);
    if exclude.find(&dir).is_some() {
        return Ok(());
    }
    let entries = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut names = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(&dir, e))?;
        names.push((
            entry.file_name(),
            entry.file_type().map_err(|e| Error::io(&dir, e))?,
        ));
    }
    names.sort_by(|a, b| a.0.cmp(&b.0));
    for (name, kind) in names {
        if name.to_string_lossy().starts_with('.') {
            continue;
        }
        let rel = rel.join(&name);
        let path = root.join(&rel);
        if kind.is_dir() {
            walk(root, &rel, extensions, exclude, found)?;
        } else if has_extension(&rel, extensions) && (kind.is_file() || path.is_file()) {
            found.push(found_at(path, &rel)?);
        }
    }
    Ok(())
}

fn has_extension(path: &Path, extensions: &[&str]) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| extensions.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

/// The file `path`, named `rel`.
fn found_at(path: PathBuf, rel: &Path) -> Result<Found> {
    let parts: Option<Vec<&str>> = rel.iter().map(|c| c.to_str()).collect();
    let Some(parts) = parts else {
        return Err(Error::Usage(format!(
            "{}: a corpus file's name must be UTF-8 (it names the outputs in the manifest)",
            path.display()
        )));
    };
    let name = parts.join("/");
    let stem = match rel.extension() {
        Some(e) => name[..name.len() - e.len() - 1].to_string(),
        None => name.clone(),
    };
    Ok(Found { path, name, stem })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(dir: &Path, rel: &str) {
        let p = dir.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, "").unwrap();
    }

    #[test]
    fn names_are_relative_sorted_and_filtered() {
        let d = tempfile::tempdir().unwrap();
        for rel in [
            "b.toml",
            "a/z.JSON",
            "a/y.toml",
            "a/notes.txt",
            ".hidden/h.toml",
            "a/.h.toml",
            "out/o.toml",
        ] {
            touch(d.path(), rel);
        }
        let found = discover(
            &[d.path().to_path_buf()],
            &["toml", "json"],
            &[d.path().join("out")],
        )
        .unwrap();
        let names: Vec<&str> = found.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["a/y.toml", "a/z.JSON", "b.toml"]);
        assert_eq!(found[1].stem, "a/z");
        assert_eq!(found[1].path, d.path().join("a").join("z.JSON"));
        assert_eq!(
            found[0].output(Path::new("o"), "exr"),
            Path::new("o/a/y.exr")
        );
    }

    #[test]
    fn a_file_is_named_by_its_file_name_and_stems_collide() {
        let d = tempfile::tempdir().unwrap();
        touch(d.path(), "x/s.toml");
        touch(d.path(), "y/s.json");
        let one = discover(&[d.path().join("x/s.toml")], &["toml"], &[]).unwrap();
        assert_eq!(
            (one[0].name.as_str(), one[0].stem.as_str()),
            ("s.toml", "s")
        );
        let both = discover(
            &[d.path().join("x/s.toml"), d.path().join("y")],
            &["toml", "json"],
            &[],
        )
        .unwrap();
        assert_eq!(both.len(), 2);
        let err = check_stems(&both).unwrap_err().to_string();
        assert!(err.contains("would write the same outputs (s.*)"), "{err}");
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            let latin1 = std::ffi::OsStr::from_bytes(b"caf\xe9.toml");
            std::fs::write(d.path().join("x").join(latin1), "").unwrap();
            let e = discover(&[d.path().join("x")], &["toml"], &[])
                .unwrap_err()
                .to_string();
            assert!(e.contains("a corpus file's name must be UTF-8"), "{e}");
        }
        let missing = discover(&[d.path().join("nope")], &["toml"], &[]).unwrap_err();
        assert!(matches!(missing, Error::Io { .. }), "{missing}");
    }
}
