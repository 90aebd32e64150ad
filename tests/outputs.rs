//! Every command that writes files refuses an output that is one of its
//! inputs, however it is named: the input itself, a symbolic link to it, a
//! hard link to it (one shared check, `phongref::film::not_an_input`,
//! comparing device and inode). Each refusal exits 2 and leaves the input's
//! bytes as they were; an output that merely resembles an input is written.

use std::path::Path;
use std::process::Output;

use crate::common;

use common::{material, mesh, phongref_in, point, stderr, temp_folder, SceneText};

const TRIANGLE: &str = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";

/// A folder with `s.toml` (a lit triangle from `m.obj`) and two small PNGs
/// `a.png`, `b.png` that differ.
fn folder() -> tempfile::TempDir {
    let scene = SceneText::new()
        .camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 40.0, 16, 12)
        .light(point([1.0, 2.0, 4.0]))
        .material(material("m").kd([0.6, 0.5, 0.4]))
        .object(mesh("m.obj").material("m"))
        .build();
    let dir = temp_folder(&[("s.toml", &scene), ("m.obj", TRIANGLE)]);
    let mut a = phongref::Film::new(4, 3);
    let mut b = phongref::Film::new(4, 3);
    a.set(1, 1, [0.5, 0.25, 1.0], 1.0);
    b.set(2, 1, [0.1, 0.9, 0.3], 1.0);
    a.write_png(&dir.path().join("a.png"), false).unwrap();
    b.write_png(&dir.path().join("b.png"), false).unwrap();
    dir
}

fn symlink(target: &str, link: &str, dir: &Path) {
    std::os::unix::fs::symlink(dir.join(target), dir.join(link)).unwrap();
}

fn hard_link(target: &str, link: &str, dir: &Path) {
    std::fs::hard_link(dir.join(target), dir.join(link)).unwrap();
}

/// Asserts `out` is the refusal of `output` as an overwrite of `input`,
/// and that every file of `dir` kept its bytes.
fn assert_refused(out: &Output, output: &str, input: &str, before: &[(String, Vec<u8>)]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("{output}: the output would overwrite the input"))
            && err.contains(input),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    for (path, bytes) in before {
        assert_eq!(&std::fs::read(path).unwrap(), bytes, "{path} changed");
    }
}

/// Every regular file of `dir` with its bytes.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

#[test]
fn compare_heatmap_never_overwrites_an_image_or_the_mask() {
    let dir = folder();
    let d = dir.path();
    symlink("a.png", "to_a.png", d);
    hard_link("b.png", "also_b.png", d);
    std::fs::copy(d.join("a.png"), d.join("mask.png")).unwrap();
    let before = snapshot(d);
    for (heatmap, input) in [
        ("b.png", "b.png"),
        ("a.png", "a.png"),
        ("to_a.png", "a.png"),
        ("also_b.png", "b.png"),
        ("./sub/../b.png", "b.png"),
    ] {
        if heatmap.contains("sub") {
            std::fs::create_dir_all(d.join("sub")).unwrap();
        }
        let out = phongref_in(d, &["compare", "a.png", "b.png", "--heatmap", heatmap]);
        assert_refused(&out, heatmap, input, &before);
    }
    let out = phongref_in(
        d,
        &[
            "compare",
            "a.png",
            "b.png",
            "--mask",
            "mask.png",
            "--heatmap",
            "mask.png",
        ],
    );
    assert_refused(&out, "mask.png", "mask.png", &before);
    // A new heatmap is written (the images differ: FAILURE, exit 1).
    let args = [
        "compare",
        "a.png",
        "b.png",
        "--fail",
        "0.01",
        "--heatmap",
        "h.png",
    ];
    let out = phongref_in(d, &args);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(d.join("h.png").is_file());
}

#[test]
fn render_and_raster_outputs_never_overwrite_the_scene_or_a_mesh() {
    let dir = folder();
    let d = dir.path();
    symlink("m.obj", "mesh_link.exr", d);
    hard_link("s.toml", "scene_link.png", d);
    let before = snapshot(d);
    let cases: [(&[&str], &str, &str); 5] = [
        (
            &["render", "s.toml", "-o", "mesh_link.exr"],
            "mesh_link.exr",
            "m.obj",
        ),
        (
            &["render", "s.toml", "-o", "o.exr", "--png", "scene_link.png"],
            "scene_link.png",
            "s.toml",
        ),
        (
            &[
                "render",
                "s.toml",
                "--aov",
                "depth,prim",
                "-o",
                "mesh_link.exr",
            ],
            "mesh_link.exr",
            "m.obj",
        ),
        (
            &["raster", "s.toml", "--mode", "phong", "-o", "mesh_link.exr"],
            "mesh_link.exr",
            "m.obj",
        ),
        (
            &[
                "raster",
                "s.toml",
                "--mode",
                "flat",
                "-o",
                "o.exr",
                "--png",
                "scene_link.png",
            ],
            "scene_link.png",
            "s.toml",
        ),
    ];
    for (args, output, input) in cases {
        let out = phongref_in(d, args);
        assert_refused(&out, output, input, &before);
        assert!(!d.join("o.exr").exists(), "{args:?} wrote its EXR");
    }
    // A copy of the mesh is not the mesh: overwritten as asked.
    std::fs::copy(d.join("m.obj"), d.join("copy.exr")).unwrap();
    let out = phongref_in(d, &["render", "s.toml", "-o", "copy.exr"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(phongref::Film::read_exr(&d.join("copy.exr")).is_ok());
    assert_eq!(std::fs::read(d.join("m.obj")).unwrap(), TRIANGLE.as_bytes());
}

#[test]
fn report_never_overwrites_its_scene_with_the_copy_it_keeps() {
    let dir = folder();
    let d = dir.path();
    // The report keeps a copy of its scene as <out>/scene.toml: pointed at
    // a folder where that name is the scene itself (or a link to it), it
    // must refuse before it writes anything.
    std::fs::create_dir(d.join("r")).unwrap();
    std::fs::copy(d.join("s.toml"), d.join("r/scene.toml")).unwrap();
    std::fs::copy(d.join("m.obj"), d.join("r/m.obj")).unwrap();
    let before = snapshot(&d.join("r"));
    let out = phongref_in(d, &["report", "r/scene.toml", "--quick", "--out", "r"]);
    assert_refused(&out, "r/scene.toml", "r/scene.toml", &before);
    std::fs::create_dir(d.join("q")).unwrap();
    symlink("s.toml", "q/scene.toml", d);
    let out = phongref_in(d, &["report", "s.toml", "--quick", "--out", "q"]);
    assert_refused(&out, "q/scene.toml", "s.toml", &snapshot(d));
    assert_eq!(
        std::fs::read_dir(d.join("q")).unwrap().count(),
        1,
        "only the link"
    );
}

#[test]
fn folder_comparisons_and_corpus_renders_never_overwrite_an_input() {
    let dir = folder();
    let d = dir.path();
    for sub in ["ref", "img"] {
        std::fs::create_dir(d.join(sub)).unwrap();
        std::fs::copy(d.join("a.png"), d.join(sub).join("a.png")).unwrap();
    }
    // A JUnit file that is a hard link to a compared image.
    hard_link("img/a.png", "junit.xml", d);
    let before = snapshot(&d.join("img"));
    let out = phongref_in(d, &["compare", "ref", "img", "--junit", "junit.xml"]);
    assert_refused(&out, "junit.xml", "img/a.png", &before);
    // A heatmap folder that is a compared folder through a symbolic link.
    symlink("ref", "maps", d);
    let out = phongref_in(d, &["compare", "ref", "img", "--heatmap-dir", "maps"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--heatmap-dir maps: the heatmaps would go among the images compared"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(d.join("ref")).unwrap().count(),
        1,
        "ref/a.png alone"
    );
    // A corpus output that is a hard link to the scene's mesh: that scene
    // fails (exit 2), the mesh unchanged.
    std::fs::create_dir(d.join("out")).unwrap();
    hard_link("m.obj", "out/s.exr", d);
    let out = phongref_in(d, &["render", "s.toml", "--out-dir", "out", "--json"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let run = common::json_object(&out);
    let why = run["failed"][0]["error"].as_str().unwrap_or_default();
    assert!(
        why.contains("out/s.exr: the output would overwrite the input") && why.contains("m.obj"),
        "{run:?}"
    );
    assert_eq!(std::fs::read(d.join("m.obj")).unwrap(), TRIANGLE.as_bytes());
}
