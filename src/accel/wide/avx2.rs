//! AVX2 + FMA kernels, selected at run time: the eight boxes of a node in
//! one 256-bit pass, four triangles in one 128-bit pass.

use std::arch::x86_64::*;

use super::watertight::{self, RayLanes};
use super::{
    batch::Hit32, closest_impl, closest_stream_impl, occluded_impl, occluded_stream_impl, Kernels,
    Node8, Prep, Ray32, Tri4, Wide,
};

/// True if this CPU can run these kernels (the answer is cached by std).
#[inline]
pub(super) fn available() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}

pub(super) struct Avx2;

impl Kernels for Avx2 {
    #[inline(always)]
    fn prefetch(w: &Wide, r: u32) {
        let p = if super::is_leaf(r) {
            let (first, _) = super::leaf_range(r);
            w.blocks.as_ptr().wrapping_add(first) as *const i8
        } else {
            w.nodes.as_ptr().wrapping_add(r as usize) as *const i8
        };
        // SAFETY: prefetching is a hint; it never faults.
        unsafe {
            for line in 0..4 {
                _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64 * line));
            }
        }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn node(n: &Node8, p: &Prep, tmax: f32) -> (u32, [f32; 8]) {
        let b = n.b.as_ptr() as *const f32;
        // Planes are 32-byte aligned: the node is 64-byte aligned.
        let plane = |k: usize| _mm256_load_ps(b.add(8 * k));
        let t = |k: usize, a: usize| {
            _mm256_fmsub_ps(
                plane(k),
                _mm256_set1_ps(p.rdir[a]),
                _mm256_set1_ps(p.org_rdir[a]),
            )
        };
        let near = _mm256_max_ps(
            _mm256_max_ps(t(p.near[0], 0), t(p.near[1], 1)),
            _mm256_max_ps(t(p.near[2], 2), _mm256_set1_ps(p.tmin)),
        );
        let far = _mm256_min_ps(
            _mm256_min_ps(t(p.far[0], 0), t(p.far[1], 1)),
            _mm256_min_ps(t(p.far[2], 2), _mm256_set1_ps(tmax)),
        );
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far)) as u32;
        let mut dist = [0.0f32; 8];
        _mm256_storeu_ps(dist.as_mut_ptr(), near);
        (mask, dist)
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn tri4<const C: bool>(b: &Tri4, p: &Prep, tmax: f32) -> (u32, [f32; 4]) {
        let base = b.v.as_ptr() as *const f32;
        let [kx, ky, kz] = p.k;
        let ld = |i: usize, axis: usize| _mm_load_ps(base.add(4 * (3 * i + axis)));
        // (Literal arrays: built with `map`, they went through memory.)
        let v = [
            [ld(0, kx), ld(0, ky), ld(0, kz)],
            [ld(1, kx), ld(1, ky), ld(1, kz)],
            [ld(2, kx), ld(2, ky), ld(2, kz)],
        ];
        let ray = RayLanes {
            org: [
                _mm_set1_ps(p.org[kx]),
                _mm_set1_ps(p.org[ky]),
                _mm_set1_ps(p.org[kz]),
            ],
            shear: [
                _mm_set1_ps(p.shear[0]),
                _mm_set1_ps(p.shear[1]),
                _mm_set1_ps(p.shear[2]),
            ],
            tmin: _mm_set1_ps(p.tmin),
            tmax: _mm_set1_ps(tmax),
            delta: _mm_set1_ps(p.delta),
        };
        let (mask, t) = watertight::test::<__m128, C>(v, &ray);
        let mut out = [0.0f32; 4];
        if mask != 0 {
            _mm_storeu_ps(out.as_mut_ptr(), t);
        }
        (mask, out)
    }
}

/// # Safety
/// The CPU must have AVX2 and FMA ([`available`]).
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn closest<const C: bool>(
    w: &Wide,
    p: &Prep,
    accept: impl FnMut(u32, f32) -> Option<f32>,
) -> Option<(f32, u32)> {
    closest_impl::<Avx2, C>(w, p, accept)
}

/// # Safety
/// As for [`closest`].
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn occluded<const C: bool>(
    w: &Wide,
    p: &Prep,
    accept: impl FnMut(u32, f32) -> bool,
) -> bool {
    occluded_impl::<Avx2, C>(w, p, accept)
}

/// # Safety
/// As for [`closest`].
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn closest_stream(w: &Wide, rays: &[Ray32], out: &mut [Hit32]) {
    closest_stream_impl::<Avx2>(w, rays, out)
}

/// # Safety
/// As for [`closest`].
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn occluded_stream(w: &Wide, rays: &[Ray32], out: &mut [bool]) {
    occluded_stream_impl::<Avx2>(w, rays, out)
}
