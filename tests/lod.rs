//! Levels of detail for the report's mesh sweep (`report::lod`): counts,
//! closedness, vertices and normals taken from the original, materials,
//! determinism.

use crate::common;

use std::collections::{HashMap, HashSet};

use common::{directional, material, mesh, point, SceneText};
use phongref::report::lod::{self, default_ratios};
use phongref::report::{self, Config, Report};
use phongref::scene::{area_weighted_normals, Shape, TriMesh};

/// The mesh of an OBJ file (relative to `reference/`, or absolute), as
/// the scene loader reads it.
fn load(file: &str) -> TriMesh {
    let text = SceneText::new()
        .camera([0.0, 0.0, 4.0], [0.0; 3], 40.0, 8, 8)
        .light(directional([0.0, -1.0, -1.0]))
        .material(material("m"))
        .object(mesh(file))
        .build();
    let scene = common::scene(&text);
    match &scene.objects[0].shape {
        Shape::Mesh(m) => m.clone(),
        other => panic!("expected a mesh, got {other:?}"),
    }
}

/// Every undirected edge's number of triangles (by position, so that a
/// normal seam does not count as a border).
fn edge_uses(m: &TriMesh) -> HashMap<([u64; 3], [u64; 3]), usize> {
    let key = |i: u32| m.positions[i as usize].to_array().map(f64::to_bits);
    let mut uses = HashMap::new();
    for t in &m.indices {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (ka, kb) = (key(a), key(b));
            *uses.entry((ka.min(kb), ka.max(kb))).or_insert(0) += 1;
        }
    }
    uses
}

#[test]
fn default_ratios_halve_down_to_the_floor() {
    assert_eq!(default_ratios(2304, 500), vec![1.0, 0.5, 0.25]);
    assert_eq!(default_ratios(4000, 500), vec![1.0, 0.5, 0.25, 0.125]);
    assert_eq!(default_ratios(300, 500), vec![1.0]);
}

#[test]
fn torus_levels_shrink_stay_closed_and_keep_original_vertices() {
    let full = load("meshes/torus.obj");
    assert_eq!(full.len(), 2304);
    let ratios = [1.0, 0.5, 0.25, 0.125, 0.0625];
    let levels = lod::levels(&full, &ratios);
    assert_eq!(levels.len(), ratios.len());
    assert_eq!(
        levels[0].mesh.len(),
        full.len(),
        "ratio 1 is the mesh itself"
    );
    let original: HashSet<[u64; 3]> = full
        .positions
        .iter()
        .map(|p| p.to_array().map(f64::to_bits))
        .collect();
    let normal_of: HashMap<[u64; 3], [u64; 3]> = full
        .indices
        .iter()
        .zip(&full.normal_indices)
        .flat_map(|(p, n)| (0..3).map(move |c| (p[c], n[c])))
        .map(|(p, n)| {
            (
                full.positions[p as usize].to_array().map(f64::to_bits),
                full.normals[n as usize].to_array().map(f64::to_bits),
            )
        })
        .collect();
    for pair in levels.windows(2) {
        assert!(pair[1].mesh.len() < pair[0].mesh.len(), "levels shrink");
    }
    for level in &levels {
        let m = &level.mesh;
        let target = level.target as f64;
        assert!(
            (m.len() as f64 - target).abs() <= 0.1 * target && !level.stalled,
            "ratio {}: {} triangles for a target of {}",
            level.ratio,
            m.len(),
            level.target
        );
        let open = edge_uses(m).values().filter(|&&n| n != 2).count();
        assert_eq!(
            open, 0,
            "ratio {}: every edge has two triangles",
            level.ratio
        );
        for (p, n) in m.indices.iter().zip(&m.normal_indices) {
            for c in 0..3 {
                let pos = m.positions[p[c] as usize].to_array().map(f64::to_bits);
                let normal = m.normals[n[c] as usize].to_array().map(f64::to_bits);
                assert!(original.contains(&pos), "a vertex of the original");
                assert_eq!(normal_of[&pos], normal, "with its own normal");
            }
        }
    }
}

#[test]
fn levels_are_the_same_bits_every_time() {
    let full = load("meshes/torus.obj");
    let a = lod::levels(&full, &[0.5, 0.25]);
    let b = lod::levels(&full, &[0.25, 0.5]);
    let bits = |m: &TriMesh| {
        let p: Vec<u64> = m
            .positions
            .iter()
            .flat_map(|v| v.to_array().map(f64::to_bits))
            .collect();
        (p, m.indices.clone(), m.materials.clone())
    };
    assert_eq!(
        bits(&a[0].mesh),
        bits(&b[1].mesh),
        "the same level whatever the order asked"
    );
    assert_eq!(bits(&a[1].mesh), bits(&b[0].mesh));
}

/// The torus without its normals and in two materials (the first half of
/// its faces `red`, the rest `blue`).
fn plain_two_material_torus() -> (tempfile::TempDir, String) {
    let text = std::fs::read_to_string(common::reference_dir().join("meshes/torus.obj")).unwrap();
    let mut obj = String::from("mtllib two.mtl\n");
    let faces = text.lines().filter(|l| l.starts_with("f ")).count();
    let mut face = 0;
    for line in text.lines().filter(|l| !l.starts_with("vn ")) {
        if line.starts_with("f ") {
            if face == 0 || face == faces / 2 {
                obj += if face == 0 {
                    "usemtl red\n"
                } else {
                    "usemtl blue\n"
                };
            }
            face += 1;
            let plain: Vec<&str> = line
                .split_whitespace()
                .map(|v| v.split('/').next().unwrap())
                .collect();
            obj += &plain.join(" ");
        } else {
            obj += line;
        }
        obj += "\n";
    }
    let mtl = "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n";
    let dir = common::temp_folder(&[("two.obj", &obj), ("two.mtl", mtl)]);
    let path = dir.path().join("two.obj").to_string_lossy().into_owned();
    (dir, path)
}

#[test]
fn computed_normals_are_recomputed_and_material_seams_kept() {
    let (_dir, path) = plain_two_material_torus();
    let full = load(&path);
    assert_eq!(full.len(), 2304);
    let materials: HashSet<u32> = full.materials.iter().copied().collect();
    assert_eq!(materials.len(), 2, "a mesh of two materials");
    let seam = |m: &TriMesh| -> HashSet<[u64; 3]> {
        // Positions used by both materials.
        let of = |mat: u32| -> HashSet<[u64; 3]> {
            m.indices
                .iter()
                .zip(&m.materials)
                .filter(|(_, &k)| k == mat)
                .flat_map(|(t, _)| t.map(|i| m.positions[i as usize].to_array().map(f64::to_bits)))
                .collect()
        };
        let mut both = materials.iter().map(|&k| of(k));
        let first = both.next().unwrap();
        both.fold(first, |a, b| a.intersection(&b).copied().collect())
    };
    let full_seam = seam(&full);
    assert_eq!(full_seam.len(), 2 * 24, "two rings of 24 vertices");
    for level in lod::levels(&full, &[0.5, 0.25]) {
        let m = &level.mesh;
        assert!(m.len() < full.len());
        assert_eq!(m.materials.len(), m.len());
        assert_eq!(
            seam(m),
            full_seam,
            "ratio {}: the material seam stays",
            level.ratio
        );
        assert_eq!(m.normal_indices, m.indices);
        assert_eq!(m.normals, area_weighted_normals(&m.positions, &m.indices));
        let open = edge_uses(m).values().filter(|&&n| n != 2).count();
        assert_eq!(open, 0, "ratio {}: no crack at the seam", level.ratio);
    }
}

/// The shiny torus under a point and a directional light, 96 x 72.
fn torus_scene() -> phongref::scene::Scene {
    let text = SceneText::new()
        .camera([0.0, 2.2, 2.6], [0.0; 3], 40.0, 96, 72)
        .light(point([2.0, 3.0, 2.0]))
        .light(directional([-0.3, -1.0, -0.5]).color([0.4; 3]))
        .material(
            material("shiny")
                .kd([0.7, 0.3, 0.2])
                .ks([0.5; 3])
                .shininess(60.0),
        )
        .object(mesh("meshes/torus.obj").material("shiny"))
        .build();
    common::scene(&text)
}

/// A report with a token convergence sweep (the mesh levels do not
/// depend on it).
fn torus_report(ratios: Option<Vec<f64>>) -> Report {
    let config = Config {
        lod_ratios: ratios,
        spp_series: vec![1, 2],
        spp_reference: 4,
        light_series: vec![1, 2],
        light_reference: 4,
        convergence_pixels: 200,
        max_runs: 1,
        ..Config::new(false)
    };
    let tmp = tempfile::tempdir().unwrap();
    report::run(&torus_scene(), "torus", &config, tmp.path(), &|_| {}).expect("report runs")
}

fn rmse(r: &Report, renderer: &str, level: usize, vs_mesh: bool) -> f64 {
    let row = r.row(renderer, level).expect("row exists");
    if vs_mesh {
        row.vs_mesh.expect("vs mesh").rmse
    } else {
        row.vs_analytic.rmse
    }
}

/// The sweep over the torus's levels: real counts rising to the full mesh,
/// the full level what a report of the full mesh alone gives, Phong's
/// error against the full mesh falling as levels get finer, and Phong
/// against the ray cast of each level's own mesh at f32 rounding.
#[test]
fn report_sweeps_mesh_levels() {
    let r = torus_report(None);
    let lod = r.lod.as_ref().expect("a scene with a mesh has mesh levels");
    assert_eq!(lod.ratios, vec![0.25, 0.5, 1.0]);
    let counts: Vec<u64> = r.levels.iter().map(|l| l.mesh_triangles).collect();
    assert_eq!(counts.len(), 3);
    assert_eq!(*counts.last().unwrap(), 2304);
    assert!(
        counts.windows(2).all(|w| w[0] < w[1]),
        "counts rise: {counts:?}"
    );
    assert_eq!(
        lod.meshes,
        vec![(0, counts.iter().map(|&c| c as usize).collect())]
    );
    let full = r.levels.len() - 1;
    // The full mesh's ray cast is the reference itself.
    assert_eq!(rmse(&r, "raycast_mesh", full, false), 0.0);
    let phong: Vec<f64> = (0..r.levels.len())
        .map(|l| rmse(&r, "phong", l, false))
        .collect();
    assert!(
        phong.windows(2).all(|w| w[1] <= w[0]),
        "phong error falls: {phong:?}"
    );
    assert!(
        phong[0] > 1e-3,
        "a quarter of the torus is visibly coarser: {phong:?}"
    );
    for level in 0..r.levels.len() {
        let own = rmse(&r, "phong", level, true);
        assert!(own < 5e-7, "level {level}: phong vs its own mesh {own}");
    }
    let alone = torus_report(Some(vec![1.0]));
    assert_eq!(alone.levels.len(), 1);
    for renderer in ["flat", "gouraud", "phong", "raycast_mesh"] {
        let (a, b) = (
            alone.row(renderer, 0).unwrap(),
            r.row(renderer, full).unwrap(),
        );
        assert_eq!(a.vs_analytic.rmse, b.vs_analytic.rmse, "{renderer}");
        assert_eq!(a.vs_analytic.max_abs, b.vs_analytic.max_abs, "{renderer}");
        assert_eq!(a.triangles, b.triangles);
    }
}

#[test]
fn bad_ratios_are_refused() {
    let config = Config {
        lod_ratios: Some(vec![0.5, 1.5]),
        ..Config::new(true)
    };
    let tmp = tempfile::tempdir().unwrap();
    let err = report::run(&torus_scene(), "torus", &config, tmp.path(), &|_| {}).unwrap_err();
    assert!(err.to_string().contains("(0, 1]"), "{err}");
}

#[test]
fn cli_takes_lod_ratios_and_refuses_bad_ones() {
    let torus = common::reference_dir().join("meshes/torus.obj");
    let text = SceneText::new()
        .camera([0.0, 2.2, 2.6], [0.0; 3], 40.0, 32, 24)
        .light(point([2.0, 3.0, 2.0]))
        .object(mesh(torus.to_str().unwrap()))
        .build();
    let dir = common::temp_folder(&[("torus.toml", &text)]);
    let scene = dir.path().join("torus.toml");
    let out = dir.path().join("report");
    let run = |ratios: &str| {
        common::phongref(&[
            "report",
            scene.to_str().unwrap(),
            "--quick",
            "--lod-ratios",
            ratios,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let bad = run("0,0.5");
    assert_eq!(bad.status.code(), Some(2), "{}", common::stderr(&bad));
    assert!(common::stderr(&bad).contains("(0, 1]"));
    assert!(!out.join("report.json").exists(), "nothing written");
    let good = run("0.5,1");
    common::assert_success(&good);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let levels = json["levels"].as_array().unwrap();
    let counts: Vec<u64> = levels
        .iter()
        .map(|l| l["mesh_triangles"].as_u64().unwrap())
        .collect();
    assert_eq!(counts.len(), 2);
    assert_eq!(counts[1], 2304);
    assert!((1100..=1250).contains(&counts[0]), "{counts:?}");
    assert!(json["lod"]["simplifier"]
        .as_str()
        .unwrap()
        .contains("meshoptimizer"));
}
