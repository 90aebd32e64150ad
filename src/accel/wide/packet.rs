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
//! Promise: each lane runs exactly the arithmetic of the single-ray AVX2
//! kernels (the same slab test, and the one watertight test of
//! `watertight.rs` on eight rays instead of four triangles), so a lane's
//! hit, and its `t`, are the single ray's. The watertight test's axis
//! permutation must be the same for all lanes: [`Packet::new`] refuses
//! mixed packets, which the caller traces ray by ray.
//!
//! Safe code on the [`F8`] lanes; [`PacketClosestJob`] and
//! [`PacketOccludedJob`] run it compiled for AVX2 (`simd::Avx2::run`).
//!
//! (About 600 lines, one file on purpose: the packet's set-up, its
//! interval and lane tests and its two traversals share the private
//! [`Packet`] and [`Interval`], and none is of use without the others.)

use super::kernels::{slabs, Kernels, SlabRay};
use super::lanes::Lanes;
use super::node::{is_leaf, leaf_range, Node8, Tri4};
use super::prep::{plane, Axis, Prep, Ray32, PREP_ERROR_SCALE, PREP_TINY};
use super::simd::{Avx2, Avx2Job, F8};
use super::traverse::{push_any_order, sort_far_to_near, subtree_closest, subtree_occluded, STACK};
use super::watertight::{self, RayLanes};
use super::{Wide, PACKET};

/// Rays in a packet: one per lane of a 256-bit vector.
const WIDTH: usize = PACKET;

/// The rays of a packet, lane by lane, and which lanes are in use.
#[derive(Clone, Copy)]
pub(crate) struct Packet {
    cpu: Avx2,
    /// The lanes' side of the box test.
    slab: SlabRay<F8>,
    /// The lanes' side of the triangle test, with their own ends `tmax`.
    tri: RayLanes<F8>,
    /// The axis permutation of the triangle test, common to the lanes.
    k: [Axis; 3],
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
    o_lo: [F8; 3],
    o_hi: [F8; 3],
    r_lo: [F8; 3],
    r_hi: [F8; 3],
    margin: [F8; 3],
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
    #[inline(always)]
    fn new(cpu: Avx2, w: &Wide, rays: &[Ray32], reach: Option<f32>) -> Option<Packet> {
        let first = rays.first()?;
        if rays.len() > WIDTH {
            return None;
        }
        // Unused lanes copy the first ray (their range is emptied below).
        let mut aos = [*first; WIDTH];
        aos[..rays.len()].copy_from_slice(rays);
        let [ox, oy, oz, dx, dy, dz, tmin, tmax] = F8::transpose(cpu, &aos);
        let used = (1u32 << rays.len()) - 1;
        let unused = F8::clear_bits(cpu, used);
        let tmax = tmax.blend(F8::splat(cpu, f32::NEG_INFINITY), unused);
        let d = [dx, dy, dz];
        let o = [ox, oy, oz];
        let zero = F8::splat(cpu, 0.0);
        let rdir = [
            reciprocal(cpu, dx),
            reciprocal(cpu, dy),
            reciprocal(cpu, dz),
        ];
        let org_rdir = [o[0].mul(rdir[0]), o[1].mul(rdir[1]), o[2].mul(rdir[2])];
        // All lanes must agree on the signs and the dominant axis.
        let mut near = [0usize; 3];
        for a in 0..3 {
            near[a] = 2 * a + uniform(rdir[a].lt(zero), used)? as usize;
        }
        let far = near.map(|p| p ^ 1);
        let (a0, a1, a2) = (abs(cpu, dx), abs(cpu, dy), abs(cpu, dz));
        // (`a > b` as `b < a`: the same ordered comparison.)
        let kz = if uniform(a1.lt(a0).and(a2.lt(a0)), used)? {
            0
        } else if uniform(a2.lt(a1), used)? {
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
        let shear = [d[kx].mul(rdir[kz]), d[ky].mul(rdir[kz]), rdir[kz]];
        let delta = match reach {
            Some(reach) => {
                let s = F8::splat(cpu, 1.0)
                    .add(abs(cpu, shear[0]))
                    .add(abs(cpu, shear[1]));
                F8::splat(cpu, reach)
                    .mul(s)
                    .mul(F8::splat(cpu, PREP_ERROR_SCALE))
            }
            None => zero,
        };
        Some(Packet {
            cpu,
            slab: SlabRay { rdir, org_rdir },
            tri: RayLanes {
                org: [o[kx], o[ky], o[kz]],
                shear,
                tmin,
                tmax,
                delta,
            },
            k: [Axis::of(kx), Axis::of(ky), Axis::of(kz)],
            lanes: used,
            ia: Interval::new(cpu, w, o, rdir, near, far, tmin.hmin()),
        })
    }

    /// Lane `l` as a single ray's [`Prep`], with the end `tmax`.
    #[inline(always)]
    fn lane(&self, l: usize, tmax: f32) -> Prep {
        let mut org = [0.0; 3];
        for (i, &k) in self.k.iter().enumerate() {
            org[k.get()] = self.tri.org[i].to_array()[l];
        }
        Prep {
            rdir: lane3(self.slab.rdir, l),
            org_rdir: lane3(self.slab.org_rdir, l),
            near: self.ia.near,
            far: self.ia.far,
            k: self.k,
            shear: lane3(self.tri.shear, l),
            org,
            tmin: self.tri.tmin.to_array()[l],
            tmax,
            delta: self.tri.delta.to_array()[l],
        }
    }
}

/// Lane `l` of each of `v`. (No closures over lanes: see `kernels::splat3`.)
#[inline(always)]
fn lane3(v: [F8; 3], l: usize) -> [f32; 3] {
    [v[0].to_array()[l], v[1].to_array()[l], v[2].to_array()[l]]
}

impl Interval {
    /// The intervals of origins `o` and reciprocal directions `rdir` for
    /// tree `w`, whose lanes all have the slab planes `near` and `far`.
    #[inline(always)]
    fn new(
        cpu: Avx2,
        w: &Wide,
        o: [F8; 3],
        rdir: [F8; 3],
        near: [usize; 3],
        far: [usize; 3],
        tmin: f32,
    ) -> Interval {
        let zero = F8::splat(cpu, 0.0);
        let mut ia = Interval {
            o_lo: [zero; 3],
            o_hi: [zero; 3],
            r_lo: [zero; 3],
            r_hi: [zero; 3],
            margin: [zero; 3],
            near,
            far,
            tmin,
            common_origin: true,
        };
        for a in 0..3 {
            let (o_lo, o_hi) = (o[a].hmin(), o[a].hmax());
            ia.common_origin &= o_lo == o_hi;
            let (r_lo, r_hi) = (rdir[a].hmin(), rdir[a].hmax());
            // A lane computes `b * r - o * r` with two roundings, the
            // interval `(b - o) * r` with two: each within 2^-23 of
            // (|b| + |o|) |r|; 2^-21 of it is a safe bound on both.
            let om = o_lo.abs().max(o_hi.abs());
            let rm = r_lo.abs().max(r_hi.abs());
            let margin = (w.reach + om) * rm * (1.0 / (1u32 << 21) as f32);
            ia.o_lo[a] = F8::splat(cpu, o_lo);
            ia.o_hi[a] = F8::splat(cpu, o_hi);
            ia.r_lo[a] = F8::splat(cpu, r_lo);
            ia.r_hi[a] = F8::splat(cpu, r_hi);
            ia.margin[a] = F8::splat(cpu, margin);
        }
        ia
    }
}

/// `1 / x`, tiny components replaced as in [`Prep::new`].
#[inline(always)]
fn reciprocal(cpu: Avx2, x: F8) -> F8 {
    let tiny = F8::splat(cpu, PREP_TINY);
    let signbit = F8::splat(cpu, -0.0);
    let small = abs(cpu, x).lt(tiny);
    let neg = x.lt(F8::splat(cpu, 0.0));
    let repl = tiny.blend(tiny.xor(signbit), neg);
    F8::splat(cpu, 1.0).div(x.blend(repl, small))
}

/// `|x|`.
#[inline(always)]
fn abs(cpu: Avx2, x: F8) -> F8 {
    F8::splat(cpu, -0.0).andnot(x)
}

/// The common value of mask `m` over the lanes `used`, if they agree.
#[inline(always)]
fn uniform(m: F8, used: u32) -> Option<bool> {
    let bits = m.movemask() & used;
    (bits == 0 || bits == used).then_some(bits != 0)
}

/// The eight boxes of `n` against the packet's intervals: a mask of the
/// boxes some lane may enter before `tfar` (the largest of the lanes'
/// ends), and a lower bound of each box's entry distance over the lanes.
/// Never misses a box that a lane's own test enters.
#[inline(always)]
fn interval_node(cpu: Avx2, n: &Node8, ia: &Interval, tfar: f32) -> (u32, [f32; 8]) {
    let [n0, n1, n2] = ia.near;
    let [f0, f1, f2] = ia.far;
    let near = [
        interval(cpu, n, ia, plane(0, n0), 0).0.sub(ia.margin[0]),
        interval(cpu, n, ia, plane(1, n1), 1).0.sub(ia.margin[1]),
        interval(cpu, n, ia, plane(2, n2), 2).0.sub(ia.margin[2]),
    ];
    let far = [
        interval(cpu, n, ia, plane(0, f0), 0).1.add(ia.margin[0]),
        interval(cpu, n, ia, plane(1, f1), 1).1.add(ia.margin[1]),
        interval(cpu, n, ia, plane(2, f2), 2).1.add(ia.margin[2]),
    ];
    let near = near[0]
        .max(near[1])
        .max(near[2].max(F8::splat(cpu, ia.tmin)));
    let far = far[0].min(far[1]).min(far[2].min(F8::splat(cpu, tfar)));
    (near.le(far).movemask(), near.to_array())
}

/// The range of `(plane k - o) * r` over the intervals of axis `a`: the
/// extremes are at the corners.
#[inline(always)]
fn interval(cpu: Avx2, n: &Node8, ia: &Interval, k: usize, a: usize) -> (F8, F8) {
    let b = cpu.plane(n, k);
    let d_lo = b.sub(ia.o_hi[a]);
    let d_hi = b.sub(ia.o_lo[a]);
    let (p0, p1) = (d_lo.mul(ia.r_lo[a]), d_lo.mul(ia.r_hi[a]));
    let (p2, p3) = (d_hi.mul(ia.r_lo[a]), d_hi.mul(ia.r_hi[a]));
    (p0.min(p1).min(p2.min(p3)), p0.max(p1).max(p2.max(p3)))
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
#[inline(always)]
fn child(n: &Node8, slot: usize, p: &Packet, tfar: F8) -> u32 {
    let [n0, n1, n2] = p.ia.near;
    let [f0, f1, f2] = p.ia.far;
    let near = [
        F8::splat(p.cpu, n.b[plane(0, n0)][slot]),
        F8::splat(p.cpu, n.b[plane(1, n1)][slot]),
        F8::splat(p.cpu, n.b[plane(2, n2)][slot]),
    ];
    let far = [
        F8::splat(p.cpu, n.b[plane(0, f0)][slot]),
        F8::splat(p.cpu, n.b[plane(1, f1)][slot]),
        F8::splat(p.cpu, n.b[plane(2, f2)][slot]),
    ];
    slabs(near, far, &p.slab, p.tri.tmin, tfar).0
}

/// One triangle (lane `l` of block `b`) against the packet: the lanes that
/// hit it within (`tmin`, `tfar`) and their distances, by the single-ray
/// kernel's test ([`watertight::test`]) on eight rays.
#[inline(always)]
fn triangle<const C: bool>(b: &Tri4, l: usize, p: &Packet, tfar: F8) -> (u32, F8) {
    // (Literal arrays: built with `map`, they went through memory.)
    let v = [vertex(p, b, 0, l), vertex(p, b, 1, l), vertex(p, b, 2, l)];
    let ray = RayLanes {
        tmax: tfar,
        ..p.tri
    };
    watertight::test::<F8, C>(p.cpu, v, &ray)
}

/// Vertex `i` of triangle `l` of `b` in every lane, in the packet's
/// permuted axes.
#[inline(always)]
fn vertex(p: &Packet, b: &Tri4, i: usize, l: usize) -> [F8; 3] {
    let [kx, ky, kz] = p.k;
    [
        F8::splat(p.cpu, b.v[i][kx.get()][l]),
        F8::splat(p.cpu, b.v[i][ky.get()][l]),
        F8::splat(p.cpu, b.v[i][kz.get()][l]),
    ]
}

/// Lanes of block `b` holding distinct triangles (unused lanes repeat the
/// last one).
#[inline(always)]
fn distinct(b: &Tri4) -> usize {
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
#[inline(always)]
fn entered(n: &Node8, mask: &mut u32, p: &Packet, far: F8) -> [u32; 8] {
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
fn leaf<const C: bool>(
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
            let far = F8::new(p.cpu, tfar);
            let (mask, t) = triangle::<C>(blk, slot, p, far);
            // (An uncertain lane of the conservative test may be one that
            // is finished or unused.)
            let mut mask = mask & lanes;
            if mask == 0 {
                continue;
            }
            let t8 = t.to_array();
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

/// Closest hits of the packet of `rays` over tree `w`, with the error
/// bounds of `reach` (fields in that order: `w`, `rays`, `reach`,
/// `accept`), or `None` if they make no packet ([`Packet::new`]), as an
/// [`Avx2Job`]. Each lane's candidates (with `C`, every triangle within
/// the conservative test's error bound) nearer than its closest so far go
/// to `accept(lane, id, t)`: `Some(t')` takes the candidate with the new
/// limit `t'`, `None` rejects it.
pub(crate) struct PacketClosestJob<'a, F, const C: bool>(
    pub &'a Wide,
    pub &'a [Ray32],
    pub Option<f32>,
    pub &'a mut F,
);

impl<F: FnMut(usize, u32, f32) -> Option<f32>, const C: bool> Avx2Job
    for PacketClosestJob<'_, F, C>
{
    type Out = Option<PacketHits>;
    #[inline(always)]
    fn run(self, cpu: Avx2) -> Option<PacketHits> {
        let PacketClosestJob(w, rays, reach, accept) = self;
        let p = Packet::new(cpu, w, rays, reach)?;
        Some(closest::<C>(w, &p, accept))
    }
}

/// Any hits of the packet (fields as in [`PacketClosestJob`]), bit `l` for
/// lane `l`, or `None` if the rays make no packet, as an [`Avx2Job`]: the
/// lanes for which `accept(lane, id, t)` took a candidate.
pub(crate) struct PacketOccludedJob<'a, F, const C: bool>(
    pub &'a Wide,
    pub &'a [Ray32],
    pub Option<f32>,
    pub &'a mut F,
);

impl<F: FnMut(usize, u32, f32) -> bool, const C: bool> Avx2Job for PacketOccludedJob<'_, F, C> {
    type Out = Option<u32>;
    #[inline(always)]
    fn run(self, cpu: Avx2) -> Option<u32> {
        let PacketOccludedJob(w, rays, reach, accept) = self;
        let p = Packet::new(cpu, w, rays, reach)?;
        Some(occluded::<C>(w, &p, accept))
    }
}

/// Closest hits of the packet (see [`PacketClosestJob`]).
///
/// Inner nodes are tested once for the packet, by intervals; leaves lane
/// by lane. The traversal is the single ray's (nearest child first, stack
/// entries culled by their entry distance) with the packet's farthest
/// lane end as the ray's end. `w` must have nodes.
#[inline(always)]
fn closest<const C: bool>(
    w: &Wide,
    p: &Packet,
    mut accept: impl FnMut(usize, u32, f32) -> Option<f32>,
) -> PacketHits {
    let cpu = p.cpu;
    let mut tfar = p.tri.tmax.to_array();
    let mut limit = p.tri.tmax.hmax();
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
                let (t, b) = subtree_closest::<Avx2, C>(cpu, w, &prep, r, &mut acc);
                if b != u32::MAX {
                    (tfar[lane], best[lane]) = (t, b);
                }
            }
            limit = F8::new(cpu, &tfar).hmax();
        } else if !is_leaf(r) {
            let node = &w.nodes[r as usize];
            let (mut mask, dist) = interval_node(cpu, node, &p.ia, limit);
            let entering = entered(node, &mut mask, p, F8::new(cpu, &tfar));
            if mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    cur = (node.child[i], entering[i]);
                    continue;
                }
                // Push all, sort them far to near, take the nearest.
                let base = sp;
                cpu.prefetch(w, node.child[i]);
                stack[sp] = (node.child[i], dist[i], entering[i]);
                sp += 1;
                while mask != 0 {
                    let k = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    cpu.prefetch(w, node.child[k]);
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
                limit = F8::new(cpu, &tfar).hmax();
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

/// Any hits of the packet (see [`PacketOccludedJob`]). A lane stops at its
/// first; inner nodes are tested by intervals, as in [`closest`], over the
/// lanes still running.
#[inline(always)]
fn occluded<const C: bool>(
    w: &Wide,
    p: &Packet,
    mut accept: impl FnMut(usize, u32, f32) -> bool,
) -> u32 {
    let cpu = p.cpu;
    let mut done = 0u32;
    // Finished lanes get an empty range, so they enter no more boxes.
    let mut tfar = p.tri.tmax.to_array();
    let mut limit = p.tri.tmax.hmax();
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
                if subtree_occluded::<Avx2, C>(cpu, w, &prep, r, |id, t| accept(lane, id, t)) {
                    done |= 1 << lane;
                    tfar[lane] = f32::NEG_INFINITY;
                }
            }
            if done == p.lanes {
                return done;
            }
        } else if lanes != 0 && !is_leaf(r) {
            let node = &w.nodes[r as usize];
            let (mut mask, _) = interval_node(cpu, node, &p.ia, limit);
            let entering = entered(node, &mut mask, p, F8::new(cpu, &tfar));
            if mask != 0 {
                let entry = |k: usize| (node.child[k], (node.child[k], entering[k]));
                let i = push_any_order(cpu, w, mask, &mut stack, &mut sp, entry);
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
            limit = F8::new(cpu, &tfar).hmax();
        }
        if sp == 0 {
            return done;
        }
        sp -= 1;
        cur = stack[sp];
    }
}
