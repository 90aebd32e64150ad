//! The exact predicates coverage is decided by: the orientation of a point
//! against an edge (Shewchuk's adaptive `orient2d`), the top-left rule for
//! points exactly on an edge, and the clip-space winding of a triangle.

/// The edge functions at `p` if `p` is covered, else `None`.
#[inline(always)]
pub(crate) fn inside(edges: &[([f64; 2], [f64; 2]); 3], p: [f64; 2]) -> Option<[f64; 3]> {
    let mut e = [0.0; 3];
    for k in 0..3 {
        e[k] = orient2d(edges[k].0, edges[k].1, p);
        // Ownership matters only exactly on the edge: decided there.
        if !(e[k] > 0.0 || (e[k] == 0.0 && top_left(edges[k].0, edges[k].1))) {
            return None;
        }
    }
    Some(e)
}

/// The top-left rule for an edge `a -> b` of a triangle whose inside is
/// where [`orient2d`] is positive (image coordinates, y down): a point on
/// the edge belongs to the triangle when the edge is a left edge (going up
/// the image) or a top edge (horizontal, inside below it). Of the two
/// triangles sharing an edge, exactly one owns it.
pub(crate) fn top_left(a: [f64; 2], b: [f64; 2]) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    dy < 0.0 || (dy == 0.0 && dx > 0.0)
}

/// Shewchuk's error bound for the first stage of orient2d.
const CCW_ERRBOUND_A: f64 = 3.330_669_073_875_471_6e-16;

/// `(b - a) x (p - a)` with an exact sign (Shewchuk's adaptive predicate):
/// positive when `p` is to the left of `a -> b` in a y-up frame. The fast
/// path decides all but points within rounding of the line.
#[inline(always)]
pub(crate) fn orient2d(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let l = (a[0] - p[0]) * (b[1] - p[1]);
    let r = (a[1] - p[1]) * (b[0] - p[0]);
    let det = l - r;
    if det.abs() > CCW_ERRBOUND_A * (l.abs() + r.abs()) {
        det
    } else {
        orient2d_exact(a, b, p)
    }
}

#[cold]
#[inline(never)]
fn orient2d_exact(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let c = |q: [f64; 2]| robust::Coord { x: q[0], y: q[1] };
    robust::orient2d(c(a), c(b), c(p))
}

/// `det [v0; v1; v2]` of clip-space (x, y, w) rows.
pub(crate) fn det3(v: [[f64; 3]; 3]) -> f64 {
    let [a, b, c] = v;
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_edge_belongs_to_exactly_one_side() {
        // Every direction, both orientations of the shared edge.
        for (a, b) in [
            ([0.0, 0.0], [1.0, 0.0]),
            ([0.0, 0.0], [0.0, 1.0]),
            ([0.0, 0.0], [1.0, 1.0]),
            ([0.0, 0.0], [-1.0, 2.0]),
        ] {
            assert_ne!(top_left(a, b), top_left(b, a));
        }
    }

    #[test]
    fn orient2d_is_exact_near_the_line() {
        let a = [0.5, 0.5];
        let b = [12.0, 12.0];
        // Points within rounding of the line y = x.
        for k in 0..100 {
            let x = 0.5 + k as f64 * 0.1;
            let p = [x, x];
            assert_eq!(orient2d(a, b, p), 0.0, "{x}");
            let above = [x, f64::from_bits(x.to_bits() + 1)];
            assert!(orient2d(a, b, above) > 0.0);
        }
    }
}
