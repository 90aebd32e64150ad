//! The depth-bounded fallback of the build: a subtree split eight ways by
//! primitive count (median cuts along the widest spread of the box
//! centres, ties by primitive id), whatever the boxes are.
//!
//! The SAH collapse can make a tree far deeper than the traversal stack
//! ([`STACK`]) holds when the boxes stop telling primitives apart: f32 box
//! areas that underflow (geometry below about 1e-22) make every cost zero,
//! and a tiny object's triangles under the padding all have the same box.
//! [`super::collapse`] then emits the subtrees that would not fit as this
//! tree, whose stack need depends only on its primitive count
//! ([`peak`]).
//!
//! Promise: [`emit`] puts each primitive it is given in exactly one leaf,
//! and its subtree needs at most [`peak`] of its count stack entries.

use glam::Vec3;
use obvhs::aabb::Aabb;

use super::node::{empty_node, leaf_blocks, set_child};
use super::traverse::STACK;
use super::Wide;

/// Most triangles in one of this tree's leaves (four blocks).
const LEAF: usize = 16;

/// Slots of a wide node.
const WIDTH: usize = 8;

/// The parts a node of `n` primitives is cut into (one, a leaf, up to
/// [`LEAF`]), and the largest part's size.
fn parts(n: usize) -> (usize, usize) {
    let p = n.div_ceil(LEAF).clamp(1, WIDTH);
    (p, n.div_ceil(p))
}

/// The most stack entries a traversal below a node of this tree over `n`
/// primitives holds at once (as `collapse.rs` counts them: a node of `k`
/// children writes `k`, and keeps `k - 1` while it visits one): what
/// [`emit`] builds. At most 64 for the 2^29 triangles leaf references can
/// address.
pub(super) fn peak(n: usize) -> usize {
    let (p, largest) = parts(n);
    if largest <= LEAF {
        p
    } else {
        p.max(p - 1 + peak(largest))
    }
}

/// Fills wide node `index` (already allocated, empty) with the tree over
/// the primitives `ids`: their blocks, from `tris`, and boxes, from
/// `boxes`.
pub(super) fn emit(
    w: &mut Wide,
    index: usize,
    ids: &mut [u32],
    boxes: &[Aabb],
    tris: &[[Vec3; 3]],
) {
    debug_assert!(!ids.is_empty() && peak(ids.len()) <= STACK);
    sort_along_widest(ids, boxes);
    let (_, size) = parts(ids.len());
    let mut inner = Vec::new();
    for (slot, start) in (0..ids.len()).step_by(size).enumerate() {
        let part = start..(start + size).min(ids.len());
        let aabb = ids[part.clone()]
            .iter()
            .fold(Aabb::empty(), |b, &id| b.union(&boxes[id as usize]));
        if part.len() <= LEAF {
            let r = leaf_blocks(w, &ids[part], tris);
            set_child(&mut w.nodes[index], slot, &aabb, r);
        } else {
            let i = w.nodes.len();
            w.nodes.push(empty_node());
            set_child(&mut w.nodes[index], slot, &aabb, i as u32);
            inner.push((part, i));
        }
    }
    // The inner parts after the leaves' blocks, as `collapse` lays out.
    for (part, i) in inner {
        emit(w, i, &mut ids[part], boxes, tris);
    }
}

/// Sorts `ids` by their box centres along the axis where the centres
/// spread most, ties (equal boxes) by id: a deterministic order even when
/// every box is the same.
fn sort_along_widest(ids: &mut [u32], boxes: &[Aabb]) {
    let centre = |id: u32| boxes[id as usize].center();
    let (lo, hi) = ids.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &id| {
            let c = Vec3::from(centre(id));
            (lo.min(c), hi.max(c))
        },
    );
    let spread = hi - lo;
    let axis = if spread.x >= spread.y && spread.x >= spread.z {
        0
    } else if spread.y >= spread.z {
        1
    } else {
        2
    };
    ids.sort_unstable_by(|&a, &b| centre(a)[axis].total_cmp(&centre(b)[axis]).then(a.cmp(&b)));
}
