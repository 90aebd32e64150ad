//! Ray preparation: a single-precision ray ([`Ray32`]) and what the box and
//! triangle tests need of it, computed once per ray ([`Prep`]), with the
//! error bounds that make the conservative test conservative.
//!
//! Promise: [`Prep::new`] is the one place a ray's reciprocals, slab
//! planes, axis permutation and shear are derived; the packet traversal
//! computes the same values lane by lane, and [`Prep::with_error`] and
//! [`EDGE_REL`] bound every rounding the f32 test makes relative to the
//! exact ray.

/// A ray in single precision with its parameter range (eight floats, in
/// this order: the packet traversal loads them as such).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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

/// Direction components smaller than this are replaced by it (with their
/// sign) before taking reciprocals.
pub(crate) const PREP_TINY: f32 = 1e-18;
/// See [`Prep::with_error`].
pub(crate) const PREP_ERROR_SCALE: f32 = 1.0 / (1u32 << 20) as f32;

/// Relative rounding bound of the products in the edge functions, with
/// slack (three roundings of 2^-24).
pub(crate) const EDGE_REL: f32 = 1.0 / (1u32 << 21) as f32;

/// What a ray needs for the box and triangle tests, computed once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prep {
    /// Reciprocal direction (zero components replaced by tiny ones).
    pub rdir: [f32; 3],
    /// `origin * rdir`, for the fused box test `b * rdir - origin * rdir`.
    pub org_rdir: [f32; 3],
    /// Plane index of the near and far side on each axis: `2 * axis` for
    /// the minimum, `2 * axis + 1` for the maximum.
    pub near: [usize; 3],
    /// See `near`.
    pub far: [usize; 3],
    /// The axis permutation of the watertight test: x, y, then the
    /// dominant axis z.
    pub k: [Axis; 3],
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

/// An axis: below three by its type, so that indexing an array of three
/// with it needs no bounds check (the kernels load a block's vertex lanes
/// by the ray's axis permutation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum Axis {
    X = 0,
    Y = 1,
    Z = 2,
}

impl Axis {
    /// Axis `k` (0, 1 or 2).
    #[inline(always)]
    pub(crate) fn of(k: usize) -> Axis {
        debug_assert!(k < 3);
        match k {
            0 => Axis::X,
            1 => Axis::Y,
            _ => Axis::Z,
        }
    }

    /// Its index.
    #[inline(always)]
    pub(crate) fn get(self) -> usize {
        self as usize
    }
}

impl Prep {
    /// The preparation of `r` for the exact (not conservative) test.
    #[inline]
    pub(crate) fn new(r: &Ray32) -> Prep {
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
            k: [Axis::of(kx), Axis::of(ky), Axis::of(kz)],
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
    #[inline]
    pub(crate) fn with_error(mut self, reach: f32) -> Prep {
        let s = 1.0 + self.shear[0].abs() + self.shear[1].abs();
        self.delta = reach * s * PREP_ERROR_SCALE;
        self
    }

    /// The [`Prep`] of `r`, with the error bound of `reach` if given.
    #[inline]
    pub(crate) fn of(r: &Ray32, reach: Option<f32>) -> Prep {
        let p = Prep::new(r);
        match reach {
            Some(reach) => p.with_error(reach),
            None => p,
        }
    }
}

/// The plane of side `side` (a [`Prep::near`] or [`Prep::far`] entry) on
/// `axis`, written so that the compiler sees it is below six (the planes
/// of a node) and checks no bound: the side's own axis is `axis`.
#[inline(always)]
pub(crate) fn plane(axis: usize, side: usize) -> usize {
    debug_assert_eq!(side >> 1, axis);
    2 * axis + (side & 1)
}
