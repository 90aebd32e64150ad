//! Levels of detail of a triangle mesh, for the report's sweep of OBJ
//! meshes: meshoptimizer's attribute-aware edge-collapse simplifier, one
//! level from the one before.
//!
//! Promises:
//! - every level's vertices are vertices of the original mesh, with their
//!   own f64 positions and normals (the simplifier only chooses which to
//!   keep; it sees f32 copies of the positions to decide);
//! - a mesh whose normals are the contract's computed ones (no `vn` in the
//!   OBJ: area-weighted vertex normals) is simplified by its positions
//!   alone and gets its normals recomputed on each level by the same rule;
//!   normals given in the file are kept and weigh in the simplifier's
//!   error;
//! - material boundaries stay where they are: each material's triangles
//!   are simplified on their own with their border locked, so no crack
//!   opens between them;
//! - the same mesh gives the same levels, bit for bit, on every run and
//!   thread count (the simplifier is sequential and deterministic).

use std::collections::HashMap;

use glam::DVec3;
use meshopt::{SimplifyOptions, SimplifyVertex};

use crate::scene::{area_weighted_normals, TriMesh};

/// The simplifier, for the report's record of how levels were made.
pub const SIMPLIFIER: &str = "meshoptimizer 1.3 (meshopt crate 0.7), simplifyWithAttributes \
     (normals weighted 1.0) for meshes with normals, simplify (positions alone) for meshes \
     whose normals are computed; LockBorder per material (Sparse when several); no error limit";

/// Default smallest level, in triangles per mesh.
pub const DEFAULT_FLOOR: usize = 500;

/// How much of its target a level may miss before it counts as stalled.
const STALL_MARGIN: f64 = 1.1;

/// One level of detail of a mesh.
#[derive(Clone, Debug)]
pub struct Level {
    /// The fraction of the full mesh's triangles asked for.
    pub ratio: f64,
    /// The triangle count asked for.
    pub target: usize,
    /// The simplified mesh.
    pub mesh: TriMesh,
    /// True when the simplifier stopped well short of `target` (more than
    /// 10 % over it): it could not collapse further without breaking the
    /// mesh's topology or a locked border.
    pub stalled: bool,
}

/// The default ratios: 1, 1/2, 1/4, ... while the level keeps at least
/// `floor` triangles (the full mesh alone when it has fewer).
pub fn default_ratios(triangles: usize, floor: usize) -> Vec<f64> {
    let mut ratios = vec![1.0];
    let mut r = 0.5;
    while (triangles as f64 * r).round() as usize >= floor.max(1) {
        ratios.push(r);
        r *= 0.5;
    }
    ratios
}

/// The levels of `mesh` at `ratios` (fractions of its triangle count, in
/// any order; 1 is the mesh itself), each simplified from the previous,
/// finer one. Returned in the order of `ratios`.
pub fn levels(mesh: &TriMesh, ratios: &[f64]) -> Vec<Level> {
    let computed_normals = has_computed_normals(mesh);
    let mut order: Vec<usize> = (0..ratios.len()).collect();
    order.sort_by(|&a, &b| ratios[b].total_cmp(&ratios[a]));
    let mut out: Vec<Option<Level>> = vec![None; ratios.len()];
    let mut current = mesh.clone();
    for k in order {
        let target = (mesh.len() as f64 * ratios[k].clamp(0.0, 1.0)).round() as usize;
        if target < current.len() {
            current = simplify(&current, target, computed_normals);
        }
        out[k] = Some(Level {
            ratio: ratios[k],
            target,
            stalled: current.len() as f64 > target as f64 * STALL_MARGIN,
            mesh: current.clone(),
        });
    }
    out.into_iter().flatten().collect()
}

/// True when the mesh's normals are the contract's area-weighted vertex
/// normals (what the loader computes for an OBJ without `vn`).
fn has_computed_normals(mesh: &TriMesh) -> bool {
    mesh.normal_indices == mesh.indices
        && mesh.normals == area_weighted_normals(&mesh.positions, &mesh.indices)
}

/// `mesh` reduced to about `target` triangles.
fn simplify(mesh: &TriMesh, target: usize, computed_normals: bool) -> TriMesh {
    let welded = Welded::of(mesh);
    let mut groups: Vec<u32> = mesh.materials.clone();
    groups.sort_unstable();
    groups.dedup();
    let mut indices: Vec<[u32; 3]> = Vec::with_capacity(target);
    let mut materials: Vec<u32> = Vec::with_capacity(target);
    for &material in &groups {
        let group: Vec<u32> = welded
            .triangles
            .iter()
            .zip(&mesh.materials)
            .filter(|(_, &m)| m == material)
            .flat_map(|(t, _)| *t)
            .collect();
        // Each material gives up the same share of its triangles.
        let share = (group.len() / 3) as f64 * target as f64 / mesh.len() as f64;
        let kept = welded.simplify(
            &group,
            share.round() as usize,
            groups.len() > 1,
            computed_normals,
        );
        materials.extend(std::iter::repeat_n(material, kept.len() / 3));
        indices.extend(kept.chunks_exact(3).map(|t| [t[0], t[1], t[2]]));
    }
    welded.mesh(indices, materials, computed_normals)
}

/// A mesh with one index per (position, normal) pair: the form the
/// simplifier works on.
struct Welded {
    positions: Vec<DVec3>,
    normals: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    /// The simplifier's copies: f32 positions, unit f32 normals.
    positions32: Vec<[f32; 3]>,
    normals32: Vec<f32>,
}

impl Welded {
    fn of(mesh: &TriMesh) -> Welded {
        if mesh.normal_indices == mesh.indices && mesh.normals.len() == mesh.positions.len() {
            // One normal per position already (computed normals, say).
            return Welded::new(
                mesh.positions.clone(),
                mesh.normals.clone(),
                mesh.indices.clone(),
            );
        }
        let mut index: HashMap<(u32, u32), u32> = HashMap::new();
        let (mut positions, mut normals) = (Vec::new(), Vec::new());
        let triangles = mesh
            .indices
            .iter()
            .zip(&mesh.normal_indices)
            .map(|(p, n)| {
                std::array::from_fn(|c| {
                    *index.entry((p[c], n[c])).or_insert_with(|| {
                        positions.push(mesh.positions[p[c] as usize]);
                        normals.push(mesh.normals[n[c] as usize]);
                        positions.len() as u32 - 1
                    })
                })
            })
            .collect();
        Welded::new(positions, normals, triangles)
    }

    fn new(positions: Vec<DVec3>, normals: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Welded {
        let positions32 = positions.iter().map(|p| p.as_vec3().to_array()).collect();
        let normals32 = normals
            .iter()
            .flat_map(|n| n.normalize_or_zero().as_vec3().to_array())
            .collect();
        Welded {
            positions,
            normals,
            triangles,
            positions32,
            normals32,
        }
    }

    /// The triangles of `group` (flat indices) reduced to about `target`.
    /// `sparse`: the group is a part of the mesh (one material of
    /// several), which the simplifier then handles in time proportional
    /// to the part.
    fn simplify(&self, group: &[u32], target: usize, sparse: bool, computed: bool) -> Vec<u32> {
        let positions = &self.positions32;
        let mut options = SimplifyOptions::LockBorder;
        if sparse {
            options |= SimplifyOptions::Sparse;
        }
        if computed {
            // Normals that follow the geometry carry no information of
            // their own: positions alone decide (and faster).
            return meshopt::simplify_decoder(
                group,
                positions,
                3 * target,
                f32::MAX,
                options,
                None,
            );
        }
        let free = vec![SimplifyVertex::None; positions.len()];
        meshopt::simplify_with_attributes_and_locks_decoder(
            group,
            positions,
            &self.normals32,
            &[1.0; 3],
            3 * std::mem::size_of::<f32>(),
            &free,
            3 * target,
            f32::MAX,
            options,
            None,
        )
    }

    /// The kept triangles as a compact mesh in first-use order.
    fn mesh(&self, triangles: Vec<[u32; 3]>, materials: Vec<u32>, computed: bool) -> TriMesh {
        let mut remap: HashMap<u32, u32> = HashMap::new();
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        let indices: Vec<[u32; 3]> = triangles
            .iter()
            .map(|t| {
                t.map(|v| {
                    *remap.entry(v).or_insert_with(|| {
                        positions.push(self.positions[v as usize]);
                        normals.push(self.normals[v as usize]);
                        positions.len() as u32 - 1
                    })
                })
            })
            .collect();
        if computed {
            normals = area_weighted_normals(&positions, &indices);
        }
        TriMesh {
            positions,
            normals,
            normal_indices: indices.clone(),
            indices,
            materials,
        }
    }
}
