//! The backends that need no system library: the renderer's accelerator,
//! obvhs used plainly (its BVHs and its own triangle test), and the `bvh`
//! crate.

use glam::{DVec3, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::{builder::build_bvh2_from_tris, Bvh2};
use obvhs::cwbvh::{builder::build_cwbvh_from_tris, CwBvh};
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle as OTri;
use obvhs::BvhBuildParams;

use rayon::prelude::*;

use super::{Backend, Mesh};
use crate::accel::wide::{coherent, lane_mask, BuildParams, Hit32, Wide, PACKET};
use crate::accel::{Accel, Ray32, Ray64};
use crate::geometry::{Geometry, Triangle};

/// The renderer's wide BVH ([`Wide`]) over the mesh in f32, traced by its
/// batch entry points: packets for coherent runs of rays, streams for the
/// rest.
pub(crate) struct WideBvh {
    wide: Wide,
}

impl WideBvh {
    /// Builds the wide BVH over the mesh's triangles and their exact boxes.
    pub(crate) fn build(mesh: &Mesh) -> WideBvh {
        let tris: Vec<[Vec3; 3]> = (0..mesh.len()).map(|i| mesh.triangle(i)).collect();
        let boxes: Vec<Aabb> = tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(Vec3A::from);
                Aabb::new(a.min(b).min(c), a.max(b).max(c))
            })
            .collect();
        WideBvh {
            wide: Wide::build(&tris, &boxes, &BuildParams::default()),
        }
    }
}

impl Backend for WideBvh {
    fn closest(&self, rays: &[Ray32], t: &mut [f32]) {
        for (r, t) in rays.iter().zip(t) {
            *t = self.wide.closest(r).map_or(f32::INFINITY, |h| h.0);
        }
    }
    fn occluded(&self, rays: &[Ray32], hit: &mut [bool]) {
        for (r, h) in rays.iter().zip(hit) {
            *h = self.wide.occluded(r);
        }
    }
    fn closest_all(&self, rays: &[Ray32], t: &mut [f32]) {
        let mut hits = vec![Hit32::MISS; rays.len()];
        self.wide.closest_batch(rays, &mut hits);
        t.par_iter_mut().zip(&hits).for_each(|(t, h)| *t = h.t);
    }
    fn occluded_all(&self, rays: &[Ray32], hit: &mut [bool]) {
        self.wide.occluded_batch(rays, hit);
    }
}

/// The renderer's [`Accel`] queries: the conservative f32 traversal with
/// every candidate decided in f64, coherent runs of rays traced as packets
/// as the renderer's camera rays are.
pub(crate) struct Renderer {
    accel: Accel,
    geometry: Geometry,
}

impl Renderer {
    /// Builds the renderer's accelerator over `mesh` for rays from within
    /// `reach` of the origin, as a render would.
    pub(crate) fn build(mesh: &Mesh, reach: f32) -> Renderer {
        let geometry = geometry(mesh);
        Renderer {
            accel: Accel::build(&geometry, reach as f64),
            geometry,
        }
    }
}

fn ray64(r: &Ray32) -> Ray64 {
    Ray64::new(
        Vec3::from(r.origin).as_dvec3(),
        Vec3::from(r.dir).as_dvec3(),
    )
}

/// The mesh as renderer geometry (exact: f32 widens to f64).
pub(crate) fn geometry(mesh: &Mesh) -> Geometry {
    let triangles = (0..mesh.len())
        .map(|i| {
            let p = mesh.triangle(i).map(|v| v.as_dvec3());
            Triangle {
                p,
                n: [DVec3::ZERO; 3],
                material: 0,
            }
        })
        .collect();
    Geometry {
        triangles,
        spheres: vec![],
    }
}

impl Backend for Renderer {
    fn closest(&self, rays: &[Ray32], t: &mut [f32]) {
        let g = &self.geometry;
        for (group, t) in rays.chunks(PACKET).zip(t.chunks_mut(PACKET)) {
            let lanes: Vec<(Ray64, f64, f64)> = group
                .iter()
                .map(|r| (ray64(r), r.tmin as f64, r.tmax as f64))
                .collect();
            let mut hits = [None; PACKET];
            if coherent(group) {
                self.accel
                    .closest_packet(g, &lanes, &mut hits[..group.len()]);
            } else {
                for (h, (r, t0, t1)) in hits.iter_mut().zip(&lanes) {
                    *h = self.accel.closest(g, r, *t0, *t1);
                }
            }
            for (t, h) in t.iter_mut().zip(hits) {
                *t = h.map_or(f32::INFINITY, |h| h.t as f32);
            }
        }
    }
    fn occluded(&self, rays: &[Ray32], hit: &mut [bool]) {
        let g = &self.geometry;
        for (group, hit) in rays.chunks(PACKET).zip(hit.chunks_mut(PACKET)) {
            let queries: Vec<_> = group
                .iter()
                .map(|r| (ray64(r), r.tmin as f64, r.tmax as f64, None))
                .collect();
            let mask = if coherent(group) {
                self.accel.occluded_packet(g, &queries)
            } else {
                lane_mask(group.len(), |l| {
                    let (r, t0, t1, skip) = &queries[l];
                    self.accel.occluded(g, r, *t0, *t1, *skip)
                })
            };
            for (l, h) in hit.iter_mut().enumerate() {
                *h = mask & (1 << l) != 0;
            }
        }
    }
}

fn obvhs_tris(mesh: &Mesh) -> Vec<OTri> {
    (0..mesh.len())
        .map(|i| {
            let [v0, v1, v2] = mesh.triangle(i).map(Vec3A::from);
            OTri { v0, v1, v2 }
        })
        .collect()
}

fn obvhs_ray(r: &Ray32) -> Ray {
    Ray::new(r.origin.into(), r.dir.into(), r.tmin, r.tmax)
}

/// The traversal calls obvhs' CWBVH and BVH2 share (they have no common
/// trait in obvhs).
pub(crate) trait ObvhsTree: Send + Sync {
    /// Builds the tree over `tris` with obvhs' medium preset.
    fn build(tris: &[OTri]) -> Self;
    /// The primitive behind a leaf slot.
    fn primitive(&self, id: usize) -> usize;
    /// Closest hit.
    fn closest(&self, ray: Ray, hit: &mut RayHit, f: impl FnMut(&Ray, usize) -> f32) -> bool;
    /// True if the ray hits nothing.
    fn misses(&self, ray: Ray, f: impl FnMut(&Ray, usize) -> f32) -> bool;
}

/// Implements [`ObvhsTree`] for an obvhs tree type built by `$build`: the
/// two types have the same methods under the same names.
macro_rules! obvhs_tree {
    ($t:ty, $build:ident) => {
        impl ObvhsTree for $t {
            fn build(tris: &[OTri]) -> Self {
                $build(
                    tris,
                    BvhBuildParams::medium_build(),
                    &mut Default::default(),
                )
            }
            fn primitive(&self, id: usize) -> usize {
                self.primitive_indices[id] as usize
            }
            fn closest(
                &self,
                ray: Ray,
                hit: &mut RayHit,
                f: impl FnMut(&Ray, usize) -> f32,
            ) -> bool {
                self.ray_traverse(ray, hit, f)
            }
            fn misses(&self, ray: Ray, f: impl FnMut(&Ray, usize) -> f32) -> bool {
                self.ray_traverse_miss(ray, f)
            }
        }
    };
}

obvhs_tree!(CwBvh, build_cwbvh_from_tris);
obvhs_tree!(Bvh2, build_bvh2_from_tris);

/// An obvhs tree with obvhs' own triangle test: the plain use of the library.
pub(crate) struct Obvhs<T> {
    bvh: T,
    tris: Vec<OTri>,
}

/// obvhs' CWBVH.
pub(crate) type ObvhsCw = Obvhs<CwBvh>;
/// obvhs' binary BVH.
pub(crate) type ObvhsBvh2 = Obvhs<Bvh2>;

impl<T: ObvhsTree> Obvhs<T> {
    /// Builds with obvhs' medium preset.
    pub(crate) fn build(mesh: &Mesh) -> Self {
        let tris = obvhs_tris(mesh);
        Obvhs {
            bvh: T::build(&tris),
            tris,
        }
    }
    fn tri(&self, id: usize) -> &OTri {
        &self.tris[self.bvh.primitive(id)]
    }
}

impl<T: ObvhsTree> Backend for Obvhs<T> {
    fn closest(&self, rays: &[Ray32], t: &mut [f32]) {
        for (r, t) in rays.iter().zip(t) {
            let mut hit = RayHit::none();
            self.bvh.closest(obvhs_ray(r), &mut hit, |ray, id| {
                self.tri(id).intersect(ray)
            });
            *t = hit.t;
        }
    }
    fn occluded(&self, rays: &[Ray32], hit: &mut [bool]) {
        for (r, h) in rays.iter().zip(hit) {
            *h = !self
                .bvh
                .misses(obvhs_ray(r), |ray, id| self.tri(id).intersect(ray));
        }
    }
}

/// A triangle as the `bvh` crate wants it: bounded, with its node index.
struct CrateTri {
    v: [nalgebra::Point3<f32>; 3],
    node: usize,
}

impl bvh::aabb::Bounded<f32, 3> for CrateTri {
    fn aabb(&self) -> bvh::aabb::Aabb<f32, 3> {
        let mut b = bvh::aabb::Aabb::with_bounds(self.v[0], self.v[0]);
        b.grow_mut(&self.v[1]);
        b.grow_mut(&self.v[2]);
        b
    }
}

impl bvh::bounding_hierarchy::BHShape<f32, 3> for CrateTri {
    fn set_bh_node_index(&mut self, index: usize) {
        self.node = index;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

/// The `bvh` crate: its parallel SAH build, its nearest-first iterator,
/// and a two-sided Moller-Trumbore test (its own culls back faces).
pub(crate) struct BvhCrate {
    bvh: bvh::bvh::Bvh<f32, 3>,
    tris: Vec<CrateTri>,
}

impl BvhCrate {
    /// Builds on the current rayon pool.
    pub(crate) fn build(mesh: &Mesh) -> BvhCrate {
        let mut tris: Vec<CrateTri> = (0..mesh.len())
            .map(|i| CrateTri {
                v: mesh
                    .triangle(i)
                    .map(|p| nalgebra::Point3::new(p.x, p.y, p.z)),
                node: 0,
            })
            .collect();
        use bvh::bounding_hierarchy::BoundingHierarchy;
        let bvh = bvh::bvh::Bvh::build_par(&mut tris);
        BvhCrate { bvh, tris }
    }

    fn trace(&self, r: &Ray32, any: bool) -> f32 {
        use bvh::aabb::Bounded;
        let o = nalgebra::Point3::from(r.origin);
        let d = nalgebra::Vector3::from(r.dir);
        let ray = bvh::ray::Ray::new(o, d);
        let mut best = r.tmax;
        let mut found = f32::INFINITY;
        for tri in self.bvh.nearest_traverse_iterator(&ray, &self.tris) {
            // Candidates come nearest box first: past `best`, none is closer.
            match ray.intersection_slice_for_aabb(&tri.aabb()) {
                Some((entry, _)) if entry <= best => {}
                _ => continue,
            }
            let t = moller(&tri.v, r);
            if t >= r.tmin && t <= best {
                best = t;
                found = t;
                if any {
                    break;
                }
            }
        }
        found
    }
}

/// Two-sided Moller-Trumbore in f32: the distance, or infinity.
fn moller(v: &[nalgebra::Point3<f32>; 3], r: &Ray32) -> f32 {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let d = nalgebra::Vector3::from(r.dir);
    let p = d.cross(&e2);
    let det = e1.dot(&p);
    if det == 0.0 {
        return f32::INFINITY;
    }
    let inv = 1.0 / det;
    let s = nalgebra::Point3::from(r.origin) - v[0];
    let u = s.dot(&p) * inv;
    let q = s.cross(&e1);
    let w = d.dot(&q) * inv;
    if u < 0.0 || w < 0.0 || u + w > 1.0 {
        return f32::INFINITY;
    }
    e2.dot(&q) * inv
}

impl Backend for BvhCrate {
    fn closest(&self, rays: &[Ray32], t: &mut [f32]) {
        for (r, t) in rays.iter().zip(t) {
            *t = self.trace(r, false);
        }
    }
    fn occluded(&self, rays: &[Ray32], hit: &mut [bool]) {
        for (r, h) in rays.iter().zip(hit) {
            *h = self.trace(r, true).is_finite();
        }
    }
}
