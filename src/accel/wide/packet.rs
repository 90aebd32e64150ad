//! Packet traversal: eight coherent rays through the tree together, one
//! ray per AVX2 lane (Wald et al., "Interactive Rendering with Coherent
//! Ray Tracing", 2001, on the 8-wide tree).
//!
//! A single ray pays for each node visit with a chain of unpredictable
//! branches (leaf or node, how many children, which is nearest); a packet
//! pays that once for eight rays, and tests each triangle against eight
//! rays in one pass. Rays that go the same way (camera rays of
//! neighbouring pixels, shadow rays from neighbouring points to one
//! light) visit nearly the same nodes, so the packet does little work the
//! rays would not have done alone.
//!
//! Each lane runs exactly the arithmetic of the single-ray AVX2 kernels
//! (the same box planes, and the one watertight test of `watertight.rs`
//! on eight rays instead of four triangles), so a lane's hit, and its `t`,
//! are the single ray's. The
//! watertight test's axis permutation must be the same for all lanes:
//! [`Packet::new`] refuses mixed packets, which the caller traces ray by
//! ray.

use std::arch::x86_64::*;

use super::avx2::Avx2;
use super::watertight::{self, RayLanes};
use super::{
    is_leaf, leaf_range, push_any_order, sort_far_to_near, subtree_closest, subtree_occluded,
    Kernels, Prep, Ray32, Wide, PREP_ERROR_SCALE, PREP_TINY, STACK,
};

/// Rays in a packet: one per lane of a 256-bit vector.
const WIDTH: usize = super::PACKET;

/// The rays of a packet, lane by lane, and which lanes are in use.
#[derive(Clone, Copy)]
pub(crate) struct Packet {
    rdir: [__m256; 3],
    org_rdir: [__m256; 3],
    /// Origin in the permuted axes (x, y, dominant z).
    org: [__m256; 3],
    shear: [__m256; 3],
    tmin: __m256,
    tmax: __m256,
    delta: __m256,
    k: [usize; 3],
    /// Lanes holding a ray.
    lanes: u32,
    /// The interval bounds of the whole packet.
    ia: Interval,
}

/// The packet as intervals, per axis: every lane's origin lies in
/// [`o_lo`, `o_hi`] and reciprocal direction in [`r_lo`, `r_hi`] (all
/// lanes' directions have the same signs, so the interval is finite), and
/// `margin` bounds the difference between a lane's rounded box distance
/// and the interval one's. One interval test of a node's eight boxes
/// stands for all eight lanes' tests (Boulos et al., "Geometric and
/// Arithmetic Culling Methods for Entire Ray Packets", 2006).
#[derive(Clone, Copy)]
struct Interval {
    o_lo: [__m256; 3],
    o_hi: [__m256; 3],
    r_lo: [__m256; 3],
    r_hi: [__m256; 3],
    margin: [__m256; 3],
    near: [usize; 3],
    far: [usize; 3],
    tmin: f32,
    /// All lanes start at the same point.
    common_origin: bool,
}

impl Packet {
    /// The packet of `rays` (one to eight) for tree `w`, or `None` if
    /// their watertight tests permute the axes differently or their
    /// directions' signs differ. With `reach`, the lanes carry the error
    /// bound of the conservative test ([`Prep::with_error`]). Each lane's
    /// values are exactly those of [`Prep::new`] for its ray.
    ///
    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(crate) unsafe fn new(w: &Wide, rays: &[Ray32], reach: Option<f32>) -> Option<Packet> {
        let first = rays.first()?;
        if rays.len() > WIDTH {
            return None;
        }
        // Unused lanes copy the first ray (their range is emptied below).
        let mut aos = [*first; WIDTH];
        aos[..rays.len()].copy_from_slice(rays);
        let [ox, oy, oz, dx, dy, dz, tmin, tmax] = transpose(&aos);
        let used = (1u32 << rays.len()) - 1;
        let lane_bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let unused = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
            _mm256_and_si256(_mm256_set1_epi32(used as i32), lane_bits),
            _mm256_setzero_si256(),
        ));
        let tmax = _mm256_blendv_ps(tmax, _mm256_set1_ps(f32::NEG_INFINITY), unused);
        let d = [dx, dy, dz];
        let o = [ox, oy, oz];
        let signbit = _mm256_set1_ps(-0.0);
        let abs = |x| _mm256_andnot_ps(signbit, x);
        let lt = |a, b| _mm256_cmp_ps::<_CMP_LT_OQ>(a, b);
        let gt = |a, b| _mm256_cmp_ps::<_CMP_GT_OQ>(a, b);
        // Reciprocals, tiny components replaced as in `Prep::new`.
        let tiny = _mm256_set1_ps(PREP_TINY);
        let rdir = d.map(|x| {
            let small = lt(abs(x), tiny);
            let neg = lt(x, _mm256_setzero_ps());
            let repl = _mm256_blendv_ps(tiny, _mm256_xor_ps(tiny, signbit), neg);
            _mm256_div_ps(_mm256_set1_ps(1.0), _mm256_blendv_ps(x, repl, small))
        });
        let org_rdir = [0, 1, 2].map(|a| _mm256_mul_ps(o[a], rdir[a]));
        // All lanes must agree on the signs and the dominant axis.
        let uniform = |m: __m256| {
            let bits = _mm256_movemask_ps(m) as u32 & used;
            (bits == 0 || bits == used).then_some(bits != 0)
        };
        let mut near = [0usize; 3];
        for a in 0..3 {
            near[a] = 2 * a + uniform(lt(rdir[a], _mm256_setzero_ps()))? as usize;
        }
        let far = near.map(|p| p ^ 1);
        let (a0, a1, a2) = (abs(dx), abs(dy), abs(dz));
        let z0 = _mm256_and_ps(gt(a0, a1), gt(a0, a2));
        let kz = if uniform(z0)? {
            0
        } else if uniform(gt(a1, a2))? {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if near[kz] & 1 == 1 {
            // d[kz] < 0 (its reciprocal has its sign).
            std::mem::swap(&mut kx, &mut ky);
        }
        let shear = [
            _mm256_mul_ps(d[kx], rdir[kz]),
            _mm256_mul_ps(d[ky], rdir[kz]),
            rdir[kz],
        ];
        let delta = match reach {
            Some(reach) => {
                let s = _mm256_add_ps(
                    _mm256_add_ps(_mm256_set1_ps(1.0), abs(shear[0])),
                    abs(shear[1]),
                );
                _mm256_mul_ps(
                    _mm256_mul_ps(_mm256_set1_ps(reach), s),
                    _mm256_set1_ps(PREP_ERROR_SCALE),
                )
            }
            None => _mm256_setzero_ps(),
        };
        let set = _mm256_set1_ps;
        let mut common_origin = true;
        let mut ia_axes = [(set(0.0), set(0.0), set(0.0), set(0.0), set(0.0)); 3];
        for a in 0..3 {
            let (o_lo, o_hi) = (hmin(o[a]), hmax(o[a]));
            common_origin &= o_lo == o_hi;
            let (r_lo, r_hi) = (hmin(rdir[a]), hmax(rdir[a]));
            // A lane computes `b * r - o * r` with two roundings, the
            // interval `(b - o) * r` with two: each within 2^-23 of
            // (|b| + |o|) |r|; 2^-21 of it is a safe bound on both.
            let om = o_lo.abs().max(o_hi.abs());
            let rm = r_lo.abs().max(r_hi.abs());
            let margin = (w.reach + om) * rm * (1.0 / (1u32 << 21) as f32);
            ia_axes[a] = (set(o_lo), set(o_hi), set(r_lo), set(r_hi), set(margin));
        }
        let [x, y, z] = ia_axes;
        Some(Packet {
            rdir,
            org_rdir,
            org: [o[kx], o[ky], o[kz]],
            shear,
            tmin,
            tmax,
            delta,
            k: [kx, ky, kz],
            lanes: used,
            ia: Interval {
                o_lo: [x.0, y.0, z.0],
                o_hi: [x.1, y.1, z.1],
                r_lo: [x.2, y.2, z.2],
                r_hi: [x.3, y.3, z.3],
                margin: [x.4, y.4, z.4],
                near,
                far,
                tmin: hmin(tmin),
                common_origin,
            },
        })
    }

    /// Lane `l` as a single ray's [`Prep`], with the end `tmax`.
    #[inline(always)]
    fn lane(&self, l: usize, tmax: f32) -> Prep {
        let at = |v: __m256| {
            // SAFETY: a vector of eight floats is an array of them.
            unsafe { std::mem::transmute::<__m256, [f32; WIDTH]>(v)[l] }
        };
        let mut org = [0.0; 3];
        for (i, &k) in self.k.iter().enumerate() {
            org[k] = at(self.org[i]);
        }
        Prep {
            rdir: self.rdir.map(at),
            org_rdir: self.org_rdir.map(at),
            near: self.ia.near,
            far: self.ia.far,
            k: self.k,
            shear: self.shear.map(at),
            org,
            tmin: at(self.tmin),
            tmax,
            delta: at(self.delta),
        }
    }
}

/// Eight rays (eight floats each) as eight vectors of one field each.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn transpose(rays: &[Ray32; WIDTH]) -> [__m256; 8] {
    let base = rays.as_ptr() as *const f32;
    let r: [__m256; 8] = std::array::from_fn(|i| _mm256_loadu_ps(base.add(8 * i)));
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    [
        _mm256_permute2f128_ps::<0x20>(s0, s4),
        _mm256_permute2f128_ps::<0x20>(s1, s5),
        _mm256_permute2f128_ps::<0x20>(s2, s6),
        _mm256_permute2f128_ps::<0x20>(s3, s7),
        _mm256_permute2f128_ps::<0x31>(s0, s4),
        _mm256_permute2f128_ps::<0x31>(s1, s5),
        _mm256_permute2f128_ps::<0x31>(s2, s6),
        _mm256_permute2f128_ps::<0x31>(s3, s7),
    ]
}

/// The eight boxes of `n` against the packet's intervals: a mask of the
/// boxes some lane may enter before `tfar` (the largest of the lanes'
/// ends), and a lower bound of each box's entry distance over the lanes.
/// Never misses a box that a lane's own test enters.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn interval_node(n: &super::Node8, ia: &Interval, tfar: f32) -> (u32, [f32; 8]) {
    let plane = |k: usize| _mm256_load_ps(n.b[k].as_ptr());
    let min = _mm256_min_ps;
    let max = _mm256_max_ps;
    let mul = _mm256_mul_ps;
    // The range of (plane - o) * r over the intervals: the extremes are
    // at the corners.
    let range = |k: usize, a: usize| {
        let b = plane(k);
        let d_lo = _mm256_sub_ps(b, ia.o_hi[a]);
        let d_hi = _mm256_sub_ps(b, ia.o_lo[a]);
        let (p0, p1) = (mul(d_lo, ia.r_lo[a]), mul(d_lo, ia.r_hi[a]));
        let (p2, p3) = (mul(d_hi, ia.r_lo[a]), mul(d_hi, ia.r_hi[a]));
        (min(min(p0, p1), min(p2, p3)), max(max(p0, p1), max(p2, p3)))
    };
    let lower = |a: usize| _mm256_sub_ps(range(ia.near[a], a).0, ia.margin[a]);
    let upper = |a: usize| _mm256_add_ps(range(ia.far[a], a).1, ia.margin[a]);
    let near = max(
        max(lower(0), lower(1)),
        max(lower(2), _mm256_set1_ps(ia.tmin)),
    );
    let far = min(min(upper(0), upper(1)), min(upper(2), _mm256_set1_ps(tfar)));
    let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far)) as u32;
    let mut dist = [0.0f32; 8];
    _mm256_storeu_ps(dist.as_mut_ptr(), near);
    (mask, dist)
}

/// The smallest lane of `v`.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn hmin(v: __m256) -> f32 {
    let m = _mm_min_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
    let m = _mm_min_ps(m, _mm_movehl_ps(m, m));
    let m = _mm_min_ss(m, _mm_shuffle_ps::<1>(m, m));
    _mm_cvtss_f32(m)
}

/// The largest lane of `v`.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn hmax(v: __m256) -> f32 {
    let m = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
    let m = _mm_max_ps(m, _mm_movehl_ps(m, m));
    let m = _mm_max_ss(m, _mm_shuffle_ps::<1>(m, m));
    _mm_cvtss_f32(m)
}

/// Per-lane closest hits: distance and block << 2 | lane of the triangle.
pub(crate) struct PacketHits {
    /// Distances (the range's end for lanes without a hit).
    pub t: [f32; WIDTH],
    /// Block << 2 | lane of each lane's triangle, or `u32::MAX`.
    pub best: [u32; WIDTH],
}

/// Child `slot` of `n` against the packet's eight rays: the lanes that
/// enter it within their range. All lanes' directions have the same signs,
/// so the near and far planes are the same for all, as in the single-ray
/// test.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn child(n: &super::Node8, slot: usize, p: &Packet, tfar: __m256) -> u32 {
    let t = |plane: usize, a: usize| {
        _mm256_fmsub_ps(_mm256_set1_ps(n.b[plane][slot]), p.rdir[a], p.org_rdir[a])
    };
    let [n0, n1, n2] = p.ia.near;
    let [f0, f1, f2] = p.ia.far;
    let near = _mm256_max_ps(
        _mm256_max_ps(t(n0, 0), t(n1, 1)),
        _mm256_max_ps(t(n2, 2), p.tmin),
    );
    let far = _mm256_min_ps(
        _mm256_min_ps(t(f0, 0), t(f1, 1)),
        _mm256_min_ps(t(f2, 2), tfar),
    );
    _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far)) as u32
}

/// One triangle (lane `l` of block `b`) against the packet: the lanes that
/// hit it within (`tmin`, `tfar`) and their distances, by the single-ray
/// kernel's test ([`watertight::test`]) on eight rays.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn triangle<const C: bool>(
    b: &super::Tri4,
    l: usize,
    p: &Packet,
    tfar: __m256,
) -> (u32, __m256) {
    let [kx, ky, kz] = p.k;
    // (Literal arrays: built with `map`, they went through memory.)
    let at = |i: usize, axis: usize| _mm256_set1_ps(b.v[i][axis][l]);
    let v = [
        [at(0, kx), at(0, ky), at(0, kz)],
        [at(1, kx), at(1, ky), at(1, kz)],
        [at(2, kx), at(2, ky), at(2, kz)],
    ];
    let ray = RayLanes {
        org: p.org,
        shear: p.shear,
        tmin: p.tmin,
        tmax: tfar,
        delta: p.delta,
    };
    watertight::test::<__m256, C>(v, &ray)
}

/// Lanes of block `b` holding distinct triangles (unused lanes repeat the
/// last one).
#[inline(always)]
fn distinct(b: &super::Tri4) -> usize {
    1 + (1..4).take_while(|&l| b.id[l] != b.id[l - 1]).count()
}

/// Subtrees entered by at most this many lanes are traversed ray by ray.
const FEW_LANES: u32 = 1;

/// The lanes of the packet entering each child of `n` in `mask`, by
/// lane-by-lane box tests before each lane's end `far`: for leaves always
/// (their triangles cost more than the test, and the lanes choose how they
/// are tested), for inner nodes when the lanes' origins differ (intervals
/// over a spread of origins are loose about the boxes near them); other
/// children get all lanes. Children no lane enters leave `mask`.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn entered(n: &super::Node8, mask: &mut u32, p: &Packet, far: __m256) -> [u32; 8] {
    let mut lanes = [p.lanes; 8];
    let mut m = *mask;
    while m != 0 {
        let s = m.trailing_zeros() as usize;
        m &= m - 1;
        if !p.ia.common_origin || is_leaf(n.child[s]) {
            lanes[s] = child(n, s, p, far);
            if lanes[s] == 0 {
                *mask &= !(1 << s);
            }
        }
    }
    lanes
}

/// The triangles of leaf `r` against the `lanes` of the packet whose ends
/// are `tfar`, a triangle at a time for all lanes: `hit(lane, block, slot,
/// t)` for each candidate nearer than the lane's end. Returns early when
/// `hit` returns true.
#[inline(always)]
unsafe fn leaf<const C: bool>(
    w: &Wide,
    r: u32,
    p: &Packet,
    lanes: u32,
    tfar: &[f32; WIDTH],
    mut hit: impl FnMut(usize, usize, usize, f32) -> bool,
) -> bool {
    let (a, b) = leaf_range(r);
    for (bi, blk) in w.blocks[a..b].iter().enumerate() {
        for slot in 0..distinct(blk) {
            let far = _mm256_loadu_ps(tfar.as_ptr());
            let (mask, t) = triangle::<C>(blk, slot, p, far);
            // (An uncertain lane of the conservative test may be one that
            // is finished or unused.)
            let mut mask = mask & lanes;
            if mask == 0 {
                continue;
            }
            let mut t8 = [0.0f32; WIDTH];
            _mm256_storeu_ps(t8.as_mut_ptr(), t);
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if t8[lane] < tfar[lane] && hit(lane, a + bi, slot, t8[lane]) {
                    return true;
                }
            }
        }
    }
    false
}

/// Closest hits of the packet. Each lane's candidates (with `C`, every
/// triangle within the conservative test's error bound) nearer than its
/// closest so far go to `accept(lane, id, t)`: `Some(t')` takes the
/// candidate with the new limit `t'`, `None` rejects it.
///
/// Inner nodes are tested once for the packet, by intervals; leaves lane
/// by lane. The traversal is the single ray's (nearest child first, stack
/// entries culled by their entry distance) with the packet's farthest
/// lane end as the ray's end.
///
/// # Safety
/// The CPU must have AVX2 and FMA; `w` must have nodes.
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn closest<const C: bool>(
    w: &Wide,
    p: &Packet,
    mut accept: impl FnMut(usize, u32, f32) -> Option<f32>,
) -> PacketHits {
    let mut tfar = [0.0f32; WIDTH];
    _mm256_storeu_ps(tfar.as_mut_ptr(), p.tmax);
    let mut limit = hmax(p.tmax);
    let mut best = [u32::MAX; WIDTH];
    // (child, entry distance bound, lanes entering).
    let mut stack = [(0u32, 0.0f32, 0u32); STACK];
    let mut sp = 0usize;
    let mut cur = (0u32, p.lanes);
    loop {
        let (r, lanes) = cur;
        if lanes.count_ones() <= FEW_LANES {
            // Few lanes left in this subtree: single-ray traversals, one
            // box test for eight children, are cheaper.
            let mut m = lanes;
            while m != 0 {
                let lane = m.trailing_zeros() as usize;
                m &= m - 1;
                let prep = p.lane(lane, tfar[lane]);
                let mut acc = |id, t| accept(lane, id, t);
                let (t, b) = subtree_closest::<Avx2, C>(w, &prep, r, &mut acc);
                if b != u32::MAX {
                    (tfar[lane], best[lane]) = (t, b);
                }
            }
            limit = hmax(_mm256_loadu_ps(tfar.as_ptr()));
        } else if !is_leaf(r) {
            let node = &w.nodes[r as usize];
            let (mut mask, dist) = interval_node(node, &p.ia, limit);
            let far = _mm256_loadu_ps(tfar.as_ptr());
            let entering = entered(node, &mut mask, p, far);
            if mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    cur = (node.child[i], entering[i]);
                    continue;
                }
                // Push all, sort them far to near, take the nearest.
                let base = sp;
                Avx2::prefetch(w, node.child[i]);
                stack[sp] = (node.child[i], dist[i], entering[i]);
                sp += 1;
                while mask != 0 {
                    let k = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    Avx2::prefetch(w, node.child[k]);
                    stack[sp] = (node.child[k], dist[k], entering[k]);
                    sp += 1;
                }
                sort_far_to_near(&mut stack[base..sp], |e| e.1);
                sp -= 1;
                cur = (stack[sp].0, stack[sp].2);
                continue;
            }
        } else {
            let mut found = false;
            let ends = tfar;
            leaf::<C>(w, r, p, lanes, &ends, |lane, block, slot, t| {
                if t < tfar[lane] {
                    if let Some(t) = accept(lane, w.blocks[block].id[slot], t) {
                        tfar[lane] = t;
                        best[lane] = (block as u32) << 2 | slot as u32;
                        found = true;
                    }
                }
                false
            });
            if found {
                limit = hmax(_mm256_loadu_ps(tfar.as_ptr()));
            }
        }
        // Pop the next entry nearer than the farthest lane end.
        loop {
            if sp == 0 {
                return PacketHits { t: tfar, best };
            }
            sp -= 1;
            let (r, d, lanes) = stack[sp];
            if d < limit {
                cur = (r, lanes);
                break;
            }
        }
    }
}

/// Any hits of the packet: the lanes for which `accept(lane, id, t)` took
/// a candidate. A lane stops at its first; inner nodes are tested by
/// intervals, as in [`closest`], over the lanes still running.
///
/// # Safety
/// As for [`closest`].
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn occluded<const C: bool>(
    w: &Wide,
    p: &Packet,
    mut accept: impl FnMut(usize, u32, f32) -> bool,
) -> u32 {
    let mut done = 0u32;
    // Finished lanes get an empty range, so they enter no more boxes.
    let mut tfar = [0.0f32; WIDTH];
    _mm256_storeu_ps(tfar.as_mut_ptr(), p.tmax);
    let mut limit = hmax(p.tmax);
    let mut stack = [(0u32, 0u32); STACK];
    let mut sp = 0usize;
    let mut cur = (0u32, p.lanes);
    loop {
        let (r, lanes) = cur;
        let lanes = lanes & !done;
        let before = done;
        if lanes != 0 && lanes.count_ones() <= FEW_LANES {
            // As in `closest`.
            let mut m = lanes;
            while m != 0 {
                let lane = m.trailing_zeros() as usize;
                m &= m - 1;
                let prep = p.lane(lane, tfar[lane]);
                if subtree_occluded::<Avx2, C>(w, &prep, r, |id, t| accept(lane, id, t)) {
                    done |= 1 << lane;
                    tfar[lane] = f32::NEG_INFINITY;
                }
            }
            if done == p.lanes {
                return done;
            }
        } else if lanes != 0 && !is_leaf(r) {
            let node = &w.nodes[r as usize];
            let (mut mask, _) = interval_node(node, &p.ia, limit);
            let far = _mm256_loadu_ps(tfar.as_ptr());
            let entering = entered(node, &mut mask, p, far);
            if mask != 0 {
                let entry = |k: usize| (node.child[k], (node.child[k], entering[k]));
                let i = push_any_order::<Avx2, _>(w, mask, &mut stack, &mut sp, entry);
                cur = (node.child[i], entering[i]);
                continue;
            }
        } else if lanes != 0 {
            let ends = tfar;
            let all = leaf::<C>(w, r, p, lanes, &ends, |lane, block, slot, t| {
                if done & (1 << lane) == 0 && accept(lane, w.blocks[block].id[slot], t) {
                    done |= 1 << lane;
                    tfar[lane] = f32::NEG_INFINITY;
                }
                done == p.lanes
            });
            if all {
                return done;
            }
        }
        if done != before {
            limit = hmax(_mm256_loadu_ps(tfar.as_ptr()));
        }
        if sp == 0 {
            return done;
        }
        sp -= 1;
        cur = stack[sp];
    }
}
