//! The watertight ray/triangle test (Woop, Benthin and Wald 2013) in AVX2,
//! written once for any vector width: four triangles against one ray
//! (`__m128`, the single-ray kernel) or one triangle against eight rays
//! (`__m256`, the packet kernel). Both feed it lanes of the same
//! arithmetic, so a packet lane's answer is the single ray's, bit for bit.

use std::arch::x86_64::*;

use super::EDGE_REL;

/// The vector operations the test needs, on `__m128` and `__m256`.
///
/// # Safety
/// Every method needs a CPU with AVX2 and FMA.
pub(super) trait Lanes: Copy {
    /// The movemask of all lanes set.
    const ALL: u32;
    unsafe fn splat(x: f32) -> Self;
    unsafe fn add(self, o: Self) -> Self;
    unsafe fn sub(self, o: Self) -> Self;
    unsafe fn mul(self, o: Self) -> Self;
    unsafe fn div(self, o: Self) -> Self;
    /// `c - self * b`, rounded once.
    unsafe fn fnmadd(self, b: Self, c: Self) -> Self;
    /// `self * b + c`, rounded once.
    unsafe fn fmadd(self, b: Self, c: Self) -> Self;
    unsafe fn and(self, o: Self) -> Self;
    unsafe fn or(self, o: Self) -> Self;
    /// `!self & o`.
    unsafe fn andnot(self, o: Self) -> Self;
    unsafe fn xor(self, o: Self) -> Self;
    unsafe fn lt(self, o: Self) -> Self;
    unsafe fn le(self, o: Self) -> Self;
    /// `o` where `mask` is set, else `self`.
    unsafe fn blend(self, o: Self, mask: Self) -> Self;
    unsafe fn movemask(self) -> u32;
}

impl Lanes for __m128 {
    const ALL: u32 = 0xf;
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn splat(x: f32) -> Self {
        _mm_set1_ps(x)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn add(self, o: Self) -> Self {
        _mm_add_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn sub(self, o: Self) -> Self {
        _mm_sub_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn mul(self, o: Self) -> Self {
        _mm_mul_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn div(self, o: Self) -> Self {
        _mm_div_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn fnmadd(self, b: Self, c: Self) -> Self {
        _mm_fnmadd_ps(self, b, c)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn fmadd(self, b: Self, c: Self) -> Self {
        _mm_fmadd_ps(self, b, c)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn and(self, o: Self) -> Self {
        _mm_and_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn or(self, o: Self) -> Self {
        _mm_or_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn andnot(self, o: Self) -> Self {
        _mm_andnot_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn xor(self, o: Self) -> Self {
        _mm_xor_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn lt(self, o: Self) -> Self {
        _mm_cmplt_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn le(self, o: Self) -> Self {
        _mm_cmple_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn blend(self, o: Self, mask: Self) -> Self {
        _mm_blendv_ps(self, o, mask)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn movemask(self) -> u32 {
        _mm_movemask_ps(self) as u32
    }
}

impl Lanes for __m256 {
    const ALL: u32 = 0xff;
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn splat(x: f32) -> Self {
        _mm256_set1_ps(x)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn add(self, o: Self) -> Self {
        _mm256_add_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn sub(self, o: Self) -> Self {
        _mm256_sub_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn mul(self, o: Self) -> Self {
        _mm256_mul_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn div(self, o: Self) -> Self {
        _mm256_div_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn fnmadd(self, b: Self, c: Self) -> Self {
        _mm256_fnmadd_ps(self, b, c)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn fmadd(self, b: Self, c: Self) -> Self {
        _mm256_fmadd_ps(self, b, c)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn and(self, o: Self) -> Self {
        _mm256_and_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn or(self, o: Self) -> Self {
        _mm256_or_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn andnot(self, o: Self) -> Self {
        _mm256_andnot_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn xor(self, o: Self) -> Self {
        _mm256_xor_ps(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn lt(self, o: Self) -> Self {
        _mm256_cmp_ps::<_CMP_LT_OQ>(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn le(self, o: Self) -> Self {
        _mm256_cmp_ps::<_CMP_LE_OQ>(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn blend(self, o: Self, mask: Self) -> Self {
        _mm256_blendv_ps(self, o, mask)
    }
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn movemask(self) -> u32 {
        _mm256_movemask_ps(self) as u32
    }
}

/// The ray side of the test, lane by lane: origin and shear in the
/// permuted axes (x, y, dominant z), the range, and the error bound of the
/// conservative test.
#[derive(Clone, Copy)]
pub(super) struct RayLanes<V> {
    pub org: [V; 3],
    pub shear: [V; 3],
    pub tmin: V,
    pub tmax: V,
    pub delta: V,
}

/// The test on lanes of triangles `v[vertex][axis]` (coordinates in the
/// permuted axes) and rays: the mask of lanes hit within (`tmin`, `tmax`)
/// and their distances (meaningful only in the mask). With `C`, also every
/// triangle the exact ray might hit: edge functions within their error
/// bound of zero count as inside, and a projected area within its error of
/// zero reports `tmin` (nearer than anything, so the exact test decides).
///
/// Always inlined, and without closures: the lane operations carry the
/// target features, and only inline into a caller that has them too.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[inline(always)]
pub(super) unsafe fn test<V: Lanes, const C: bool>(v: [[V; 3]; 3], r: &RayLanes<V>) -> (u32, V) {
    let [a, b, c] = [sheared(v[0], r), sheared(v[1], r), sheared(v[2], r)];
    // Edge functions: separate roundings (no FMA) keep them exactly
    // antisymmetric across a shared edge.
    let u = c[0].mul(b[1]).sub(c[1].mul(b[0]));
    let w1 = a[0].mul(c[1]).sub(a[1].mul(c[0]));
    let w = b[0].mul(a[1]).sub(b[1].mul(a[0]));
    let signbit = V::splat(-0.0);
    let det = u.add(w1).add(w);
    let zero = V::splat(0.0);
    // Error bounds of the edge functions (zero for the exact test).
    let (eu, ev, ew) = if C {
        let ma = signbit.andnot(a[0]).add(signbit.andnot(a[1]));
        let mb = signbit.andnot(b[0]).add(signbit.andnot(b[1]));
        let mc = signbit.andnot(c[0]).add(signbit.andnot(c[1]));
        (
            bound(r.delta, mb, mc),
            bound(r.delta, mc, ma),
            bound(r.delta, ma, mb),
        )
    } else {
        (zero, zero, zero)
    };
    let neg = u
        .lt(eu.xor(signbit))
        .or(w1.lt(ev.xor(signbit)))
        .or(w.lt(ew.xor(signbit)));
    let pos = eu.lt(u).or(ev.lt(w1)).or(ew.lt(w));
    let outside = neg.and(pos);
    if outside.movemask() == V::ALL {
        // Outside in every lane: skip the distances.
        return (0, zero);
    }
    let tt = u.mul(a[2]).add(w1.mul(b[2])).add(w.mul(c[2]));
    let sign = det.and(signbit);
    let ts = tt.xor(sign);
    let adet = det.xor(sign);
    // Range test without a division: sign(det) T against |det| t.
    let in_range = r.tmin.mul(adet).lt(ts).and(ts.lt(r.tmax.mul(adet)));
    let uncertain = if C { adet.le(eu.add(ev).add(ew)) } else { zero };
    let mask = outside.andnot(in_range.or(uncertain)).movemask();
    if mask == 0 {
        return (0, zero);
    }
    let t = tt.div(det);
    let t = if C { t.blend(r.tmin, uncertain) } else { t };
    (mask, t)
}

/// Vertex `p` translated to the ray origin and sheared.
#[inline(always)]
unsafe fn sheared<V: Lanes>(p: [V; 3], r: &RayLanes<V>) -> [V; 3] {
    let [sx, sy, sz] = r.shear;
    let x = p[0].sub(r.org[0]);
    let y = p[1].sub(r.org[1]);
    let z = p[2].sub(r.org[2]);
    [sx.fnmadd(z, x), sy.fnmadd(z, y), sz.mul(z)]
}

/// The error bound of an edge function whose two vertices have coordinate
/// magnitudes `m` and `n`.
#[inline(always)]
unsafe fn bound<V: Lanes>(delta: V, m: V, n: V) -> V {
    delta.fmadd(m.add(n), V::splat(EDGE_REL).mul(m.mul(n)))
}
