//! Clipping against the near and far planes: the part of a triangle with
//! view depth in [near, far], computed so that neighbours stay watertight.

/// A convex polygon of at most 9 clip-space (x, y, w) points.
pub(crate) struct Polygon {
    /// The points, in the triangle's winding.
    pub pts: [[f64; 3]; 9],
    /// How many are used.
    pub len: usize,
}

impl Polygon {
    fn push(&mut self, p: [f64; 3]) {
        self.pts[self.len] = p;
        self.len += 1;
    }
}

/// The part of triangle `v` (mesh vertex indices `idx`) with view depth w in
/// [near, far]: its vertices in the slab and the points where its edges
/// cross the planes, in boundary order. The planes are parallel, so no
/// other vertex can arise. Each crossing is computed from the edge's
/// lower-indexed vertex, so neighbours sharing the edge get the same point.
pub(crate) fn clip_to_slab(idx: [u32; 3], v: [[f64; 3]; 3], near: f64, far: f64) -> Polygon {
    let mut poly = Polygon {
        pts: [[0.0; 3]; 9],
        len: 0,
    };
    let inside = |p: &[f64; 3]| p[2] >= near && p[2] <= far;
    for k in 0..3 {
        let (a, b) = (k, (k + 1) % 3);
        if inside(&v[a]) {
            poly.push(v[a]);
        }
        // The planes in the order the edge meets them going from a to b.
        let planes = if v[a][2] <= v[b][2] {
            [near, far]
        } else {
            [far, near]
        };
        for plane in planes {
            if (v[a][2] < plane) != (v[b][2] < plane) {
                let (lo, hi) = if idx[a] <= idx[b] { (a, b) } else { (b, a) };
                poly.push(crossing(v[lo], v[hi], plane));
            }
        }
    }
    poly
}

/// The point of segment `a b` (clip space) at view depth `plane`; the two
/// ends straddle it.
fn crossing(a: [f64; 3], b: [f64; 3], plane: f64) -> [f64; 3] {
    let t = (plane - a[2]) / (b[2] - a[2]);
    let mut p = [0.0; 3];
    for i in 0..2 {
        p[i] = a[i] + t * (b[i] - a[i]);
    }
    // Exactly on the plane: no rounding can put it behind the eye.
    p[2] = plane;
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slab_clip_keeps_the_part_in_front() {
        // One vertex behind the eye, one before near, one inside.
        let v = [[0.0, 0.0, -1.0], [1.0, 0.0, 5.0], [0.0, 1.0, 0.05]];
        let poly = clip_to_slab([0, 1, 2], v, 0.1, 100.0);
        assert_eq!(poly.len, 3);
        assert!(poly.pts[..3].iter().all(|p| p[2] >= 0.1));
        // Crossing both planes on one edge.
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 200.0], [0.0, 1.0, 50.0]];
        let poly = clip_to_slab([0, 1, 2], v, 0.1, 100.0);
        assert_eq!(poly.len, 5);
        assert!(poly.pts[..5].iter().all(|p| p[2] >= 0.1 && p[2] <= 100.0));
    }
}
