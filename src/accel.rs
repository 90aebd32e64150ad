//! The accelerator: a wide BVH over the triangles (`wide`) and an obvhs
//! CWBVH over analytic spheres, with closest-hit and any-hit queries whose
//! answers are decided by primitive tests in `f64`.
//!
//! Promise: [`Accel`]'s answers are those of an all-f64 traversal, whatever
//! the CPU, the thread count, or whether a ray is traced alone or in a
//! packet: single and packet queries share their acceptance rules
//! (`take_nearer`, `triangle_blocks`, `sphere_blocks`).
//!
//! Traversal is single precision; boxes are padded so that the f32
//! rounding of a ray cannot cull a primitive the f64 ray hits, and the f32
//! triangle test is made conservative for the same reason. Triangles use
//! the watertight test of Woop, Benthin and Wald (JCGT 2013), so a ray
//! through a shared edge or vertex of a closed mesh always hits one of its
//! triangles; spheres use the numerically careful quadratic of Haines et al.
//! (Ray Tracing Gems, ch. 7).

use glam::{DVec3, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::cwbvh::{builder::build_cwbvh, CwBvh};
use obvhs::BvhBuildParams;

pub(crate) mod wide;

#[cfg(test)]
mod tests;

pub use wide::Ray32;
use wide::{BuildParams, Prep, Wide, PACKET};

use crate::geometry::{Geometry, Sphere, Triangle};

/// A primitive of the geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    /// Index into `Geometry::triangles`.
    Triangle(u32),
    /// Index into `Geometry::spheres`.
    Sphere(u32),
}

/// The closest intersection along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter (distance, for a unit direction).
    pub t: f64,
    /// What was hit.
    pub prim: Prim,
    /// Barycentric weights of the triangle's vertices (zero for spheres).
    pub bary: [f64; 3],
}

/// A ray in f64 with its watertight-test setup.
#[derive(Clone, Copy, Debug)]
pub struct Ray64 {
    /// Origin.
    pub origin: DVec3,
    /// Direction (unit for primary and shadow rays).
    pub dir: DVec3,
    kx: usize,
    ky: usize,
    kz: usize,
    shear: DVec3,
}

impl Ray64 {
    /// Prepares the ray (the permutation and shear of Woop et al.).
    pub fn new(origin: DVec3, dir: DVec3) -> Self {
        let a = dir.abs();
        let kz = if a.x > a.y && a.x > a.z {
            0
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let shear = DVec3::new(dir[kx] / dir[kz], dir[ky] / dir[kz], 1.0 / dir[kz]);
        Ray64 {
            origin,
            dir,
            kx,
            ky,
            kz,
            shear,
        }
    }

    /// Watertight ray/triangle test: `(t, barycentrics)` for `t` in
    /// (`t_min`, `t_max`). Degenerate triangles never hit.
    ///
    /// The algorithm of the f32 kernels' test (`wide/watertight.rs`), in
    /// f64, but not that function: sharing it would change answers (this
    /// test rounds the shear unfused and divides before its range test;
    /// that file says more).
    pub fn triangle(&self, tri: &[DVec3; 3], t_min: f64, t_max: f64) -> Option<(f64, [f64; 3])> {
        let s = self.shear;
        let rel = tri.map(|p| p - self.origin);
        let xy = rel.map(|p| (p[self.kx] - s.x * p[self.kz], p[self.ky] - s.y * p[self.kz]));
        let [(ax, ay), (bx, by), (cx, cy)] = xy;
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let z = rel.map(|p| s.z * p[self.kz]);
        let t = (u * z[0] + v * z[1] + w * z[2]) / det;
        if !(t > t_min && t < t_max) {
            return None;
        }
        Some((t, [u / det, v / det, w / det]))
    }

    /// Ray/sphere test for a unit direction: the nearest `t` in
    /// (`t_min`, `t_max`).
    pub fn sphere(&self, sphere: &Sphere, t_min: f64, t_max: f64) -> Option<f64> {
        let f = self.origin - sphere.center;
        let b = -f.dot(self.dir);
        // r^2 - |f + b d|^2, factored: no catastrophic cancellation when the
        // ray passes far from the centre relative to its distance.
        let l = (f + self.dir * b).length();
        let r = sphere.radius;
        let disc = (r - l) * (r + l);
        if disc < 0.0 {
            return None;
        }
        let q = b + disc.sqrt().copysign(b);
        let fl = f.length();
        let c = (fl - r) * (fl + r);
        let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q) };
        let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        [t0, t1].into_iter().find(|&t| t > t_min && t < t_max)
    }
}

/// The BVH over a [`Geometry`]: an 8-wide BVH over the triangles (the
/// fast path) and an obvhs CWBVH over the analytic spheres.
///
/// Queries run the f32 traversal with a conservative watertight triangle
/// test (every triangle the exact ray might hit is a candidate) and decide
/// each candidate with the exact f64 test of [`Ray64`], so the answers are
/// those of an all-f64 traversal: f32 rounding neither loses nor invents
/// a hit, and the hit's `t` and barycentrics are f64.
pub struct Accel {
    wide: Wide,
    spheres: CwBvh,
    triangles: usize,
    reach: f32,
}

/// A shadow query: the ray, its range (`t_min`, `t_max`), and the
/// primitive that must not count (the surface the ray leaves).
pub(crate) type Query = (Ray64, f64, f64, Option<Prim>);

/// Pads an f64 box to an f32 one that surely contains it.
fn padded(min: DVec3, max: DVec3, pad: f32) -> Aabb {
    let lo = min.as_vec3a() - Vec3A::splat(pad);
    let hi = max.as_vec3a() + Vec3A::splat(pad);
    Aabb::new(lo.min(min.as_vec3a()), hi.max(max.as_vec3a()))
}

fn triangle_box(t: &Triangle, pad: f32) -> Aabb {
    let min = t.p[0].min(t.p[1]).min(t.p[2]);
    let max = t.p[0].max(t.p[1]).max(t.p[2]);
    padded(min, max, pad)
}

fn sphere_box(s: &Sphere, pad: f32) -> Aabb {
    let r = DVec3::splat(s.radius);
    padded(s.center - r, s.center + r, pad)
}

impl Accel {
    /// Builds the BVH. `reach` is the largest coordinate magnitude any ray
    /// origin will have (the eye, the geometry); boxes are padded by a
    /// relative 2^-18 of it, well above the f32 rounding of a ray over that
    /// range, and the conservative triangle test uses it for its error
    /// bounds.
    pub fn build(geometry: &Geometry, reach: f64) -> Accel {
        let extent = geometry
            .triangles
            .iter()
            .flat_map(|t| t.p)
            .chain(geometry.spheres.iter().map(|s| s.center.abs() + s.radius))
            .fold(reach.abs(), |m, p| m.max(p.abs().max_element()));
        let pad = (extent * 2f64.powi(-18)) as f32 + f32::MIN_POSITIVE;
        let tris: Vec<[Vec3; 3]> = geometry
            .triangles
            .iter()
            .map(|t| t.p.map(|p| p.as_vec3()))
            .collect();
        let boxes: Vec<Aabb> = geometry
            .triangles
            .iter()
            .map(|t| triangle_box(t, pad))
            .collect();
        let sphere_boxes: Vec<Aabb> = geometry
            .spheres
            .iter()
            .map(|s| sphere_box(s, pad))
            .collect();
        let spheres = if sphere_boxes.is_empty() {
            CwBvh::default()
        } else {
            build_cwbvh(
                &sphere_boxes,
                BvhBuildParams::medium_build(),
                &mut Default::default(),
            )
        };
        Accel {
            wide: Wide::build(&tris, &boxes, &BuildParams::default()),
            spheres,
            triangles: geometry.triangles.len(),
            reach: extent as f32,
        }
    }

    /// The triangles' wide BVH.
    #[cfg(test)]
    pub(crate) fn triangles(&self) -> &Wide {
        &self.wide
    }

    /// How many triangles the BVH holds.
    pub(crate) fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// The nearest hit with `t` in (`t_min`, `t_max`).
    pub fn closest(&self, g: &Geometry, ray: &Ray64, t_min: f64, t_max: f64) -> Option<Hit> {
        let mut best = None;
        if self.triangles > 0 {
            let (p, slack) = self.prep(ray, t_min, t_max);
            let q = (*ray, t_min, t_max);
            let accept = |id, _| take_nearer(g, &q, &mut best, id, slack);
            self.wide.closest_with::<true>(&p, accept);
        }
        self.nearer_sphere(g, ray, t_min, t_max, &mut best);
        best
    }

    /// [`Accel::closest`] of up to eight rays `(ray, t_min, t_max)`, traced
    /// together (fastest for rays that go the same way, as camera rays of
    /// neighbouring pixels do): `out[l]` is what [`Accel::closest`] answers
    /// for `rays[l]`, whatever the order in which the candidates were met.
    pub(crate) fn closest_packet(
        &self,
        g: &Geometry,
        rays: &[(Ray64, f64, f64)],
        out: &mut [Option<Hit>],
    ) {
        assert!(
            rays.len() <= PACKET && rays.len() == out.len(),
            "one result per ray"
        );
        out.fill(None);
        if self.triangles > 0 && !rays.is_empty() {
            let (r32, slack) = self.f32_rays(rays.iter().map(|&(r, t0, t1)| (r, t0, t1)));
            let accept = |l: usize, id, _| take_nearer(g, &rays[l], &mut out[l], id, slack[l]);
            let mut unused = [None; PACKET];
            let n = rays.len();
            let reach = Some(self.reach);
            self.wide
                .closest_packet_with::<true>(&r32[..n], reach, accept, &mut unused[..n]);
        }
        for ((ray, t_min, t_max), best) in rays.iter().zip(out.iter_mut()) {
            self.nearer_sphere(g, ray, *t_min, *t_max, best);
        }
    }

    /// True if anything other than `skip` lies at `t` in (`t_min`, `t_max`).
    pub fn occluded(
        &self,
        g: &Geometry,
        ray: &Ray64,
        t_min: f64,
        t_max: f64,
        skip: Option<Prim>,
    ) -> bool {
        let q = (*ray, t_min, t_max, skip);
        if self.triangles > 0 {
            let (p, _) = self.prep(ray, t_min, t_max);
            if self
                .wide
                .occluded_with::<true>(&p, |id, _| triangle_blocks(g, &q, id))
            {
                return true;
            }
        }
        self.sphere_blocks(g, &q)
    }

    /// [`Accel::occluded`] of up to eight queries traced together (fastest
    /// for rays that go the same way): bit `l` of the answer is query
    /// `l`'s.
    pub(crate) fn occluded_packet(&self, g: &Geometry, queries: &[Query]) -> u32 {
        let n = queries.len();
        assert!(n <= PACKET, "at most a packet of queries");
        let mut mask = 0;
        if self.triangles > 0 && n > 0 {
            let (r32, _) = self.f32_rays(queries.iter().map(|&(r, t0, t1, _)| (r, t0, t1)));
            let blocks = |l: usize, id, _| triangle_blocks(g, &queries[l], id);
            mask = self
                .wide
                .occluded_packet_with::<true>(&r32[..n], Some(self.reach), blocks);
        }
        mask | wide::lane_mask(n, |l| {
            mask & (1 << l) == 0 && self.sphere_blocks(g, &queries[l])
        })
    }

    /// [`Accel::f32_ray`] prepared for the conservative test.
    #[inline]
    fn prep(&self, ray: &Ray64, t_min: f64, t_max: f64) -> (Prep, f32) {
        let (r, slack) = self.f32_ray(ray, t_min, t_max);
        (Prep::new(&r).with_error(self.reach), slack)
    }

    /// The f32 rays of `rays` (at most [`PACKET`]) for the conservative
    /// traversal over their ranges, widened by the slack of their f32
    /// distances, and those slacks.
    #[inline]
    fn f32_rays(
        &self,
        rays: impl Iterator<Item = (Ray64, f64, f64)>,
    ) -> ([Ray32; PACKET], [f32; PACKET]) {
        let mut r32 = [Ray32::default(); PACKET];
        let mut slack = [0.0; PACKET];
        for (l, (ray, t_min, t_max)) in rays.enumerate() {
            (r32[l], slack[l]) = self.f32_ray(&ray, t_min, t_max);
        }
        (r32, slack)
    }

    /// The f32 ray of `ray` for the conservative traversal over
    /// (`t_min`, `t_max`), widened by the slack of its f32 distances, and
    /// that slack.
    #[inline]
    fn f32_ray(&self, ray: &Ray64, t_min: f64, t_max: f64) -> (Ray32, f32) {
        let dir = ray.dir.as_vec3();
        let slack =
            self.reach * (1.0 + 1.0 / dir.abs().max_element()) * (1.0 / (1u32 << 17) as f32);
        let r = Ray32 {
            origin: ray.origin.as_vec3().to_array(),
            dir: dir.to_array(),
            tmin: t_min as f32 - slack - (t_min.abs() as f32) * T_REL,
            tmax: widen(t_max, slack),
        };
        (r, slack)
    }

    /// Replaces `best` by the nearest sphere hit nearer than it.
    fn nearer_sphere(
        &self,
        g: &Geometry,
        ray: &Ray64,
        t_min: f64,
        t_max: f64,
        best: &mut Option<Hit>,
    ) {
        if self.spheres.nodes.is_empty() {
            return;
        }
        let limit = best.map_or(t_max, |h| h.t);
        let mut hit = obvhs::ray::RayHit::none();
        self.spheres
            .ray_traverse(sphere_ray(ray, limit), &mut hit, |_, id| {
                let limit = best.map_or(t_max, |h| h.t);
                let i = self.spheres.primitive_indices[id];
                match ray.sphere(&g.spheres[i as usize], t_min, limit) {
                    Some(t) => {
                        *best = Some(Hit {
                            t,
                            prim: Prim::Sphere(i),
                            bary: [0.0; 3],
                        });
                        (t as f32).next_up()
                    }
                    None => f32::INFINITY,
                }
            });
    }

    /// True if a sphere other than the query's `skip` lies along its ray in
    /// its range.
    fn sphere_blocks(&self, g: &Geometry, &(ray, t_min, t_max, skip): &Query) -> bool {
        if self.spheres.nodes.is_empty() {
            return false;
        }
        let miss = self
            .spheres
            .ray_traverse_miss(sphere_ray(&ray, t_max), |_, id| {
                let i = self.spheres.primitive_indices[id];
                if Some(Prim::Sphere(i)) == skip {
                    return f32::INFINITY;
                }
                match ray.sphere(&g.spheres[i as usize], t_min, t_max) {
                    Some(_) => f32::NEG_INFINITY,
                    None => f32::INFINITY,
                }
            });
        !miss
    }
}

/// True if triangle `id`, unless it is the query's `skip`, lies along its
/// ray in its range by the exact test.
fn triangle_blocks(g: &Geometry, &(ray, t_min, t_max, skip): &Query, id: u32) -> bool {
    Some(Prim::Triangle(id)) != skip
        && ray
            .triangle(&g.triangles[id as usize].p, t_min, t_max)
            .is_some()
}

/// Makes triangle `id` the query's `best` if its exact hit is nearer
/// ([`nearer_triangle`]): then the traversal's new f32 limit, `best`'s `t`
/// widened by the query's `slack`; else `None`. The one acceptance rule of
/// single and packet closest-hit queries.
fn take_nearer(
    g: &Geometry,
    &(ray, t_min, t_max): &(Ray64, f64, f64),
    best: &mut Option<Hit>,
    id: u32,
    slack: f32,
) -> Option<f32> {
    *best = Some(nearer_triangle(g, &ray, t_min, t_max, *best, id)?);
    best.map(|h| widen(h.t, slack))
}

/// The exact hit of triangle `id` if it is nearer than `best`, or as
/// near and of a lower id (so that the closest hit does not depend on the
/// order the candidates come in); else `None`.
fn nearer_triangle(
    g: &Geometry,
    ray: &Ray64,
    t_min: f64,
    t_max: f64,
    best: Option<Hit>,
    id: u32,
) -> Option<Hit> {
    let limit = best.map_or(t_max, |h| h.t.next_up());
    let (t, bary) = ray.triangle(&g.triangles[id as usize].p, t_min, limit)?;
    if let Some(b) = best {
        let nearer = t < b.t || matches!(b.prim, Prim::Triangle(j) if id < j);
        if !nearer {
            return None;
        }
    }
    Some(Hit {
        t,
        prim: Prim::Triangle(id),
        bary,
    })
}

/// Relative slack of an f32 distance (a few roundings, with margin).
const T_REL: f32 = 1.0 / (1u32 << 20) as f32;

/// `t` as an f32 limit surely beyond the exact `t`.
fn widen(t: f64, slack: f32) -> f32 {
    if t.is_finite() {
        (t as f32) + slack + (t.abs() as f32) * T_REL
    } else {
        f32::INFINITY
    }
}

/// The f32 ray the sphere BVH is traversed with.
fn sphere_ray(ray: &Ray64, t_max: f64) -> obvhs::ray::Ray {
    // obvhs's node test clamps every ray's entry distance to an absolute
    // 1e-4, culling boxes the ray leaves sooner (a sphere 1e-4 above a
    // floor). Start the f32 ray that far back, plus its origin's rounding,
    // so no box the real segment meets is culled.
    let back = SPHERE_RAY_BACKSTEP + ray.origin.abs().max_element() * f64::from(f32::EPSILON) * 4.0;
    let t_max = if t_max.is_finite() {
        ((t_max + back) as f32).next_up()
    } else {
        f32::INFINITY
    };
    let origin = ray.origin - ray.dir * back;
    obvhs::ray::Ray::new(origin.as_vec3a(), ray.dir.as_vec3a(), 0.0, t_max)
}

/// Twice obvhs's internal minimum entry distance (`cwbvh::node::EPSILON`).
const SPHERE_RAY_BACKSTEP: f64 = 2e-4;

/// The self-intersection offset of Waechter and Binder ("A Fast and Robust
/// Method for Avoiding Self-Intersection", Ray Tracing Gems, ch. 6), in
/// f64: moves `p` off the surface along the unit geometric normal `n` (on
/// the side the new ray leaves toward) by a fixed number of ulps of `p`, or
/// by a tiny absolute step near the origin where ulps vanish.
pub(crate) fn offset_origin(p: DVec3, n: DVec3) -> DVec3 {
    const ORIGIN: f64 = 1.0 / 32.0;
    const FLOAT_SCALE: f64 = 1.0 / (1u64 << 45) as f64;
    const INT_SCALE: f64 = 256.0;
    let step = |pc: f64, nc: f64| -> f64 {
        if pc.abs() < ORIGIN {
            return pc + FLOAT_SCALE * nc;
        }
        let ulps = (INT_SCALE * nc) as i64;
        let bits = pc.to_bits() as i64;
        f64::from_bits((if pc < 0.0 { bits - ulps } else { bits + ulps }) as u64)
    };
    DVec3::new(step(p.x, n.x), step(p.y, n.y), step(p.z, n.z))
}
