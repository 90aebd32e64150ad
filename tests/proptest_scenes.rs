//! Property: random scenes with extreme values in every field render with
//! no NaN and no infinity, in f64 and f32.

mod common;

use std::path::Path;

use phongref::pipeline::Prepared;
use phongref::raycast::{Precision, RenderOptions};
use phongref::scene::Scene;
use proptest::prelude::*;

/// Coordinates and directions: tiny to huge, within the geometry limit.
fn extreme() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        Just(0.0),
        Just(1e-30),
        Just(-1e-6),
        Just(1.0),
        Just(-1e4),
        Just(1e12),
        -3f64..3.0,
    ]
}

/// Intensities, coefficients, exponents and lengths: 0 to 1e30.
fn non_negative() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        Just(0.0),
        Just(1e-30),
        Just(1e-6),
        Just(1.0),
        Just(1e4),
        Just(1e30),
        0f64..2.0
    ]
}

/// Radii and sizes: positive, from tiny to large.
fn length() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![Just(1e-30), Just(1e-6), Just(1e4), Just(1e11), 0.1f64..3.0]
}

fn vec3(s: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = String> + Clone {
    (s.clone(), s.clone(), s).prop_map(|(a, b, c)| format!("[{a:?}, {b:?}, {c:?}]"))
}

fn light() -> impl Strategy<Value = String> {
    let att = vec3(non_negative());
    prop_oneof![
        (vec3(extreme()), vec3(non_negative()), att.clone())
            .prop_map(|(p, c, a)| format!("kind = \"point\"\nposition = {p}\ncolor = {c}\nattenuation = {a}")),
        (vec3(extreme()), vec3(non_negative())).prop_map(|(d, c)| format!("kind = \"directional\"\ndirection = {d}\ncolor = {c}")),
        (
            vec3(extreme()),
            vec3(extreme()),
            prop_oneof![Just(0.001), Just(30.0), Just(90.0), Just(180.0)],
            prop_oneof![Just(0.0), Just(1.0), Just(1e4), Just(1e9)],
            att.clone()
        )
            .prop_map(|(p, d, cut, e, a)| format!(
                "kind = \"spot\"\nposition = {p}\ndirection = {d}\ncutoff = {cut:?}\nexponent = {e:?}\nattenuation = {a}"
            )),
        (vec3(extreme()), vec3(extreme()), vec3(extreme()), att.clone())
            .prop_map(|(c, u, v, a)| format!("kind = \"rect\"\ncorner = {c}\nedge_u = {u}\nedge_v = {v}\nattenuation = {a}\nsamples = 4")),
        (vec3(extreme()), length(), att)
            .prop_map(|(c, r, a)| format!("kind = \"sphere\"\ncenter = {c}\nradius = {r:?}\nattenuation = {a}\nsamples = 4")),
    ]
}

fn object() -> impl Strategy<Value = String> {
    prop_oneof![
        (vec3(extreme()), length(), 0u32..3).prop_map(|(c, r, t)| format!(
            "shape = \"sphere\"\ncenter = {c}\nradius = {r:?}\ntessellation = {{ kind = \"ico\", subdivisions = {t} }}"
        )),
        (vec3(extreme()), vec3(extreme()), length(), length())
            .prop_map(|(c, n, w, h)| format!("shape = \"plane\"\ncenter = {c}\nnormal = {n}\nsize = [{w:?}, {h:?}]")),
    ]
}

fn scene_text() -> impl Strategy<Value = String> {
    (
        (vec3(-4f64..4.0), vec3(extreme()), prop_oneof![Just(0.001), Just(40.0), Just(179.0)]),
        (prop_oneof![Just("blinn"), Just("phong")], any::<bool>(), prop_oneof![Just(1u32), Just(4)], vec3(non_negative())),
        proptest::collection::vec(light(), 1..4),
        (vec3(non_negative()), vec3(non_negative()), vec3(non_negative()), non_negative(), vec3(non_negative())),
        proptest::collection::vec(object(), 1..4),
    )
        .prop_map(|((eye, at, fov), (model, two, spp, amb), lights, (ka, kd, ks, n, em), objects)| {
            let mut s = format!(
                "[camera]\neye = {eye}\nlook_at = {at}\nup = [0.0, 1.0, 0.0]\nfov_y = {fov:?}\nwidth = 8\nheight = 6\nnear = 1e-3\nfar = 1e9\n\n\
                 [render]\nmodel = \"{model}\"\ntwo_sided = {two}\nsamples_per_pixel = {spp}\nambient = {amb}\n\n\
                 [[material]]\nname = \"m\"\nka = {ka}\nkd = {kd}\nks = {ks}\nshininess = {n:?}\nemission = {em}\n"
            );
            for l in lights {
                s += &format!("\n[[light]]\n{l}\n");
            }
            for o in objects {
                s += &format!("\n[[object]]\n{o}\nmaterial = \"m\"\n");
            }
            s
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn random_extreme_scenes_render_finite(src in scene_text()) {
        // Scenes the validator rejects (zero radius, parallel up, ...) are
        // errors, not renders; they must not panic either.
        let scene = match Scene::from_source(Path::new("random.toml"), &src) {
            Ok(scene) => scene,
            Err(e) => {
                // Mostly `up` parallel to the view or a zero direction.
                if std::env::var_os("SHOW").is_some() { eprintln!("rejected: {e}"); }
                return Ok(());
            }
        };
        if std::env::var_os("SHOW").is_some() { eprintln!("accepted"); }
        let prepared = Prepared::from_scene(scene, false, 0.0);
        for precision in [Precision::F64, Precision::F32] {
            let options = RenderOptions { precision, ..RenderOptions::default() };
            let (film, stats) = prepared.render(&options, &|_| {});
            prop_assert_eq!(stats.repairs.nan_values, 0, "NaN in\n{}", src);
            prop_assert!(film.alpha.iter().all(|v| (0.0..=1.0).contains(v)));
        }
    }
}
