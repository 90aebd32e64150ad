//! Near-degenerate input: directions parallel up to rounding, and numbers
//! at the edges of f64. Each either renders a finite image or is refused
//! with an error naming the file, line and key.

use std::path::Path;

use phongref::{Prepared, RenderOptions, Scene};

/// A small valid scene; tests replace parts of it.
const BASE: &str = r#"[camera]
eye = [1.1, 0.7, 3.3]
look_at = [0.1, 0.2, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 40.0
width = 12
height = 9
near = 0.1
far = 100.0

[[light]]
kind = "rect"
corner = [-0.5, 3.0, -0.5]
edge_u = [1.0, 0.0, 0.0]
edge_v = [0.0, 0.0, 1.0]
samples = 4

[[object]]
shape = "sphere"
"#;

fn load(src: &str) -> phongref::Result<Scene> {
    Scene::from_source(Path::new("edge.toml"), src)
}

fn error(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "test typo: {from}");
    match load(&BASE.replacen(from, to, 1)) {
        Ok(_) => panic!("accepted: {to}"),
        Err(e) => e.to_string(),
    }
}

/// Renders and checks that no channel value was NaN (counted before the
/// film's repair) and that the image covers something when `seen`.
fn renders_finite(src: &str, seen: bool) {
    let scene = load(src).unwrap_or_else(|e| panic!("refused: {e}"));
    let (film, stats) =
        Prepared::from_scene(scene, false, 0.0).render(&RenderOptions::default(), &|_| {});
    assert_eq!(stats.repairs.nan_values, 0, "{src}");
    assert!(film.rgb.iter().all(|v| v.is_finite()));
    if seen {
        assert!(film.alpha.iter().any(|&a| a > 0.0), "nothing seen:\n{src}");
    }
}

/// `up = eye - look_at` written out in decimal: parallel to the view but
/// for rounding, which alone would decide the camera's roll.
#[test]
fn an_up_parallel_to_the_view_up_to_rounding_is_refused() {
    let e = error("up = [0.0, 1.0, 0.0]", "up = [1.0, 0.5, 3.3]");
    assert!(
        e.contains("edge.toml:4: `camera.up`: must not be parallel to the view direction: the sine of the angle between them is"),
        "{e}"
    );
    // Just above the tolerance (a sine of 2e-6) is a camera.
    let f = glam::DVec3::new(-1.0, -0.5, -3.3).normalize();
    let side = f.cross(glam::DVec3::Y).normalize();
    let up = f + side * 2e-6;
    let src = BASE.replace(
        "up = [0.0, 1.0, 0.0]",
        &format!("up = [{:?}, {:?}, {:?}]", up.x, up.y, up.z),
    );
    renders_finite(&src, true);
}

#[test]
fn rect_light_edges_parallel_up_to_rounding_are_refused() {
    let e = error(
        "edge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 0.0, 1.0]",
        "edge_u = [0.2, 0.0, 0.5]\nedge_v = [0.4, 0.0, 1.0000000000000002]",
    );
    assert!(
        e.contains("edge.toml:15: `light[0].edge_v`: must not be parallel to edge_u"),
        "{e}"
    );
}

/// Every numeric field of a scene with every light and shape kind.
const FULL: &str = r#"[camera]
eye = [1.1, 0.7, 3.3]
look_at = [0.1, 0.2, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 40.0
width = 12
height = 9
near = 0.1
far = 100.0

[render]
samples_per_pixel = 1
ambient = [0.1, 0.1, 0.1]
background = [0.05, 0.05, 0.05]

[[light]]
kind = "point"
position = [2.0, 3.0, 2.0]
color = [0.5, 0.5, 0.5]
attenuation = [1.0, 0.1, 0.01]

[[light]]
kind = "directional"
direction = [-0.3, -1.0, -0.2]
color = [0.4, 0.4, 0.4]

[[light]]
kind = "spot"
position = [0.0, 4.0, 0.0]
direction = [0.0, -1.0, 0.0]
cutoff = 30.0
exponent = 4.0
color = [0.6, 0.6, 0.6]
attenuation = [1.0, 0.0, 0.05]

[[light]]
kind = "rect"
corner = [-0.5, 3.0, -0.5]
edge_u = [1.0, 0.0, 0.0]
edge_v = [0.0, 0.0, 1.0]
color = [0.3, 0.3, 0.3]
samples = 4

[[light]]
kind = "disk"
center = [1.0, 3.0, -1.0]
normal = [0.0, -1.0, 0.0]
radius = 0.5
color = [0.3, 0.3, 0.3]
samples = 4

[[light]]
kind = "sphere"
center = [-1.0, 2.0, 1.0]
radius = 0.3
color = [0.3, 0.3, 0.3]
samples = 4

[[material]]
name = "m"
ka = [0.2, 0.2, 0.2]
kd = [0.7, 0.6, 0.5]
ks = [0.4, 0.4, 0.4]
shininess = 20.0
emission = [0.01, 0.01, 0.01]

[[object]]
shape = "sphere"
center = [0.0, 0.5, 0.0]
radius = 0.5
material = "m"
translate = [0.0, 0.0, 0.0]
scale = 1.0

[[object]]
shape = "plane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = [6.0, 6.0]
material = "m"
rotate = [0.0, 10.0, 0.0]
"#;

/// Every number in `FULL`, as (byte range) of its text.
fn numbers() -> Vec<std::ops::Range<usize>> {
    let b = FULL.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            (b[i].is_ascii_digit() || b[i] == b'-') && (i == 0 || b" [,=".contains(&b[i - 1]));
        if starts {
            let j = (i + 1..b.len())
                .find(|&j| !(b[j].is_ascii_digit() || b".-eE".contains(&b[j])))
                .unwrap_or(b.len());
            out.push(i..j);
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// Each number replaced, one at a time, by `value`: the scene renders with
/// no NaN in f64 and f32, or is refused with an error that names the file,
/// the line and the key. Returns how many were refused and rendered.
fn each_number_replaced_by(value: &str) -> (usize, usize) {
    let (mut refused, mut rendered) = (0, 0);
    let integers = ["width", "height", "samples", "samples_per_pixel"];
    for range in numbers() {
        let line = FULL[..range.start].rsplit('\n').next().unwrap_or("");
        if integers.iter().any(|k| line.starts_with(&format!("{k} ="))) {
            continue;
        }
        let src = format!("{}{value}{}", &FULL[..range.start], &FULL[range.end..]);
        match load(&src) {
            Err(e) => {
                let text = e.to_string();
                let located = matches!(&e, phongref::Error::Input { at, .. }
                    if at.file.is_some() && at.line.is_some() && at.key.is_some());
                assert!(
                    located,
                    "{value} in `{line}`: the error lacks file, line or key: {text}"
                );
                refused += 1;
            }
            Ok(scene) => {
                let prepared = Prepared::from_scene(scene, false, 0.0);
                for precision in [phongref::Precision::F64, phongref::Precision::F32] {
                    let options = RenderOptions {
                        precision,
                        ..RenderOptions::default()
                    };
                    let (_, stats) = prepared.render(&options, &|_| {});
                    assert_eq!(
                        stats.repairs.nan_values, 0,
                        "{value} in `{line}` ({precision:?})"
                    );
                }
                let geometry = phongref::geometry::Geometry::build(&prepared.scene, true);
                let rasterizer = phongref::Rasterizer::new(&prepared.scene, &geometry);
                for mode in phongref::Mode::ALL {
                    let (_, stats) = rasterizer.draw(mode);
                    assert_eq!(stats.repairs.nan_values, 0, "{value} in `{line}` ({mode})");
                }
                rendered += 1;
            }
        }
    }
    (refused, rendered)
}

/// Each number of the full scene replaced by `value` in turn: every case
/// was refused with its location or rendered finite (checked inside), and
/// the value is neither refused nor accepted everywhere.
fn some_refused_the_rest_rendered(value: &str) {
    let (refused, rendered) = each_number_replaced_by(value);
    assert!(
        refused > 0 && rendered > 0,
        "{value}: {refused} refused, {rendered} rendered"
    );
}

#[test]
fn the_smallest_subnormal_in_every_field() {
    some_refused_the_rest_rendered("5e-324");
}

#[test]
fn a_subnormal_near_the_normal_range_in_every_field() {
    some_refused_the_rest_rendered("1.5e-308");
}

#[test]
fn the_largest_f64_in_every_field() {
    some_refused_the_rest_rendered("1.7976931348623157e308");
}

#[test]
fn a_huge_value_in_every_field() {
    some_refused_the_rest_rendered("1e300");
}

#[test]
fn negative_zero_in_every_field() {
    some_refused_the_rest_rendered("-0.0");
}

#[test]
fn fields_of_view_at_the_ends_of_the_range() {
    for fov in ["1e-9", "179.999999"] {
        renders_finite(
            &FULL.replace("fov_y = 40.0", &format!("fov_y = {fov}")),
            false,
        );
    }
}

#[test]
fn near_within_one_ulp_of_far() {
    let far = 100.0f64;
    let near = f64::from_bits(far.to_bits() - 1);
    let src = FULL.replace("near = 0.1", &format!("near = {near:?}"));
    renders_finite(&src, false);
    // And near one ulp above far is refused.
    let above = f64::from_bits(far.to_bits() + 1);
    let e = load(&FULL.replace("near = 0.1", &format!("near = {above:?}")))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("edge.toml:9: `camera.far`: must be greater than near"),
        "{e}"
    );
}
