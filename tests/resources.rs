//! Work that cannot fit, and work that would take forever (issue 17).
//!
//! Memory: under an address-space limit (`ulimit -v`, through `sh -c`),
//! the issue's 4096 x 8192 sphere, a 16384 x 16384 film with every AOV and
//! a rect light of four billion samples are refused with exit 2 and the
//! estimate, never an allocation failure (exit 134); ordinary scenes still
//! render under the same kind of limit; and the estimate (`--explain`)
//! covers the peak resident memory of real runs without exceeding it by
//! much.
//!
//! Time and signals: a long render says how much work and how long before
//! it starts, prints progress lines on a stderr that is not a terminal,
//! and SIGINT or SIGTERM stop a render (during the render or during the
//! final write), a rasterizer run or a report with status 130 or 143, no
//! temporary file left and the previous output untouched.

use crate::common;

use std::path::Path;
use std::process::Output;

use common::{
    material, mesh, point, rect, spawn_phongref_in, sphere, stderr, temp_folder, temporary_files,
    SceneText,
};

/// Runs phongref with `args` in `dir` under an address-space limit of
/// `mib` MiB.
fn limited(dir: &Path, mib: u64, args: &[&str]) -> Output {
    let script = format!(
        "ulimit -v {}; exec '{}' \"$@\"",
        mib * 1024,
        env!("CARGO_BIN_EXE_phongref")
    );
    std::process::Command::new("sh")
        .current_dir(dir)
        .arg("-c")
        .arg(script)
        .arg("phongref")
        .args(args)
        .output()
        .expect("sh runs")
}

/// A lit scene: a camera of `w` x `h` looking at the origin, a point light,
/// and `objects`.
fn scene(w: u32, h: u32, objects: &[common::Table]) -> String {
    let mut s = SceneText::new()
        .camera([0.0, 0.5, 4.0], [0.0, 0.0, 0.0], 40.0, w, h)
        .light(point([2.0, 3.0, 4.0]))
        .material(material("m").kd([0.6, 0.5, 0.4]).ks([0.3, 0.3, 0.3]));
    for o in objects {
        s = s.object(o.clone());
    }
    s.build()
}

/// Asserts a refusal for memory: exit 2, the estimate in the message, no
/// abort, no output.
fn assert_refused_for_memory(out: &Output, work: &str, dir: &Path) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("{work} needs an estimated "))
            && err.contains("available (room under the address-space limit (ulimit -v))"),
        "{err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "{err}"
    );
    assert!(!dir.join("o.exr").exists());
}

#[test]
fn the_issues_sphere_and_huge_films_are_refused_under_a_memory_limit() {
    let huge = sphere().material("m").uv(4096, 8192);
    let dir = temp_folder(&[
        ("sphere.toml", &scene(320, 240, &[huge])),
        ("film.toml", &scene(16384, 16384, &[sphere().material("m")])),
    ]);
    let d = dir.path();
    let start = std::time::Instant::now();
    let out = limited(
        d,
        4096,
        &["raster", "sphere.toml", "--mode", "flat", "-o", "o.exr"],
    );
    assert_refused_for_memory(&out, "raster", d);
    // 2 * 8192 * (4096 - 1) triangles of 152 bytes each, at least.
    let err = stderr(&out);
    assert!(err.contains("67092480 world triangles x 152 B"), "{err}");
    let out = limited(
        d,
        4096,
        &["render", "sphere.toml", "--tessellate", "-o", "o.exr"],
    );
    assert_refused_for_memory(&out, "render", d);
    // The analytic sphere needs no triangles: it renders.
    let out = limited(d, 4096, &["render", "sphere.toml", "-o", "o.exr"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    std::fs::remove_file(d.join("o.exr")).unwrap();
    std::fs::remove_file(d.join("o.png")).ok();
    // 2^28 pixels: films, AOVs and their writing.
    let aovs = [
        "render",
        "film.toml",
        "--aov",
        "depth,normal,prim",
        "-o",
        "o.exr",
    ];
    assert_refused_for_memory(&limited(d, 2048, &aovs), "render", d);
    let out = limited(
        d,
        2048,
        &["raster", "film.toml", "--mode", "phong", "-o", "o.exr"],
    );
    assert_refused_for_memory(&out, "raster", d);
    // The report keeps several images of the scene's size.
    let out = limited(d, 2048, &["report", "film.toml", "--quick", "--out", "r"]);
    assert_refused_for_memory(&out, "report", d);
    assert!(!d.join("r").exists(), "the report wrote before refusing");
    // Refused from the scene, not after building anything.
    assert!(start.elapsed().as_secs() < 60, "{:?}", start.elapsed());
}

#[test]
fn a_rect_light_of_four_billion_samples_over_a_mesh_is_refused_for_memory() {
    // Over a mesh (packets of shadow rays traced ahead) each thread keeps
    // a row per light sample: 2^32 rows of 8 bytes.
    let light = rect([-1.0, 3.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]).samples(4_000_000_000);
    let src = SceneText::new()
        .camera([0.0, 0.5, 4.0], [0.0, 0.0, 0.0], 40.0, 64, 48)
        .light(light)
        .object(sphere().ico(3))
        .object(mesh("m.obj"))
        .build();
    let dir = temp_folder(&[("s.toml", &src), ("m.obj", &grid_obj(16))]);
    let out = limited(
        dir.path(),
        8192,
        &["render", "s.toml", "--tessellate", "-o", "o.exr"],
    );
    assert_refused_for_memory(&out, "render", dir.path());
    assert!(
        stderr(&out).contains("shadow rays traced ahead: 4294967296 light samples x 8 B"),
        "{}",
        stderr(&out)
    );
}

/// An `n` x `n` grid of quads in the plane y = -1 as OBJ text.
fn grid_obj(n: u32) -> String {
    let mut s = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (
                i as f64 / n as f64 * 4.0 - 2.0,
                j as f64 / n as f64 * 4.0 - 2.0,
            );
            s += &format!("v {x} -1 {z}\n");
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i + 1;
    for j in 0..n {
        for i in 0..n {
            s += &format!(
                "f {} {} {} {}\n",
                at(i, j),
                at(i, j + 1),
                at(i + 1, j + 1),
                at(i + 1, j)
            );
        }
    }
    s
}

#[test]
fn ordinary_scenes_render_under_a_moderate_memory_limit() {
    let reference = common::reference_dir();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (args, what) in [
        (vec!["render", "three_spheres.toml"], "render"),
        (
            vec![
                "render",
                "every_light.toml",
                "--tessellate",
                "--aov",
                "depth,normal,prim",
            ],
            "render",
        ),
        (
            vec!["raster", "three_spheres.toml", "--mode", "phong"],
            "raster",
        ),
    ] {
        let out_exr = d.join(format!("{what}.exr"));
        let mut args = args.clone();
        let scene = reference.join(args[1]);
        args[1] = scene.to_str().unwrap();
        args.extend(["-o", out_exr.to_str().unwrap()]);
        let out = limited(d, 1024, &args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        assert!(out_exr.is_file());
    }
}

/// `(estimated, peak resident)` bytes from `--explain`'s memory lines.
fn explained(out: &Output) -> (u64, u64) {
    let text = common::stdout(out);
    let field = |prefix: &str| -> u64 {
        let line = text
            .lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("{text}"));
        let at = line.find(" = ").expect("= N bytes") + 3;
        line[at..]
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .expect("bytes")
    };
    (field("memory: estimated "), field("memory: peak resident "))
}

#[test]
fn the_estimate_covers_the_measured_peak_without_exceeding_it_much() {
    // A million triangles, smooth (shared vertices) and flat (three
    // corners each); and 2048 x 2048 pixels all covered (a plane filling
    // the view: the estimate counts every pixel as covered).
    let sphere_1m = sphere().material("m").uv(512, 1024);
    let flat_1m = sphere_1m.clone().line("smooth = false");
    let wall = common::plane()
        .material("m")
        .normal([0.0, 0.0, 1.0])
        .size([100.0, 100.0]);
    let dir = temp_folder(&[
        ("mesh.toml", &scene(160, 120, &[sphere_1m])),
        ("flat.toml", &scene(160, 120, &[flat_1m])),
        ("film.toml", &scene(2048, 2048, &[wall])),
    ]);
    let d = dir.path();
    let cases: [&[&str]; 5] = [
        &[
            "render",
            "mesh.toml",
            "--tessellate",
            "--explain",
            "-o",
            "o.exr",
        ],
        &[
            "raster",
            "mesh.toml",
            "--mode",
            "gouraud",
            "--explain",
            "-o",
            "o.exr",
        ],
        &[
            "raster",
            "flat.toml",
            "--mode",
            "flat",
            "--explain",
            "-o",
            "o.exr",
        ],
        &[
            "render",
            "film.toml",
            "--aov",
            "depth,normal,prim",
            "--explain",
            "-o",
            "o.exr",
        ],
        &[
            "raster",
            "film.toml",
            "--mode",
            "phong",
            "--explain",
            "-o",
            "o.exr",
        ],
    ];
    for args in cases {
        let out = common::phongref_in(d, args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        let (estimate, peak) = explained(&out);
        let ratio = estimate as f64 / peak as f64;
        eprintln!("{args:?}: estimate {estimate}, peak {peak}: {ratio:.2}");
        assert!(
            (1.0..1.6).contains(&ratio),
            "{args:?}: estimate {estimate}, peak {peak}"
        );
    }
}

// ---- long work and signals ----

/// A folder with `s.toml` (`render` lines given) over one analytic sphere
/// and a rect light, and an `o.exr` holding `previous`.
fn slow_scene(render: &str, light_samples: u32) -> tempfile::TempDir {
    let src = SceneText::new()
        .camera([0.0, 0.5, 4.0], [0.0, 0.0, 0.0], 40.0, 64, 48)
        .render(render)
        .light(rect([-1.0, 3.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]).samples(light_samples))
        .object(sphere())
        .build();
    temp_folder(&[("s.toml", &src), ("o.exr", "previous")])
}

/// Asserts the run ended by `code` after a signal: nothing left behind,
/// `o.exr` still `previous`, and no PNG.
fn assert_stopped(status: std::process::ExitStatus, err: &str, code: i32, dir: &Path) {
    assert_eq!(status.code(), Some(code), "{err}");
    assert!(err.contains("phongref: stopped by SIG"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(temporary_files(dir), Vec::<String>::new());
    assert_eq!(std::fs::read(dir.join("o.exr")).unwrap(), b"previous");
    assert!(!dir.join("o.png").exists());
}

#[test]
fn a_long_render_says_how_long_shows_progress_and_stops_on_sigint() {
    let dir = slow_scene("samples_per_pixel = 4294836225", 1);
    let d = dir.path();
    let mut run = spawn_phongref_in(
        d,
        &["render", "s.toml", "-o", "o.exr", "--png", "o.png"],
        &[],
    );
    // 64 x 48 pixels of 65535^2 samples, a light sample each: the
    // estimate comes first, in work and time at a probe's rate.
    run.expect_line("phongref: a long render: ", 60.0);
    let said = run.stderr.last().unwrap().clone();
    // 3072 * 4294836225 = 1.3193e13; a lone sphere casts no shadow.
    let work =
        "1.32e13 camera rays, up to 1.32e13 light samples (about 0.00e0 shadow rays): about ";
    assert!(said.contains(work), "{said}");
    assert!(said.contains(" at the rate a probe measured on "), "{said}");
    // Then, stderr being a pipe, a progress line every few seconds.
    run.expect_line("phongref: progress: 0.0% (0 of 3072) after 0:00:0", 20.0);
    run.signal("INT");
    let (status, err) = run.finish(20.0);
    assert_stopped(status, &err, 130, d);
}

#[test]
fn sigterm_stops_a_pixel_of_four_billion_light_samples() {
    // One analytic sphere: no packets, so no memory per light sample; each
    // pixel asks 4e9 shadow rays.
    let dir = slow_scene("shadows = true", 4_000_000_000);
    let d = dir.path();
    let mut run = spawn_phongref_in(d, &["render", "s.toml", "-o", "o.exr"], &[]);
    // 3072 * 4e9 = 1.2288e13 light samples.
    run.expect_line("up to 1.23e13 light samples", 60.0);
    std::thread::sleep(std::time::Duration::from_millis(500));
    let sent = std::time::Instant::now();
    run.signal("TERM");
    let (status, err) = run.finish(20.0);
    assert_stopped(status, &err, 143, d);
    assert!(
        sent.elapsed().as_secs() < 10,
        "took {:?} to stop",
        sent.elapsed()
    );
}

/// Waits up to a minute for `done`.
fn wait_until(what: &str, done: impl Fn() -> bool) {
    let until = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !done() {
        assert!(
            std::time::Instant::now() < until,
            "{what}: not after a minute"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

#[test]
fn a_signal_during_the_final_write_removes_the_temporary_file() {
    let args = ["render", "s.toml", "-o", "o.exr", "--png", "o.png"];
    // SIGTERM while the EXR is written (each write pauses before its
    // rename, as `PHONGREF_TEST_PAUSE_BEFORE_RENAME_MS` asks): neither
    // output changes.
    let dir = slow_scene("shadows = true", 4);
    let d = dir.path();
    std::fs::write(d.join("o.png"), "previous").unwrap();
    let pause = [("PHONGREF_TEST_PAUSE_BEFORE_RENAME_MS", "30000")];
    let run = spawn_phongref_in(d, &args, &pause);
    wait_until("a temporary file", || !temporary_files(d).is_empty());
    run.signal("TERM");
    let (status, err) = run.finish(20.0);
    assert_eq!(status.code(), Some(143), "{err}");
    assert_eq!(temporary_files(d), Vec::<String>::new(), "{err}");
    for name in ["o.exr", "o.png"] {
        assert_eq!(std::fs::read(d.join(name)).unwrap(), b"previous", "{name}");
    }
    // SIGINT while the PNG is written, the EXR already in place: the EXR
    // is the new image, the PNG the previous one.
    let dir = slow_scene("shadows = true", 4);
    let d = dir.path();
    std::fs::write(d.join("o.png"), "previous").unwrap();
    let pause = [("PHONGREF_TEST_PAUSE_BEFORE_RENAME_MS", "3000")];
    let run = spawn_phongref_in(d, &args, &pause);
    let exr_written = || std::fs::read(d.join("o.exr")).unwrap() != b"previous";
    wait_until("the EXR", exr_written);
    wait_until("the PNG's temporary file", || {
        !temporary_files(d).is_empty()
    });
    run.signal("INT");
    let (status, err) = run.finish(20.0);
    assert_eq!(status.code(), Some(130), "{err}");
    assert_eq!(temporary_files(d), Vec::<String>::new(), "{err}");
    assert_eq!(std::fs::read(d.join("o.png")).unwrap(), b"previous");
    let film = phongref::Film::read_exr(&d.join("o.exr")).expect("the new EXR");
    assert_eq!((film.width, film.height), (64, 48));
}

/// A raster of 10^8 frames (`backend`: extra flags) stopped by SIGINT
/// once its first progress line is out, within `seconds`.
fn sigint_stops_a_raster(backend: &[&str], seconds: u64) {
    let dir = slow_scene("shadows = true", 4);
    let d = dir.path();
    let mut args = vec!["raster", "s.toml", "--mode", "phong"];
    args.extend_from_slice(backend);
    args.extend(["--repeat", "100000000", "-o", "o.exr"]);
    let mut run = spawn_phongref_in(d, &args, &[]);
    run.expect_line("phongref: progress: ", 60.0);
    let sent = std::time::Instant::now();
    run.signal("INT");
    let (status, err) = run.finish(20.0);
    assert_stopped(status, &err, 130, d);
    assert!(sent.elapsed().as_secs() < seconds, "{:?}", sent.elapsed());
}

#[test]
fn sigint_stops_the_rasterizer_between_frames() {
    sigint_stops_a_raster(&[], 20);
}

#[test]
fn sigint_stops_a_report_between_renders() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The full default report takes tens of seconds: signalled once its
    // first progress line is out.
    let mut run = spawn_phongref_in(d, &["report", "--out", "r"], &[]);
    run.expect_line("phongref: progress: ", 120.0);
    run.signal("INT");
    let (status, err) = run.finish(60.0);
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("phongref: stopped by SIGINT"), "{err}");
    let mut folders = vec![d.join("r")];
    while let Some(folder) = folders.pop() {
        assert_eq!(temporary_files(&folder), Vec::<String>::new(), "{folder:?}");
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
            }
        }
    }
    assert!(!d.join("r/index.html").exists(), "the report finished");
}

// ---- main's other paths: the GPU backend, corpora, folder comparisons ----

#[test]
fn the_gpu_backend_and_a_corpus_scene_are_refused_for_memory_too() {
    let huge = sphere().material("m").uv(4096, 8192);
    let dir = temp_folder(&[
        ("sphere.toml", &scene(320, 240, &[huge])),
        ("small.toml", &scene(16, 12, &[sphere().material("m")])),
    ]);
    let d = dir.path();
    // Refused from the scene, before any adapter is opened: no GPU needed.
    let args = [
        "raster",
        "sphere.toml",
        "--backend",
        "wgpu",
        "--mode",
        "phong",
        "-o",
        "o.exr",
    ];
    let out = limited(d, 4096, &args);
    assert_refused_for_memory(&out, "raster --backend wgpu", d);
    let err = stderr(&out);
    assert!(
        err.contains("67092480 world triangles x 152 B") && err.contains("the GPU's buffers"),
        "{err}"
    );
    // In a corpus the scene fails alone, the others render.
    let args = [
        "render",
        "sphere.toml",
        "small.toml",
        "--tessellate",
        "--out-dir",
        "out",
        "--json",
    ];
    let out = limited(d, 4096, &args);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let run = common::json_object(&out);
    assert_eq!(
        run["rendered"],
        serde_json::json!(["small.toml"]),
        "{run:?}"
    );
    let failed = run["failed"].as_array().unwrap();
    assert_eq!(failed.len(), 1, "{run:?}");
    assert_eq!(failed[0]["scene"], "sphere.toml");
    let why = failed[0]["error"].as_str().unwrap();
    assert!(why.starts_with("render needs an estimated "), "{why}");
    assert!(d.join("out/small.exr").is_file() && !d.join("out/sphere.exr").exists());
}

#[test]
fn sigint_stops_a_corpus_render_and_keeps_the_previous_manifest() {
    let dir = slow_scene("samples_per_pixel = 4294836225", 1);
    let d = dir.path();
    std::fs::copy(d.join("s.toml"), d.join("t.toml")).unwrap();
    std::fs::create_dir(d.join("out")).unwrap();
    std::fs::write(d.join("out/manifest.json"), "previous").unwrap();
    let args = [
        "render",
        "s.toml",
        "t.toml",
        "--out-dir",
        "out",
        "--force",
        "--pngs",
    ];
    let run = spawn_phongref_in(d, &args, &[]);
    // Well into the first scene's render (its probe alone takes a second).
    std::thread::sleep(std::time::Duration::from_secs(3));
    let sent = std::time::Instant::now();
    run.signal("INT");
    let (status, err) = run.finish(20.0);
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("phongref: stopped by SIGINT"), "{err}");
    assert!(sent.elapsed().as_secs() < 10, "{:?}", sent.elapsed());
    assert_eq!(temporary_files(&d.join("out")), Vec::<String>::new());
    let manifest = std::fs::read(d.join("out/manifest.json")).unwrap();
    assert_eq!(manifest, b"previous", "a manifest was written");
    let written: Vec<_> = std::fs::read_dir(d.join("out")).unwrap().collect();
    assert_eq!(written.len(), 1, "only the previous manifest: {written:?}");
}

#[cfg(feature = "gpu")]
#[test]
fn sigint_stops_the_gpu_rasterizer_between_frames() {
    if common::gpu::gpu("sigint_stops_the_gpu_rasterizer_between_frames").is_none() {
        return;
    }
    sigint_stops_a_raster(&["--backend", "wgpu"], 5);
}

#[test]
fn a_signal_while_a_folder_comparison_writes_removes_the_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (folder, value) in [("ref", 0.5), ("img", 0.25)] {
        std::fs::create_dir(d.join(folder)).unwrap();
        let mut film = phongref::Film::new(8, 6);
        film.set(3, 2, [value, value, value], 1.0);
        film.write_png(&d.join(folder).join("a.png"), false)
            .unwrap();
    }
    std::fs::create_dir(d.join("h")).unwrap();
    std::fs::write(d.join("h/a.png"), "previous").unwrap();
    let args = ["compare", "ref", "img", "--heatmap-dir", "h"];
    let pause = [("PHONGREF_TEST_PAUSE_BEFORE_RENAME_MS", "30000")];
    let run = spawn_phongref_in(d, &args, &pause);
    wait_until("the heatmap's temporary file", || {
        !temporary_files(&d.join("h")).is_empty()
    });
    run.signal("TERM");
    let (status, err) = run.finish(20.0);
    assert_eq!(status.code(), Some(143), "{err}");
    assert!(err.contains("phongref: stopped by SIGTERM"), "{err}");
    assert_eq!(temporary_files(&d.join("h")), Vec::<String>::new());
    assert_eq!(std::fs::read(d.join("h/a.png")).unwrap(), b"previous");
}
