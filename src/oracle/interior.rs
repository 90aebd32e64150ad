//! The interior mask: the pixels of a reference that are far from anything
//! a different rasterizer may decide differently.
//!
//! GPU rasterizers snap vertices to a fixed-point grid and break ties on
//! edges by their own rules, and their depth is f32; so along an edge
//! between two surfaces, a depth discontinuity or the edge of coverage, a
//! pixel may show a different primitive than the reference's exact edge
//! functions give it. Away from those places every correct renderer sees
//! the same surface. A pixel is a *boundary* pixel when
//!
//! - it is uncovered (`A == 0`), or a 4-neighbour is;
//! - a 4-neighbour shows another surface (`prim.surface`: triangles that
//!   share an edge are one surface, so this is a change of primitive
//!   between triangles not sharing an edge);
//! - the depth is discontinuous there: along a row or a column, the second
//!   difference of 1 / depth across the pixel (zero on a plane, since
//!   1 / depth is affine on screen for planar surfaces) exceeds
//!   [`DEPTH_JUMP`] times its 1 / depth.
//!
//! The interior is every covered pixel farther than `n` pixels (in the
//! maximum norm) from a boundary pixel.

use std::cmp::Ordering;

use crate::error::{Error, Result};
use crate::film::Film;

/// Relative size of the second difference of 1 / depth that marks a depth
/// discontinuity: curved surfaces stay far below it away from their
/// silhouettes, a jump between layers far above.
pub const DEPTH_JUMP: f64 = 0.01;

/// The interior of `reference` at distance `n`, one flag per pixel.
pub(super) fn interior(reference: &Film, n: u32) -> Result<Vec<bool>> {
    let (Some(depth), Some(surface)) = (&reference.aovs.depth, &reference.aovs.surface) else {
        return Err(Error::Usage(
            "the interior mask needs the reference's depth and primitive channels \
             (Z and prim.surface: render it with the depth and prim AOVs)"
                .into(),
        ));
    };
    let (w, h) = (reference.width as usize, reference.height as usize);
    let boundary = boundary(reference, depth, surface, w, h);
    Ok(grow(&boundary, w, h, n as usize)
        .into_iter()
        .map(|near| !near)
        .collect())
}

/// The boundary pixels (see the module documentation).
fn boundary(reference: &Film, depth: &[f32], surface: &[u32], w: usize, h: usize) -> Vec<bool> {
    let covered = |i: usize| reference.alpha[i] > 0.0;
    let inv = |i: usize| 1.0 / f64::from(depth[i]);
    let mut out = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let mut neighbours = [None; 4];
            if x > 0 {
                neighbours[0] = Some(i - 1);
            }
            if x + 1 < w {
                neighbours[1] = Some(i + 1);
            }
            if y > 0 {
                neighbours[2] = Some(i - w);
            }
            if y + 1 < h {
                neighbours[3] = Some(i + w);
            }
            let edge = !covered(i)
                || neighbours
                    .iter()
                    .flatten()
                    .any(|&j| !covered(j) || surface[j] != surface[i]);
            let jump = |a: Option<usize>, b: Option<usize>| match (a, b) {
                (Some(a), Some(b)) => {
                    // NaN (a zero depth read from a foreign file) is a jump.
                    let d2 = (inv(a) - 2.0 * inv(i) + inv(b)).abs();
                    let limit = DEPTH_JUMP * inv(i).abs();
                    !matches!(
                        d2.partial_cmp(&limit),
                        Some(Ordering::Less | Ordering::Equal)
                    )
                }
                _ => false,
            };
            out[i] =
                edge || jump(neighbours[0], neighbours[1]) || jump(neighbours[2], neighbours[3]);
        }
    }
    out
}

/// Pixels within `n` (maximum norm) of a marked one: the marks dilated by
/// a (2n + 1)-square, separably.
fn grow(marked: &[bool], w: usize, h: usize, n: usize) -> Vec<bool> {
    let along = |src: &[bool], step: usize, len: usize, lines: usize, stride: usize| {
        let mut out = vec![false; src.len()];
        for line in 0..lines {
            let at = |k: usize| line * stride + k * step;
            for k in 0..len {
                let (lo, hi) = (k.saturating_sub(n), (k + n).min(len - 1));
                out[at(k)] = (lo..=hi).any(|j| src[at(j)]);
            }
        }
        out
    };
    let rows = along(marked, 1, w, h, w);
    along(&rows, w, h, w, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growing_marks_a_square_of_side_2n_plus_1() {
        let (w, h) = (7, 5);
        let mut m = vec![false; w * h];
        m[2 * w + 3] = true;
        let g = grow(&m, w, h, 1);
        let set: Vec<usize> = (0..w * h).filter(|&i| g[i]).collect();
        assert_eq!(set, vec![9, 10, 11, 16, 17, 18, 23, 24, 25]);
        assert_eq!(grow(&m, w, h, 0), m);
    }
}
