//! The world-space geometry of a scene: triangles and analytic spheres,
//! transforms applied, materials resolved.

use glam::DVec3;

use crate::scene::{shapes, Object, Scene, Shape, TriMesh};

/// A world-space triangle with its shading normals (not normalised).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// Vertices, counter-clockwise seen from the front.
    pub p: [DVec3; 3],
    /// Vertex normals, interpolated barycentrically and normalised at the
    /// shading point; for `smooth = false` all three are the face normal.
    pub n: [DVec3; 3],
    /// Index into `Scene::materials`.
    pub material: u32,
}

impl Triangle {
    /// `(p1 - p0) x (p2 - p0)`: the front-facing geometric normal, with
    /// length twice the area.
    pub fn cross(&self) -> DVec3 {
        (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0])
    }
}

/// A world-space analytic sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: DVec3,
    /// Radius (> 0).
    pub radius: f64,
    /// Index into `Scene::materials`.
    pub material: u32,
}

/// Everything a ray can hit.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// All triangles: meshes, planes and (when tessellated) spheres.
    pub triangles: Vec<Triangle>,
    /// Analytic spheres (empty when tessellated).
    pub spheres: Vec<Sphere>,
}

impl Geometry {
    /// World geometry of `scene`. With `tessellate_spheres`, analytic spheres
    /// become the triangles of their `tessellation`, exactly the mesh the
    /// rasterizer draws.
    pub fn build(scene: &Scene, tessellate_spheres: bool) -> Geometry {
        let mut g = Geometry::default();
        for object in &scene.objects {
            match &object.shape {
                Shape::Mesh(mesh) => g.add_mesh(scene, object, mesh),
                Shape::Plane {
                    center,
                    normal,
                    size,
                } => g.add_mesh(scene, object, &shapes::plane(*center, *normal, *size)),
                Shape::Sphere {
                    center,
                    radius,
                    tessellation,
                } => {
                    if tessellate_spheres {
                        g.add_mesh(
                            scene,
                            object,
                            &shapes::sphere(*center, *radius, *tessellation),
                        );
                    } else {
                        let t = &object.transform;
                        g.spheres.push(Sphere {
                            center: t.point(*center),
                            radius: radius * t.linear.x_axis.length(),
                            material: object.material.unwrap_or(scene.default_material()),
                        });
                    }
                }
            }
        }
        g
    }

    fn add_mesh(&mut self, scene: &Scene, object: &Object, mesh: &TriMesh) {
        let t = &object.transform;
        let positions: Vec<DVec3> = mesh.positions.iter().map(|&p| t.point(p)).collect();
        let normals: Vec<DVec3> = mesh.normals.iter().map(|&n| t.normal(n)).collect();
        self.triangles.reserve(mesh.len());
        for (k, tri) in mesh.indices.iter().enumerate() {
            let p = tri.map(|i| positions[i as usize]);
            let n = if object.smooth {
                mesh.normal_indices[k].map(|i| normals[i as usize])
            } else {
                [(p[1] - p[0]).cross(p[2] - p[0]); 3]
            };
            let material = object.material.unwrap_or(match mesh.materials[k] {
                crate::scene::NO_MATERIAL => scene.default_material(),
                m => m,
            });
            self.triangles.push(Triangle { p, n, material });
        }
    }

    /// Number of primitives (triangles + spheres).
    pub fn len(&self) -> usize {
        self.triangles.len() + self.spheres.len()
    }

    /// True if there is nothing to hit.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
