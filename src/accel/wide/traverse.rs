//! The single-ray traversals, generic over the [`Kernels`]: closest hit
//! ([`Closest`]) and any hit ([`Occluded`]), each a state advanced a node
//! or a leaf at a time, so that the same code runs a whole traversal
//! ([`closest`], [`occluded`]), one below a given subtree (the packet
//! traversal's single lanes), or one step among a stream's
//! (`stream.rs`).
//!
//! This is the classic single-ray traversal of Embree's BVH8: all eight
//! boxes of a node at once, the hit children visited nearest first (any
//! order for an any hit), stack entries culled by their entry distance.
//!
//! Promise: every candidate triangle nearer than the closest accepted so
//! far (any, for an any hit) goes to `accept`, and nothing else does.

use super::kernels::{node, tri4, Job, Kernels};
use super::node::{is_leaf, leaf_range};
use super::prep::Prep;
use super::Wide;

/// Traversal stack depth: a wide BVH over 2^32 triangles is far shallower.
pub(crate) const STACK: usize = 64;

/// The state of one closest-hit traversal, advanced a node or a leaf at a
/// time: by [`subtree_closest`] to the end, or interleaved with other
/// rays' by a stream.
pub(crate) struct Closest {
    p: Prep,
    at: At,
    stack: [(u32, f32); STACK],
}

/// Where a closest-hit traversal is. Apart from the stack so that, copied
/// into a local while the traversal runs ([`Closest::advance`]), it lives
/// in registers: kept beside the stack, it went through memory at every
/// visit.
#[derive(Clone, Copy)]
struct At {
    /// The closest hit so far, or the ray's `tmax`.
    tmax: f32,
    /// Block << 2 | lane of the closest hit so far, or `u32::MAX`.
    best: u32,
    /// The node or leaf to visit next.
    cur: u32,
    /// Entries on the stack.
    sp: usize,
}

impl At {
    /// At `root`, nothing hit yet.
    #[inline(always)]
    fn start(p: &Prep, root: u32) -> At {
        At {
            tmax: p.tmax,
            best: u32::MAX,
            cur: root,
            sp: 0,
        }
    }
}

impl Closest {
    /// A traversal of the tree below `root` (0: the whole tree).
    #[inline(always)]
    pub(crate) fn new(p: &Prep, root: u32) -> Closest {
        Closest {
            p: *p,
            at: At::start(p, root),
            stack: [(0, 0.0); STACK],
        }
    }

    /// Starts over, for ray `p`, from the root.
    #[inline(always)]
    pub(crate) fn reset(&mut self, p: &Prep) {
        self.p = *p;
        self.at = At::start(p, 0);
    }

    /// The node or leaf the next step visits.
    #[inline(always)]
    pub(crate) fn next(&self) -> u32 {
        self.at.cur
    }

    /// `(t, id)` of the closest hit, once [`Closest::step`] has finished.
    #[inline(always)]
    pub(crate) fn result(&self, w: &Wide) -> Option<(f32, u32)> {
        w.found(self.at.tmax, self.at.best)
    }

    /// Visits `cur` and chooses the next; false when the traversal is over.
    #[inline(always)]
    pub(crate) fn step<K: Kernels, const C: bool>(
        &mut self,
        k: K,
        w: &Wide,
        accept: &mut impl FnMut(u32, f32) -> Option<f32>,
    ) -> bool {
        self.advance::<K, C, true>(k, w, accept)
    }

    /// Visits nodes and leaves until the traversal is over (false), or,
    /// with `ONE`, after the first (true if there is more).
    #[inline(always)]
    fn advance<K: Kernels, const C: bool, const ONE: bool>(
        &mut self,
        k: K,
        w: &Wide,
        accept: &mut impl FnMut(u32, f32) -> Option<f32>,
    ) -> bool {
        let mut at = self.at;
        let more = loop {
            if !is_leaf(at.cur) {
                if descend(k, w, &self.p, &mut at, &mut self.stack) {
                    if ONE {
                        break true;
                    }
                    continue;
                }
            } else {
                closest_in_leaf::<K, C>(k, w, &self.p, &mut at, accept);
            }
            if !pop(&mut at, &self.stack) {
                break false;
            }
            if ONE {
                break true;
            }
        };
        self.at = at;
        more
    }
}

/// Pops the next entry still nearer than the closest hit so far into
/// `cur`; false if none is left.
#[inline(always)]
fn pop(at: &mut At, stack: &[(u32, f32); STACK]) -> bool {
    while at.sp > 0 {
        at.sp -= 1;
        let (r, d) = stack[at.sp];
        if d < at.tmax {
            at.cur = r;
            return true;
        }
    }
    false
}

/// Tests the children of node `cur`; true if it chose one to visit (the
/// others hit are pushed, far first).
#[inline(always)]
fn descend<K: Kernels>(
    k: K,
    w: &Wide,
    p: &Prep,
    at: &mut At,
    stack: &mut [(u32, f32); STACK],
) -> bool {
    let n = &w.nodes[at.cur as usize];
    let (mut mask, dist) = node(k, n, p, at.tmax);
    if mask == 0 {
        return false;
    }
    let i = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    if mask == 0 {
        at.cur = n.child[i];
        return true;
    }
    let j = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    let (c0, d0, c1, d1) = (n.child[i], dist[i], n.child[j], dist[j]);
    k.prefetch(w, c0);
    k.prefetch(w, c1);
    let sp = at.sp;
    if mask == 0 {
        // Two: visit the nearer, keep the farther.
        let (near, far) = if d0 <= d1 {
            (c0, (c1, d1))
        } else {
            (c1, (c0, d0))
        };
        stack[sp] = far;
        at.sp = sp + 1;
        at.cur = near;
        return true;
    }
    // Three or more: push all, sort them far to near, take the nearest.
    stack[sp] = (c0, d0);
    stack[sp + 1] = (c1, d1);
    let mut top = sp + 2;
    while mask != 0 {
        let s = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        k.prefetch(w, n.child[s]);
        stack[top] = (n.child[s], dist[s]);
        top += 1;
    }
    sort_far_to_near(&mut stack[sp..top], |e| e.1);
    at.sp = top - 1;
    at.cur = stack[top - 1].0;
    true
}

/// Tests the triangles of leaf `cur`, taking each candidate `accept` takes
/// as the closest hit so far.
#[inline(always)]
fn closest_in_leaf<K: Kernels, const C: bool>(
    k: K,
    w: &Wide,
    p: &Prep,
    at: &mut At,
    accept: &mut impl FnMut(u32, f32) -> Option<f32>,
) {
    let (a, b) = leaf_range(at.cur);
    for (bi, blk) in w.blocks[a..b].iter().enumerate() {
        let (mut mask, t) = tri4::<K, C>(k, blk, p, at.tmax);
        while mask != 0 {
            let lane = mask.trailing_zeros();
            mask &= mask - 1;
            let tl = t[lane as usize];
            if tl < at.tmax {
                if let Some(t) = accept(blk.id[lane as usize], tl) {
                    at.tmax = t;
                    at.best = ((a + bi) as u32) << 2 | lane;
                }
            }
        }
    }
}

/// The closest hit below `root`: `(t, block << 2 | slot)` of the closest
/// hit nearer than `p.tmax` that `accept` took, or `(p.tmax, u32::MAX)`.
#[inline(always)]
pub(crate) fn subtree_closest<K: Kernels, const C: bool>(
    k: K,
    w: &Wide,
    p: &Prep,
    root: u32,
    accept: &mut impl FnMut(u32, f32) -> Option<f32>,
) -> (f32, u32) {
    let mut s = Closest::new(p, root);
    s.advance::<K, C, false>(k, w, accept);
    (s.at.tmax, s.at.best)
}

/// The state of one any-hit traversal (see [`Closest`]).
pub(crate) struct Occluded {
    p: Prep,
    cur: u32,
    sp: usize,
    hit: bool,
    stack: [u32; STACK],
}

impl Occluded {
    /// A traversal of the tree below `root` (0: the whole tree).
    #[inline(always)]
    pub(crate) fn new(p: &Prep, root: u32) -> Occluded {
        Occluded {
            p: *p,
            cur: root,
            sp: 0,
            hit: false,
            stack: [0; STACK],
        }
    }

    /// Starts over, for ray `p`, from the root.
    #[inline(always)]
    pub(crate) fn reset(&mut self, p: &Prep) {
        self.p = *p;
        self.cur = 0;
        self.sp = 0;
        self.hit = false;
    }

    /// The node or leaf the next step visits.
    #[inline(always)]
    pub(crate) fn next(&self) -> u32 {
        self.cur
    }

    /// Whether `accept` took a candidate, once [`Occluded::step`] has
    /// finished.
    #[inline(always)]
    pub(crate) fn hit(&self) -> bool {
        self.hit
    }

    /// Visits `cur` and chooses the next; false when over (`hit` says how).
    #[inline(always)]
    pub(crate) fn step<K: Kernels, const C: bool>(
        &mut self,
        k: K,
        w: &Wide,
        accept: &mut impl FnMut(u32, f32) -> bool,
    ) -> bool {
        self.advance::<K, C, true>(k, w, accept)
    }

    /// Visits nodes and leaves until the traversal is over (false), or,
    /// with `ONE`, after the first (true if there is more). The position
    /// and the stack depth are locals while it runs (see [`At`]).
    #[inline(always)]
    fn advance<K: Kernels, const C: bool, const ONE: bool>(
        &mut self,
        k: K,
        w: &Wide,
        accept: &mut impl FnMut(u32, f32) -> bool,
    ) -> bool {
        let (mut cur, mut sp) = (self.cur, self.sp);
        let more = loop {
            if !is_leaf(cur) {
                let n = &w.nodes[cur as usize];
                let (mask, _) = node(k, n, &self.p, self.p.tmax);
                if mask != 0 {
                    let stack = &mut self.stack;
                    let i =
                        push_any_order(k, w, mask, stack, &mut sp, |s| (n.child[s], n.child[s]));
                    cur = n.child[i];
                    if ONE {
                        break true;
                    }
                    continue;
                }
            } else if any_in_leaf::<K, C>(k, w, &self.p, cur, accept) {
                self.hit = true;
                break false;
            }
            if sp == 0 {
                break false;
            }
            sp -= 1;
            cur = self.stack[sp];
            if ONE {
                break true;
            }
        };
        (self.cur, self.sp) = (cur, sp);
        more
    }
}

/// True if `accept` takes a candidate of leaf `r` (any hit).
#[inline(always)]
fn any_in_leaf<K: Kernels, const C: bool>(
    k: K,
    w: &Wide,
    p: &Prep,
    r: u32,
    accept: &mut impl FnMut(u32, f32) -> bool,
) -> bool {
    let (a, b) = leaf_range(r);
    for blk in &w.blocks[a..b] {
        let (mut mask, t) = tri4::<K, C>(k, blk, p, p.tmax);
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if accept(blk.id[lane], t[lane]) {
                return true;
            }
        }
    }
    false
}

/// True if `accept` takes a candidate below `root`.
#[inline(always)]
pub(crate) fn subtree_occluded<K: Kernels, const C: bool>(
    k: K,
    w: &Wide,
    p: &Prep,
    root: u32,
    mut accept: impl FnMut(u32, f32) -> bool,
) -> bool {
    let mut s = Occluded::new(p, root);
    s.advance::<K, C, false>(k, w, &mut accept);
    s.hit
}

/// A closest-hit traversal of the whole tree, as a [`Job`]: candidates
/// (with `C`, every triangle within the conservative test's error bound)
/// go to `accept(id, t)`, which returns the new limit or `None`.
pub(crate) struct ClosestJob<'a, F, const C: bool> {
    pub w: &'a Wide,
    pub p: &'a Prep,
    pub accept: F,
}

impl<F: FnMut(u32, f32) -> Option<f32>, const C: bool> Job for ClosestJob<'_, F, C> {
    type Out = Option<(f32, u32)>;
    #[inline(always)]
    fn run<K: Kernels>(mut self, k: K) -> Self::Out {
        let (t, slot) = subtree_closest::<K, C>(k, self.w, self.p, 0, &mut self.accept);
        self.w.found(t, slot)
    }
}

/// An any-hit traversal of the whole tree, as a [`Job`]: true at the first
/// candidate `accept(id, t)` takes.
pub(crate) struct OccludedJob<'a, F, const C: bool> {
    pub w: &'a Wide,
    pub p: &'a Prep,
    pub accept: F,
}

impl<F: FnMut(u32, f32) -> bool, const C: bool> Job for OccludedJob<'_, F, C> {
    type Out = bool;
    #[inline(always)]
    fn run<K: Kernels>(self, k: K) -> bool {
        subtree_occluded::<K, C>(k, self.w, self.p, 0, self.accept)
    }
}

/// For an any-hit traversal, where any order will do: pushes `entry(s)`
/// for each child slot `s` of `mask` but the first, prefetching the child,
/// and returns the first slot (to visit next).
#[inline(always)]
pub(crate) fn push_any_order<K: Kernels, T>(
    k: K,
    w: &Wide,
    mut mask: u32,
    stack: &mut [T],
    sp: &mut usize,
    entry: impl Fn(usize) -> (u32, T),
) -> usize {
    let first = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    while mask != 0 {
        let s = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        let (child, e) = entry(s);
        k.prefetch(w, child);
        stack[*sp] = e;
        *sp += 1;
    }
    first
}

/// Insertion sort by `key`, largest first (so the nearest is popped first).
#[inline(always)]
pub(crate) fn sort_far_to_near<T: Copy>(s: &mut [T], key: impl Fn(&T) -> f32) {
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
