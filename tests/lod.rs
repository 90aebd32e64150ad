//! Levels of detail for the report's mesh sweep (`report::lod`): counts,
//! closedness, vertices and normals taken from the original, materials,
//! determinism.

mod common;

use std::collections::{HashMap, HashSet};

use common::{directional, material, mesh, SceneText};
use phongref::report::lod::{self, default_ratios};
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
