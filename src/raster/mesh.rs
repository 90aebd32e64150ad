//! The rasterizer's input: the world triangles of a [`Geometry`] as an
//! indexed mesh, so that a vertex shared by several triangles is transformed
//! and (in `gouraud` mode) lit once per frame, as a GL vertex buffer would be.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use glam::DVec3;

use crate::geometry::Geometry;

/// One distinct vertex: everything a corner's shading depends on.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Vertex {
    /// World position.
    pub p: DVec3,
    /// The corner's shading normal as the geometry gives it (not unit): the
    /// `phong` mode interpolates these raw normals, as the ray caster does.
    pub n: DVec3,
    /// The unit normal the `gouraud` mode lights the vertex with.
    pub n_unit: DVec3,
    /// Index into `Scene::materials`.
    pub material: u32,
}

/// Distinct vertices and the triangles over them, in the geometry's order.
#[derive(Clone, Debug, Default)]
pub(crate) struct IndexedMesh {
    /// The distinct vertices.
    pub vertices: Vec<Vertex>,
    /// Their positions again, densely: all the vertex transform reads.
    pub positions: Vec<DVec3>,
    /// Vertex indices per triangle, in the geometry's corner order.
    pub tris: Vec<[u32; 3]>,
    /// Material per triangle.
    pub materials: Vec<u32>,
}

/// Identity of a corner: the bits of its position, normal and material, and
/// for a corner whose normal has no direction the triangle it belongs to
/// (its `gouraud` normal then comes from that triangle).
type Key = [u64; 8];

impl IndexedMesh {
    /// Merges the corners of `geometry.triangles` that are bit-identical;
    /// analytic spheres are not drawn (build the geometry tessellated).
    pub fn build(geometry: &Geometry) -> IndexedMesh {
        let n = geometry.triangles.len();
        let mut map: HashMap<Key, u32, BuildHasherDefault<FxHasher>> =
            HashMap::with_capacity_and_hasher(n / 2 + 16, Default::default());
        let mut mesh = IndexedMesh {
            vertices: Vec::with_capacity(n / 2 + 16),
            positions: Vec::new(),
            tris: Vec::with_capacity(n),
            materials: Vec::with_capacity(n),
        };
        for (t, tri) in geometry.triangles.iter().enumerate() {
            let face = tri.cross().try_normalize().unwrap_or(DVec3::ZERO);
            let corners = std::array::from_fn(|k| {
                let unit = tri.n[k].try_normalize();
                let owner = if unit.is_some() { 0 } else { t as u64 + 1 };
                let (p, nn) = (tri.p[k], tri.n[k]);
                let key = [
                    p.x.to_bits(),
                    p.y.to_bits(),
                    p.z.to_bits(),
                    nn.x.to_bits(),
                    nn.y.to_bits(),
                    nn.z.to_bits(),
                    tri.material as u64,
                    owner,
                ];
                *map.entry(key).or_insert_with(|| {
                    mesh.vertices.push(Vertex {
                        p,
                        n: nn,
                        // A normal without direction lights the vertex with
                        // the face normal of its (only) triangle.
                        n_unit: unit.unwrap_or(face),
                        material: tri.material,
                    });
                    (mesh.vertices.len() - 1) as u32
                })
            });
            mesh.tris.push(corners);
            mesh.materials.push(tri.material);
        }
        mesh.positions = mesh.vertices.iter().map(|v| v.p).collect();
        mesh
    }

    /// The three vertices of triangle `t`.
    pub fn corners(&self, t: usize) -> [&Vertex; 3] {
        self.tris[t].map(|i| &self.vertices[i as usize])
    }
}

/// The multiply-rotate hash of rustc (FxHash): the keys are float bits, no
/// adversary chooses them, and SipHash would dominate building a large mesh.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher {
    hash: u64,
}

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.hash = (self.hash.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn finish(&self) -> u64 {
        self.hash
    }
}
