//! The single-precision traversal core: an 8-wide BVH with uncompressed
//! f32 boxes and triangles stored in leaf order, four to a block, with the
//! vertices laid out for a SIMD watertight test.
//!
//! The tree is built by obvhs (PLOC, reinsertion, SAH leaf collapse) and
//! widened here by repeatedly opening the largest child, as Embree and
//! Wald et al. ("Getting Rid of Packets", 2008) do. Traversal is the
//! classic single-ray one of Embree's BVH8: all eight boxes at once, the
//! hit children visited nearest first, stack entries culled by their entry
//! distance. The kernels exist twice, AVX2+FMA (chosen at run time) and
//! portable scalar code with the same arithmetic.

use glam::Vec3;
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::ploc::{PlocSearchDistance, SortPrecision};
use obvhs::BvhBuildParams;

#[cfg(target_arch = "x86_64")]
mod avx2;
mod batch;
mod collapse;
#[cfg(target_arch = "x86_64")]
mod packet;
mod scalar;
#[cfg(target_arch = "x86_64")]
mod watertight;

pub use batch::{coherent, Hit32};
pub use collapse::Costs;

/// Rays traced together by the packet traversal ([`Wide::closest_packet`]).
pub const PACKET: usize = 8;

/// A ray in single precision with its parameter range (eight floats, in
/// this order: the packet traversal loads them as such).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Ray32 {
    /// Origin.
    pub origin: [f32; 3],
    /// Direction (need not be unit; `t` is in its units).
    pub dir: [f32; 3],
    /// Smallest `t` accepted (exclusive).
    pub tmin: f32,
    /// Largest `t` accepted (exclusive).
    pub tmax: f32,
}

/// An inner node: eight child boxes as planes (`min x, max x, min y, ...`,
/// eight lanes each) and eight child references. Empty slots have inverted
/// boxes, which no ray enters.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct Node8 {
    /// `b[2 * axis + (0 for min, 1 for max)][child]`.
    pub b: [[f32; 8]; 6],
    /// Child references ([`leaf_ref`] or an index into `nodes`).
    pub child: [u32; 8],
}

/// Four triangles: `v[vertex][axis][lane]`, and their primitive ids.
/// Unused lanes repeat a real triangle of the block, so they can only
/// report a hit that is already reported.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct Tri4 {
    /// Vertex coordinates, structure of arrays.
    pub v: [[[f32; 4]; 3]; 3],
    /// Primitive ids (indices into the builder's input).
    pub id: [u32; 4],
}

const LEAF: u32 = 1 << 31;
const COUNT_SHIFT: u32 = 27;
/// Most blocks one leaf can hold.
pub const MAX_LEAF_BLOCKS: u32 = 16;

/// The reference of a leaf of `count` blocks starting at block `first`.
pub fn leaf_ref(first: u32, count: u32) -> u32 {
    debug_assert!((1..=MAX_LEAF_BLOCKS).contains(&count) && first < (1 << COUNT_SHIFT));
    LEAF | ((count - 1) << COUNT_SHIFT) | first
}

#[inline(always)]
fn is_leaf(r: u32) -> bool {
    r & LEAF != 0
}

#[inline(always)]
fn leaf_range(r: u32) -> (usize, usize) {
    let first = (r & ((1 << COUNT_SHIFT) - 1)) as usize;
    let count = (((r >> COUNT_SHIFT) & 0xf) + 1) as usize;
    (first, first + count)
}

/// Tuning of the build, chosen by measurement on the benchmark meshes.
#[derive(Clone, Copy, Debug)]
pub struct BuildParams {
    /// obvhs' BVH2 parameters (PLOC, reinsertion; its leaf collapse is
    /// not used: leaves come from [`Costs`]).
    pub bvh2: BvhBuildParams,
    /// The SAH costs of the collapse to eight-wide nodes.
    pub costs: Costs,
}

impl Default for BuildParams {
    fn default() -> Self {
        BuildParams {
            bvh2: BvhBuildParams {
                pre_split: false,
                ploc_search_distance: PlocSearchDistance::Medium,
                search_depth_threshold: 3,
                reinsertion_batch_ratio: 0.05,
                post_collapse_reinsertion_batch_ratio_multiplier: 2.0,
                sort_precision: SortPrecision::U64,
                max_prims_per_leaf: 1,
                collapse_traversal_cost: 3.0,
            },
            costs: Costs {
                block: 0.15,
                max_leaf: 16,
            },
        }
    }
}

/// The wide BVH over triangles.
#[derive(Clone, Debug, Default)]
pub struct Wide {
    /// Inner nodes; the root is `nodes[0]`.
    pub nodes: Vec<Node8>,
    /// Triangle blocks in leaf order.
    pub blocks: Vec<Tri4>,
    /// The largest coordinate magnitude of any box (for the packet
    /// traversal's rounding bound).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    reach: f32,
}

impl Wide {
    /// Builds over `tris` (f32 vertices for the test) whose boxes are
    /// `boxes` (which may be padded to contain the exact primitives).
    pub fn build(tris: &[[Vec3; 3]], boxes: &[Aabb], params: &BuildParams) -> Wide {
        if tris.is_empty() {
            return Wide::default();
        }
        let bvh2 = build_bvh2(boxes, params.bvh2, &mut Default::default());
        let w = collapse::collapse(&bvh2, tris, params.costs);
        let reach = boxes.iter().fold(0.0f32, |m, b| {
            m.max(b.min.abs().max_element())
                .max(b.max.abs().max_element())
        });
        Wide {
            nodes: rehouse(w.nodes),
            blocks: rehouse(w.blocks),
            reach,
        }
    }

    /// Closest hit: `(t, primitive id)` with `t` in (`tmin`, `tmax`), by
    /// the watertight f32 test.
    pub fn closest(&self, ray: &Ray32) -> Option<(f32, u32)> {
        self.closest_with::<false>(&Prep::new(ray), |_, t| Some(t))
    }

    /// True if any triangle lies along the ray within its range.
    pub fn occluded(&self, ray: &Ray32) -> bool {
        self.occluded_with::<false>(&Prep::new(ray), |_, _| true)
    }

    /// Closest-hit traversal where `accept(id, t)` decides each candidate
    /// nearer than the current closest: `Some(t')` takes it (and makes `t'`
    /// the new limit), `None` rejects it. With `CONSERVATIVE`, candidates
    /// include every triangle within the error bound `p.delta`.
    pub(crate) fn closest_with<const CONSERVATIVE: bool>(
        &self,
        p: &Prep,
        accept: impl FnMut(u32, f32) -> Option<f32>,
    ) -> Option<(f32, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { avx2::closest::<CONSERVATIVE>(self, p, accept) };
        }
        scalar::closest::<CONSERVATIVE>(self, p, accept)
    }

    /// Any-hit traversal: true at the first candidate `accept(id, t)` takes.
    pub(crate) fn occluded_with<const CONSERVATIVE: bool>(
        &self,
        p: &Prep,
        accept: impl FnMut(u32, f32) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: as in `closest_with`.
            return unsafe { avx2::occluded::<CONSERVATIVE>(self, p, accept) };
        }
        scalar::occluded::<CONSERVATIVE>(self, p, accept)
    }

    /// Closest hits of `rays`, several traversals interleaved (one thread).
    pub fn closest_stream(&self, rays: &[Ray32], out: &mut [batch::Hit32]) {
        assert_eq!(rays.len(), out.len(), "one result per ray");
        if self.nodes.is_empty() || rays.is_empty() {
            out.fill(batch::Hit32::MISS);
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: as in `closest_with`.
            return unsafe { avx2::closest_stream(self, rays, out) };
        }
        scalar::closest_stream(self, rays, out)
    }

    /// Any hits of `rays`, several traversals interleaved (one thread).
    pub fn occluded_stream(&self, rays: &[Ray32], out: &mut [bool]) {
        assert_eq!(rays.len(), out.len(), "one result per ray");
        if self.nodes.is_empty() || rays.is_empty() {
            out.fill(false);
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: as in `closest_with`.
            return unsafe { avx2::occluded_stream(self, rays, out) };
        }
        scalar::occluded_stream(self, rays, out)
    }

    /// Closest hits of up to [`PACKET`] rays traced together: fastest for
    /// rays that go the same way (the packet traversal of
    /// `wide/packet.rs`); any rays are answered as [`Wide::closest`] would.
    pub fn closest_packet(&self, rays: &[Ray32], out: &mut [Hit32]) {
        assert!(
            rays.len() <= PACKET && rays.len() == out.len(),
            "one result per ray"
        );
        let mut hits = [None; PACKET];
        self.closest_packet_with::<false>(rays, None, |_, _, t| Some(t), &mut hits);
        for (o, h) in out.iter_mut().zip(hits) {
            *o = h.map_or(Hit32::MISS, |(t, id)| Hit32 { t, id });
        }
    }

    /// Any hits of up to [`PACKET`] rays traced together (see
    /// [`Wide::closest_packet`]).
    pub fn occluded_packet(&self, rays: &[Ray32], out: &mut [bool]) {
        assert!(
            rays.len() <= PACKET && rays.len() == out.len(),
            "one result per ray"
        );
        let mask = self.occluded_packet_with::<false>(rays, None, |_, _, _| true);
        for (l, o) in out.iter_mut().enumerate() {
            *o = mask & (1 << l) != 0;
        }
    }

    /// [`Wide::closest_with`] for `rays` (at most [`PACKET`]; with
    /// `reach`, prepared with [`Prep::with_error`]), traced as a packet
    /// where the CPU and the rays allow: `accept(lane, id, t)` decides lane
    /// `lane`'s candidates; lane `l`'s answer goes to `out[l]`.
    pub(crate) fn closest_packet_with<const CONSERVATIVE: bool>(
        &self,
        rays: &[Ray32],
        reach: Option<f32>,
        mut accept: impl FnMut(usize, u32, f32) -> Option<f32>,
        out: &mut [Option<(f32, u32)>],
    ) {
        if self.nodes.is_empty() {
            out.fill(None);
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            if let Some(p) = unsafe { packet::Packet::new(self, rays, reach) } {
                // SAFETY: as above; the tree has nodes.
                let h = unsafe { packet::closest::<CONSERVATIVE>(self, &p, accept) };
                for (l, o) in out.iter_mut().take(rays.len()).enumerate() {
                    let b = h.best[l];
                    *o = (b != u32::MAX)
                        .then(|| (h.t[l], self.blocks[(b >> 2) as usize].id[(b & 3) as usize]));
                }
                return;
            }
        }
        for (l, (r, o)) in rays.iter().zip(out.iter_mut()).enumerate() {
            let p = prep(r, reach);
            *o = self.closest_with::<CONSERVATIVE>(&p, |id, t| accept(l, id, t));
        }
    }

    /// [`Wide::occluded_with`] for `rays`, as a packet where possible (see
    /// [`Wide::closest_packet_with`]): bit `l` of the answer is lane `l`'s.
    pub(crate) fn occluded_packet_with<const CONSERVATIVE: bool>(
        &self,
        rays: &[Ray32],
        reach: Option<f32>,
        mut accept: impl FnMut(usize, u32, f32) -> bool,
    ) -> u32 {
        if self.nodes.is_empty() {
            return 0;
        }
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: as in `closest_packet_with`.
            if let Some(p) = unsafe { packet::Packet::new(self, rays, reach) } {
                // SAFETY: as above.
                return unsafe { packet::occluded::<CONSERVATIVE>(self, &p, accept) };
            }
        }
        let mut mask = 0;
        for (l, r) in rays.iter().enumerate() {
            let p = prep(r, reach);
            if self.occluded_with::<CONSERVATIVE>(&p, |id, t| accept(l, id, t)) {
                mask |= 1 << l;
            }
        }
        mask
    }

    /// [`Wide::closest`] by the portable kernels, whatever the CPU (tests).
    pub fn closest_scalar(&self, ray: &Ray32) -> Option<(f32, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        scalar::closest::<false>(self, &Prep::new(ray), |_, t| Some(t))
    }

    /// [`Wide::occluded`] by the portable kernels (tests).
    pub fn occluded_scalar(&self, ray: &Ray32) -> bool {
        !self.nodes.is_empty() && scalar::occluded::<false>(self, &Prep::new(ray), |_, _| true)
    }
}

/// The [`Prep`] of `r`, with the error bound of `reach` if given.
fn prep(r: &Ray32, reach: Option<f32>) -> Prep {
    let p = Prep::new(r);
    match reach {
        Some(reach) => p.with_error(reach),
        None => p,
    }
}

fn empty_node() -> Node8 {
    let mut b = [[0.0; 8]; 6];
    for axis in 0..3 {
        b[2 * axis] = [f32::INFINITY; 8];
        b[2 * axis + 1] = [f32::NEG_INFINITY; 8];
    }
    Node8 { b, child: [0; 8] }
}

fn set_child(node: &mut Node8, slot: usize, aabb: &Aabb, r: u32) {
    for axis in 0..3 {
        node.b[2 * axis][slot] = aabb.min[axis];
        node.b[2 * axis + 1][slot] = aabb.max[axis];
    }
    node.child[slot] = r;
}

fn block(ids: &[u32], tris: &[[Vec3; 3]]) -> Tri4 {
    let mut b = Tri4 {
        v: [[[0.0; 4]; 3]; 3],
        id: [0; 4],
    };
    for lane in 0..4 {
        let id = ids[lane.min(ids.len() - 1)];
        let t = &tris[id as usize];
        for (vertex, p) in t.iter().enumerate() {
            for axis in 0..3 {
                b.v[vertex][axis][lane] = p[axis];
            }
        }
        b.id[lane] = id;
    }
    b
}

/// Direction components smaller than this are replaced by it (with their
/// sign) before taking reciprocals.
const PREP_TINY: f32 = 1e-18;
/// See [`Prep::with_error`].
const PREP_ERROR_SCALE: f32 = 1.0 / (1u32 << 20) as f32;

/// What a ray needs for the box and triangle tests, computed once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prep {
    /// Reciprocal direction (zero components replaced by tiny ones).
    pub rdir: [f32; 3],
    /// `origin * rdir`, for the fused box test `b * rdir - origin * rdir`.
    pub org_rdir: [f32; 3],
    /// Plane index of the near and far side on each axis.
    pub near: [usize; 3],
    /// See `near`.
    pub far: [usize; 3],
    /// The axis permutation of the watertight test: x, y, then the
    /// dominant axis z.
    pub k: [usize; 3],
    /// Shear constants `(dx/dz, dy/dz, 1/dz)` in permuted axes.
    pub shear: [f32; 3],
    /// Origin.
    pub org: [f32; 3],
    /// Range.
    pub tmin: f32,
    /// See `tmin`.
    pub tmax: f32,
    /// For the conservative test: a bound on the error of each permuted,
    /// sheared vertex coordinate (see [`Prep::with_error`]).
    pub delta: f32,
}

impl Prep {
    pub fn new(r: &Ray32) -> Prep {
        const TINY: f32 = PREP_TINY;
        let d = r.dir;
        let safe = |x: f32| {
            if x.abs() < TINY {
                if x >= 0.0 {
                    TINY
                } else {
                    -TINY
                }
            } else {
                x
            }
        };
        let rdir = d.map(|x| 1.0 / safe(x));
        let org_rdir = std::array::from_fn(|a| r.origin[a] * rdir[a]);
        let near = std::array::from_fn(|a| 2 * a + (rdir[a] < 0.0) as usize);
        let far = near.map(|p| p ^ 1);
        let a = d.map(f32::abs);
        let kz = if a[0] > a[1] && a[0] > a[2] {
            0
        } else if a[1] > a[2] {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        // The dominant axis is far from zero, so `rdir[kz]` is exactly
        // 1 / d[kz]: two products instead of three more divisions.
        let shear = [d[kx] * rdir[kz], d[ky] * rdir[kz], rdir[kz]];
        Prep {
            rdir,
            org_rdir,
            near,
            far,
            k: [kx, ky, kz],
            shear,
            org: r.origin,
            tmin: r.tmin,
            tmax: r.tmax,
            delta: 0.0,
        }
    }

    /// Sets the error bound of the conservative test for a ray whose
    /// origin, and the vertices, were rounded from f64 coordinates of
    /// magnitude at most `reach`: a few roundings of that size on each
    /// translated, sheared coordinate, with slack.
    pub fn with_error(mut self, reach: f32) -> Prep {
        let s = 1.0 + self.shear[0].abs() + self.shear[1].abs();
        self.delta = reach * s * PREP_ERROR_SCALE;
        self
    }
}

/// Relative rounding bound of the products in the edge functions, with
/// slack (three roundings of 2^-24).
pub(crate) const EDGE_REL: f32 = 1.0 / (1u32 << 21) as f32;

/// Traversal stack depth: a wide BVH over 2^32 triangles is far shallower.
pub(crate) const STACK: usize = 64;

/// The single-ray traversal, generic over the kernels so that the AVX2 and
/// scalar versions share it (and inline it into their own entry points).
pub(crate) trait Kernels {
    /// Hit mask of the eight children of `n` within (`tmin`, `tmax`), and
    /// their entry distances.
    ///
    /// # Safety
    /// The CPU must have the kernels' target features.
    unsafe fn node(n: &Node8, p: &Prep, tmax: f32) -> (u32, [f32; 8]);
    /// Hit mask and distances of the four triangles of `b` in (`tmin`, `tmax`).
    /// With `CONSERVATIVE`, also every triangle the exact ray might hit:
    /// edge functions within their error bound of zero, and projected
    /// areas within theirs, count as inside.
    ///
    /// # Safety
    /// As for `node`.
    unsafe fn tri4<const CONSERVATIVE: bool>(b: &Tri4, p: &Prep, tmax: f32) -> (u32, [f32; 4]);
    /// Starts loading child `r` (a node or a leaf's first block) into cache.
    #[inline(always)]
    fn prefetch(_w: &Wide, _r: u32) {}
}

/// The state of one closest-hit traversal, advanced a node or a leaf at a
/// time: by [`closest_impl`] to the end, or interleaved with other rays'
/// by [`stream_impl`].
pub(crate) struct Closest {
    p: Prep,
    tmax: f32,
    /// Block << 2 | lane of the closest hit so far, or `u32::MAX`.
    best: u32,
    /// The node or leaf to visit next.
    cur: u32,
    sp: usize,
    stack: [(u32, f32); STACK],
}

impl Closest {
    #[inline(always)]
    pub(crate) fn new(p: &Prep) -> Closest {
        Closest {
            p: *p,
            tmax: p.tmax,
            best: u32::MAX,
            cur: 0,
            sp: 0,
            stack: [(0, 0.0); STACK],
        }
    }

    #[inline(always)]
    fn reset(&mut self, p: &Prep) {
        self.p = *p;
        self.tmax = p.tmax;
        self.best = u32::MAX;
        self.cur = 0;
        self.sp = 0;
    }

    /// `(t, id)` of the closest hit, once [`Closest::step`] has finished.
    #[inline(always)]
    fn result(&self, w: &Wide) -> Option<(f32, u32)> {
        (self.best != u32::MAX).then(|| {
            let b = &w.blocks[(self.best >> 2) as usize];
            (self.tmax, b.id[(self.best & 3) as usize])
        })
    }

    /// Visits `cur` and chooses the next; false when the traversal is over.
    ///
    /// # Safety
    /// The CPU must have `K`'s target features.
    #[inline(always)]
    unsafe fn step<K: Kernels, const C: bool>(
        &mut self,
        w: &Wide,
        accept: &mut impl FnMut(u32, f32) -> Option<f32>,
    ) -> bool {
        if !is_leaf(self.cur) {
            if self.descend::<K>(w) {
                return true;
            }
        } else {
            self.leaf::<K, C>(w, accept);
        }
        // Pop the next entry still nearer than the closest hit so far.
        while self.sp > 0 {
            self.sp -= 1;
            let (r, d) = self.stack[self.sp];
            if d < self.tmax {
                self.cur = r;
                return true;
            }
        }
        false
    }

    /// Tests the children of node `cur`; true if it chose one to visit
    /// (the others hit are pushed, far first).
    #[inline(always)]
    unsafe fn descend<K: Kernels>(&mut self, w: &Wide) -> bool {
        let node = &w.nodes[self.cur as usize];
        let (mut mask, dist) = K::node(node, &self.p, self.tmax);
        if mask == 0 {
            return false;
        }
        let i = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        if mask == 0 {
            self.cur = node.child[i];
            return true;
        }
        let j = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        let (c0, d0, c1, d1) = (node.child[i], dist[i], node.child[j], dist[j]);
        K::prefetch(w, c0);
        K::prefetch(w, c1);
        let sp = self.sp;
        if mask == 0 {
            // Two: visit the nearer, keep the farther.
            let (near, far) = if d0 <= d1 {
                (c0, (c1, d1))
            } else {
                (c1, (c0, d0))
            };
            self.stack[sp] = far;
            self.sp = sp + 1;
            self.cur = near;
            return true;
        }
        // Three or more: push all, sort them far to near, take the nearest.
        self.stack[sp] = (c0, d0);
        self.stack[sp + 1] = (c1, d1);
        let mut top = sp + 2;
        while mask != 0 {
            let k = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            K::prefetch(w, node.child[k]);
            self.stack[top] = (node.child[k], dist[k]);
            top += 1;
        }
        sort_far_to_near(&mut self.stack[sp..top], |e| e.1);
        self.sp = top - 1;
        self.cur = self.stack[top - 1].0;
        true
    }

    /// Tests the triangles of leaf `cur`.
    #[inline(always)]
    unsafe fn leaf<K: Kernels, const C: bool>(
        &mut self,
        w: &Wide,
        accept: &mut impl FnMut(u32, f32) -> Option<f32>,
    ) {
        let (a, b) = leaf_range(self.cur);
        for (bi, blk) in w.blocks[a..b].iter().enumerate() {
            let (mut mask, t) = K::tri4::<C>(blk, &self.p, self.tmax);
            while mask != 0 {
                let lane = mask.trailing_zeros();
                mask &= mask - 1;
                let tl = t[lane as usize];
                if tl < self.tmax {
                    if let Some(t) = accept(blk.id[lane as usize], tl) {
                        self.tmax = t;
                        self.best = ((a + bi) as u32) << 2 | lane;
                    }
                }
            }
        }
    }
}

/// # Safety
/// The CPU must have `K`'s target features.
#[inline(always)]
pub(crate) unsafe fn closest_impl<K: Kernels, const C: bool>(
    w: &Wide,
    p: &Prep,
    mut accept: impl FnMut(u32, f32) -> Option<f32>,
) -> Option<(f32, u32)> {
    let mut s = Closest::new(p);
    while s.step::<K, C>(w, &mut accept) {}
    s.result(w)
}

/// [`closest_impl`] over the subtree `root` only: `(t, block << 2 | slot)`
/// of the closest hit nearer than `p.tmax`, or `(p.tmax, u32::MAX)`.
///
/// # Safety
/// As for [`closest_impl`].
#[inline(always)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) unsafe fn subtree_closest<K: Kernels, const C: bool>(
    w: &Wide,
    p: &Prep,
    root: u32,
    accept: &mut impl FnMut(u32, f32) -> Option<f32>,
) -> (f32, u32) {
    let mut s = Closest::new(p);
    s.cur = root;
    while s.step::<K, C>(w, accept) {}
    (s.tmax, s.best)
}

/// Rays traced at once by the stream traversal.
pub(crate) const STREAM: usize = 16;

/// One traversal of a stream: started, advanced a step at a time, and
/// read out when over.
trait StreamLane: Sized {
    /// The answer for one ray.
    type Answer;
    fn start(p: &Prep) -> Self;
    fn restart(&mut self, p: &Prep);
    /// # Safety
    /// The CPU must have `K`'s target features.
    unsafe fn step<K: Kernels>(&mut self, w: &Wide) -> bool;
    /// The node or leaf the next step visits.
    fn next(&self) -> u32;
    fn answer(&self, w: &Wide) -> Self::Answer;
}

impl StreamLane for Closest {
    type Answer = batch::Hit32;
    fn start(p: &Prep) -> Self {
        Closest::new(p)
    }
    fn restart(&mut self, p: &Prep) {
        self.reset(p)
    }
    #[inline(always)]
    unsafe fn step<K: Kernels>(&mut self, w: &Wide) -> bool {
        Closest::step::<K, false>(self, w, &mut |_, t| Some(t))
    }
    fn next(&self) -> u32 {
        self.cur
    }
    fn answer(&self, w: &Wide) -> batch::Hit32 {
        self.result(w)
            .map_or(batch::Hit32::MISS, |(t, id)| batch::Hit32 { t, id })
    }
}

impl StreamLane for Occluded {
    type Answer = bool;
    fn start(p: &Prep) -> Self {
        Occluded::new(p)
    }
    fn restart(&mut self, p: &Prep) {
        self.reset(p)
    }
    #[inline(always)]
    unsafe fn step<K: Kernels>(&mut self, w: &Wide) -> bool {
        Occluded::step::<K>(self, w)
    }
    fn next(&self) -> u32 {
        self.cur
    }
    fn answer(&self, _: &Wide) -> bool {
        self.hit
    }
}

/// The answers for many rays, [`STREAM`] traversals interleaved: each step
/// of one ray prefetches the node it goes to next and yields to the
/// others, so several cache misses are in flight at once instead of one
/// (the memory-level parallelism an incoherent ray alone cannot offer).
///
/// # Safety
/// As for [`closest_impl`].
#[inline(always)]
unsafe fn stream_impl<K: Kernels, L: StreamLane>(w: &Wide, rays: &[Ray32], out: &mut [L::Answer]) {
    let n = rays.len().min(STREAM);
    let mut lanes: [(usize, L); STREAM] =
        std::array::from_fn(|l| (l, L::start(&Prep::new(&rays[l.min(rays.len() - 1)]))));
    let mut next = n;
    let mut active = n;
    while active > 0 {
        for (i, s) in lanes[..n].iter_mut() {
            if *i == usize::MAX {
                continue;
            }
            if s.step::<K>(w) {
                K::prefetch(w, s.next());
                continue;
            }
            out[*i] = s.answer(w);
            if next < rays.len() {
                *i = next;
                s.restart(&Prep::new(&rays[next]));
                next += 1;
            } else {
                *i = usize::MAX;
                active -= 1;
            }
        }
    }
}

/// Closest hits of many rays, interleaved (see [`stream_impl`]).
///
/// # Safety
/// As for [`closest_impl`].
#[inline(always)]
pub(crate) unsafe fn closest_stream_impl<K: Kernels>(
    w: &Wide,
    rays: &[Ray32],
    out: &mut [batch::Hit32],
) {
    stream_impl::<K, Closest>(w, rays, out)
}

/// # Safety
/// As for [`closest_impl`].
#[inline(always)]
pub(crate) unsafe fn occluded_impl<K: Kernels, const C: bool>(
    w: &Wide,
    p: &Prep,
    accept: impl FnMut(u32, f32) -> bool,
) -> bool {
    subtree_occluded::<K, C>(w, p, 0, accept)
}

/// [`occluded_impl`] over the subtree `root` only.
///
/// # Safety
/// As for [`closest_impl`].
#[inline(always)]
pub(crate) unsafe fn subtree_occluded<K: Kernels, const C: bool>(
    w: &Wide,
    p: &Prep,
    root: u32,
    mut accept: impl FnMut(u32, f32) -> bool,
) -> bool {
    let p = *p;
    let tmax = p.tmax;
    let mut stack = [0u32; STACK];
    let mut sp = 0usize;
    let mut cur = root;
    loop {
        if !is_leaf(cur) {
            let node = &w.nodes[cur as usize];
            let (mask, _) = K::node(node, &p, tmax);
            if mask != 0 {
                let i = push_any_order::<K, _>(w, mask, &mut stack, &mut sp, |k| {
                    (node.child[k], node.child[k])
                });
                cur = node.child[i];
                continue;
            }
        } else {
            let (a, b) = leaf_range(cur);
            for blk in &w.blocks[a..b] {
                let (mut mask, t) = K::tri4::<C>(blk, &p, tmax);
                while mask != 0 {
                    let lane = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if accept(blk.id[lane], t[lane]) {
                        return true;
                    }
                }
            }
        }
        if sp == 0 {
            return false;
        }
        sp -= 1;
        cur = stack[sp];
    }
}

/// The state of one any-hit traversal (see [`Closest`]).
struct Occluded {
    p: Prep,
    cur: u32,
    sp: usize,
    hit: bool,
    stack: [u32; STACK],
}

impl Occluded {
    #[inline(always)]
    fn new(p: &Prep) -> Occluded {
        Occluded {
            p: *p,
            cur: 0,
            sp: 0,
            hit: false,
            stack: [0; STACK],
        }
    }

    #[inline(always)]
    fn reset(&mut self, p: &Prep) {
        self.p = *p;
        self.cur = 0;
        self.sp = 0;
        self.hit = false;
    }

    /// Visits `cur` and chooses the next; false when over (`hit` says how).
    #[inline(always)]
    unsafe fn step<K: Kernels>(&mut self, w: &Wide) -> bool {
        if !is_leaf(self.cur) {
            let node = &w.nodes[self.cur as usize];
            let (mask, _) = K::node(node, &self.p, self.p.tmax);
            if mask != 0 {
                let (stack, sp) = (&mut self.stack, &mut self.sp);
                let i =
                    push_any_order::<K, _>(w, mask, stack, sp, |k| (node.child[k], node.child[k]));
                self.cur = node.child[i];
                return true;
            }
        } else {
            let (a, b) = leaf_range(self.cur);
            for blk in &w.blocks[a..b] {
                if K::tri4::<false>(blk, &self.p, self.p.tmax).0 != 0 {
                    self.hit = true;
                    return false;
                }
            }
        }
        if self.sp == 0 {
            return false;
        }
        self.sp -= 1;
        self.cur = self.stack[self.sp];
        true
    }
}

/// Any hits of many rays, interleaved (see [`stream_impl`]).
///
/// # Safety
/// As for [`closest_impl`].
#[inline(always)]
pub(crate) unsafe fn occluded_stream_impl<K: Kernels>(w: &Wide, rays: &[Ray32], out: &mut [bool]) {
    stream_impl::<K, Occluded>(w, rays, out)
}

/// For an any-hit traversal, where any order will do: pushes `entry(k)`
/// for each child slot `k` of `mask` but the first, prefetching the child,
/// and returns the first slot (to visit next).
#[inline(always)]
fn push_any_order<K: Kernels, T>(
    w: &Wide,
    mut mask: u32,
    stack: &mut [T],
    sp: &mut usize,
    entry: impl Fn(usize) -> (u32, T),
) -> usize {
    let first = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    while mask != 0 {
        let k = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        let (child, e) = entry(k);
        K::prefetch(w, child);
        stack[*sp] = e;
        *sp += 1;
    }
    first
}

/// Insertion sort by `key`, largest first (so the nearest is popped first).
#[inline(always)]
fn sort_far_to_near<T: Copy>(s: &mut [T], key: impl Fn(&T) -> f32) {
    for i in 1..s.len() {
        let x = s[i];
        let mut j = i;
        while j > 0 && key(&s[j - 1]) < key(&x) {
            s[j] = s[j - 1];
            j -= 1;
        }
        s[j] = x;
    }
}

/// Moves `v` into memory backed by huge pages where the OS offers them on
/// request ([`crate::os::advise_huge_pages`]): incoherent rays touch nodes
/// and blocks all over tens of megabytes, and with 4 KiB pages nearly
/// every access would also miss the TLB.
fn rehouse<T: Copy>(v: Vec<T>) -> Vec<T> {
    if std::mem::size_of_val(v.as_slice()) < 2 * crate::os::HUGE_PAGE {
        return v;
    }
    let mut out: Vec<T> = Vec::with_capacity(v.len());
    crate::os::advise_huge_pages(&mut out.spare_capacity_mut()[..v.len()]);
    out.extend_from_slice(&v);
    out
}
