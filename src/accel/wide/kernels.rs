//! The single-ray kernels, written once over [`Lanes`]: the eight child
//! boxes of a node against one ray ([`node`]), and four triangles of a
//! block against one ray ([`tri4`], the watertight test of
//! `watertight.rs`). [`Kernels`] says which lanes run them, and [`Job`]
//! is a traversal to run on a choice of kernels.
//!
//! Promise: the AVX2 and portable kernels are these functions; only the
//! lanes differ (`lanes.rs` says how).

use super::lanes::{Lanes, Portable, Scalar};
use super::node::{Node8, Tri4};
use super::prep::{plane, Axis, Prep};
use super::watertight::{self, RayLanes};
use super::Wide;

/// The lanes a traversal runs on, and the loads of the tree's layout into
/// them.
pub(crate) trait Kernels: Copy {
    /// Four lanes: one ray against four triangles.
    type F4: Lanes<Cpu = Self, Array = [f32; 4]>;
    /// Eight lanes: one ray against eight boxes.
    type F8: Lanes<Cpu = Self, Array = [f32; 8]>;
    /// Plane `k` of the child boxes of `n`.
    fn plane(self, n: &Node8, k: usize) -> Self::F8;
    /// Coordinate `axis` of vertex `i` of the triangles of `b`.
    fn vertex(self, b: &Tri4, i: usize, axis: Axis) -> Self::F4;
    /// Starts loading child `r` (a node or a leaf's first block) into cache.
    #[inline(always)]
    fn prefetch(self, _w: &Wide, _r: u32) {}
}

/// A traversal to run on any kernels (compiled for them: see
/// `simd::Avx2::run`).
pub(crate) trait Job {
    /// Its answer.
    type Out;
    /// Runs it; implementations are `#[inline(always)]`, so that the
    /// kernels inline into the caller compiled for them.
    fn run<K: Kernels>(self, k: K) -> Self::Out;
}

impl Kernels for Scalar {
    type F4 = Portable<4>;
    type F8 = Portable<8>;
    #[inline(always)]
    fn plane(self, n: &Node8, k: usize) -> Portable<8> {
        Portable::new(self, n.b[k])
    }
    #[inline(always)]
    fn vertex(self, b: &Tri4, i: usize, axis: Axis) -> Portable<4> {
        Portable::new(self, b.v[i][axis.get()])
    }
}

/// The ray side of the slab test, lane by lane: the reciprocal direction
/// and the origin times it.
#[derive(Clone, Copy)]
pub(crate) struct SlabRay<V> {
    /// Reciprocal direction.
    pub rdir: [V; 3],
    /// `origin * rdir`.
    pub org_rdir: [V; 3],
}

/// The slab test of boxes against rays, lane by lane: the entry distance
/// into each box (its `near` planes, the ray's `tmin`), and the mask of
/// lanes where it is no later than the exit (its `far` planes, `tmax`).
/// Distances are `plane * rdir - origin * rdir`, one fused operation on
/// AVX2.
#[inline(always)]
pub(crate) fn slabs<V: Lanes>(
    near: [V; 3],
    far: [V; 3],
    r: &SlabRay<V>,
    tmin: V,
    tmax: V,
) -> (u32, V) {
    let (rdir, org_rdir) = (r.rdir, r.org_rdir);
    let entry = near[0]
        .fmsub(rdir[0], org_rdir[0])
        .max(near[1].fmsub(rdir[1], org_rdir[1]))
        .max(near[2].fmsub(rdir[2], org_rdir[2]).max(tmin));
    let exit = far[0]
        .fmsub(rdir[0], org_rdir[0])
        .min(far[1].fmsub(rdir[1], org_rdir[1]))
        .min(far[2].fmsub(rdir[2], org_rdir[2]).min(tmax));
    (entry.le(exit).movemask(), entry)
}

/// Hit mask of the eight children of `n` within (`tmin`, `tmax`), and
/// their entry distances.
#[inline(always)]
pub(crate) fn node<K: Kernels>(k: K, n: &Node8, p: &Prep, tmax: f32) -> (u32, [f32; 8]) {
    let near = [
        k.plane(n, plane(0, p.near[0])),
        k.plane(n, plane(1, p.near[1])),
        k.plane(n, plane(2, p.near[2])),
    ];
    let far = [
        k.plane(n, plane(0, p.far[0])),
        k.plane(n, plane(1, p.far[1])),
        k.plane(n, plane(2, p.far[2])),
    ];
    let ray = SlabRay {
        rdir: splat3::<K::F8>(k, p.rdir),
        org_rdir: splat3::<K::F8>(k, p.org_rdir),
    };
    let (tmin, tmax) = (K::F8::splat(k, p.tmin), K::F8::splat(k, tmax));
    let (mask, entry) = slabs(near, far, &ray, tmin, tmax);
    (mask, entry.to_array())
}

/// Hit mask and distances of the four triangles of `b` in (`tmin`,
/// `tmax`). With `CONSERVATIVE`, also every triangle the exact ray might
/// hit: edge functions within their error bound of zero, and projected
/// areas within theirs, count as inside.
#[inline(always)]
pub(crate) fn tri4<K: Kernels, const CONSERVATIVE: bool>(
    k: K,
    b: &Tri4,
    p: &Prep,
    tmax: f32,
) -> (u32, [f32; 4]) {
    let [kx, ky, kz] = p.k;
    // (Literal arrays: built with `map`, they went through memory.)
    let v = [
        [k.vertex(b, 0, kx), k.vertex(b, 0, ky), k.vertex(b, 0, kz)],
        [k.vertex(b, 1, kx), k.vertex(b, 1, ky), k.vertex(b, 1, kz)],
        [k.vertex(b, 2, kx), k.vertex(b, 2, ky), k.vertex(b, 2, kz)],
    ];
    let ray = RayLanes {
        org: splat3::<K::F4>(k, [p.org[kx.get()], p.org[ky.get()], p.org[kz.get()]]),
        shear: splat3::<K::F4>(k, p.shear),
        tmin: K::F4::splat(k, p.tmin),
        tmax: K::F4::splat(k, tmax),
        delta: K::F4::splat(k, p.delta),
    };
    let (mask, t) = watertight::test::<K::F4, CONSERVATIVE>(k, v, &ray);
    (mask, if mask != 0 { t.to_array() } else { [0.0; 4] })
}

/// Lanes of each of `x`'s three values. (No closures over lanes in the
/// kernels: in generic code a closure is a function of its own, without
/// target features, and the AVX2 lane operations would not inline into
/// it.)
#[inline(always)]
fn splat3<V: Lanes>(cpu: V::Cpu, x: [f32; 3]) -> [V; 3] {
    [
        V::splat(cpu, x[0]),
        V::splat(cpu, x[1]),
        V::splat(cpu, x[2]),
    ]
}
