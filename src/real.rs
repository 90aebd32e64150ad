//! The scalar and vector types the lighting equation is generic over.
//!
//! The reference ray caster evaluates in `f64`, the rasterizer in `f32`; both
//! call the same generic code through [`Real`] and [`V3`].

use std::array::from_fn;
use std::ops::{Add, Div, Mul, Neg, Sub};

mod hypot;
mod powf;
#[cfg(test)]
mod test_bits;
pub use hypot::hypot;
pub use powf::{powf, powf_lanes};

/// A floating-point scalar: `f32` or `f64`.
pub trait Real:
    num_traits::Float + num_traits::FloatConst + Send + Sync + Default + std::fmt::Debug + 'static
{
    /// Converts from `f64`, rounding to nearest.
    fn of(x: f64) -> Self;
    /// Converts from `f64`, rounding to nearest, a finite value beyond this
    /// type's range held at its largest finite value: a coefficient of
    /// 1e300 stays a (huge) number in f32 instead of becoming infinity,
    /// whose product with a zero would be NaN.
    fn saturating(x: f64) -> Self;
    /// Converts to `f64` exactly.
    fn to_f64(self) -> f64;
    /// `sqrt(x^2 + y^2 + z^2)` without overflow or underflow.
    fn hypot3(x: Self, y: Self, z: Self) -> Self;
    /// `self^e`, the powers of the equation (specular, spot): the C
    /// library's `pow` in f64, [`powf`] (glibc's bits everywhere) in f32.
    fn power(self, e: Self) -> Self;
    /// [`Real::power`] of `N` bases and one exponent, lane `j` the bits of
    /// `x[j].power(e)`.
    fn power_lanes<const N: usize>(x: [Self; N], e: Self) -> [Self; N];
}

impl Real for f32 {
    fn of(x: f64) -> Self {
        x as f32
    }
    fn saturating(x: f64) -> Self {
        if x.is_finite() {
            x.clamp(-f64::from(f32::MAX), f64::from(f32::MAX)) as f32
        } else {
            x as f32
        }
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
    /// In f64, where the squares of any f32 neither overflow nor underflow
    /// and the result rounds to within half an f32 ulp: as exact as
    /// `hypotf`, at a fraction of its cost (the rasterizer's hot path).
    fn hypot3(x: Self, y: Self, z: Self) -> Self {
        let (x, y, z) = (x as f64, y as f64, z as f64);
        (x * x + y * y + z * z).sqrt() as f32
    }
    fn power(self, e: Self) -> Self {
        powf(self, e)
    }
    #[inline(always)]
    fn power_lanes<const N: usize>(x: [Self; N], e: Self) -> [Self; N] {
        powf_lanes(x, e)
    }
}

impl Real for f64 {
    fn of(x: f64) -> Self {
        x
    }
    fn saturating(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
    /// [`hypot`] twice: glibc's bits on every platform.
    #[inline(always)]
    fn hypot3(x: Self, y: Self, z: Self) -> Self {
        hypot(hypot(x, y), z)
    }
    fn power(self, e: Self) -> Self {
        self.powf(e)
    }
    #[inline(always)]
    fn power_lanes<const N: usize>(x: [Self; N], e: Self) -> [Self; N] {
        x.map(|x| x.powf(e))
    }
}

/// A 3-vector of [`Real`]s: points, directions and RGB colours alike.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V3<R> {
    /// First component (x, or red).
    pub x: R,
    /// Second component (y, or green).
    pub y: R,
    /// Third component (z, or blue).
    pub z: R,
}

/// Shorthand constructor for [`V3`].
pub fn v3<R>(x: R, y: R, z: R) -> V3<R> {
    V3 { x, y, z }
}

impl<R: Real> V3<R> {
    /// All three components set to `s`.
    pub fn splat(s: R) -> Self {
        v3(s, s, s)
    }
    /// The zero vector.
    pub fn zero() -> Self {
        Self::splat(R::zero())
    }
    /// Converts from an `f64` array.
    pub fn of(a: [f64; 3]) -> Self {
        v3(R::of(a[0]), R::of(a[1]), R::of(a[2]))
    }
    /// Converts from a glam `DVec3`.
    pub fn from_dvec(d: glam::DVec3) -> Self {
        Self::of(d.to_array())
    }
    /// Converts to an `f64` array.
    pub fn to_f64(self) -> [f64; 3] {
        [self.x.to_f64(), self.y.to_f64(), self.z.to_f64()]
    }
    /// Dot product.
    pub fn dot(self, o: Self) -> R {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    pub fn cross(self, o: Self) -> Self {
        v3(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Euclidean length, computed without overflow or underflow (hypot).
    pub fn length(self) -> R {
        R::hypot3(self.x, self.y, self.z)
    }
    /// The unit vector along `self`, or `None` if it has no direction
    /// (zero length, or not finite).
    pub fn try_normalize(self) -> Option<Self> {
        self.length_and_unit().1
    }
    /// [`V3::length`] and [`V3::try_normalize`] at the cost of one length.
    pub fn length_and_unit(self) -> (R, Option<Self>) {
        let len = self.length();
        let unit = (len > R::zero() && len.is_finite()).then(|| self / len);
        (len, unit)
    }
    /// Per-component product (colours).
    pub fn mul_elem(self, o: Self) -> Self {
        v3(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    /// True if every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    /// True if every component is zero.
    pub fn is_zero(self) -> bool {
        self.x == R::zero() && self.y == R::zero() && self.z == R::zero()
    }
    /// Converts to another precision, saturating (see [`Real::saturating`]).
    pub fn cast<S: Real>(self) -> V3<S> {
        let [x, y, z] = self.to_f64();
        v3(S::saturating(x), S::saturating(y), S::saturating(z))
    }
}

impl<R: Real> Add for V3<R> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        v3(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<R: Real> Sub for V3<R> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        v3(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<R: Real> Neg for V3<R> {
    type Output = Self;
    fn neg(self) -> Self {
        v3(-self.x, -self.y, -self.z)
    }
}
impl<R: Real> Mul<R> for V3<R> {
    type Output = Self;
    fn mul(self, s: R) -> Self {
        v3(self.x * s, self.y * s, self.z * s)
    }
}
impl<R: Real> Div<R> for V3<R> {
    type Output = Self;
    fn div(self, s: R) -> Self {
        v3(self.x / s, self.y / s, self.z / s)
    }
}

/// `N` [`V3`]s in lanes, a component array each, so that a loop over the
/// lanes compiles to vector instructions. Each lane holds its own vector,
/// computed with the same operations as a lone [`V3`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes3<R, const N: usize> {
    /// The lanes' first components.
    pub x: [R; N],
    /// The lanes' second components.
    pub y: [R; N],
    /// The lanes' third components.
    pub z: [R; N],
}

impl<R: Real, const N: usize> Lanes3<R, N> {
    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: V3<R>) -> Self {
        Lanes3 {
            x: [v.x; N],
            y: [v.y; N],
            z: [v.z; N],
        }
    }
    /// Lane `j`.
    #[inline(always)]
    pub fn get(&self, j: usize) -> V3<R> {
        v3(self.x[j], self.y[j], self.z[j])
    }
    /// Sets lane `j` to `v`.
    #[inline(always)]
    pub fn set(&mut self, j: usize, v: V3<R>) {
        (self.x[j], self.y[j], self.z[j]) = (v.x, v.y, v.z);
    }

    // Lane-by-lane arithmetic: each lane the operations of `V3`'s, in their
    // order, one array at a time.

    /// Lane `j` `(s[j], s[j], s[j])`: a scalar per lane, as a vector.
    #[inline(always)]
    fn each(s: &[R; N]) -> Self {
        Lanes3 {
            x: *s,
            y: *s,
            z: *s,
        }
    }
    #[inline(always)]
    fn zip(&self, o: &Self, f: impl Fn(R, R) -> R) -> Self {
        Lanes3 {
            x: from_fn(|j| f(self.x[j], o.x[j])),
            y: from_fn(|j| f(self.y[j], o.y[j])),
            z: from_fn(|j| f(self.z[j], o.z[j])),
        }
    }
    /// `self + o`.
    #[inline(always)]
    pub fn add(&self, o: &Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
    /// `self - o`.
    #[inline(always)]
    pub fn sub(&self, o: &Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
    /// `q - self`: from each lane's point to `q`.
    #[inline(always)]
    pub fn to(&self, q: V3<R>) -> Self {
        Self::splat(q).sub(self)
    }
    /// `self * s`, lane `j` by `s[j]`.
    #[inline(always)]
    pub fn scale(&self, s: &[R; N]) -> Self {
        self.zip(&Self::each(s), |a, b| a * b)
    }
    /// `self / s`, lane `j` by `s[j]`.
    #[inline(always)]
    pub fn div(&self, s: &[R; N]) -> Self {
        self.zip(&Self::each(s), |a, b| a / b)
    }
    /// [`V3::dot`].
    #[inline(always)]
    pub fn dot(&self, o: &Self) -> [R; N] {
        from_fn(|j| self.x[j] * o.x[j] + self.y[j] * o.y[j] + self.z[j] * o.z[j])
    }
    /// [`V3::length_and_unit`] lane by lane: the lengths, whether each
    /// lane has a unit vector, and the unit vectors (zero where none).
    #[inline(always)]
    pub fn length_and_unit(&self) -> ([R; N], [bool; N], Self) {
        let len: [R; N] = from_fn(|j| R::hypot3(self.x[j], self.y[j], self.z[j]));
        // `&`, not `&&`: both tests on every lane, which vectorises.
        let some: [bool; N] = from_fn(|j| (len[j] > R::zero()) & len[j].is_finite());
        let unit = self.div(&len);
        let pick = |u: [R; N]| from_fn(|j| if some[j] { u[j] } else { R::zero() });
        let unit = Lanes3 {
            x: pick(unit.x),
            y: pick(unit.y),
            z: pick(unit.z),
        };
        (len, some, unit)
    }
}

impl<R: Real, const N: usize> Default for Lanes3<R, N> {
    fn default() -> Self {
        Self::splat(V3::zero())
    }
}
