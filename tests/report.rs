//! `phongref report`: the default report's JSON has the properties the
//! shading modes must show, every file it lists exists, and the library's
//! sweep pieces behave.
//!
//! The default scene is reported once, with `--quick`, through the real
//! command line; the tests share that run.

use crate::common;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use approx::{assert_abs_diff_eq, assert_relative_eq};
use common::{assert_success, phongref, phongref_in, stderr, stdout};
use phongref::report::{self, sweep, Config};
use serde_json::Value;

/// The quick default report: its folder and its parsed `report.json`.
fn quick_report() -> &'static (PathBuf, Value) {
    static REPORT: OnceLock<(PathBuf, Value)> = OnceLock::new();
    REPORT.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report_quick");
        let _ = std::fs::remove_dir_all(&dir);
        let out = phongref(&[
            "report",
            "--quick",
            "--threads",
            "2",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "phongref report failed: {}",
            stderr(&out)
        );
        let stdout = stdout(&out);
        assert!(
            stdout.contains("index.html"),
            "summary names the page: {stdout}"
        );
        let text = std::fs::read_to_string(dir.join("report.json")).expect("report.json");
        let json: Value = serde_json::from_str(&text).expect("report.json parses");
        (dir, json)
    })
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// RMSE against the analytic reference of `renderer`, level by level
/// (levels in increasing tessellation), with the level's triangle count.
fn rmse_by_level(json: &Value, renderer: &str) -> Vec<(u64, f64)> {
    json["modes"]
        .as_array()
        .expect("modes")
        .iter()
        .filter(|r| r["renderer"] == renderer)
        .map(|r| {
            (
                r["triangles"].as_u64().expect("triangles"),
                f(&r["vs_analytic"]["rmse"]),
            )
        })
        .collect()
}

#[test]
fn phong_error_does_not_increase_as_tessellation_grows() {
    let (_, json) = quick_report();
    let rows = rmse_by_level(json, "phong");
    assert!(rows.len() >= 3, "at least three levels: {rows:?}");
    for pair in rows.windows(2) {
        let ((t0, e0), (t1, e1)) = (pair[0], pair[1]);
        assert!(t1 > t0, "levels grow: {rows:?}");
        assert!(
            e1 <= e0,
            "phong error grew from {e0} at {t0} to {e1} at {t1} triangles"
        );
    }
    // So does the mesh ray cast's (the tessellation error alone).
    let mesh = rmse_by_level(json, "raycast_mesh");
    assert!(mesh.windows(2).all(|p| p[1].1 <= p[0].1), "{mesh:?}");
}

#[test]
fn flat_worse_than_gouraud_worse_than_phong_at_every_level() {
    let (_, json) = quick_report();
    let flat = rmse_by_level(json, "flat");
    let gouraud = rmse_by_level(json, "gouraud");
    let phong = rmse_by_level(json, "phong");
    assert_eq!(flat.len(), phong.len());
    assert_eq!(gouraud.len(), phong.len());
    for ((f, g), p) in flat.iter().zip(&gouraud).zip(&phong) {
        assert_eq!((f.0, g.0), (p.0, p.0), "same levels");
        assert!(
            f.1 > g.1 && g.1 > p.1,
            "at {} triangles: flat {}, gouraud {}, phong {}",
            p.0,
            f.1,
            g.1,
            p.1
        );
    }
}

#[test]
fn interpolation_and_tessellation_errors_are_told_apart() {
    let (_, json) = quick_report();
    for r in json["modes"].as_array().expect("modes") {
        let renderer = r["renderer"].as_str().expect("renderer");
        let level = r["level"].as_u64().expect("level");
        let mesh = json["modes"]
            .as_array()
            .expect("modes")
            .iter()
            .find(|m| m["renderer"] == "raycast_mesh" && m["level"].as_u64() == Some(level))
            .expect("a mesh ray cast per level");
        if renderer == "raycast_mesh" {
            assert!(r["vs_mesh"].is_null());
            continue;
        }
        // Against the mesh ray cast the error is interpolation alone:
        // phong's per-pixel shading of the same triangles is the ray cast's
        // up to f32 rounding; flat and gouraud are not.
        let vs_mesh = f(&r["vs_mesh"]["rmse"]);
        if renderer == "phong" || renderer == "wgpu_phong" {
            assert!(vs_mesh < 1e-5, "phong vs mesh {vs_mesh}");
            let tess = f(&mesh["vs_analytic"]["rmse"]);
            let total = f(&r["vs_analytic"]["rmse"]);
            assert_abs_diff_eq!(total, tess, epsilon = 1e-5);
        } else {
            assert!(vs_mesh > 1e-4, "{renderer} vs mesh {vs_mesh}");
        }
    }
}

#[test]
fn reference_rows_shadows_and_f32() {
    let (_, json) = quick_report();
    let r = &json["reference"];
    let shadows = f(&r["shadows_left_out"]["rmse"]);
    assert!(
        shadows > 1e-3,
        "the default scene has visible shadows: {shadows}"
    );
    assert!(r["shadows_left_out"]["over_1e3"].as_u64().unwrap() > 0);
    let max = f(&r["f32_vs_f64"]["max_abs"]);
    let rms = f(&r["f32_vs_f64"]["rmse"]);
    assert!(max > 0.0 && max < 1e-4, "f32 vs f64 max {max}");
    assert!(rms > 0.0 && rms <= max, "f32 vs f64 rms {rms}");
    // The figures docs/report.md states. The reference rows are the same
    // full-size renders with or without --quick, so these are the default
    // report's too. Errors within a factor of 2 (max_relative = 0.5 is
    // the band [x / 2, 2 x]), the pixel count exact.
    assert_relative_eq!(shadows, 0.066, max_relative = 0.5);
    let shadow_max = f(&r["shadows_left_out"]["max_abs"]);
    assert_relative_eq!(shadow_max, 0.60, max_relative = 0.5);
    assert_eq!(r["shadows_left_out"]["over_1e3"].as_u64(), Some(4131));
    assert_relative_eq!(rms, 8.5e-8, max_relative = 0.5);
    assert_relative_eq!(max, 2.6e-6, max_relative = 0.5);
    for key in ["no_shadows", "shadows", "f32_time"] {
        assert!(f(&r[key]["ms"]) > 0.0);
        assert!(r[key]["runs"].as_u64().unwrap() >= 1);
    }
    assert_eq!(json["threads"].as_u64(), Some(2));
}

/// The slopes docs/report.md states are those of the `--quick` sweep
/// (spp 1 to 16 against 256, light samples 1 to 64 against 1024, about
/// 2,048 pixels), within 0.05 of the stated value: the images are
/// deterministic, so only a change of the code moves them.
#[test]
fn convergence_slopes_are_negative() {
    let (_, json) = quick_report();
    for (key, stated) in [("spp", -0.56), ("light_samples", -0.83)] {
        let s = &json[key];
        let slope = f(&s["slope"]);
        assert!(slope < -0.3, "{key} slope {slope}");
        assert_abs_diff_eq!(slope, stated, epsilon = 0.05);
        let points = s["points"].as_array().expect("points");
        assert!(points.len() >= 3);
        let first = f(&points[0]["errors"]["rmse"]);
        let last = f(&points[points.len() - 1]["errors"]["rmse"]);
        assert!(last < first, "{key}: {first} -> {last}");
        assert!(
            s["reference_samples"].as_u64().unwrap()
                > points.last().unwrap()["samples"].as_u64().unwrap()
        );
    }
}

#[test]
fn every_listed_file_exists() {
    let (dir, json) = quick_report();
    let files: Vec<&str> = json["files"]
        .as_array()
        .expect("files")
        .iter()
        .map(|v| v.as_str().expect("a path"))
        .collect();
    for required in [
        "report.md",
        "report.json",
        "report.csv",
        "error_vs_time.svg",
        "error_vs_time.png",
        "convergence.svg",
        "convergence.png",
        "index.html",
        "scene.toml",
        "images/analytic.exr",
        "images/analytic.png",
        "heatmaps/shadows_left_out.png",
        "heatmaps/f32_vs_f64.png",
    ] {
        assert!(files.contains(&required), "{required} is listed");
    }
    for rel in &files {
        let path = dir.join(rel);
        let len = std::fs::metadata(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .len();
        assert!(len > 0, "{rel} is empty");
        if rel.ends_with(".png") {
            phongref::film::Film::read_png(&path, false)
                .unwrap_or_else(|e| panic!("{rel} is not a PNG: {e}"));
        }
    }
    // Every image a row names is listed.
    for r in json["modes"].as_array().unwrap() {
        for key in ["image", "heatmap_analytic", "heatmap_mesh"] {
            if let Some(p) = r[key].as_str() {
                assert!(files.contains(&p), "{p}");
            }
        }
    }
    // The page links only files that exist.
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    for part in html
        .split("src=\"")
        .skip(1)
        .chain(html.split("href=\"").skip(1))
    {
        let target = part.split('"').next().unwrap();
        assert!(dir.join(target).is_file(), "index.html links {target}");
    }
    let svg = std::fs::read_to_string(dir.join("error_vs_time.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("raster phong"));
}

#[test]
fn tables_have_every_row() {
    let (dir, json) = quick_report();
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for needle in [
        "| flat |",
        "| gouraud |",
        "| phong |",
        "| ray cast of the mesh |",
        "shadows left out",
        "f32 against f64",
        "fitted slope",
        "2 threads",
    ] {
        assert!(md.contains(needle), "report.md has {needle:?}");
    }
    let csv = std::fs::read_to_string(dir.join("report.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let modes = json["modes"].as_array().unwrap().len();
    let points = json["spp"]["points"].as_array().unwrap().len()
        + json["light_samples"]["points"].as_array().unwrap().len();
    assert_eq!(lines.len(), 1 + modes + 4 + points + 2, "{csv}");
    let columns = lines[0].split(',').count();
    assert!(lines.iter().all(|l| l.split(',').count() == columns));
}

/// The default scene, small, for library-level tests.
fn small_scene() -> phongref::scene::Scene {
    let mut scene = report::default_scene().expect("the built-in scene parses");
    scene.camera.width = 48;
    scene.camera.height = 36;
    scene
}

fn tiny_config() -> Config {
    Config {
        levels: vec![3, 6],
        spp_series: vec![1, 4],
        spp_reference: 16,
        light_series: vec![1, 4],
        light_reference: 16,
        convergence_pixels: 400,
        ..Config::new(true)
    }
}

#[test]
fn progress_adds_up_to_the_planned_work() {
    let scene = small_scene();
    let config = tiny_config();
    let tmp = tempfile::tempdir().unwrap();
    let done = AtomicU64::new(0);
    let r = report::run(&scene, "small", &config, tmp.path(), &|n| {
        done.fetch_add(n, Ordering::Relaxed);
    })
    .expect("report runs");
    assert_eq!(done.into_inner(), report::planned_work(&scene, &config));
    assert_eq!(r.levels.len(), 2);
    let wgpu = if r.gpu.adapter.is_some() { 3 } else { 0 };
    assert_eq!(r.modes.len(), 2 * (4 + wgpu));
    assert!(tmp.path().join("index.html").is_file());
}

#[test]
fn the_builtin_scene_is_the_committed_reference_scene() {
    let committed = common::reference_dir().join("report_default.toml");
    let text = std::fs::read_to_string(committed).unwrap();
    assert_eq!(text, report::DEFAULT_SCENE);
    let scene = report::default_scene().unwrap();
    assert_eq!(scene.lights.len(), 3);
    assert!(!scene.lights.iter().any(|l| l.is_area()));
}

#[test]
fn tessellation_levels_replace_spheres_and_planes() {
    let scene = small_scene();
    let level = sweep::tessellated(&scene, 10, 7);
    let g = phongref::geometry::Geometry::build(&level, true);
    assert_eq!(
        g.triangles.len() as u64,
        sweep::uv_triangles(10) + 2 * 7 * 7,
        "one uv sphere and one plane grid"
    );
    // The analytic scene is untouched.
    let analytic = phongref::geometry::Geometry::build(&scene, false);
    assert_eq!((analytic.spheres.len(), analytic.triangles.len()), (1, 2));
}

#[test]
fn area_light_variant_replaces_the_point_light_only() {
    let scene = small_scene();
    let (lit, what) = sweep::with_area_light(&scene);
    assert_eq!(lit.lights.len(), scene.lights.len());
    assert_eq!(lit.lights.iter().filter(|l| l.is_area()).count(), 1);
    assert!(lit.lights[0].is_area(), "{what}");
    assert_eq!(lit.lights[1..], scene.lights[1..]);
    // A scene that has an area light is used as it is.
    let (again, what) = sweep::with_area_light(&lit);
    assert_eq!(again.lights, lit.lights);
    assert!(what.contains("own"));
}

#[test]
fn output_folder_that_is_a_file_is_refused() {
    let tmp = tempfile::NamedTempFile::new().unwrap();
    let out = phongref(&["report", "--quick", "--out", tmp.path().to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("not an output folder"));
}

#[test]
fn a_scene_file_is_reported_under_its_name() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("tiny.toml");
    let text = report::DEFAULT_SCENE
        .replace("width = 256", "width = 32")
        .replace("height = 192", "height = 24");
    std::fs::write(&scene, text).unwrap();
    let out = phongref_in(tmp.path(), &["report", "--quick", "tiny.toml"]);
    assert_success(&out);
    let dir: &Path = &tmp.path().join("out/report/tiny");
    assert!(dir.join("report.json").is_file());
    let copied = std::fs::read_to_string(dir.join("scene.toml")).unwrap();
    assert!(copied.contains("width = 32"));
}

/// The report counts what its images could not hold: on the default scene,
/// nothing (the counts are taken before the film's repair, so a NaN from
/// the equation would show here), and the summary says so.
#[test]
fn the_report_counts_nan_and_saturated_values() {
    let (dir, json) = quick_report();
    assert_eq!(json["repairs"]["nan_values"].as_u64(), Some(0));
    assert_eq!(json["repairs"]["saturated_values"].as_u64(), Some(0));
    assert!(json["repairs"]["first_nan"].is_null());
    let md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(md.contains("0 NaN values"), "report.md states the counts");
}

/// The table of docs/report.md: the default report's first and last
/// tessellation levels (uv 4 x 8 and 128 x 256 spheres, plane grids of 8 x 8
/// and 128 x 128 quads: 176 and 97,792 triangles), computed by
/// `report::run` with only those two levels and a token convergence sweep
/// (the table does not depend on it). Triangle counts exact; every RMSE
/// within a factor of 2 of the stated figure (max_relative = 0.5 is the
/// band [x / 2, 2 x]).
#[test]
fn the_documented_table_at_176_and_97792_triangles() {
    let scene = report::default_scene().expect("the built-in scene parses");
    let config = Config {
        levels: vec![4, 128],
        max_runs: 1,
        spp_series: vec![1, 4],
        spp_reference: 16,
        light_series: vec![1, 4],
        light_reference: 16,
        convergence_pixels: 400,
        ..Config::new(false)
    };
    let tmp = tempfile::tempdir().unwrap();
    let r = report::run(&scene, "table", &config, tmp.path(), &|_| {}).expect("report runs");
    let triangles: Vec<u64> = r.levels.iter().map(|l| l.triangles).collect();
    assert_eq!(triangles, [176, 97_792]);
    // renderer: RMSE against the analytic reference, then against the ray
    // cast of the same mesh, at 176 and at 97,792 triangles.
    let table = [
        ("flat", [0.0645, 0.00226], Some([0.0408, 0.00226])),
        ("gouraud", [0.0607, 0.00108], Some([0.0321, 0.00108])),
        ("phong", [0.0517, 1.77e-5], Some([8.5e-8, 8.5e-8])),
        ("raycast_mesh", [0.0517, 1.77e-5], None),
    ];
    for (renderer, analytic, mesh) in table {
        for level in 0..2 {
            let row = r
                .row(renderer, level)
                .expect("a row per renderer and level");
            assert_relative_eq!(row.vs_analytic.rmse, analytic[level], max_relative = 0.5);
            match (mesh, &row.vs_mesh) {
                (Some(m), Some(e)) => assert_relative_eq!(e.rmse, m[level], max_relative = 0.5),
                (None, None) => {}
                _ => panic!("{renderer}: a mesh row where none is stated, or none where one is"),
            }
        }
    }
    assert_eq!(r.repairs.nan_values, 0);
}

/// With an adapter, the wgpu modes at every level, in the tables, the plot
/// (with the adapter's name) and the image grid, their Phong equal to the
/// mesh ray cast to f32 rounding; without one, one line saying why. A
/// sweep run without the GPU says so.
#[test]
fn the_report_shows_the_gpu_or_says_why_not() {
    let (dir, json) = quick_report();
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let levels = json["levels"].as_array().unwrap().len();
    let rows = |renderer: &str| {
        json["modes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["renderer"] == renderer)
            .count()
    };
    match json["gpu"]["adapter"].as_str() {
        Some(adapter) => {
            for mode in ["flat", "gouraud", "phong"] {
                assert_eq!(rows(&format!("wgpu_{mode}")), levels, "{mode}");
                assert!(md.contains(&format!("| wgpu {mode} |")));
            }
            assert!(md.contains(&format!("The wgpu rows are drawn on {adapter}")));
            let svg = std::fs::read_to_string(dir.join("error_vs_time.svg")).unwrap();
            assert!(
                svg.contains("wgpu phong")
                    && svg.contains("llvmpipe") == adapter.contains("llvmpipe")
            );
            let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
            assert!(html.contains("<th>wgpu phong</th>"));
        }
        None => {
            let required = common::gpu_required();
            assert!(!required, "{} is set: {}", common::REQUIRE_GPU, json["gpu"]);
            assert_eq!(rows("wgpu_phong"), 0);
            let why = json["gpu"]["missing"].as_str().expect("the reason");
            assert_eq!(md.matches("No wgpu rows: ").count(), 1, "{why}");
        }
    }
    let scene = small_scene();
    let config = Config {
        gpu: false,
        ..tiny_config()
    };
    let tmp = tempfile::tempdir().unwrap();
    let r = report::run(&scene, "no_gpu", &config, tmp.path(), &|_| {}).unwrap();
    assert!(r.modes.iter().all(|m| !m.renderer.starts_with("wgpu")));
    let md = std::fs::read_to_string(tmp.path().join("report.md")).unwrap();
    assert!(md.contains("No wgpu rows: the sweep was run without them."));
}
