//! `phongref shader`: a mode's shaders as files, WGSL as phongref runs it
//! or GLSL 430 core translated from it, so that another renderer can use
//! the contract's exact equation (docs/gpu.md gives the buffers they read).

use std::path::{Path, PathBuf};

use super::wgsl;
use crate::error::{Error, Result};
use crate::raster::Mode;

/// A shading language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lang {
    /// WGSL: `<mode>.wgsl`, vertex and fragment shader in one module.
    Wgsl,
    /// GLSL 430 core: `<mode>.vert` and `<mode>.frag`.
    Glsl,
}

/// The files of `mode` in `lang`: their names and texts, each opening with
/// a comment that says what it is.
pub fn files(lang: Lang, mode: Mode) -> Result<Vec<(String, String)>> {
    let header = format!(
        "phongref {}: {mode} shading with the lighting equation of \
         docs/scene-format.md; the buffers it reads are in docs/gpu.md",
        env!("CARGO_PKG_VERSION")
    );
    match lang {
        Lang::Wgsl => Ok(vec![(
            format!("{mode}.wgsl"),
            format!("// {header}\n\n{}", wgsl::mode_module(mode)),
        )]),
        Lang::Glsl => {
            let (vert, frag) = glsl(mode)?;
            // The #version line must come first.
            let with_header = |text: String| match text.split_once('\n') {
                Some((version, rest)) => format!("{version}\n// {header}\n{rest}"),
                None => text,
            };
            Ok(vec![
                (format!("{mode}.vert"), with_header(vert)),
                (format!("{mode}.frag"), with_header(frag)),
            ])
        }
    }
}

/// Writes the files of every mode in `modes` into the folder `dir`
/// (created if needed), each atomically; gives their paths.
pub fn write(dir: &Path, lang: Lang, modes: &[Mode]) -> Result<Vec<PathBuf>> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Usage(format!(
            "{}: is not a folder (-o names the folder the shaders go to)",
            dir.display()
        )));
    }
    let all: Vec<(String, String)> = modes
        .iter()
        .map(|&m| files(lang, m))
        .collect::<Result<Vec<_>>>()?
        .concat();
    let mut written = Vec::new();
    for (name, text) in all {
        let path = dir.join(name);
        crate::film::write_atomic(&path, |f| {
            use std::io::Write;
            f.write_all(text.as_bytes())
        })?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(feature = "gpu")]
fn glsl(mode: Mode) -> Result<(String, String)> {
    super::glsl::shaders(mode)
}

#[cfg(not(feature = "gpu"))]
fn glsl(_mode: Mode) -> Result<(String, String)> {
    Err(Error::Gpu(format!(
        "GLSL is translated by naga: {}",
        super::NOT_BUILT
    )))
}
