//! The wgpu backend against the CPU on the reference scenes, on the pixels
//! of the interior mask (`compare --mask interior`: one pixel away from
//! edges between surfaces, depth discontinuities and uncovered pixels,
//! where GPU coverage and f32 depth may pick another triangle):
//!
//! - wgpu Phong against `render --tessellate --no-shadows` (the f64 ray
//!   cast of the same triangles) on scenes of point, directional and spot
//!   lights;
//! - wgpu Gouraud and flat against the CPU rasterizer's modes;
//! - on the scene with area lights, every mode against the CPU rasterizer's
//!   (both use the same fixed sample set; the ray caster samples per pixel).
//!
//! The limits asserted are the figures of docs/gpu.md with a margin; the
//! test prints what it measured. Plus the command line: `--json` keys, the
//! adapter's name, and the errors when there is no adapter.

#![cfg(feature = "gpu")]

use crate::common;

use phongref::aov::AovSet;
use phongref::geometry::Geometry;
use phongref::gpu::GpuRasterizer;
use phongref::oracle::Mask;
use phongref::{Film, Mode, Prepared, Rasterizer, RenderOptions, Scene};

/// Per channel over the interior pixels: the 99.9th percentile and the
/// largest difference, and how many pixels were compared.
#[derive(Debug, Clone, Copy)]
struct Agreement {
    p999: f64,
    max: f64,
    pixels: usize,
}

/// The interior mask, and for flat shading, whose colour jumps at every
/// triangle edge, also away from every change of primitive id (within one
/// pixel, maximum norm).
fn mask(reference: &Film, mode: Mode) -> Vec<bool> {
    let mut keep = Mask::Interior(1)
        .select(reference)
        .expect("the reference has AOVs");
    if mode == Mode::Flat {
        let prim = reference.aovs.prim.as_ref().expect("prim.id");
        let (w, h) = (reference.width as i64, reference.height as i64);
        for (i, k) in keep.iter_mut().enumerate() {
            let (x, y) = (i as i64 % w, i as i64 / w);
            let neighbours = (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (x + dx, y + dy)));
            *k &= neighbours
                .filter(|&(x, y)| x >= 0 && y >= 0 && x < w && y < h)
                .all(|(x, y)| prim[(y * w + x) as usize] == prim[i]);
        }
    }
    keep
}

fn agreement(keep: &[bool], a: &Film, b: &Film) -> Agreement {
    let mut diffs: Vec<f64> = keep
        .iter()
        .enumerate()
        .filter(|(_, &k)| k)
        .flat_map(|(i, _)| (0..3).map(move |c| 3 * i + c))
        .map(|k| f64::from((a.rgb[k] - b.rgb[k]).abs()))
        .collect();
    let pixels = diffs.len() / 3;
    if pixels == 0 {
        return Agreement {
            p999: 0.0,
            max: 0.0,
            pixels,
        };
    }
    diffs.sort_by(f64::total_cmp);
    let at = |q: f64| diffs[((q * diffs.len() as f64).ceil() as usize).clamp(1, diffs.len()) - 1];
    Agreement {
        p999: at(0.999),
        max: at(1.0),
        pixels,
    }
}

/// The no-shadow ray cast of the tessellated scene, with the AOVs the
/// interior mask reads.
fn reference(scene: &Scene) -> Film {
    let options = RenderOptions {
        no_shadows: true,
        aovs: AovSet::parse("depth,prim").unwrap(),
        ..RenderOptions::default()
    };
    Prepared::from_scene(scene.clone(), true, 0.0)
        .render(&options, &|_| {})
        .0
}

fn load(name: &str) -> Scene {
    Scene::load(&common::reference_dir().join(name)).expect("a reference scene loads")
}

/// What one scene measured: (what, agreement).
fn measure(gpu: &phongref::gpu::Gpu, name: &str) -> Vec<(String, Agreement)> {
    let scene = load(name);
    let area = scene.lights.iter().any(|l| l.is_area());
    let geometry = Geometry::build(&scene, true);
    let cpu = Rasterizer::new(&scene, &geometry);
    let wgpu = GpuRasterizer::new(gpu, &scene, &geometry).expect("the scene uploads");
    let reference = reference(&scene);
    let mut out = Vec::new();
    for mode in Mode::ALL {
        let (g, stats) = wgpu.draw(mode).expect("the GPU draws");
        assert_eq!(stats.repairs.nan_values, 0, "{name} {mode}");
        assert_eq!(stats.triangles, geometry.triangles.len() as u64);
        let (c, _) = cpu.draw(mode);
        // Coverage agrees but near edges.
        let keep = mask(&reference, mode);
        assert!(keep.iter().zip(&g.alpha).all(|(&k, &a)| !k || a == 1.0));
        if mode == Mode::Phong && !area {
            let a = agreement(&keep, &g, &reference);
            out.push((format!("{name} wgpu phong vs ray cast"), a));
        }
        out.push((
            format!("{name} wgpu {mode} vs cpu {mode}"),
            agreement(&keep, &g, &c),
        ));
    }
    out
}

/// Every reference scene, every mode: the agreement of docs/gpu.md.
#[test]
fn wgpu_modes_agree_with_the_cpu_on_interior_pixels() {
    let Some(gpu) = common::gpu::gpu("wgpu_modes_agree_with_the_cpu_on_interior_pixels") else {
        return;
    };
    let scenes: Vec<String> = common::reference_scenes()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(scenes.iter().any(|s| s == "obj_materials.toml"));
    let (mut phong, mut modes) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
    let mut flat_pixels = 0;
    for name in &scenes {
        for (what, a) in measure(gpu, name) {
            println!(
                "{what}: p99.9 {:.2e}, max {:.2e} over {} pixels",
                a.p999, a.max, a.pixels
            );
            // Flat shading's mask leaves out every triangle edge, which on
            // finely tessellated spheres is nearly every pixel.
            if what.contains("flat") {
                flat_pixels += a.pixels;
            } else {
                assert!(a.pixels > 1000, "{what}: {} interior pixels", a.pixels);
            }
            let worst = if what.contains("ray cast") {
                &mut phong
            } else {
                &mut modes
            };
            *worst = (worst.0.max(a.p999), worst.1.max(a.max));
        }
    }
    assert!(
        flat_pixels > 20_000,
        "{flat_pixels} pixels of flat triangles"
    );
    println!(
        "phong vs ray cast: p99.9 {:.2e}, max {:.2e}",
        phong.0, phong.1
    );
    println!("modes vs cpu: p99.9 {:.2e}, max {:.2e}", modes.0, modes.1);
    // docs/gpu.md's figures, with a margin of about 4.
    assert!(phong.0 <= 4e-5 && phong.1 <= 2e-4, "{phong:?}");
    assert!(modes.0 <= 4e-5 && modes.1 <= 2e-4, "{modes:?}");
}

/// `raster --backend wgpu --json`: the CPU backend's keys plus `backend`,
/// `adapter` (name, driver, device type, API) and `frame_timing`; the EXR
/// and PNG written; the image the library draws.
#[test]
fn the_wgpu_backend_writes_images_and_json() {
    let Some(gpu) = common::gpu::gpu("the_wgpu_backend_writes_images_and_json") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let scene = common::reference_dir().join("spotlight.toml");
    let exr = dir.path().join("s.exr");
    let png = dir.path().join("s.png");
    let out = common::phongref(&[
        "raster",
        scene.to_str().unwrap(),
        "--mode",
        "gouraud",
        "--backend",
        "wgpu",
        "--repeat",
        "3",
        "-o",
        exr.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--json",
    ]);
    let obj = common::json_object(&out);
    assert_eq!(
        common::sorted_keys(&obj),
        [
            "adapter",
            "backend",
            "frame_ms",
            "frame_timing",
            "load_s",
            "mode",
            "nan_values",
            "pixels_shaded",
            "saturated_values",
            "threads",
            "triangles"
        ]
    );
    assert_eq!(obj["backend"], "wgpu");
    let adapter = obj["adapter"].as_object().unwrap();
    assert_eq!(adapter["name"], gpu.info().name.as_str());
    for key in ["driver", "device_type", "api"] {
        assert!(
            adapter[key].as_str().is_some_and(|s| !s.is_empty()),
            "{key}"
        );
    }
    let timing = obj["frame_timing"].as_str().unwrap();
    assert!(["gpu_timestamps", "submit_to_idle"].contains(&timing));
    assert!(obj["frame_ms"].as_f64().unwrap() > 0.0);
    let film = Film::read_exr(&exr).unwrap();
    assert!(png.exists());
    let s = load("spotlight.toml");
    let (want, stats) = GpuRasterizer::new(gpu, &s, &Geometry::build(&s, true))
        .unwrap()
        .draw(Mode::Gouraud)
        .unwrap();
    assert_eq!(film.rgb, want.rgb);
    assert_eq!(obj["pixels_shaded"], stats.pixels_shaded);
    let attributes = Film::read_exr_attributes(&exr).unwrap();
    assert!(attributes["phongref:options"].contains("backend=wgpu"));
}

/// No adapter (a backend this platform does not have): exit 2, nothing
/// written, a message that names what to install. An adapter name that
/// matches none: exit 2, the message lists the adapters there are.
/// `--adapter` without `--backend wgpu`: a usage error.
#[test]
fn no_adapter_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::reference_dir().join("single_sphere.toml");
    let exr = dir.path().join("x.exr");
    let base = [
        "raster",
        scene.to_str().unwrap(),
        "--mode",
        "flat",
        "-o",
        exr.to_str().unwrap(),
    ];
    let run = |extra: &[&str], env: Option<(&str, &str)>| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_phongref"));
        cmd.args(base).args(extra);
        if let Some((k, v)) = env {
            cmd.env(k, v);
        }
        cmd.output().unwrap()
    };
    // Metal exists only on Apple platforms.
    #[cfg(not(target_vendor = "apple"))]
    {
        let out = run(&["--backend", "wgpu"], Some(("WGPU_BACKEND", "metal")));
        assert_eq!(out.status.code(), Some(2));
        let err = common::stderr(&out);
        assert!(
            err.contains("no GPU adapter") && err.contains("mesa-vulkan-drivers"),
            "{err}"
        );
        assert!(!exr.exists());
    }
    let out = run(
        &["--backend", "wgpu", "--adapter", "no such adapter 123"],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    let err = common::stderr(&out);
    assert!(err.contains("\"no such adapter 123\""), "{err}");
    if common::gpu::gpu("no_adapter_is_a_clear_error (the adapter list)").is_some() {
        assert!(err.contains("there are:"), "{err}");
    }
    let out = run(&["--adapter", "x"], None);
    assert_eq!(out.status.code(), Some(2));
    assert!(common::stderr(&out).contains("needs --backend wgpu"));
    assert!(!exr.exists());
}

/// The GPU's own limits and options: an image wider than the adapter's
/// textures, `--explain` (the CPU's plan), and wgpu's OpenGL backend on
/// llvmpipe, which cannot render into `Rgba32Float` without Mesa's
/// extension override: each exit 2 with a message that says so, nothing
/// written.
#[test]
fn gpu_limits_and_options_are_clear_errors() {
    let Some(gpu) = common::gpu::gpu("gpu_limits_and_options_are_clear_errors") else {
        return;
    };
    let wide = 20_000;
    let text = common::SceneText::new()
        .camera([0.0, 0.0, 5.0], [0.0; 3], 30.0, wide, 8)
        .light(common::point([1.0, 2.0, 3.0]))
        .object(common::sphere())
        .build();
    let dir = common::temp_folder(&[("wide.toml", &text)]);
    let out = common::phongref_in(
        dir.path(),
        &[
            "raster",
            "wide.toml",
            "--mode",
            "flat",
            "--backend",
            "wgpu",
            "-o",
            "w.exr",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = common::stderr(&out);
    let limit = gpu.max_texture_side();
    assert!(
        limit < wide
            && err.contains(&format!("{wide} x 8 pixels"))
            && err.contains(&format!("{limit} x {limit}")),
        "{err}"
    );
    let out = common::phongref_in(
        dir.path(),
        &[
            "raster",
            "wide.toml",
            "--mode",
            "flat",
            "--backend",
            "wgpu",
            "--explain",
            "-o",
            "w.exr",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(common::stderr(&out).contains("--explain shows the CPU rasterizer's plan"));
    assert!(!dir.path().join("w.exr").exists());
    // The GL backend, where there is one without the override.
    let scene = common::reference_dir().join("single_sphere.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_phongref"))
        .args([
            "raster",
            scene.to_str().unwrap(),
            "--mode",
            "flat",
            "--backend",
            "wgpu",
        ])
        .arg("-o")
        .arg(dir.path().join("gl.exr"))
        .env("WGPU_BACKEND", "gl")
        .env_remove("MESA_EXTENSION_OVERRIDE")
        .output()
        .unwrap();
    let err = common::stderr(&out);
    if err.contains("cannot render into Rgba32Float") {
        assert_eq!(out.status.code(), Some(2));
        assert!(
            err.contains("MESA_EXTENSION_OVERRIDE=+GL_ARB_color_buffer_float"),
            "{err}"
        );
        assert!(!dir.path().join("gl.exr").exists());
    }
}
