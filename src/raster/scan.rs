//! Walking a screen triangle's pixel centres: pixel by pixel for small
//! bounding boxes, in row spans for larger ones, each candidate decided by
//! the exact predicates, with 1/w interpolated on the way.

use super::predicates::{inside, top_left};

/// Bounding boxes of at most this many pixel centres are tested pixel by
/// pixel; larger triangles are walked in spans.
pub(crate) const SMALL: u32 = 16;

/// Where a walk's fragments go.
pub(crate) trait Fragments {
    /// The fragment at pixel (`x`, `y`) with depth `inv_w`.
    fn put(&mut self, x: u32, y: u32, inv_w: f64);
    /// Every pixel `x0..=x1` of row `y`, all inside the triangle, their
    /// depths [`DepthPlane::at`] the centres: one straight loop.
    fn put_run(&mut self, y: u32, x0: u32, x1: u32, depth: &DepthPlane);
}

/// A screen triangle whose inside is where [`orient2d`] is positive on all
/// three edges, with 1/w at the vertices.
pub(crate) struct ScreenTriangle {
    edges: [([f64; 2], [f64; 2]); 3],
    /// Per edge, `dx / dy` (computed once: the same value every row).
    slope: [f64; 3],
    iw: [f64; 3],
    s: [[f64; 2]; 3],
}

impl ScreenTriangle {
    pub fn new(s: [[f64; 2]; 3], iw: [f64; 3]) -> Self {
        let edges = [(s[1], s[2]), (s[2], s[0]), (s[0], s[1])];
        let slope = edges.map(|(a, b)| (b[0] - a[0]) / (b[1] - a[1]));
        ScreenTriangle {
            edges,
            slope,
            iw,
            s,
        }
    }

    /// Every covered centre of the box, each tested exactly; the depth is
    /// the barycentric blend of the vertices' 1/w.
    #[inline(always)]
    pub fn each_pixel(&self, xs: [u32; 2], ys: [u32; 2], out: &mut impl Fragments) {
        let iw = self.iw;
        for y in ys[0]..ys[1] + 1 {
            for x in xs[0]..xs[1] + 1 {
                let p = [x as f64 + 0.5, y as f64 + 0.5];
                if let Some(e) = inside(&self.edges, p) {
                    let inv_w = (e[0] * iw[0] + e[1] * iw[1] + e[2] * iw[2]) / (e[0] + e[1] + e[2]);
                    out.put(x, y, inv_w);
                }
            }
        }
    }

    /// Row by row: where each edge crosses the row is computed once; centres
    /// farther than a safe margin inside all edges are covered without a
    /// test, in one run per row, those near a crossing get the exact
    /// per-pixel test, so the result is the same as [`Self::each_pixel`]'s.
    /// The depth is the plane of 1/w over the screen, clamped to the
    /// vertices' range.
    #[inline(always)]
    pub fn each_span(&self, xs: [u32; 2], ys: [u32; 2], out: &mut impl Fragments) {
        let s = self.s;
        let scale = s.iter().flatten().fold(1.0f64, |m, c| m.max(c.abs()));
        // Crossings are computed to a few ulps of `scale`; 1e-9 is millions
        // of ulps, and costs only an exact test for centres that close.
        let margin = 1e-9 * scale;
        let depth = DepthPlane::new(s, self.iw);
        for y in ys[0]..ys[1] + 1 {
            let py = y as f64 + 0.5;
            let Some(span) = self.row_span(py, margin) else {
                continue;
            };
            let lo = fast_ceil((span.maybe[0] - 0.5).max(xs[0] as f64)) as u32;
            let hi = fast_floor((span.maybe[1] - 0.5).min(xs[1] as f64));
            if hi < lo as f64 {
                continue;
            }
            let hi = hi as u32;
            let sure = |x: u32| {
                let px = x as f64 + 0.5;
                px > span.sure[0] && px < span.sure[1]
            };
            let mut exact = |x: u32| {
                let px = x as f64 + 0.5;
                if sure(x) || inside(&self.edges, [px, py]).is_some() {
                    out.put(x, y, depth.at(px, py));
                }
            };
            // The centres left of the sure part, tested; then the sure
            // part in one run; then the rest, tested.
            let mut x = lo;
            while x <= hi && !sure(x) {
                exact(x);
                x += 1;
            }
            // The sure centres are an interval: its end from the crossing,
            // then settled by the test itself.
            let guess = fast_floor((span.sure[1] - 0.5).min(hi as f64)) + 1.0;
            let mut end = if guess > x as f64 { guess as u32 } else { x };
            while end > x && !sure(end - 1) {
                end -= 1;
            }
            while end <= hi && sure(end) {
                end += 1;
            }
            for x in end..hi + 1 {
                exact(x);
            }
            if x < end {
                out.put_run(y, x, end - 1, &depth);
            }
        }
    }

    /// The interval of x on row `py` inside all edges, widened (`maybe`) and
    /// narrowed (`sure`) by `margin`; `None` if a horizontal edge excludes
    /// the whole row.
    #[inline(always)]
    fn row_span(&self, py: f64, margin: f64) -> Option<RowSpan> {
        let mut span = RowSpan {
            sure: [f64::NEG_INFINITY, f64::INFINITY],
            maybe: [f64::NEG_INFINITY, f64::INFINITY],
        };
        for (&(a, b), &slope) in self.edges.iter().zip(&self.slope) {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            if dy == 0.0 {
                // E = dx (py - ay) on the whole row; its sign is exact.
                let e = dx * (py - a[1]);
                if !(e > 0.0 || (e == 0.0 && top_left(a, b))) {
                    return None;
                }
                continue;
            }
            // E = dx (py - ay) - dy (px - ax) is zero at px = xc.
            let xc = a[0] + (py - a[1]) * slope;
            if dy > 0.0 {
                span.sure[1] = span.sure[1].min(xc - margin);
                span.maybe[1] = span.maybe[1].min(xc + margin);
            } else {
                span.sure[0] = span.sure[0].max(xc + margin);
                span.maybe[0] = span.maybe[0].max(xc - margin);
            }
        }
        Some(span)
    }
}

/// Where a row is certainly and possibly inside a triangle.
struct RowSpan {
    sure: [f64; 2],
    maybe: [f64; 2],
}

/// 1/w as an affine function of the image position.
pub(crate) struct DepthPlane {
    origin: [f64; 2],
    base: f64,
    grad: [f64; 2],
    range: [f64; 2],
}

impl DepthPlane {
    fn new(s: [[f64; 2]; 3], iw: [f64; 3]) -> Self {
        let e1 = [s[1][0] - s[0][0], s[1][1] - s[0][1]];
        let e2 = [s[2][0] - s[0][0], s[2][1] - s[0][1]];
        let (d1, d2) = (iw[1] - iw[0], iw[2] - iw[0]);
        let det = e1[0] * e2[1] - e1[1] * e2[0];
        DepthPlane {
            origin: s[0],
            base: iw[0],
            grad: [
                (d1 * e2[1] - d2 * e1[1]) / det,
                (e1[0] * d2 - e2[0] * d1) / det,
            ],
            range: [iw[0].min(iw[1]).min(iw[2]), iw[0].max(iw[1]).max(iw[2])],
        }
    }

    /// 1/w at (`px`, `py`).
    #[inline(always)]
    pub(crate) fn at(&self, px: f64, py: f64) -> f64 {
        let v =
            self.base + (px - self.origin[0]) * self.grad[0] + (py - self.origin[1]) * self.grad[1];
        // A sliver's gradient is ill-conditioned; the true value is a blend.
        v.max(self.range[0]).min(self.range[1])
    }
}

/// `ceil` for |x| < 2^52 without a libm call (baseline x86-64 has no
/// rounding instruction); NaN gives 0.
#[inline(always)]
fn fast_ceil(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t < x {
        t + 1.0
    } else {
        t
    }
}

/// `floor` for |x| < 2^52, as [`fast_ceil`].
#[inline(always)]
fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// The pixel indices whose centres `i + 0.5` lie in [min, max] of the three
/// coordinates, clamped to [0, size - 1]; `None` if there are none.
#[inline(always)]
pub(crate) fn pixel_span(a: f64, b: f64, c: f64, size: u32) -> Option<[u32; 2]> {
    // Clamped first, so the conversions are exact truncations; rounded
    // with comparisons, not branches: for tiny triangles they are coin
    // flips the branch predictor would lose.
    let lo_f = (a.min(b).min(c) - 0.5).max(0.0).min(size as f64);
    let hi_f = (a.max(b).max(c) - 0.5).min(size as f64 - 1.0).max(-1.0);
    let lo = lo_f as i64 + ((lo_f as i64 as f64) < lo_f) as i64;
    let hi = hi_f as i64 - ((hi_f as i64 as f64) > hi_f) as i64;
    (lo <= hi).then_some([lo as u32, hi as u32])
}
