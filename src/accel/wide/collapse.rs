//! Collapsing a binary BVH into the 8-wide one by the SAH-optimal dynamic
//! program of Ylitie, Karras and Laine ("Efficient Incoherent Ray
//! Traversal on GPUs Through Compressed Wide BVHs", HPG 2017), with leaf
//! costs counted in blocks of four triangles, as they are tested.
//!
//! A subtree whose traversal would hold more stack entries than the
//! traversal stack has ([`STACK`]; the SAH tree is then degenerate: see
//! `median.rs`) is emitted by the depth-bounded median build instead.
//!
//! Promise: every triangle of the binary tree lands in exactly one leaf,
//! each leaf's blocks are contiguous, in the order leaves are met, and no
//! traversal of the tree holds more than [`STACK`] entries at once
//! ([`Wide::stack_peak`]).

use glam::Vec3;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;

use super::median;
use super::node::{empty_node, leaf_blocks, set_child, MAX_LEAF_BLOCKS};
use super::traverse::STACK;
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
    /// Triangles below `n`.
    count: Vec<u32>,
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
            self.count[n] = node.prim_count;
            return node.prim_count;
        }
        let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
        let count = self.solve(l) + self.solve(r);
        self.count[n] = count;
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

/// The stack need of subtrees as the dynamic program emits them.
struct Peaks<'a> {
    dp: &'a Dp<'a>,
    /// `peak[n]`, once known; `u32::MAX` before.
    memo: Vec<u32>,
}

impl Peaks<'_> {
    /// The most stack entries a traversal below `n` (an inner node of the
    /// wide tree) holds at once: a node of `k` children writes all `k`
    /// before it takes the nearest, and keeps the other `k - 1` while it
    /// visits that one (the packet and single-ray traversals alike).
    fn peak(&mut self, n: usize) -> usize {
        if self.memo[n] != u32::MAX {
            return self.memo[n] as usize;
        }
        let kids = self.dp.children(n);
        let k = kids.len();
        let below = kids
            .iter()
            .filter(|&&c| !self.dp.leaf[c])
            .map(|&c| self.peak(c))
            .max();
        let p = below.map_or(k, |b| k.max(k - 1 + b));
        self.memo[n] = p.min(u32::MAX as usize - 1) as u32;
        p
    }

    /// Whether subtree `n` (an inner node) can be emitted within `budget`
    /// entries: as the program chose, or else by the median build.
    fn fits(&mut self, n: usize, budget: usize) -> bool {
        self.peak(n) <= budget || median::peak(self.dp.count[n] as usize) <= budget
    }
}

/// Builds the wide BVH of `bvh2` (leaves of one triangle each, or more)
/// over `tris`, whose boxes are `boxes`.
pub(super) fn collapse(bvh2: &Bvh2, tris: &[[Vec3; 3]], boxes: &[Aabb], costs: Costs) -> Wide {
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
        count: vec![0; n],
    };
    dp.solve(0);
    let mut e = Emit {
        w: Wide {
            nodes: Vec::with_capacity(tris.len() / 16 + 1),
            blocks: Vec::with_capacity(tris.len() / 3 + 1),
            reach: 0.0,
            repaired: 0,
        },
        peaks: Peaks {
            dp: &dp,
            memo: vec![u32::MAX; n],
        },
        boxes,
        tris,
    };
    e.w.nodes.push(empty_node());
    if dp.leaf[0] || bvh2.nodes[0].is_leaf() {
        // The whole tree is one leaf: a root node with one child.
        let r = e.leaf(0);
        set_child(&mut e.w.nodes[0], 0, bvh2.nodes[0].aabb(), r);
    } else {
        // Fits: the median build of as many triangles as leaf references
        // can address does (`median::peak`).
        e.node(0, 0, STACK);
    }
    e.w
}

/// The emission of the wide tree.
struct Emit<'a> {
    w: Wide,
    peaks: Peaks<'a>,
    boxes: &'a [Aabb],
    tris: &'a [[Vec3; 3]],
}

impl Emit<'_> {
    /// Fills wide node `index` from BVH2 node `n`, whose traversal may hold
    /// `budget` stack entries ([`Peaks::fits`] must hold): its leaves'
    /// blocks first (adjacent in memory), then its inner children in
    /// consecutive slots. As the program chose where each inner child fits
    /// the budget the others leave it, else by the median build.
    fn node(&mut self, n: usize, index: usize, budget: usize) {
        let dp = self.peaks.dp;
        let kids = dp.children(n);
        let rest = budget.saturating_sub(kids.len() - 1);
        let as_chosen =
            kids.len() <= budget && kids.iter().all(|&k| dp.leaf[k] || self.peaks.fits(k, rest));
        if !as_chosen {
            self.median(n, index);
            return;
        }
        let mut inner = Vec::new();
        for (slot, &k) in kids.iter().enumerate() {
            let aabb = dp.bvh2.nodes[k].aabb();
            if dp.leaf[k] {
                let r = self.leaf(k);
                set_child(&mut self.w.nodes[index], slot, aabb, r);
            } else {
                let i = self.w.nodes.len();
                self.w.nodes.push(empty_node());
                set_child(&mut self.w.nodes[index], slot, aabb, i as u32);
                inner.push((k, i));
            }
        }
        for (k, i) in inner {
            self.node(k, i, rest);
        }
    }

    /// Fills wide node `index` with the median build over the triangles
    /// below BVH2 node `n`.
    fn median(&mut self, n: usize, index: usize) {
        let mut ids = Vec::new();
        collect(self.peaks.dp.bvh2, n, &mut ids);
        median::emit(&mut self.w, index, &mut ids, self.boxes, self.tris);
        self.w.repaired += 1;
    }

    /// Emits the triangles under BVH2 node `n` as one leaf.
    fn leaf(&mut self, n: usize) -> u32 {
        let mut ids = Vec::new();
        collect(self.peaks.dp.bvh2, n, &mut ids);
        leaf_blocks(&mut self.w, &ids, self.tris)
    }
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
