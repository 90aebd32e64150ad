//! The tree's memory layout and its construction: eight-wide inner nodes
//! ([`Node8`]), triangles four to a block ([`Tri4`]) in leaf order, the
//! child references that tell them apart, and [`Wide::build`] (obvhs'
//! binary tree, collapsed by [`super::collapse`]).
//!
//! Promise: the layout the kernels load from. Planes of a node are 32-byte
//! aligned, a block's vertex lanes 16-byte aligned; an empty child slot has
//! an inverted box that no ray enters; an unused triangle lane repeats a
//! real triangle of its block.

use glam::Vec3;
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::ploc::{PlocSearchDistance, SortPrecision};
use obvhs::BvhBuildParams;

use super::collapse::{self, Costs};
use super::traverse::STACK;
use super::Wide;

/// An inner node: eight child boxes as planes (`min x, max x, min y, ...`,
/// eight lanes each) and eight child references. Empty slots have inverted
/// boxes, which no ray enters.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub(crate) struct Node8 {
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
pub(crate) struct Tri4 {
    /// Vertex coordinates, structure of arrays.
    pub v: [[[f32; 4]; 3]; 3],
    /// Primitive ids (indices into the builder's input).
    pub id: [u32; 4],
}

const LEAF: u32 = 1 << 31;
const COUNT_SHIFT: u32 = 27;
/// Most blocks one leaf can hold.
pub(crate) const MAX_LEAF_BLOCKS: u32 = 16;

/// The reference of a leaf of `count` blocks starting at block `first`.
pub(crate) fn leaf_ref(first: u32, count: u32) -> u32 {
    debug_assert!((1..=MAX_LEAF_BLOCKS).contains(&count) && first < (1 << COUNT_SHIFT));
    LEAF | ((count - 1) << COUNT_SHIFT) | first
}

/// True if child reference `r` is a leaf (else it indexes `nodes`).
#[inline(always)]
pub(crate) fn is_leaf(r: u32) -> bool {
    r & LEAF != 0
}

/// The blocks `first..end` of leaf reference `r`.
#[inline(always)]
pub(crate) fn leaf_range(r: u32) -> (usize, usize) {
    let first = (r & ((1 << COUNT_SHIFT) - 1)) as usize;
    let count = (((r >> COUNT_SHIFT) & 0xf) + 1) as usize;
    (first, first + count)
}

/// Tuning of the build, chosen by measurement on the benchmark meshes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BuildParams {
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

impl Wide {
    /// Builds over `tris` (f32 vertices for the test) whose boxes are
    /// `boxes` (which may be padded to contain the exact primitives).
    pub(crate) fn build(tris: &[[Vec3; 3]], boxes: &[Aabb], params: &BuildParams) -> Wide {
        if tris.is_empty() {
            return Wide::default();
        }
        let bvh2 = build_bvh2(boxes, params.bvh2, &mut Default::default());
        let w = collapse::collapse(&bvh2, tris, boxes, params.costs);
        let reach = boxes.iter().fold(0.0f32, |m, b| {
            m.max(b.min.abs().max_element())
                .max(b.max.abs().max_element())
        });
        let w = Wide {
            nodes: rehouse(w.nodes),
            blocks: rehouse(w.blocks),
            reach,
            repaired: w.repaired,
        };
        debug_assert!(w.stack_peak() <= STACK, "{}", w.stack_peak());
        w
    }

    /// The most traversal stack entries any traversal of the tree holds at
    /// once, counted on the nodes as emitted (see `collapse.rs`).
    pub(crate) fn stack_peak(&self) -> usize {
        // Nodes are emitted parents first: children have larger indices.
        let mut peak = vec![0usize; self.nodes.len()];
        for (i, n) in self.nodes.iter().enumerate().rev() {
            let slots = (0..8).filter(|&s| n.b[0][s] <= n.b[1][s]);
            let k = slots.clone().count();
            let below = slots
                .filter(|&s| !is_leaf(n.child[s]))
                .map(|s| peak[n.child[s] as usize])
                .max();
            peak[i] = below.map_or(k, |b| k.max(k - 1 + b));
        }
        peak.first().copied().unwrap_or(0)
    }
}

impl Wide {
    /// The hit at `t` of the triangle in `slot` (block << 2 | lane), or
    /// `None` for `u32::MAX` (no hit).
    #[inline(always)]
    pub(crate) fn found(&self, t: f32, slot: u32) -> Option<(f32, u32)> {
        (slot != u32::MAX).then(|| (t, self.blocks[(slot >> 2) as usize].id[(slot & 3) as usize]))
    }
}

/// A node with every slot empty.
pub(crate) fn empty_node() -> Node8 {
    let mut b = [[0.0; 8]; 6];
    for axis in 0..3 {
        b[2 * axis] = [f32::INFINITY; 8];
        b[2 * axis + 1] = [f32::NEG_INFINITY; 8];
    }
    Node8 { b, child: [0; 8] }
}

/// Puts child `r` with box `aabb` into `slot` of `node`.
pub(crate) fn set_child(node: &mut Node8, slot: usize, aabb: &Aabb, r: u32) {
    for axis in 0..3 {
        node.b[2 * axis][slot] = aabb.min[axis];
        node.b[2 * axis + 1][slot] = aabb.max[axis];
    }
    node.child[slot] = r;
}

/// The block of the triangles `ids` (one to four) of `tris`.
pub(crate) fn block(ids: &[u32], tris: &[[Vec3; 3]]) -> Tri4 {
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

/// Appends the blocks of the triangles `ids` (at most
/// `4 * MAX_LEAF_BLOCKS`) of `tris` to `w`'s, as one leaf: its reference.
pub(crate) fn leaf_blocks(w: &mut Wide, ids: &[u32], tris: &[[Vec3; 3]]) -> u32 {
    let start = w.blocks.len() as u32;
    for chunk in ids.chunks(4) {
        w.blocks.push(block(chunk, tris));
    }
    leaf_ref(start, w.blocks.len() as u32 - start)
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
