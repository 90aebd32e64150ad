//! Collapsing a binary BVH into the 8-wide one by the SAH-optimal dynamic
//! program of Ylitie, Karras and Laine ("Efficient Incoherent Ray
//! Traversal on GPUs Through Compressed Wide BVHs", HPG 2017), with leaf
//! costs counted in blocks of four triangles, as they are tested.
//!
//! Promise: every triangle of the binary tree lands in exactly one leaf,
//! and each leaf's blocks are contiguous, in the order leaves are met.

use glam::Vec3;
use obvhs::bvh2::Bvh2;

use super::node::{block, empty_node, leaf_ref, set_child, MAX_LEAF_BLOCKS};
use super::Wide;

/// Slots of a wide node.
const WIDTH: usize = 8;

/// A choice for a subtree given some number of child slots: be one child
/// itself, or give `k` slots to the left and `m` to the right subtree.
#[derive(Clone, Copy, Default)]
struct Split {
    k: u8,
    m: u8,
}

const SELF: Split = Split { k: 0, m: 0 };

/// Costs of the SAH, relative to one wide node test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Costs {
    /// Cost of testing one block of four triangles.
    pub(crate) block: f32,
    /// Most triangles in one leaf.
    pub(crate) max_leaf: u32,
}

struct Dp<'a> {
    bvh2: &'a Bvh2,
    costs: Costs,
    /// `cost[n][s - 1]`: least cost of subtree `n` as at most `s` children.
    cost: Vec<[f32; WIDTH]>,
    split: Vec<[Split; WIDTH]>,
    /// Whether `n` as a single child is a leaf.
    leaf: Vec<bool>,
}

impl Dp<'_> {
    /// Fills the tables for subtree `n`; returns its triangle count.
    fn solve(&mut self, n: usize) -> u32 {
        let node = &self.bvh2.nodes[n];
        let area = node.aabb().half_area();
        let leaf_cost = |count: u32, c: &Costs| area * c.block * count.div_ceil(4) as f32;
        if node.is_leaf() {
            let c = leaf_cost(node.prim_count, &self.costs);
            self.cost[n] = [c; WIDTH];
            self.split[n] = [SELF; WIDTH];
            self.leaf[n] = true;
            return node.prim_count;
        }
        let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
        let count = self.solve(l) + self.solve(r);
        // As an inner node, its children share the eight slots (recomputed
        // by `children` when emitting).
        let (best8, split8) = self.distribute(l, r, WIDTH);
        let internal = area + best8;
        let as_leaf = if count <= self.costs.max_leaf {
            leaf_cost(count, &self.costs)
        } else {
            f32::INFINITY
        };
        self.leaf[n] = as_leaf <= internal;
        self.cost[n][0] = as_leaf.min(internal);
        self.split[n][0] = SELF;
        let _ = split8;
        for s in 2..=WIDTH {
            let (mut best, mut split) = (self.cost[n][s - 2], self.split[n][s - 2]);
            let (c, sp) = self.distribute(l, r, s);
            if c < best {
                best = c;
                split = sp;
            }
            self.cost[n][s - 1] = best;
            self.split[n][s - 1] = split;
        }
        count
    }

    /// Best way to share `s` slots between `l` and `r`.
    fn distribute(&self, l: usize, r: usize, s: usize) -> (f32, Split) {
        let mut best = (f32::INFINITY, SELF);
        for k in 1..s {
            let c = self.cost[l][k - 1] + self.cost[r][s - k - 1];
            if c < best.0 {
                best = (
                    c,
                    Split {
                        k: k as u8,
                        m: (s - k) as u8,
                    },
                );
            }
        }
        best
    }

    /// The BVH2 nodes that are the children of `n` as a wide node.
    fn children(&self, n: usize) -> Vec<usize> {
        let node = &self.bvh2.nodes[n];
        let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
        let (_, sp) = self.distribute(l, r, WIDTH);
        let mut out = Vec::with_capacity(WIDTH);
        self.gather(l, sp.k as usize, &mut out);
        self.gather(r, sp.m as usize, &mut out);
        out
    }

    fn gather(&self, n: usize, s: usize, out: &mut Vec<usize>) {
        let sp = self.split[n][s - 1];
        if sp.k == 0 {
            out.push(n);
        } else {
            let first = self.bvh2.nodes[n].first_index as usize;
            self.gather(first, sp.k as usize, out);
            self.gather(first + 1, sp.m as usize, out);
        }
    }
}

/// Builds the wide BVH of `bvh2` (leaves of one triangle each, or more).
pub(super) fn collapse(bvh2: &Bvh2, tris: &[[Vec3; 3]], costs: Costs) -> Wide {
    let costs = Costs {
        max_leaf: costs.max_leaf.clamp(1, 4 * MAX_LEAF_BLOCKS),
        ..costs
    };
    let n = bvh2.nodes.len();
    let mut dp = Dp {
        bvh2,
        costs,
        cost: vec![[0.0; WIDTH]; n],
        split: vec![[SELF; WIDTH]; n],
        leaf: vec![false; n],
    };
    dp.solve(0);
    let mut w = Wide {
        nodes: Vec::with_capacity(tris.len() / 16 + 1),
        blocks: Vec::with_capacity(tris.len() / 3 + 1),
        reach: 0.0,
    };
    w.nodes.push(empty_node());
    if dp.leaf[0] || bvh2.nodes[0].is_leaf() {
        // The whole tree is one leaf: a root node with one child.
        let r = emit_leaf(&mut w, bvh2, 0, tris);
        set_child(&mut w.nodes[0], 0, bvh2.nodes[0].aabb(), r);
    } else {
        emit(&mut w, &dp, 0, 0, tris);
    }
    w
}

/// Fills wide node `index` from BVH2 node `n`: its leaves' blocks first
/// (adjacent in memory), then its inner children in consecutive slots.
fn emit(w: &mut Wide, dp: &Dp, n: usize, index: usize, tris: &[[Vec3; 3]]) {
    let kids = dp.children(n);
    let mut inner = Vec::new();
    for (slot, &k) in kids.iter().enumerate() {
        let aabb = dp.bvh2.nodes[k].aabb();
        if dp.leaf[k] {
            let r = emit_leaf(w, dp.bvh2, k, tris);
            set_child(&mut w.nodes[index], slot, aabb, r);
        } else {
            let i = w.nodes.len();
            w.nodes.push(empty_node());
            set_child(&mut w.nodes[index], slot, aabb, i as u32);
            inner.push((k, i));
        }
    }
    for (k, i) in inner {
        emit(w, dp, k, i, tris);
    }
}

/// Emits the triangles under BVH2 node `n` as one leaf.
fn emit_leaf(w: &mut Wide, bvh2: &Bvh2, n: usize, tris: &[[Vec3; 3]]) -> u32 {
    let mut ids = Vec::new();
    collect(bvh2, n, &mut ids);
    let start = w.blocks.len() as u32;
    for chunk in ids.chunks(4) {
        w.blocks.push(block(chunk, tris));
    }
    leaf_ref(start, w.blocks.len() as u32 - start)
}

fn collect(bvh2: &Bvh2, n: usize, ids: &mut Vec<u32>) {
    let node = &bvh2.nodes[n];
    if node.is_leaf() {
        let first = node.first_index as usize;
        ids.extend_from_slice(&bvh2.primitive_indices[first..first + node.prim_count as usize]);
    } else {
        collect(bvh2, node.first_index as usize, ids);
        collect(bvh2, node.first_index as usize + 1, ids);
    }
}
