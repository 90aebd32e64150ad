//! Every reference scene against its small golden EXR (PHONGREF_BLESS=1
//! rewrites them, then fails the run), and the image-file contract: channels, coverage,
//! header attributes, PNG quantisation; identical bits on 1 and 2 threads
//! and with packets or one ray at a time.

use crate::common;

use std::path::Path;

use common::reference_scenes;
use phongref::film::{to_u8, Film};
use phongref::pipeline::{exr_attributes, Prepared};
use phongref::raster::{Mode, Rasterizer};
use phongref::raycast::RenderOptions;

fn render_file(path: &Path) -> (Film, Prepared) {
    let prepared = Prepared::load(path, false).unwrap();
    let film = prepared.render(&RenderOptions::default(), &|_| {}).0;
    (film, prepared)
}

/// Goldens are f32 EXRs of f64 renders: across platforms libm may differ in
/// the last bits, so compare within 1e-5 absolute, with the image's own
/// coverage identical. A NaN on either side fails. With PHONGREF_BLESS set
/// the goldens are rewritten and the test fails, so that a bless run is
/// never a pass: the run must be repeated without it.
#[test]
fn reference_scenes_match_golden_images() {
    let scenes = reference_scenes();
    assert!(
        scenes.len() >= 7,
        "the issue asks for at least 7 reference scenes"
    );
    let bless = std::env::var_os("PHONGREF_BLESS").is_some();
    for scene in &scenes {
        let name = scene.file_stem().unwrap().to_string_lossy().to_string();
        let (film, prepared) = render_file(scene);
        assert!(
            film.width <= 256 && film.height <= 256,
            "{name}: goldens stay small"
        );
        let golden = common::reference_dir()
            .join("golden")
            .join(format!("{name}.exr"));
        if bless {
            film.write_exr(&golden, &exr_attributes(&prepared.scene, "golden"))
                .unwrap();
            continue;
        }
        let expected = Film::read_exr(&golden)
            .unwrap_or_else(|e| panic!("{name}: {e} (bless with PHONGREF_BLESS=1)"));
        assert_eq!(
            (expected.width, expected.height),
            (film.width, film.height),
            "{name}"
        );
        assert_eq!(expected.alpha, film.alpha, "{name}: coverage");
        let worst = common::max_abs_diff(&expected.rgb, &film.rgb);
        assert!(
            worst <= 1e-5,
            "{name}: max difference {worst} from the golden image (NaN: a NaN on either side)"
        );
    }
    assert!(
        !bless,
        "PHONGREF_BLESS: rewrote the {} goldens in reference/golden; \
         run the tests again without PHONGREF_BLESS to check them",
        scenes.len()
    );
}

/// The image difference used above propagates NaN from either side (a
/// NaN-dropping max, `fold(0.0, f32::max)`, would pass it as 0).
#[test]
fn image_difference_propagates_nan() {
    let a = [0.25f32, 0.5, 1.0];
    assert_eq!(common::max_abs_diff(&a, &[0.25, 0.75, 1.0]), 0.25);
    for k in 0..3 {
        let mut b = a;
        b[k] = f32::NAN;
        assert!(
            common::max_abs_diff(&a, &b).is_nan(),
            "NaN at {k} on the right"
        );
        assert!(
            common::max_abs_diff(&b, &a).is_nan(),
            "NaN at {k} on the left"
        );
    }
    let inf = [f32::INFINITY; 3];
    assert!(common::max_abs_diff(&inf, &inf).is_nan(), "inf - inf");
}

#[test]
fn same_bits_on_one_and_two_threads_rendered_and_rasterized() {
    for scene in reference_scenes() {
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| render_file(&scene).0)
        };
        let (a, b) = (run(1), run(2));
        assert!(
            bits(&a) == bits(&b),
            "{}: images differ between 1 and 2 threads",
            scene.display()
        );
        // And rasterized, in every mode.
        let loaded = phongref::scene::Scene::load(&scene).unwrap();
        let geometry = phongref::geometry::Geometry::build(&loaded, true);
        for mode in [Mode::Flat, Mode::Gouraud, Mode::Phong] {
            let draw = |threads| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| Rasterizer::new(&loaded, &geometry).draw(mode).0)
            };
            assert!(
                bits(&draw(1)) == bits(&draw(2)),
                "{}: {mode:?} differs between 1 and 2 threads",
                scene.display()
            );
        }
    }
}

/// Packets (camera rays of eight pixels, and the shadow rays they are about
/// to ask for) are only a way to trace: the image and the ray counts are
/// those of one ray at a time, bit for bit, with supersampling, in f32
/// lighting, and with area lights sampled.
#[test]
fn packets_give_the_bits_of_one_ray_at_a_time() {
    use phongref::raycast::Precision;
    let variants = [
        RenderOptions::default(),
        RenderOptions {
            samples_per_pixel: Some(4),
            light_samples: Some(4),
            ..RenderOptions::default()
        },
        RenderOptions {
            precision: Precision::F32,
            ..RenderOptions::default()
        },
    ];
    let (mut shadow_rays, mut large) = (0, 0);
    // Tessellated, the spheres give most scenes thousands of triangles, so
    // that packets are used (below 256 triangles a render traces single
    // rays either way).
    for scene in reference_scenes() {
        let prepared = Prepared::load(&scene, true).unwrap();
        large += (prepared.geometry.triangles.len() >= 256) as u32;
        for options in &variants {
            let (packets, a) = prepared.render(options, &|_| {});
            let single = RenderOptions {
                single_rays: true,
                ..options.clone()
            };
            let (one, b) = prepared.render(&single, &|_| {});
            assert_eq!(bits(&packets), bits(&one), "{scene:?} {options:?}");
            assert_eq!(packets.alpha, one.alpha, "{scene:?}");
            assert_eq!(a, b, "{scene:?}: ray counts");
            shadow_rays += a.shadow_rays;
        }
    }
    assert!(shadow_rays > 100_000, "{shadow_rays}");
    assert!(large >= 6, "only {large} scenes are traced in packets");
}

fn bits(f: &Film) -> Vec<u32> {
    f.rgb.iter().chain(&f.alpha).map(|x| x.to_bits()).collect()
}

#[test]
fn exr_holds_raw_values_coverage_and_header() {
    let scene = common::reference_dir().join("single_sphere.toml");
    let (film, prepared) = render_file(&scene);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.exr");
    film.write_exr(&path, &exr_attributes(&prepared.scene, "opts"))
        .unwrap();
    let back = Film::read_exr(&path).unwrap();
    assert_eq!(back, film, "EXR round trip is exact (f32)");
    assert_eq!(back.coverage(0, 0), 0.0);
    assert_eq!(back.coverage(64, 64), 1.0);
    let attrs = Film::read_exr_attributes(&path).unwrap();
    assert_eq!(attrs["phongref:version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(attrs["phongref:options"], "opts");
    let bytes = std::fs::read(&scene).unwrap();
    use sha2::Digest;
    let digest: String = sha2::Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(attrs["phongref:scene_sha256"], digest);
}

#[test]
fn png_quantisation_follows_the_contract() {
    // floor(255 * clamp(v, 0, 1) + 0.5), no gamma.
    for (v, q) in [
        (0.0, 0),
        (-1.0, 0),
        (1.0, 255),
        (7.0, 255),
        (0.5, 128),
        (0.499, 127),
        (1.0 / 255.0, 1),
    ] {
        assert_eq!(to_u8(v, false), q, "v = {v}");
    }
    // sRGB: 0.5 linear encodes to 0.7354 -> 188.
    assert_eq!(to_u8(0.5, true), 188);
    assert_eq!(
        to_u8(0.002, true),
        (255.0f32 * 0.002 * 12.92 + 0.5).floor() as u8
    );
    let mut film = Film::new(2, 1);
    film.set(0, 0, [0.25, 0.5, 1.5], 1.0);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.png");
    film.write_png(&path, false).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.get_pixel(0, 0).0, [64, 128, 255]);
    assert_eq!(img.get_pixel(1, 0).0, [0, 0, 0]);
}

/// The same image gives the same file bytes, header included: the exr crate
/// keeps custom attributes in a hash map, whose order changes between map
/// instances and runs, and phongref puts them in name order. Written by two
/// processes (each with its own hash seeds) and several times in one.
#[test]
fn exr_files_are_the_same_bytes_on_every_write() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::reference_dir().join("single_sphere.toml");
    let mut files = Vec::new();
    for k in 0..2 {
        let out = dir.path().join(format!("cli{k}.exr"));
        let run = common::phongref(&[
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        common::assert_success(&run);
        files.push(out);
    }
    let (film, prepared) = render_file(&scene);
    let attributes = exr_attributes(&prepared.scene, "test");
    assert_eq!(attributes.len(), 4, "several attributes, so order can vary");
    for k in 0..6 {
        let out = dir.path().join(format!("lib{k}.exr"));
        film.write_exr(&out, &attributes).unwrap();
        files.push(out);
    }
    let bytes: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    assert_eq!(bytes[0], bytes[1], "two CLI runs differ");
    for (k, b) in bytes[3..].iter().enumerate() {
        assert_eq!(
            &bytes[2],
            b,
            "library write {} differs from the first",
            k + 1
        );
    }
    let read = Film::read_exr_attributes(&files[2]).unwrap();
    for (key, value) in &attributes {
        assert_eq!(read.get(key), Some(value), "{key} survives the reordering");
    }
}
