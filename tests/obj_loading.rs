//! OBJ/MTL loading: fan triangulation, MTL materials, faces without a
//! material, given and computed normals, transforms.

use crate::common;

use common::{material, mesh, plane, sphere, SceneText, Table};

use approx::assert_abs_diff_eq;
use glam::DVec3;
use phongref::geometry::Geometry;
use phongref::scene::{Scene, Shape};

fn scene_with(dir: &std::path::Path, object: Table) -> Scene {
    let src = SceneText::new()
        .camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0, 32, 32)
        .material(material("override").kd([0.1, 0.2, 0.3]))
        .object(object)
        .build();
    Scene::from_source(&dir.join("s.toml"), &src).unwrap()
}

#[test]
fn mtl_materials_and_default_for_faces_before_usemtl() {
    let scene = scene_with(&common::reference_dir(), mesh("meshes/two_tone.obj"));
    let g = Geometry::build(&scene, false);
    assert_eq!(g.triangles.len(), 12, "6 quads fan-triangulated");
    let name = |t: &phongref::geometry::Triangle| scene.material_names[t.material as usize].clone();
    let names: Vec<String> = g.triangles.iter().map(name).collect();
    assert_eq!(names.iter().filter(|n| *n == "red").count(), 4);
    assert_eq!(names.iter().filter(|n| *n == "blue").count(), 4);
    assert_eq!(names.iter().filter(|n| n.contains("default")).count(), 4);
    let red = &scene.materials[scene
        .material_names
        .iter()
        .position(|n| n == "red")
        .unwrap()];
    assert_eq!(red.ka.to_f64(), [0.2, 0.0, 0.0]);
    assert_eq!(red.kd.to_f64(), [0.8, 0.1, 0.1]);
    assert_eq!(red.ks.to_f64(), [0.5, 0.5, 0.5]);
    assert_eq!(red.shininess, 50.0);
    assert_eq!(red.emission.to_f64(), [0.0; 3], "missing Ke is 0");
    let blue = &scene.materials[scene
        .material_names
        .iter()
        .position(|n| n == "blue")
        .unwrap()];
    assert_eq!(blue.ks.to_f64(), [0.0; 3], "missing Ks is 0");
    assert_eq!(blue.shininess, 0.0, "missing Ns is 0");
    assert_eq!(blue.emission.to_f64(), [0.0, 0.0, 0.1]);
    let default = &scene.materials[scene.default_material() as usize];
    assert_eq!(default.ka.to_f64(), [0.2; 3]);
    assert_eq!(default.kd.to_f64(), [0.8; 3]);
}

#[test]
fn object_material_overrides_the_mtl() {
    let scene = scene_with(
        &common::reference_dir(),
        mesh("meshes/two_tone.obj").material("override"),
    );
    let g = Geometry::build(&scene, false);
    assert!(g
        .triangles
        .iter()
        .all(|t| scene.material_names[t.material as usize] == "override"));
}

#[test]
fn given_vn_are_used_and_missing_ones_computed_area_weighted() {
    // Two triangles sharing an edge; areas 1/2 and 1 (second one scaled).
    let base = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 2\n";
    let dir = common::temp_folder(&[
        (
            "given.obj",
            &format!("{base}vn 0 0 3\nf 1//1 2//1 3//1\nf 1//1 4//1 2//1\n"),
        ),
        (
            "partial.obj",
            &format!("{base}vn 0 0 3\nf 1//1 2//1 3//1\nf 1 4 2\n"),
        ),
    ]);
    let g = Geometry::build(&scene_with(dir.path(), mesh("given.obj")), false);
    assert_eq!(
        g.triangles[1].n,
        [DVec3::new(0.0, 0.0, 3.0); 3],
        "vn used as given, not normalised"
    );
    // One corner lacks vn: the whole mesh uses computed normals.
    let g = Geometry::build(&scene_with(dir.path(), mesh("partial.obj")), false);
    let t0 = (DVec3::X).cross(DVec3::Y); // (v1-v0)x(v2-v0) of face 1 = (0,0,1)
    let t1 = (DVec3::new(0.0, 0.0, 2.0)).cross(DVec3::X); // face 2 = (0,2,0)
    assert_eq!(
        g.triangles[0].n[0],
        t0 + t1,
        "vertex 1 is shared: sum, unnormalised"
    );
    assert_eq!(g.triangles[0].n[2], t0, "vertex 3 only in face 1");
    assert_eq!(g.triangles[1].n[1], t1, "vertex 4 only in face 2");
}

#[test]
fn transform_is_t_plus_rz_ry_rx_s_with_inverse_transpose_normals() {
    let dir = common::temp_folder(&[(
        "t.obj",
        "v 1 0 0\nv 0 1 0\nv 0 0 1\nvn 1 1 0\nf 1//1 2//1 3//1\n",
    )]);
    let scene = scene_with(
        dir.path(),
        mesh("t.obj")
            .translate([1.0, 2.0, 3.0])
            .rotate([90.0, 90.0, 0.0])
            .set("scale", [2.0, 1.0, 1.0]),
    );
    let g = Geometry::build(&scene, false);
    // By hand: S (x2 on x), then Rx 90 (y -> z, z -> -y), then Ry 90 (z -> x, x -> -z), then T.
    let f = |p: DVec3| {
        let s = DVec3::new(2.0 * p.x, p.y, p.z);
        let rx = DVec3::new(s.x, -s.z, s.y);
        let ry = DVec3::new(rx.z, rx.y, -rx.x);
        ry + DVec3::new(1.0, 2.0, 3.0)
    };
    let expect = [f(DVec3::X), f(DVec3::Y), f(DVec3::Z)];
    for (got, want) in g.triangles[0].p.iter().zip(expect) {
        assert_abs_diff_eq!(*got, want, epsilon = 1e-12);
    }
    // Normal: R S^-1 n, i.e. (0.5, 1, 0) rotated the same way.
    let n = g.triangles[0].n[0];
    let m = DVec3::new(0.5, 1.0, 0.0);
    let rx = DVec3::new(m.x, -m.z, m.y);
    let ry = DVec3::new(rx.z, rx.y, -rx.x);
    assert_abs_diff_eq!(n, ry, epsilon = 1e-12);
    // The normal stays perpendicular to transformed tangents.
    let e = g.triangles[0].p[1] - g.triangles[0].p[0];
    let tangent_before = DVec3::Y - DVec3::X; // perpendicular to (1,1,0)
    assert_abs_diff_eq!(
        tangent_before.dot(DVec3::new(1.0, 1.0, 0.0)),
        0.0,
        epsilon = 1e-12
    );
    assert_abs_diff_eq!(e.dot(n), 0.0, epsilon = 1e-12);
}

#[test]
fn analytic_shapes_are_resolved_with_the_transform() {
    let scene = scene_with(
        &common::reference_dir(),
        sphere()
            .center([1.0, 0.0, 0.0])
            .radius(0.5)
            .scale(2.0)
            .translate([0.0, 1.0, 0.0]),
    );
    assert!(matches!(scene.objects[0].shape, Shape::Sphere { .. }));
    let g = Geometry::build(&scene, false);
    assert_eq!(g.spheres[0].center, DVec3::new(2.0, 1.0, 0.0));
    assert_eq!(g.spheres[0].radius, 1.0);
    // The plane frame and its two triangles, CCW from the front.
    let scene = scene_with(
        &common::reference_dir(),
        plane().normal([0.0, 0.0, 1.0]).size([2.0, 4.0]),
    );
    let g = Geometry::build(&scene, false);
    let t = &g.triangles;
    assert_eq!(t.len(), 2);
    assert_eq!(
        t[0].p,
        [
            DVec3::new(-1.0, -2.0, 0.0),
            DVec3::new(1.0, -2.0, 0.0),
            DVec3::new(1.0, 2.0, 0.0)
        ]
    );
    assert_eq!(t[1].p[2], DVec3::new(-1.0, 2.0, 0.0));
    assert!(t[0].cross().dot(DVec3::Z) > 0.0);
}
