//! The watertight ray/triangle test (Woop, Benthin and Wald 2013), written
//! once over [`Lanes`] of any width: four triangles against one ray (the
//! single-ray kernel, `kernels::tri4`) or one triangle against eight rays
//! (the packet kernel). Both feed it lanes of the same arithmetic, so a
//! packet lane's answer is the single ray's, bit for bit; and the AVX2 and
//! portable kernels are this one function on different lanes.
//!
//! Promise: a ray through a shared edge or vertex of a closed mesh hits
//! one of its triangles (the edge functions are exactly antisymmetric
//! across a shared edge); with the conservative flag, no triangle the
//! exact (f64) ray hits is missed.
//!
//! The exact f64 test (`Ray64::triangle` in `accel.rs`) is the same
//! algorithm but not this function, and cannot be without changing its
//! answers: it rounds the shear's product and difference separately where
//! the AVX2 lanes fuse them, divides before its range test where this
//! test compares `sign(det) T` with `|det| t` undivided (different
//! roundings at the ends of the range), and returns barycentrics.

use super::lanes::Lanes;
use super::prep::EDGE_REL;

/// The ray side of the test, lane by lane: origin and shear in the
/// permuted axes (x, y, dominant z), the range, and the error bound of the
/// conservative test.
#[derive(Clone, Copy)]
pub(crate) struct RayLanes<V> {
    /// Origin in the permuted axes.
    pub org: [V; 3],
    /// Shear constants (see `Prep::shear`).
    pub shear: [V; 3],
    /// Range.
    pub tmin: V,
    /// See `tmin`.
    pub tmax: V,
    /// Error bound of the conservative test (see `Prep::delta`).
    pub delta: V,
}

/// The test on lanes of triangles `v[vertex][axis]` (coordinates in the
/// permuted axes) and rays: the mask of lanes hit within (`tmin`, `tmax`)
/// and their distances (meaningful only in the mask). With `C`, also every
/// triangle the exact ray might hit: edge functions within their error
/// bound of zero count as inside, and a projected area within its error of
/// zero reports `tmin` (nearer than anything, so the exact test decides).
///
/// Always inlined, and without closures: the AVX2 lane operations inline
/// only into a caller compiled for AVX2 (see `simd::Avx2::run`).
#[inline(always)]
pub(crate) fn test<V: Lanes, const C: bool>(
    cpu: V::Cpu,
    v: [[V; 3]; 3],
    r: &RayLanes<V>,
) -> (u32, V) {
    let [a, b, c] = [sheared(v[0], r), sheared(v[1], r), sheared(v[2], r)];
    // Edge functions: separate roundings (no FMA) keep them exactly
    // antisymmetric across a shared edge.
    let u = c[0].mul(b[1]).sub(c[1].mul(b[0]));
    let w1 = a[0].mul(c[1]).sub(a[1].mul(c[0]));
    let w = b[0].mul(a[1]).sub(b[1].mul(a[0]));
    let signbit = V::splat(cpu, -0.0);
    let det = u.add(w1).add(w);
    let zero = V::splat(cpu, 0.0);
    // Error bounds of the edge functions (zero for the exact test).
    let (eu, ev, ew) = if C {
        let ma = signbit.andnot(a[0]).add(signbit.andnot(a[1]));
        let mb = signbit.andnot(b[0]).add(signbit.andnot(b[1]));
        let mc = signbit.andnot(c[0]).add(signbit.andnot(c[1]));
        (
            bound(cpu, r.delta, mb, mc),
            bound(cpu, r.delta, mc, ma),
            bound(cpu, r.delta, ma, mb),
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
fn sheared<V: Lanes>(p: [V; 3], r: &RayLanes<V>) -> [V; 3] {
    let [sx, sy, sz] = r.shear;
    let x = p[0].sub(r.org[0]);
    let y = p[1].sub(r.org[1]);
    let z = p[2].sub(r.org[2]);
    [sx.fnmadd(z, x), sy.fnmadd(z, y), sz.mul(z)]
}

/// The error bound of an edge function whose two vertices have coordinate
/// magnitudes `m` and `n`.
#[inline(always)]
fn bound<V: Lanes>(cpu: V::Cpu, delta: V, m: V, n: V) -> V {
    delta.fmadd(m.add(n), V::splat(cpu, EDGE_REL).mul(m.mul(n)))
}
