//! Portable kernels: the same arithmetic as the AVX2 ones, lane by lane
//! (products and differences rounded separately, so shared edges give
//! exactly opposite edge functions: the test stays watertight).

use super::{
    batch::Hit32, closest_impl, closest_stream_impl, occluded_impl, occluded_stream_impl, Kernels,
    Node8, Prep, Ray32, Tri4, Wide, EDGE_REL,
};

pub(super) struct Scalar;

// Lane loops index several arrays at once.
#[allow(clippy::needless_range_loop)]
impl Kernels for Scalar {
    #[inline(always)]
    unsafe fn node(n: &Node8, p: &Prep, tmax: f32) -> (u32, [f32; 8]) {
        let mut mask = 0;
        let mut dist = [0.0; 8];
        for i in 0..8 {
            let t = |plane: usize, a: usize| n.b[plane][i] * p.rdir[a] - p.org_rdir[a];
            let near = t(p.near[0], 0)
                .max(t(p.near[1], 1))
                .max(t(p.near[2], 2).max(p.tmin));
            let far = t(p.far[0], 0)
                .min(t(p.far[1], 1))
                .min(t(p.far[2], 2).min(tmax));
            mask |= ((near <= far) as u32) << i;
            dist[i] = near;
        }
        (mask, dist)
    }

    #[inline(always)]
    unsafe fn tri4<const C: bool>(b: &Tri4, p: &Prep, tmax: f32) -> (u32, [f32; 4]) {
        let [kx, ky, kz] = p.k;
        let [sx, sy, sz] = p.shear;
        let mut mask = 0;
        let mut out = [0.0; 4];
        for l in 0..4 {
            // Translate, permute and shear each vertex.
            let v = |i: usize| {
                let x = b.v[i][kx][l] - p.org[kx];
                let y = b.v[i][ky][l] - p.org[ky];
                let z = b.v[i][kz][l] - p.org[kz];
                (x - sx * z, y - sy * z, sz * z)
            };
            let (ax, ay, az) = v(0);
            let (bx, by, bz) = v(1);
            let (cx, cy, cz) = v(2);
            let u = cx * by - cy * bx;
            let vv = ax * cy - ay * cx;
            let w = bx * ay - by * ax;
            let (eu, ev, ew) = if C {
                let (ma, mb, mc) = (
                    ax.abs() + ay.abs(),
                    bx.abs() + by.abs(),
                    cx.abs() + cy.abs(),
                );
                let e = |m: f32, n: f32| p.delta * (m + n) + EDGE_REL * (m * n);
                (e(mb, mc), e(mc, ma), e(ma, mb))
            } else {
                (0.0, 0.0, 0.0)
            };
            let neg = u < -eu || vv < -ev || w < -ew;
            let pos = u > eu || vv > ev || w > ew;
            let det = u + vv + w;
            let tt = u * az + vv * bz + w * cz;
            // Range test without a division: sign(det) T against |det| t.
            let ts = if det < 0.0 { -tt } else { tt };
            let adet = det.abs();
            let in_range = ts > p.tmin * adet && ts < tmax * adet;
            let uncertain = C && adet <= eu + ev + ew;
            let hit = !(neg && pos) && (in_range || uncertain);
            mask |= (hit as u32) << l;
            out[l] = if uncertain { p.tmin } else { tt / det };
        }
        (mask, out)
    }
}

pub(super) fn closest<const C: bool>(
    w: &Wide,
    p: &Prep,
    accept: impl FnMut(u32, f32) -> Option<f32>,
) -> Option<(f32, u32)> {
    // SAFETY: the scalar kernels need no CPU feature.
    unsafe { closest_impl::<Scalar, C>(w, p, accept) }
}

pub(super) fn occluded<const C: bool>(
    w: &Wide,
    p: &Prep,
    accept: impl FnMut(u32, f32) -> bool,
) -> bool {
    // SAFETY: as above.
    unsafe { occluded_impl::<Scalar, C>(w, p, accept) }
}

pub(super) fn closest_stream(w: &Wide, rays: &[Ray32], out: &mut [Hit32]) {
    // SAFETY: as above.
    unsafe { closest_stream_impl::<Scalar>(w, rays, out) }
}

pub(super) fn occluded_stream(w: &Wide, rays: &[Ray32], out: &mut [bool]) {
    // SAFETY: as above.
    unsafe { occluded_stream_impl::<Scalar>(w, rays, out) }
}
