//! The meshes the benchmark traces: an OBJ file's triangles in single
//! precision, and the procedural meshes of the tests and benches.
//!
//! Promise: a [`Mesh`] has at least one triangle when loaded from a file,
//! and every index is a vertex of it; the procedural meshes are the same
//! on every run.

use std::path::Path;

use glam::Vec3;

use super::Lcg;
use crate::error::Result;

/// A triangle mesh in single precision, as the benchmark traces it.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Three vertex indices per triangle.
    pub indices: Vec<[u32; 3]>,
}

impl Mesh {
    /// Loads an OBJ through the scene loader's checks (`scene::load_mesh`:
    /// what `render` refuses in a mesh, this refuses too), its polygons fan-triangulated and its objects merged,
    /// rounded to f32.
    pub fn load_obj(path: &Path) -> Result<Mesh> {
        Ok(Mesh::from_trimesh(&crate::scene::load_mesh(path)?))
    }

    /// Builds a mesh from a renderer triangle mesh (rounded to f32).
    pub(crate) fn from_trimesh(m: &crate::scene::TriMesh) -> Mesh {
        Mesh {
            positions: m.positions.iter().map(|p| p.as_vec3().to_array()).collect(),
            indices: m.indices.clone(),
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// True if there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// The three corners of triangle `i`.
    pub(crate) fn triangle(&self, i: usize) -> [Vec3; 3] {
        self.indices[i].map(|k| Vec3::from(self.positions[k as usize]))
    }

    /// The bounding box of the referenced vertices.
    pub(crate) fn bounds(&self) -> (Vec3, Vec3) {
        self.indices
            .iter()
            .flatten()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &k| {
                let p = Vec3::from(self.positions[k as usize]);
                (lo.min(p), hi.max(p))
            })
    }
}

/// A closed unit icosphere of `20 * 4^levels` triangles (shared vertices):
/// the procedural mesh of the tests and benches.
pub fn icosphere(levels: u32) -> Mesh {
    let m = crate::scene::shapes::sphere(
        glam::DVec3::ZERO,
        1.0,
        crate::scene::Tessellation::Ico {
            subdivisions: levels,
        },
    );
    Mesh::from_trimesh(&m)
}

/// An `n` x `n` grid of quads (two triangles each) over [-1, 1]^2 in the
/// xz plane, heights jittered by a fixed LCG: a terrain-like open mesh.
pub fn noisy_grid(n: u32) -> Mesh {
    let mut g = Lcg(12345);
    let mut positions = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            let x = 2.0 * i as f32 / n as f32 - 1.0;
            let z = 2.0 * j as f32 / n as f32 - 1.0;
            let y = 0.2 * (3.0 * x).sin() * (2.0 * z).cos() + 0.02 * g.next_f32();
            positions.push([x, y, z]);
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut indices = Vec::with_capacity(2 * (n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            indices.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            indices.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    Mesh { positions, indices }
}
