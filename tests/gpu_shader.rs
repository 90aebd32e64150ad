//! `phongref shader`: the WGSL it writes is the module phongref runs (the
//! equation in it once), valid for naga; the GLSL 430 it writes validates
//! with glslang (`glslangValidator`, Debian's glslang-tools). Without
//! glslangValidator that test skips with a printed line, unless
//! `PHONGREF_REQUIRE_GPU` is set (CI installs it).

#![cfg(feature = "gpu")]

use crate::common;

use std::io::Write;
use std::process::Command;

use phongref::gpu::wgsl;
use phongref::Mode;

fn write(lang: &str) -> (tempfile::TempDir, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shaders");
    let run = common::phongref(&["shader", "--lang", lang, "-o", out.to_str().unwrap()]);
    common::assert_success(&run);
    let mut files: Vec<String> = common::stdout(&run).lines().map(str::to_string).collect();
    files.sort();
    (dir, files)
}

/// Every mode's WGSL: one file each, phongref's own module after a
/// comment, valid for naga, with the equation in it exactly once and in
/// none of the modes' own sources.
#[test]
fn wgsl_export_is_the_module_phongref_runs() {
    let (_dir, files) = write("wgsl");
    assert_eq!(files.len(), 3);
    for mode in Mode::ALL {
        let path = files
            .iter()
            .find(|f| f.ends_with(&format!("/{mode}.wgsl")))
            .expect("one file per mode");
        let text = std::fs::read_to_string(path).unwrap();
        let module = wgsl::mode_module(mode);
        assert!(text.starts_with("// phongref") && text.ends_with(&module));
        assert_eq!(text.matches(wgsl::EQUATION).count(), 1);
        assert_eq!(text.matches("fn shade(").count(), 1);
        assert_eq!(
            text.matches("return pow(").count(),
            1,
            "one pow, in `power`"
        );
        let parsed = naga::front::wgsl::parse_str(&text).expect("the WGSL parses");
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&parsed)
        .expect("the WGSL validates without extra capabilities");
        for entry in [wgsl::VERTEX_ENTRY, wgsl::FRAGMENT_ENTRY] {
            assert!(parsed.entry_points.iter().any(|e| e.name == entry));
        }
    }
}

/// Every mode's GLSL: a vertex and a fragment shader, `#version 430 core`
/// first, each accepted by glslangValidator.
#[test]
fn glsl_export_validates_with_glslang() {
    let (_dir, files) = write("glsl");
    assert_eq!(files.len(), 6);
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        assert!(text.starts_with("#version 430 core\n"), "{f}");
        // The shaders that light read the lights from a storage buffer.
        if ["flat.vert", "gouraud.vert", "phong.frag"]
            .iter()
            .any(|l| f.ends_with(l))
        {
            assert!(
                text.contains("layout(std430, binding = 1) readonly buffer"),
                "{f}"
            );
        }
    }
    let validator = "glslangValidator";
    let Ok(version) = Command::new(validator).arg("--version").output() else {
        if common::gpu::required() {
            panic!("{validator} is missing and {} is set", common::gpu::REQUIRE);
        }
        let _ = writeln!(
            std::io::stderr(),
            "skipped glsl_export_validates_with_glslang: no {validator} (Debian: glslang-tools)"
        );
        return;
    };
    assert!(version.status.success());
    for f in &files {
        let out = Command::new(validator).arg(f).output().unwrap();
        assert!(
            out.status.success(),
            "{f}: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// `-o` naming a file is refused, and nothing is written.
#[test]
fn shader_output_must_be_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("f");
    std::fs::write(&file, "x").unwrap();
    let out = common::phongref(&["shader", "--lang", "wgsl", "-o", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(common::stderr(&out).contains("is not a folder"));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}
