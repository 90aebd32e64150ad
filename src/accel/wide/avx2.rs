//! AVX2 + FMA kernels, selected at run time: the eight boxes of a node in
//! one 256-bit pass, four triangles in one 128-bit pass.

use std::arch::x86_64::*;

use super::{
    batch::Hit32, closest_impl, closest_stream_impl, occluded_impl, occluded_stream_impl, Kernels,
    Node8, Prep, Ray32, Tri4, Wide, EDGE_REL,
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
        let (ox, oy, oz) = (
            _mm_set1_ps(p.org[kx]),
            _mm_set1_ps(p.org[ky]),
            _mm_set1_ps(p.org[kz]),
        );
        let (sx, sy, sz) = (
            _mm_set1_ps(p.shear[0]),
            _mm_set1_ps(p.shear[1]),
            _mm_set1_ps(p.shear[2]),
        );
        // Translate, permute and shear each vertex (per vertex, so a vertex
        // shared by two triangles transforms identically in both).
        let vertex = |i: usize| {
            let ld = |axis: usize| _mm_load_ps(base.add(4 * (3 * i + axis)));
            let x = _mm_sub_ps(ld(kx), ox);
            let y = _mm_sub_ps(ld(ky), oy);
            let z = _mm_sub_ps(ld(kz), oz);
            (
                _mm_fnmadd_ps(sx, z, x),
                _mm_fnmadd_ps(sy, z, y),
                _mm_mul_ps(sz, z),
            )
        };
        let (ax, ay, az) = vertex(0);
        let (bx, by, bz) = vertex(1);
        let (cx, cy, cz) = vertex(2);
        // Edge functions: separate roundings (no FMA) keep them exactly
        // antisymmetric across a shared edge.
        let u = _mm_sub_ps(_mm_mul_ps(cx, by), _mm_mul_ps(cy, bx));
        let v = _mm_sub_ps(_mm_mul_ps(ax, cy), _mm_mul_ps(ay, cx));
        let w = _mm_sub_ps(_mm_mul_ps(bx, ay), _mm_mul_ps(by, ax));
        let signbit = _mm_set1_ps(-0.0);
        let det = _mm_add_ps(_mm_add_ps(u, v), w);
        // Error bounds of the edge functions (zero for the exact test).
        let (eu, ev, ew) = if C {
            let abs = |x| _mm_andnot_ps(signbit, x);
            let ma = _mm_add_ps(abs(ax), abs(ay));
            let mb = _mm_add_ps(abs(bx), abs(by));
            let mc = _mm_add_ps(abs(cx), abs(cy));
            let (d, g) = (_mm_set1_ps(p.delta), _mm_set1_ps(EDGE_REL));
            let e = |m: __m128, n: __m128| {
                _mm_fmadd_ps(d, _mm_add_ps(m, n), _mm_mul_ps(g, _mm_mul_ps(m, n)))
            };
            (e(mb, mc), e(mc, ma), e(ma, mb))
        } else {
            let z = _mm_setzero_ps();
            (z, z, z)
        };
        let neg = _mm_or_ps(
            _mm_or_ps(
                _mm_cmplt_ps(u, _mm_xor_ps(eu, signbit)),
                _mm_cmplt_ps(v, _mm_xor_ps(ev, signbit)),
            ),
            _mm_cmplt_ps(w, _mm_xor_ps(ew, signbit)),
        );
        let pos = _mm_or_ps(
            _mm_or_ps(_mm_cmpgt_ps(u, eu), _mm_cmpgt_ps(v, ev)),
            _mm_cmpgt_ps(w, ew),
        );
        let outside = _mm_and_ps(neg, pos);
        if _mm_movemask_ps(outside) == 0xf {
            // The ray passes outside all four: skip the distances.
            return (0, [0.0; 4]);
        }
        let tt = _mm_add_ps(
            _mm_add_ps(_mm_mul_ps(u, az), _mm_mul_ps(v, bz)),
            _mm_mul_ps(w, cz),
        );
        let sign = _mm_and_ps(det, signbit);
        let ts = _mm_xor_ps(tt, sign);
        let adet = _mm_xor_ps(det, sign);
        let in_range = _mm_and_ps(
            _mm_cmpgt_ps(ts, _mm_mul_ps(_mm_set1_ps(p.tmin), adet)),
            _mm_cmplt_ps(ts, _mm_mul_ps(_mm_set1_ps(tmax), adet)),
        );
        // A projected area within its error of zero: t is unknown, so the
        // conservative test lets the exact one decide.
        let uncertain = if C {
            _mm_cmple_ps(adet, _mm_add_ps(_mm_add_ps(eu, ev), ew))
        } else {
            _mm_setzero_ps()
        };
        let in_range = _mm_or_ps(in_range, uncertain);
        let hit = _mm_andnot_ps(outside, in_range);
        let mask = _mm_movemask_ps(hit) as u32;
        let mut t = [0.0f32; 4];
        if mask != 0 {
            // An uncertain lane reports `tmin`: nearer than anything, so the
            // caller's exact test always sees it.
            let q = _mm_div_ps(tt, det);
            let q = if C {
                _mm_blendv_ps(q, _mm_set1_ps(p.tmin), uncertain)
            } else {
                q
            };
            _mm_storeu_ps(t.as_mut_ptr(), q);
        }
        (mask, t)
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
