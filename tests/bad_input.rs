//! Bad input: every error names the file, the line and the key where they
//! are known; the CLI exits with status 2 and writes no output file.

use crate::common;

use std::path::Path;
use std::process::Command;

use phongref::scene::Scene;

const GOOD: &str = r#"[camera]
eye = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 40.0
width = 16
height = 16
near = 0.1
far = 100.0

[[light]]
kind = "point"
position = [1.0, 1.0, 1.0]

[[material]]
name = "m"
kd = [0.5, 0.5, 0.5]

[[object]]
shape = "sphere"
material = "m"
"#;

/// The good scene with its sphere replaced by the OBJ file `name` holding
/// `obj`, both in a folder of their own.
fn load_with_mesh(name: &str, obj: &str) -> phongref::Result<Scene> {
    let dir = common::temp_folder(&[(name, obj)]);
    let src = GOOD.replace("shape = \"sphere\"", &format!("mesh = \"{name}\""));
    Scene::from_source(&dir.path().join("s.toml"), &src)
}

/// Replaces `from` with `to` in the good scene and returns the error text.
fn error_of(from: &str, to: &str) -> String {
    assert!(GOOD.contains(from), "test typo: {from}");
    let src = GOOD.replacen(from, to, 1);
    match Scene::from_source(Path::new("bad.toml"), &src) {
        Ok(_) => panic!("accepted: {to}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_good_scene_is_good() {
    Scene::from_source(Path::new("good.toml"), GOOD).unwrap();
}

#[test]
fn each_error_names_file_line_and_key() {
    let cases: &[(&str, &str, &str)] = &[
        // (replace, with, expected substring of the message)
        ("fov_y = 40.0", "fov_y = 40.0\nfocal = 3.0", "bad.toml:6: unknown field `focal`"),
        ("kind = \"point\"", "kind = \"laser\"", "bad.toml:12: unknown variant `laser`"),
        ("width = 16", "width = \"wide\"", "bad.toml:6: invalid type: string \"wide\""),
        ("fov_y = 40.0", "fov_y = 180.0", "bad.toml:5: `camera.fov_y`: must be in (0, 180)"),
        ("width = 16", "width = 0", "bad.toml:6: `camera.width`: must be at least 1"),
        ("height = 16", "height = 0", "bad.toml:7: `camera.height`: must be at least 1"),
        ("near = 0.1", "near = -1.0", "bad.toml:8: `camera.near`: must be > 0"),
        ("far = 100.0", "far = 0.05", "bad.toml:9: `camera.far`: must be greater than near"),
        ("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, -1.0]", "bad.toml:4: `camera.up`: must not be parallel to the view direction"),
        ("eye = [0.0, 0.0, 5.0]", "eye = [nan, 0.0, 5.0]", "bad.toml:2: `camera.eye`: must be finite"),
        ("position = [1.0, 1.0, 1.0]", "position = [1.0, 1.0, 1.0]\nattenuation = [0.0, 0.0, 0.0]", "bad.toml:14: `light[0].attenuation`: coefficients must not all be zero"),
        ("position = [1.0, 1.0, 1.0]", "position = [1.0, 1.0, 1.0]\nattenuation = [1.0, -1.0, 0.0]", "bad.toml:14: `light[0].attenuation`: must be >= 0"),
        ("position = [1.0, 1.0, 1.0]", "position = [1.0, 1.0, inf]", "bad.toml:13: `light[0].position`: must be finite"),
        ("position = [1.0, 1.0, 1.0]", "position = [1.0, 1.0, 1.0]\ncutoff = 30.0", "bad.toml:14: `light[0].cutoff`: is not a key of a point light"),
        ("kind = \"point\"\nposition = [1.0, 1.0, 1.0]", "kind = \"spot\"\nposition = [1.0, 1.0, 1.0]\ndirection = [0.0, -1.0, 0.0]\ncutoff = 95.0", "bad.toml:15: `light[0].cutoff`: must be in (0, 90] degrees, or 180"),
        ("kind = \"point\"\nposition = [1.0, 1.0, 1.0]", "kind = \"spot\"\nposition = [1.0, 1.0, 1.0]\ndirection = [0.0, 0.0, 0.0]", "bad.toml:14: `light[0].direction`: must be a non-zero vector"),
        ("kind = \"point\"\nposition = [1.0, 1.0, 1.0]", "kind = \"directional\"", "bad.toml:11: `light[0].direction`: is required for a directional light"),
        ("kd = [0.5, 0.5, 0.5]", "kd = [0.5, 0.5, 0.5]\nshininess = -2.0", "bad.toml:18: `material[0].shininess`: must be >= 0"),
        ("material = \"m\"", "material = \"gold\"", "bad.toml:21: `object[0].material`: no [[material]] is named `gold`"),
        ("shape = \"sphere\"", "shape = \"sphere\"\nradius = 0.0", "bad.toml:21: `object[0].radius`: must be a finite number > 0"),
        ("shape = \"sphere\"", "shape = \"sphere\"\nsize = [1.0, 1.0]", "bad.toml:21: `object[0].size`: is not a key of a sphere object"),
        ("shape = \"sphere\"", "shape = \"sphere\"\nscale = [1.0, 2.0, 1.0]", "bad.toml:21: `object[0].scale`: an analytic sphere takes a uniform scale only"),
        ("shape = \"sphere\"", "shape = \"sphere\"\nscale = 0.0", "bad.toml:21: `object[0].scale`: must not be zero"),
        ("shape = \"sphere\"", "mesh = \"nowhere.obj\"", "nowhere.obj: No such file"),
        // A device would be read forever: refused by what it is.
        ("shape = \"sphere\"", "mesh = \"/dev/zero\"", "/dev/zero: not a regular file"),
        ("[[material]]", "[render]\nsamples_per_pixel = 3\n\n[[material]]", "bad.toml:16: `render.samples_per_pixel`: must be a square"),
        ("[[material]]", "[render]\nmodel = \"cook\"\n\n[[material]]", "bad.toml:16: unknown variant `cook`"),
        ("fov_y = 40.0", "fov_y = = 40.0", "bad.toml:5: extra `=`"),
    ];
    for (from, to, expected) in cases {
        let e = error_of(from, to);
        assert!(
            e.contains(expected),
            "for {to:?}:\n  got      {e}\n  expected {expected}"
        );
    }
    // The oversized image is refused by name, before any allocation.
    assert!(
        error_of("width = 16\nheight = 16", "width = 100000\nheight = 100000")
            .contains("exceeds the limit")
    );
}

#[test]
fn bad_obj_indices_name_the_line() {
    let e = load_with_mesh("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("m.obj:5: vertex index 9 is out of range (the file has 3 vertices)"),
        "{e}"
    );
    let e = load_with_mesh("m.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not finite"), "{e}");
}

#[test]
fn json_scenes_are_accepted_and_their_errors_located() {
    let json = r#"{"camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40,
 "width": 8, "height": 8, "near": 0.1, "far": 10},
 "object": [{"shape": "sphere", "colour": 1}]}"#;
    let e = Scene::from_source(Path::new("s.json"), json)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("s.json:3: unknown field `colour`"), "{e}");
    let ok = json.replace(", \"colour\": 1", "");
    let scene = Scene::from_source(Path::new("s.json"), &ok).unwrap();
    assert_eq!(scene.camera.width, 8);
}

/// Runs phongref: its exit code (-1 for a signal) and its stderr.
fn run(args: &[&str]) -> (i32, String) {
    let out = common::phongref(args);
    (out.status.code().unwrap_or(-1), common::stderr(&out))
}

/// `phongref render SCENE -o OUT ARGS...`: its exit code and stderr.
fn render_to(scene: &Path, out: &Path, args: &[&str]) -> (i32, String) {
    let paths = [
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    run(&[&paths[..], args].concat())
}

#[test]
fn cli_exits_2_and_writes_nothing_on_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.toml");
    std::fs::write(
        &scene,
        GOOD.replace("fov_y = 40.0", "fov_y = 40.0\nfocal = 1.0"),
    )
    .unwrap();
    let exr = dir.path().join("o.exr");
    let png = dir.path().join("o.png");
    let (code, err) = render_to(&scene, &exr, &["--png", png.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("bad.toml:6: unknown field `focal`"), "{err}");
    assert!(!exr.exists() && !png.exists());
    // A missing scene file.
    let (code, err) = render_to(Path::new("/nonexistent/scene.toml"), &exr, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/scene.toml"), "{err}");
    // An output that is a directory, and one that is the input itself.
    std::fs::write(&scene, GOOD).unwrap();
    let (code, err) = render_to(&scene, dir.path(), &[]);
    assert_eq!(code, 2);
    assert!(err.contains("is a directory"), "{err}");
    let (code, err) = render_to(&scene, &scene, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("overwrite the input"), "{err}");
    // A good render leaves exactly the two outputs, and no temporary files.
    let (code, err) = render_to(&scene, &exr, &["--png", png.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(names, ["bad.toml", "o.exr", "o.png"]);
}

#[test]
fn outputs_never_overwrite_inputs_and_failures_leave_existing_files_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let scene = d.join("s.toml");
    std::fs::write(
        &scene,
        GOOD.replace("shape = \"sphere\"", "mesh = \"m.obj\""),
    )
    .unwrap();
    // The EXR would overwrite the mesh: refused, mesh intact.
    let (code, err) = render_to(&scene, &d.join("m.obj"), &[]);
    assert_eq!(code, 2);
    assert!(
        err.contains("would overwrite the input") && err.contains("m.obj"),
        "{err}"
    );
    assert!(std::fs::read_to_string(d.join("m.obj"))
        .unwrap()
        .starts_with("v 0 0 0"));
    // An existing output survives a failed run untouched.
    let out = d.join("keep.exr");
    std::fs::write(&out, b"previous").unwrap();
    std::fs::write(d.join("bad.toml"), "[camera]\n").unwrap();
    let (code, err) = render_to(&d.join("bad.toml"), &out, &[]);
    assert_eq!(code, 2);
    assert!(
        err.contains("bad.toml") && err.contains("missing field"),
        "{err}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"previous");
    // A scene path that is a folder, a scene that is not UTF-8, an output
    // whose folder is a file.
    let (code, err) = run(&["render", d.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a regular file"), "{err}");
    std::fs::write(d.join("latin1.toml"), b"# caf\xe9\n").unwrap();
    let (code, err) = render_to(&d.join("latin1.toml"), &out, &[]);
    assert_eq!(code, 2);
    assert!(
        err.contains("latin1.toml: the scene file is not valid UTF-8"),
        "{err}"
    );
    let (code, err) = render_to(&scene, &d.join("m.obj/x.exr"), &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("m.obj/x.exr") || err.contains("m.obj"),
        "{err}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"previous");
    let leftovers: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(".phongref-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

/// A write that fails part-way (here: the file-size limit, RLIMIT_FSIZE,
/// far below the EXR's size, so the kernel refuses the write after some
/// bytes are out) is an I/O error: exit 2 with the path and the reason, the
/// file that was there before byte-for-byte unchanged, no temporary file
/// left. A plain write into the destination would have truncated it.
#[cfg(target_os = "linux")]
#[test]
fn a_write_cut_short_by_a_file_size_limit_leaves_the_previous_file() {
    use std::os::unix::process::CommandExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let big = GOOD
        .replace("width = 16", "width = 256")
        .replace("height = 16", "height = 256");
    std::fs::write(d.join("big.toml"), big).unwrap();
    let out = d.join("o.exr");
    let previous: Vec<u8> = (0..=255u8).cycle().take(3000).collect();
    std::fs::write(&out, &previous).unwrap();
    // Unlimited, the EXR is far larger than the limit below.
    let free = d.join("free.exr");
    let (code, _) = render_to(&d.join("big.toml"), &free, &[]);
    assert_eq!(code, 0);
    let size = std::fs::metadata(&free).unwrap().len();
    std::fs::remove_file(&free).unwrap();
    const LIMIT: u64 = 4 * 1024;
    assert!(
        size > 4 * LIMIT,
        "the EXR ({size} bytes) must exceed the limit"
    );
    let mut command = Command::new(env!("CARGO_BIN_EXE_phongref"));
    command.args([
        "render",
        d.join("big.toml").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between
    // fork and exec.
    unsafe {
        command.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: LIMIT,
                rlim_max: LIMIT,
            };
            match libc::setrlimit(libc::RLIMIT_FSIZE, &limit) {
                0 => Ok(()),
                _ => Err(std::io::Error::last_os_error()),
            }
        });
    }
    let result = command.output().unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("o.exr") && stderr.contains("too large"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(&out).unwrap(),
        previous,
        "the previous file changed"
    );
    let names: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    let mut expected = vec!["big.toml".to_string(), "o.exr".to_string()];
    let mut names_sorted = names.clone();
    names_sorted.sort();
    expected.sort();
    assert_eq!(names_sorted, expected, "temporary files left");
}

#[test]
fn remaining_error_rows_of_the_readme_table() {
    let e = error_of(
        "[[material]]\nname = \"m\"",
        "[[material]]\nname = \"m\"\n\n[[material]]\nname = \"m\"",
    );
    assert!(
        e.contains("`material[1].name`: material `m` is defined twice"),
        "{e}"
    );
    let e = error_of("far = 100.0", "far = 100.0\nfov_y = 3.0");
    assert!(e.contains("duplicate key"), "{e}");
    let e = error_of(
        "shape = \"sphere\"",
        "shape = \"sphere\"\ncenter = [2e15, 0.0, 0.0]",
    );
    assert!(e.contains("bad.toml:19: `object[0]`: the object reaches 2.000e15 from the origin; geometry must lie within +-1e15"), "{e}");
    let e = error_of("eye = [0.0, 0.0, 5.0]", "eye = [0.0, 0.0, 5e15]");
    assert!(
        e.contains("bad.toml:2: `camera.eye`: coordinates must lie within"),
        "{e}"
    );
    let e = Scene::from_source(Path::new("bad.toml"), "[render]\nshadows = true\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.toml") && e.contains("missing field `camera`"),
        "{e}"
    );
    let e = load_with_mesh("empty.obj", "v 0 0 0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty.obj: the OBJ file has no faces"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, GOOD).unwrap();
    let out = dir.path().join("o.exr");
    for (flag, value, message) in [
        ("--threads", "0", "--threads must be at least 1"),
        ("--spp", "3", "--spp: samples per pixel must be a square"),
        (
            "--light-samples",
            "0",
            "--light-samples: light samples must be at least 1",
        ),
    ] {
        let (code, err) = render_to(&scene, &out, &[flag, value]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(message), "{err}");
        assert!(!out.exists());
    }
}
/// Found by fuzzing: a sample count near u32::MAX overflowed `k * k` in the
/// perfect-square check (a panic with overflow checks on).
#[test]
fn sample_counts_near_u32_max_are_errors_not_overflows() {
    for spp in ["4294967295", "4294901761"] {
        let e = error_of(
            "[[light]]",
            &format!("[render]\nsamples_per_pixel = {spp}\n\n[[light]]"),
        );
        assert!(
            e.contains("`render.samples_per_pixel`: must be a square"),
            "{e}"
        );
    }
    // The largest square that fits is accepted (and not rendered here).
    let src = GOOD.replacen(
        "[[light]]",
        "[render]\nsamples_per_pixel = 4294836225\n\n[[light]]",
        1,
    );
    let scene = Scene::from_source(Path::new("ok.toml"), &src).unwrap();
    assert_eq!(scene.render.samples_per_pixel, 65535 * 65535);
}

/// Found by fuzzing: tobj panics on an MTL colour of fewer than three
/// numbers. MTL lines are now checked first, with the file and line, and
/// so are their values' ranges.
#[test]
fn malformed_mtl_lines_name_the_mtl_file_and_line() {
    let dir = common::temp_folder(&[(
        "m.obj",
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
    )]);
    let src = GOOD
        .replace("shape = \"sphere\"", "mesh = \"m.obj\"")
        .replace("material = \"m\"\n", "");
    let load = |mtl: &[u8]| {
        std::fs::write(dir.path().join("m.mtl"), mtl).unwrap();
        Scene::from_source(&dir.path().join("s.toml"), &src)
    };
    for (mtl, expected) in [
        (
            &b"newmtl a\nKd 0.1 0.1\n"[..],
            "m.mtl:2: `Kd` needs 1 or 3 numbers",
        ),
        (b"newmtl a\n\nKa\n", "m.mtl:3: `Ka` needs 1 or 3 numbers"),
        (
            b"newmtl a\nKs 1 x 1\n",
            "m.mtl:2: `Ks` needs 1 or 3 numbers",
        ),
        (
            b"newmtl a\nKe 1 1 1 1\n",
            "m.mtl:2: `Ke` needs 1 or 3 numbers",
        ),
        (b"newmtl a\nNs\n", "m.mtl:2: `Ns` needs one number"),
        (
            b"newmtl\nKd 1 1 1\n",
            "m.mtl:1: `newmtl` needs a material name",
        ),
        (
            b"newmtl a\nKd 1 1 1\n\xff",
            "m.mtl: the MTL file is not valid UTF-8",
        ),
        // Values out of range, with the line too.
        (
            b"newmtl a\nKd 0.5 -0.1 0.5\n",
            "m.mtl:2: MTL material `a`: `Kd` must be finite and >= 0",
        ),
        (
            b"newmtl a\nKd 1 1 1\nKe 1e400\n",
            "m.mtl:3: MTL material `a`: `Ke` must be finite and >= 0",
        ),
        (
            b"newmtl a\nnewmtl b\n\nNs nan\n",
            "m.mtl:4: MTL material `b`: `Ns` must be finite and >= 0",
        ),
    ] {
        let e = load(mtl).unwrap_err().to_string();
        assert!(e.contains(expected), "{e}");
    }
    // One number is a grey (the MTL format's `Kd r` = `Kd r r r`), and the
    // statements phongref ignores are ignored even when malformed.
    let scene = load(b"newmtl a\nKd 0.25\nd\nillum x\nmap_Kd\nNi\nTr 0.5\n").unwrap();
    let a = scene.material_names.iter().position(|n| n == "a").unwrap();
    assert_eq!(scene.materials[a].kd.to_f64(), [0.25; 3]);
}

/// Found while fuzzing: texture-coordinate indices were not checked (tobj's
/// index arithmetic overflows on a bad relative one), and a polyline `l`
/// of three or more points became a face.
#[test]
fn texture_indices_are_checked_and_polylines_are_not_faces() {
    let load = |obj: &str| load_with_mesh("m.obj", obj);
    let e = load("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/-5 2/1 3/1\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("m.obj:5: texture coordinate index -5 is out of range (the file has 1 texture coordinates)"),
        "{e}"
    );
    let e = load("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("m.obj:4: face corner `1/1/1/1` has more than 3 indices"),
        "{e}"
    );
    let scene = load("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nl 1 2 3 4\nf 1 2 3\n").unwrap();
    let phongref::scene::Shape::Mesh(mesh) = &scene.objects[0].shape else {
        unreachable!()
    };
    assert_eq!(mesh.len(), 1, "the polyline is not a face");
}

/// Found by fuzzing: with debug assertions on (tests, `cargo run` without
/// `--release`) obvhs validated each BVH with an absolute 1e-5 tolerance
/// and panicked on valid meshes with large coordinates; that self-check is
/// now off for obvhs (Cargo.toml).
#[test]
fn large_coordinates_build_a_bvh_in_debug_builds() {
    let scene = load_with_mesh(
        "m.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 -42949672965\nv -.5 .5 -0.5\n\
         v -0.5 -0 .5\nv 0.5 100.5 055\nf 1 4 3 2\nf 5 6 1 8 7 3\nf 1 8 4\nf 2 3 7 6 4 1\n",
    )
    .unwrap();
    let prepared = phongref::pipeline::Prepared::from_scene(scene, false, 0.0);
    let (film, stats) = prepared.render(&Default::default(), &|_| {});
    assert_eq!(stats.repairs.nan_values, 0);
    assert!(film.alpha.iter().any(|&a| a > 0.0), "the mesh is seen");
}
