//! `phongref scene SCENE --json`: the resolved scene, every default applied,
//! for people who reproduce it in their own renderer.
//!
//! Matrices follow OpenGL: column-major arrays (16 numbers for a 4x4, 9 for
//! a 3x3), the view matrix of `gluLookAt` and the projection of
//! `gluPerspective` (clip z in [-w, w]), ready for `glUniformMatrix4fv(...,
//! GL_FALSE, ...)`. Lights are in world space with unit directions;
//! `gl_position` is what `glLightfv(GL_POSITION)` takes (w = 0 for a
//! directional light, pointing toward it) when the modelview is the
//! identity.

use std::borrow::Cow;
use std::collections::BTreeMap;

use glam::{DMat3, DMat4, DVec3};
use serde_json::{json, Value};

use crate::geometry::Geometry;
use crate::light::{Emitter, Light};
use crate::lighting::{Material, Model};
use crate::scene::{shapes, Object, Scene, Shape, Tessellation, TriMesh, NO_MATERIAL};

/// The resolved scene as one JSON object: `camera`, `viewport`,
/// `view_matrix`, `projection_matrix`, `view_projection_matrix`,
/// `webgpu_projection_matrix`, `render`,
/// `lights`, `materials`, `objects` and the total `triangles` the
/// rasterizer draws.
pub fn scene_json(scene: &Scene) -> Value {
    let cam = &scene.camera;
    let (view, projection) = (cam.view_matrix(), cam.projection_matrix());
    json!({
        "scene": scene.file.display().to_string(),
        "scene_sha256": scene.sha256,
        "camera": camera_json(scene),
        "viewport": [0, 0, cam.width, cam.height],
        "view_matrix": cols(view),
        "projection_matrix": cols(projection),
        "view_projection_matrix": cols(projection * view),
        "webgpu_projection_matrix": cols(cam.webgpu_projection_matrix()),
        "render": render_json(scene),
        "lights": scene.lights.iter().map(light_json).collect::<Vec<_>>(),
        "materials": (0..scene.materials.len()).map(|i| material_json(scene, i as u32)).collect::<Vec<_>>(),
        "objects": scene.objects.iter().enumerate().map(|(i, o)| object_json(scene, i, o)).collect::<Vec<_>>(),
        "triangles": Geometry::build(scene, true).triangles.len(),
    })
}

fn camera_json(scene: &Scene) -> Value {
    let cam = &scene.camera;
    let frame = cam.frame();
    json!({
        "eye": cam.eye.to_array(),
        "look_at": cam.look_at.to_array(),
        "up": cam.up.to_array(),
        "fov_y": cam.fov_y,
        "width": cam.width,
        "height": cam.height,
        "near": cam.near,
        "far": cam.far,
        "aspect": cam.aspect(),
        "forward": clean(frame.forward),
        "right": clean(frame.right),
        "true_up": clean(frame.up),
    })
}

fn render_json(scene: &Scene) -> Value {
    let r = &scene.render;
    json!({
        "model": match r.model { Model::Blinn => "blinn", Model::Phong => "phong" },
        "shadows": r.shadows,
        "samples_per_pixel": r.samples_per_pixel,
        "two_sided": r.two_sided,
        "ambient": r.ambient.to_f64(),
        "background": r.background.to_f64(),
        "terminator": r.terminator,
    })
}

/// A light with its kind, world-space geometry and unit directions.
fn light_json(light: &Light<f64>) -> Value {
    let mut v = match light.emitter {
        Emitter::Point { position } => point_json(light, position.to_f64()),
        Emitter::Directional { to_light } => {
            let t = to_light.to_f64();
            json!({
                "kind": "directional",
                "direction": t.map(|c| -c),
                "to_light": t,
                "gl_position": [t[0], t[1], t[2], 0.0],
            })
        }
        _ => area_json(light),
    };
    v["color"] = json!(light.color.to_f64());
    if !matches!(light.emitter, Emitter::Directional { .. }) {
        v["attenuation"] = json!(light.attenuation.k);
    }
    v
}

fn point_json(light: &Light<f64>, p: [f64; 3]) -> Value {
    let mut v = json!({
        "kind": if light.cone.is_some() { "spot" } else { "point" },
        "position": p,
        "gl_position": [p[0], p[1], p[2], 1.0],
    });
    if let Some(cone) = &light.cone {
        let cutoff = cone
            .cos_cutoff
            .map_or(180.0, |c| round9(c.acos().to_degrees()));
        v["direction"] = json!(cone.axis.to_f64());
        v["cutoff"] = json!(cutoff);
        v["cos_cutoff"] = json!(cone.cos_cutoff);
        v["exponent"] = json!(cone.exponent);
    }
    v
}

fn area_json(light: &Light<f64>) -> Value {
    let mut v = match light.emitter {
        Emitter::Rect {
            corner,
            edge_u,
            edge_v,
        } => json!({
            "kind": "rect",
            "corner": corner.to_f64(),
            "edge_u": edge_u.to_f64(),
            "edge_v": edge_v.to_f64(),
            "normal": unit(edge_u.to_f64(), edge_v.to_f64()),
        }),
        Emitter::Disk {
            center,
            u,
            v,
            radius,
        } => json!({
            "kind": "disk",
            "center": center.to_f64(),
            "normal": unit(u.to_f64(), v.to_f64()),
            "radius": radius,
            "u": u.to_f64(),
            "v": v.to_f64(),
        }),
        Emitter::Sphere { center, radius } => json!({
            "kind": "sphere",
            "center": center.to_f64(),
            "radius": radius,
        }),
        Emitter::Point { .. } | Emitter::Directional { .. } => json!({}),
    };
    v["samples"] = json!(light.samples);
    v
}

/// `normalize(a x b)`.
fn unit(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    DVec3::from(a)
        .cross(DVec3::from(b))
        .normalize_or_zero()
        .to_array()
}

/// Rounds to 9 decimals, so that 30 degrees read back from its cosine
/// prints as 30.
fn round9(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

fn material_json(scene: &Scene, index: u32) -> Value {
    let m: &Material<f64> = &scene.materials[index as usize];
    json!({
        "index": index,
        "name": scene.material_names[index as usize],
        "ka": m.ka.to_f64(),
        "kd": m.kd.to_f64(),
        "ks": m.ks.to_f64(),
        "shininess": m.shininess,
        "emission": m.emission.to_f64(),
    })
}

/// The triangles the rasterizer draws for `object`, in object space.
fn object_mesh(object: &Object) -> Cow<'_, TriMesh> {
    match &object.shape {
        Shape::Mesh(mesh) => Cow::Borrowed(mesh),
        Shape::Plane {
            center,
            normal,
            size,
        } => Cow::Owned(shapes::plane(*center, *normal, *size)),
        Shape::Sphere {
            center,
            radius,
            tessellation,
        } => Cow::Owned(shapes::sphere(*center, *radius, *tessellation)),
    }
}

/// Triangles per resolved material index, as `Geometry::build` assigns them.
fn material_counts(scene: &Scene, object: &Object, mesh: &TriMesh) -> BTreeMap<u32, usize> {
    let mut counts = BTreeMap::new();
    for &m in &mesh.materials {
        let m = object.material.unwrap_or(match m {
            NO_MATERIAL => scene.default_material(),
            m => m,
        });
        *counts.entry(m).or_insert(0) += 1;
    }
    counts
}

fn object_json(scene: &Scene, index: usize, object: &Object) -> Value {
    let mesh = object_mesh(object);
    let materials: Vec<Value> = material_counts(scene, object, &mesh)
        .into_iter()
        .map(|(m, n)| {
            let mut v = material_json(scene, m);
            v["triangles"] = json!(n);
            v
        })
        .collect();
    let t = &object.transform;
    let mut v = json!({ "index": index });
    for (k, x) in shape_json(&object.shape).as_object().into_iter().flatten() {
        v[k] = x.clone();
    }
    v["smooth"] = json!(object.smooth);
    v["transform"] = json!(cols(model_matrix(t.linear, t.translate)));
    v["normal_matrix"] = json!(t.normal.to_cols_array().map(|x| x + 0.0));
    v["triangles"] = json!(mesh.len());
    v["materials"] = json!(materials);
    v
}

/// A vector's components, with -0 printed as 0.
fn clean(v: DVec3) -> [f64; 3] {
    v.to_array().map(|x| x + 0.0)
}

/// A matrix as OpenGL takes it: column-major, with -0 printed as 0.
fn cols(m: DMat4) -> [f64; 16] {
    m.to_cols_array().map(|x| x + 0.0)
}

/// The 4x4 model matrix `[R S | T]`.
fn model_matrix(linear: DMat3, translate: DVec3) -> DMat4 {
    DMat4::from_cols(
        linear.x_axis.extend(0.0),
        linear.y_axis.extend(0.0),
        linear.z_axis.extend(0.0),
        translate.extend(1.0),
    )
}

fn shape_json(shape: &Shape) -> Value {
    match shape {
        Shape::Mesh(_) => json!({ "shape": "mesh" }),
        Shape::Plane {
            center,
            normal,
            size,
        } => json!({
            "shape": "plane",
            "center": center.to_array(),
            "normal": normal.to_array(),
            "size": size,
        }),
        Shape::Sphere {
            center,
            radius,
            tessellation,
        } => json!({
            "shape": "sphere",
            "center": center.to_array(),
            "radius": radius,
            "tessellation": match tessellation {
                Tessellation::Uv { stacks, slices } =>
                    json!({ "kind": "uv", "stacks": stacks, "slices": slices }),
                Tessellation::Ico { subdivisions } =>
                    json!({ "kind": "ico", "subdivisions": subdivisions }),
            },
        }),
    }
}

/// JSON text with two-space indentation, arrays of numbers on one line.
pub fn pretty(value: &Value) -> String {
    let mut out = String::new();
    write_value(&mut out, value, 0);
    out.push('\n');
    out
}

fn write_value(out: &mut String, value: &Value, depth: usize) {
    let pad = |d: usize| "  ".repeat(d);
    match value {
        Value::Array(items) if items.iter().all(|v| !v.is_array() && !v.is_object()) => {
            let parts: Vec<String> = items.iter().map(Value::to_string).collect();
            out.push_str(&format!("[{}]", parts.join(", ")));
        }
        Value::Array(items) => {
            out.push_str("[\n");
            for (i, v) in items.iter().enumerate() {
                out.push_str(&pad(depth + 1));
                write_value(out, v, depth + 1);
                out.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
            }
            out.push_str(&format!("{}]", pad(depth)));
        }
        Value::Object(map) if !map.is_empty() => {
            out.push_str("{\n");
            for (i, (k, v)) in map.iter().enumerate() {
                out.push_str(&format!("{}{}: ", pad(depth + 1), Value::from(k.as_str())));
                write_value(out, v, depth + 1);
                out.push_str(if i + 1 < map.len() { ",\n" } else { "\n" });
            }
            out.push_str(&format!("{}}}", pad(depth)));
        }
        v => out.push_str(&v.to_string()),
    }
}
