//! What the fuzz targets share: a scratch folder and the render check.

use std::path::PathBuf;

use phongref::pipeline::Prepared;
use phongref::raycast::{Precision, RenderOptions};

/// A scratch folder for this process (the input is written there, since
/// scenes load their meshes from files), with `files` written once. Those
/// of processes that have ended (libFuzzer exits without unwinding, and
/// `tmin` runs many) are removed.
pub fn scratch(tag: &str, files: &[(&str, &str)]) -> PathBuf {
    let prefix = format!("phongref-fuzz-{tag}-");
    let tmp = std::env::temp_dir();
    for entry in std::fs::read_dir(&tmp).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(pid) = name.strip_prefix(&prefix) {
            if pid.parse::<u32>().is_ok() && !PathBuf::from(format!("/proc/{pid}")).exists() {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }
    let dir = tmp.join(format!("{prefix}{}", std::process::id()));
    for (name, text) in files {
        let path = dir.join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Renders in f64 and f32 and checks every pixel: finite colour, coverage
/// in [0, 1]. `options` caps the work.
pub fn render_and_check(prepared: &Prepared, options: &RenderOptions) {
    for precision in [Precision::F64, Precision::F32] {
        let options = RenderOptions {
            precision,
            ..options.clone()
        };
        let (film, stats) = prepared.render(&options, &|_| {});
        let cam = &prepared.scene.camera;
        assert_eq!(film.rgb.len(), 3 * cam.width as usize * cam.height as usize);
        // (Under cfg(fuzzing) a NaN already stops at the film's store.)
        assert_eq!(stats.repairs.nan_values, 0, "NaN ({precision:?})");
        assert!(
            film.rgb.iter().all(|v| v.is_finite()),
            "non-finite pixel ({precision:?})"
        );
        assert!(
            film.alpha.iter().all(|a| (0.0..=1.0).contains(a)),
            "coverage outside [0, 1] ({precision:?})"
        );
    }
}

/// An error must say what is wrong and name the file it is about (the
/// scene, the OBJ, its MTL, ...).
pub fn check_error(e: &phongref::Error) {
    let msg = e.to_string();
    let file = match e {
        phongref::Error::Input { at, message } => {
            assert!(!message.trim().is_empty(), "empty error message: {msg}");
            at.file.clone()
        }
        phongref::Error::Io { path, .. } => Some(path.clone()),
        phongref::Error::Usage(_)
        | phongref::Error::Memory(_)
        | phongref::Error::Cancelled
        | phongref::Error::Gpu(_)
        | phongref::Error::Internal(_) => None,
    };
    let file = file.unwrap_or_else(|| panic!("the error names no file: {msg}"));
    assert!(msg.contains(&*file.display().to_string()), "{msg}");
}
