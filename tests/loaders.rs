//! The loaders every command shares, fed broken input: `bvh-bench`'s OBJ
//! loader (the scene loader, `scene::load_mesh`) and `compare`'s image
//! readers (`oracle::read_image`). Each input either loads, into a mesh or
//! an image whose every index and size is consistent, or gives an error
//! that names its file: never a panic. Seeds: the `obj` fuzz target's
//! corpus, and PNGs (8- and 16-bit, grey, grey + alpha, RGB, RGBA) and
//! EXRs (phongref's own with AOVs, f16, a lone R channel, a lone Y
//! channel) written here. Every prefix of every image seed is read
//! (truncation), then random byte edits of all seeds (proptest). Huge
//! declared sizes are refused from the header, before any pixel is
//! allocated: tested through the binary under an address-space limit.
//!
//! The cargo-fuzz targets `obj` (which also loads its input the
//! bvh-bench way) and `image` explore further (docs/fuzzing.md).

use crate::common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use phongref::bvhbench::Mesh;
use phongref::film::Film;
use phongref::{oracle, Error};
use proptest::prelude::*;

use common::{mesh, stderr, temp_folder, SceneText};

/// The file an error is about, if it names one.
fn file_of(e: &Error) -> Option<&Path> {
    match e {
        Error::Input { at, .. } => at.file.as_deref(),
        Error::Io { path, .. } => Some(path),
        _ => None,
    }
}

// ---- bvh-bench's OBJ loader ----

/// Loads `obj` (with `mtl` as `m.mtl` beside it) the bvh-bench way and the
/// render way; both answers, as error text or `ok`.
fn both_loaders(obj: &[u8], mtl: Option<&str>) -> (String, String) {
    let dir = temp_folder(&[("m.mtl", mtl.unwrap_or(""))]);
    if mtl.is_none() {
        std::fs::remove_file(dir.path().join("m.mtl")).unwrap();
    }
    std::fs::write(dir.path().join("m.obj"), obj).unwrap();
    let bench = match Mesh::load_obj(&dir.path().join("m.obj")) {
        Ok(_) => "ok".to_string(),
        Err(e) => e.to_string(),
    };
    let text = SceneText::new()
        .camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0, 8, 8)
        .object(mesh("m.obj"))
        .build();
    let render = match phongref::Scene::from_source(&dir.path().join("s.toml"), &text) {
        Ok(_) => "ok".to_string(),
        Err(e) => e.to_string(),
    };
    // The folder differs by run: compare what follows it.
    let strip = |s: String| s.replace(&dir.path().display().to_string(), "");
    (strip(bench), strip(render))
}

#[test]
fn bvh_bench_refuses_what_render_refuses_with_the_same_message() {
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let cases: [(String, Option<&str>, &str); 9] = [
        // tobj itself panics on this MTL line (found by fuzzing): the
        // loader reads the MTL first.
        (
            format!("mtllib m.mtl\n{tri}usemtl a\nf 1 2 3\n"),
            Some("newmtl a\nKd 0.1 0.1\n"),
            "/m.mtl:2: `Kd` needs 1 or 3 numbers",
        ),
        (
            format!("{tri}f 1 2 9\n"),
            None,
            "/m.obj:4: vertex index 9 is out of range",
        ),
        (
            format!("{tri}vt 0 0\nf 1/1 2/7 3/1\n"),
            None,
            "/m.obj:5: texture coordinate index 7 is out of range",
        ),
        (
            format!("{tri}f 1 -4 3\n"),
            None,
            "/m.obj:4: vertex index -4 is out of range",
        ),
        (
            format!("{tri}f 1 2\n"),
            None,
            "/m.obj:4: a face needs at least 3 vertices",
        ),
        (
            "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n".into(),
            None,
            "/m.obj: a vertex position is not finite",
        ),
        (tri.into(), None, "/m.obj: the OBJ file has no faces"),
        (format!("{tri}# caf\u{e9}\nf 1 2 3\n"), None, "ok"),
        (
            format!("{tri}f 1 2 3/1/1/1\n"),
            None,
            "has more than 3 indices",
        ),
    ];
    for (obj, mtl, expected) in &cases {
        let (bench, render) = both_loaders(obj.as_bytes(), *mtl);
        assert!(bench.contains(expected), "{obj:?}: {bench}");
        assert_eq!(bench, render, "{obj:?}");
    }
    let (bench, render) = both_loaders(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n# \xe9\n", None);
    assert!(
        bench.ends_with("/m.obj: the OBJ file is not valid UTF-8"),
        "{bench}"
    );
    assert_eq!(bench, render);
    // A vertex beyond the coordinate bound: the scene refuses the object,
    // the benchmark the file, each in its words.
    let far = "v 0 0 0\nv 2e15 0 0\nv 0 1 0\nf 1 2 3\n";
    let (bench, render) = both_loaders(far.as_bytes(), None);
    assert!(
        bench.ends_with(
            "/m.obj: a vertex reaches 2.000e15 from the origin; geometry must lie within +-1e15"
        ),
        "{bench}"
    );
    assert!(render.contains("the object reaches 2.000e15"), "{render}");
}

#[test]
fn bvh_bench_exits_2_on_the_mtl_that_panicked_tobj() {
    let dir = temp_folder(&[
        (
            "m.obj",
            "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
        ),
        ("m.mtl", "newmtl a\nKs 1\nKd 0.1 0.1\n"),
    ]);
    let out = common::phongref_in(dir.path(), &["bvh-bench", "m.obj", "--reps", "1"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("m.mtl:3: `Kd` needs 1 or 3 numbers"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// The `obj` fuzz target's seeds: `OBJ [0xFF MTL]`.
fn obj_seeds() -> Vec<(Vec<u8>, Option<Vec<u8>>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/obj");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| {
            let bytes = std::fs::read(p).unwrap();
            match bytes.iter().position(|&b| b == 0xFF) {
                Some(i) => (bytes[..i].to_vec(), Some(bytes[i + 1..].to_vec())),
                None => (bytes, None),
            }
        })
        .collect()
}

/// Asserts a loaded mesh is what the benchmark may trace: triangles, every
/// index a vertex, every vertex finite and within the coordinate bound.
fn assert_traceable(mesh: &Mesh) {
    assert!(!mesh.is_empty());
    let n = mesh.positions.len() as u32;
    assert!(mesh.indices.iter().flatten().all(|&i| i < n));
    let ok = |p: &[f32; 3]| p.iter().all(|x| x.is_finite() && x.abs() <= 1e15);
    assert!(mesh.positions.iter().all(ok));
}

// ---- compare's image readers ----

/// A seed image: its file name, bytes, and the first pixel's RGB as read.
struct Seed {
    name: &'static str,
    bytes: Vec<u8>,
    first: [f32; 3],
    size: (u32, u32),
}

fn png_bytes<P: image::PixelWithColorType>(img: image::ImageBuffer<P, Vec<P::Subpixel>>) -> Vec<u8>
where
    [P::Subpixel]: image::EncodableLayout,
{
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn exr_bytes(
    channels: Vec<exr::prelude::AnyChannel<exr::prelude::FlatSamples>>,
    size: (usize, usize),
) -> Vec<u8> {
    use exr::prelude::*;
    let channels = AnyChannels::sort(SmallVec::from_vec(channels));
    let layer = Layer::new(
        size,
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let mut out = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut out)
        .unwrap();
    out.into_inner()
}

fn seeds() -> Vec<Seed> {
    use exr::prelude::{AnyChannel, FlatSamples};
    use image::{ImageBuffer, Luma, LumaA, Rgb, Rgba};
    let (w, h) = (5u32, 3u32);
    let n = (w * h) as usize;
    let mut own = Film::new(w, h);
    own.set(0, 0, [0.25, 2.5, -1.0], 0.5);
    own.aovs.depth = Some(vec![3.0; n]);
    own.aovs.prim = Some(vec![7; n]);
    own.aovs.surface = Some(vec![1; n]);
    let dir = tempfile::tempdir().unwrap();
    let own_path = dir.path().join("own.exr");
    own.write_exr(&own_path, &[("k".into(), "v".into())])
        .unwrap();
    let half = |v: f32| FlatSamples::F16(vec![exr::prelude::f16::from_f32(v); n]);
    vec![
        Seed {
            name: "rgb8.png",
            bytes: png_bytes(ImageBuffer::from_pixel(w, h, Rgb([255u8, 51, 0]))),
            first: [1.0, 0.2, 0.0],
            size: (w, h),
        },
        Seed {
            name: "rgba16.png",
            bytes: png_bytes(ImageBuffer::from_pixel(w, h, Rgba([65535u16, 0, 13107, 9]))),
            first: [1.0, 0.0, 0.2],
            size: (w, h),
        },
        Seed {
            name: "grey8.png",
            bytes: png_bytes(ImageBuffer::from_pixel(w, h, Luma([51u8]))),
            first: [0.2; 3],
            size: (w, h),
        },
        Seed {
            name: "grey16.png",
            bytes: png_bytes(ImageBuffer::from_pixel(w, h, Luma([13107u16]))),
            first: [0.2; 3],
            size: (w, h),
        },
        Seed {
            name: "grey_alpha8.png",
            bytes: png_bytes(ImageBuffer::from_pixel(w, h, LumaA([255u8, 0]))),
            first: [1.0; 3],
            size: (w, h),
        },
        Seed {
            name: "own.exr",
            bytes: std::fs::read(&own_path).unwrap(),
            first: [0.25, 2.5, -1.0],
            size: (w, h),
        },
        Seed {
            name: "half.exr",
            bytes: exr_bytes(
                vec![
                    AnyChannel::new("R", half(0.5)),
                    AnyChannel::new("G", half(0.25)),
                    AnyChannel::new("B", half(2.0)),
                ],
                (w as usize, h as usize),
            ),
            first: [0.5, 0.25, 2.0],
            size: (w, h),
        },
        // Missing channels read 0 (and a missing A reads 1).
        Seed {
            name: "red_only.exr",
            bytes: exr_bytes(
                vec![AnyChannel::new("R", FlatSamples::F32(vec![0.75; n]))],
                (w as usize, h as usize),
            ),
            first: [0.75, 0.0, 0.0],
            size: (w, h),
        },
        Seed {
            name: "luminance.exr",
            bytes: exr_bytes(
                vec![AnyChannel::new("Y", FlatSamples::F32(vec![0.5; n]))],
                (w as usize, h as usize),
            ),
            first: [0.0; 3],
            size: (w, h),
        },
    ]
}

/// Reads `bytes` as the image file `name` in `dir`.
fn read(dir: &Path, name: &str, bytes: &[u8]) -> phongref::Result<Film> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    oracle::read_image(&path, false)
}

/// Asserts a read either failed naming `name`, or gave an image whose
/// buffers match its size.
fn assert_clean(result: &phongref::Result<Film>, name: &str, what: &str) {
    match result {
        Ok(film) => {
            let n = film.width as usize * film.height as usize;
            assert!(
                n > 0 && n as u64 <= 1 << 28,
                "{what}: {}x{}",
                film.width,
                film.height
            );
            assert_eq!((film.rgb.len(), film.alpha.len()), (3 * n, n), "{what}");
        }
        Err(e) => {
            let file = file_of(e).unwrap_or_else(|| panic!("{what}: no file in `{e}`"));
            assert!(file.ends_with(name), "{what}: `{e}`");
        }
    }
}

#[test]
fn every_seed_reads_as_written_and_every_truncation_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    for seed in seeds() {
        let film = read(dir.path(), seed.name, &seed.bytes).unwrap();
        assert_eq!((film.width, film.height), seed.size, "{}", seed.name);
        let got = film.pixel(0, 0);
        for c in 0..3 {
            assert!(
                (got[c] - seed.first[c]).abs() < 1e-6,
                "{}: {got:?}",
                seed.name
            );
        }
        let coverage = if seed.name == "own.exr" { 0.5 } else { 1.0 };
        assert_eq!(film.coverage(0, 0), coverage, "{}", seed.name);
        for len in 0..seed.bytes.len() {
            let what = format!("{} cut to {len} bytes", seed.name);
            let result = catch_unwind(AssertUnwindSafe(|| {
                read(dir.path(), seed.name, &seed.bytes[..len])
            }))
            .unwrap_or_else(|_| panic!("{what}: panicked"));
            assert_clean(&result, seed.name, &what);
            // Only a cut into the file's last bytes (the PNG's end chunk)
            // may still read, and then as the whole image.
            if let Ok(f) = &result {
                assert_eq!(f, &film, "{what}");
            }
        }
    }
}

/// A byte edit: set, insert or delete a byte, or write a 32-bit value (a
/// size, an offset, a count) little- or big-endian.
#[derive(Clone, Debug)]
enum Edit {
    Set(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Word(usize, u32, bool),
}

fn edit() -> impl Strategy<Value = Edit> {
    let word = prop_oneof![
        Just(0u32),
        Just(1),
        Just(0x7fff_ffff),
        Just(0xffff_ffff),
        Just(0x8000_0000),
        Just(65536),
        any::<u32>()
    ];
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Insert(i, b)),
        any::<usize>().prop_map(Edit::Delete),
        (any::<usize>(), word, any::<bool>()).prop_map(|(i, w, le)| Edit::Word(i, w, le)),
    ]
}

fn apply(bytes: &mut Vec<u8>, edit: &Edit) {
    if bytes.is_empty() {
        return;
    }
    let n = bytes.len();
    match *edit {
        Edit::Set(i, b) => bytes[i % n] = b,
        Edit::Insert(i, b) => bytes.insert(i % (n + 1), b),
        Edit::Delete(i) => {
            bytes.remove(i % n);
        }
        Edit::Word(i, w, le) => {
            let at = i % n;
            let w = if le { w.to_le_bytes() } else { w.to_be_bytes() };
            for (k, b) in w.into_iter().enumerate().take(n - at) {
                bytes[at + k] = b;
            }
        }
    }
}

fn cases() -> u32 {
    std::env::var("PHONGREF_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(384)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_images_read_or_fail_naming_the_file(
        seed in 0usize..9,
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let seeds = seeds();
        let seed = &seeds[seed % seeds.len()];
        let mut bytes = seed.bytes.clone();
        for e in &edits {
            apply(&mut bytes, e);
        }
        let dir = tempfile::tempdir().unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| read(dir.path(), seed.name, &bytes)));
        prop_assert!(result.is_ok(), "{}: {edits:?} panicked", seed.name);
        assert_clean(&result.unwrap(), seed.name, &format!("{}: {edits:?}", seed.name));
    }

    #[test]
    fn mutated_objs_load_traceable_meshes_or_fail_naming_a_file(
        seed in 0usize..16,
        edits in prop::collection::vec(edit(), 1..6),
        in_mtl in any::<bool>(),
    ) {
        let seeds = obj_seeds();
        let (mut obj, mut mtl) = seeds[seed % seeds.len()].clone();
        let target = match (&mut mtl, in_mtl) {
            (Some(m), true) => m,
            _ => &mut obj,
        };
        for e in &edits {
            apply(target, e);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.obj");
        std::fs::write(&path, &obj).unwrap();
        if let Some(m) = &mtl {
            std::fs::write(dir.path().join("m.mtl"), m).unwrap();
        }
        let result = catch_unwind(AssertUnwindSafe(|| Mesh::load_obj(&path)));
        prop_assert!(result.is_ok(), "{edits:?} panicked");
        match result.unwrap() {
            Ok(mesh) => assert_traceable(&mesh),
            Err(e) => {
                let file = file_of(&e).map(|f| f.to_path_buf());
                let named = file.as_ref().is_some_and(|f| f.ends_with("m.obj") || f.ends_with("m.mtl"));
                prop_assert!(named, "{edits:?}: `{e}`");
            }
        }
    }
}

/// The 4-byte big-endian CRC-32 of a PNG chunk's type and data.
fn crc32(bytes: &[u8]) -> [u8; 4] {
    let mut crc = 0xffff_ffffu32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    (!crc).to_be_bytes()
}

/// `png` with its IHDR declaring `w` x `h` (CRC fixed, so only the size
/// is wrong).
fn png_declaring(png: &[u8], w: u32, h: u32) -> Vec<u8> {
    let mut out = png.to_vec();
    // Signature (8), length (4), "IHDR" (4), then width and height.
    assert_eq!(&out[12..16], b"IHDR");
    out[16..20].copy_from_slice(&w.to_be_bytes());
    out[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&out[12..29]);
    out[29..33].copy_from_slice(&crc);
    out
}

/// `exr` with its data window declaring `w` x `h`.
fn exr_declaring(exr: &[u8], w: u32, h: u32) -> Vec<u8> {
    let mut out = exr.to_vec();
    let key = b"dataWindow\0box2i\0";
    let at = out
        .windows(key.len())
        .position(|k| k == key)
        .expect("a data window")
        + key.len()
        + 4;
    out[at + 8..at + 12].copy_from_slice(&(w as i32 - 1).to_le_bytes());
    out[at + 12..at + 16].copy_from_slice(&(h as i32 - 1).to_le_bytes());
    out
}

#[test]
fn huge_declared_sizes_are_refused_from_the_header_under_a_memory_limit() {
    let seeds = seeds();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let png = &seeds[0].bytes;
    let exr = &seeds[5].bytes;
    std::fs::write(d.join("small.png"), png).unwrap();
    std::fs::write(d.join("small.exr"), exr).unwrap();
    // More pixels than phongref reads (refused from the header, or by the
    // decoders' own checks), and fewer that still cannot fit under the
    // limit (refused by the estimate).
    let cases = [
        (
            "wide.png",
            png_declaring(png, 1 << 30, 1 << 30),
            "small.png",
        ),
        (
            "tall.png",
            png_declaring(png, 3, 2_000_000_000),
            "small.png",
        ),
        ("big.png", png_declaring(png, 16000, 16000), "small.png"),
        (
            "wide.exr",
            exr_declaring(exr, 1 << 30, 1 << 30),
            "small.exr",
        ),
        ("over.exr", exr_declaring(exr, 20000, 20000), "small.exr"),
        ("big.exr", exr_declaring(exr, 16000, 16000), "small.exr"),
    ];
    for (name, bytes, other) in &cases {
        std::fs::write(d.join(name), bytes).unwrap();
        // In the process: an error naming the file.
        let result = oracle::read_image(&d.join(name), false);
        assert_clean(&result, name, name);
        let err = result
            .err()
            .unwrap_or_else(|| panic!("{name} read"))
            .to_string();
        let too_many = match *name {
            "wide.png" => Some("1073741824 x 1073741824"),
            "over.exr" => Some("20000 x 20000"),
            _ => None,
        };
        if let Some(size) = too_many {
            let message = format!(
                "{name}: the image declares {size} pixels, more than the 268435456 phongref reads"
            );
            assert!(err.ends_with(&message), "{err}");
        }
        // Through the binary, under 1 GiB of address space: exit 2 with a
        // message, not an allocation failure (134).
        let script = format!(
            "ulimit -v 1048576; exec '{}' compare {other} {name}",
            env!("CARGO_BIN_EXE_phongref")
        );
        let out = std::process::Command::new("sh")
            .current_dir(d)
            .args(["-c", &script])
            .output()
            .unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(name) && !err.contains("panicked"),
            "{name}: {err}"
        );
    }
}
