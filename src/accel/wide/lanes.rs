//! The lane operations the kernels are written in ([`Lanes`]), and the
//! portable lanes ([`Portable`]) that run them on any CPU.
//!
//! The box and triangle tests are written once, over [`Lanes`]
//! (`kernels.rs`, `watertight.rs`); the AVX2 kernels run them on
//! `__m128`/`__m256` (`simd.rs`), the portable kernels on arrays. So both
//! take the same steps in the same order by construction, and a change to
//! a test changes both.
//!
//! Where the portable lanes round differently from AVX2, and why: the
//! fused operations ([`Lanes::fmadd`], [`Lanes::fnmadd`],
//! [`Lanes::fmsub`]) round once with FMA and twice here (product, then
//! sum), and [`Lanes::min`]/[`Lanes::max`] with a NaN operand give the
//! number here and the second operand on AVX2. The portable kernels run
//! where the CPU lacks AVX2 or FMA, and there a correctly rounded fused
//! operation is a library call each; and these are the answers the scalar
//! kernels always gave. Either rounding is within the error bounds of the
//! conservative test ([`super::prep`]), and the shared edges of the
//! watertight test are unfused on both.
//!
//! Promise: every operation is safe to call; a lane type whose operations
//! need a CPU feature can only be made with the proof that the CPU has it
//! ([`Lanes::Cpu`]).

/// Lanes of `f32`, and masks over them (all bits set in a lane that is
/// true), with the operations of the box and triangle tests.
pub(crate) trait Lanes: Copy {
    /// The proof that these operations can run on this CPU, needed to make
    /// the first value (every other value comes from one).
    type Cpu: Copy;
    /// The lanes as an array.
    type Array;
    /// The movemask of all lanes set.
    const ALL: u32;
    /// Every lane `x`.
    fn splat(cpu: Self::Cpu, x: f32) -> Self;
    /// The lanes in order.
    fn to_array(self) -> Self::Array;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn div(self, o: Self) -> Self;
    /// `c - self * b` (rounded once on AVX2; see the module).
    fn fnmadd(self, b: Self, c: Self) -> Self;
    /// `self * b + c` (as `fnmadd`).
    fn fmadd(self, b: Self, c: Self) -> Self;
    /// `self * b - c` (as `fnmadd`).
    fn fmsub(self, b: Self, c: Self) -> Self;
    /// The smaller lane (a NaN: see the module).
    fn min(self, o: Self) -> Self;
    /// The larger lane (a NaN: see the module).
    fn max(self, o: Self) -> Self;
    fn and(self, o: Self) -> Self;
    fn or(self, o: Self) -> Self;
    /// `!self & o`.
    fn andnot(self, o: Self) -> Self;
    fn xor(self, o: Self) -> Self;
    /// `self < o` (false where either is NaN).
    fn lt(self, o: Self) -> Self;
    /// `self <= o` (false where either is NaN).
    fn le(self, o: Self) -> Self;
    /// `o` where the sign bit of `mask` is set, else `self`.
    fn blend(self, o: Self, mask: Self) -> Self;
    /// The sign bits, lane `i` as bit `i`.
    fn movemask(self) -> u32;
}

/// The kernels that run anywhere: the proof [`Lanes::Cpu`] of the
/// [`Portable`] lanes, which need nothing.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scalar;

/// `N` lanes as an array, each operation lane by lane in plain `f32`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Portable<const N: usize>([f32; N]);

/// A true lane of a mask.
const TRUE: f32 = f32::from_bits(u32::MAX);

impl<const N: usize> Portable<N> {
    /// The lanes of `x`.
    #[inline(always)]
    pub(crate) fn new(_: Scalar, x: [f32; N]) -> Self {
        Portable(x)
    }

    #[inline(always)]
    fn map2(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        let mut out = self.0;
        for (x, y) in out.iter_mut().zip(o.0) {
            *x = f(*x, y);
        }
        Portable(out)
    }

    #[inline(always)]
    fn bits(self, o: Self, f: impl Fn(u32, u32) -> u32) -> Self {
        self.map2(o, |x, y| f32::from_bits(f(x.to_bits(), y.to_bits())))
    }

    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f32, f32) -> bool) -> Self {
        self.map2(o, |x, y| if f(x, y) { TRUE } else { 0.0 })
    }
}

impl<const N: usize> Lanes for Portable<N> {
    type Cpu = Scalar;
    type Array = [f32; N];
    const ALL: u32 = (1 << N) - 1;
    #[inline(always)]
    fn splat(_: Scalar, x: f32) -> Self {
        Portable([x; N])
    }
    #[inline(always)]
    fn to_array(self) -> [f32; N] {
        self.0
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.map2(o, |x, y| x + y)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.map2(o, |x, y| x - y)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.map2(o, |x, y| x * y)
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self.map2(o, |x, y| x / y)
    }
    #[inline(always)]
    fn fnmadd(self, b: Self, c: Self) -> Self {
        c.sub(self.mul(b))
    }
    #[inline(always)]
    fn fmadd(self, b: Self, c: Self) -> Self {
        self.mul(b).add(c)
    }
    #[inline(always)]
    fn fmsub(self, b: Self, c: Self) -> Self {
        self.mul(b).sub(c)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.map2(o, f32::min)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.map2(o, f32::max)
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        self.bits(o, |x, y| x & y)
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        self.bits(o, |x, y| x | y)
    }
    #[inline(always)]
    fn andnot(self, o: Self) -> Self {
        self.bits(o, |x, y| !x & y)
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        self.bits(o, |x, y| x ^ y)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        self.test(o, |x, y| x < y)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self {
        self.test(o, |x, y| x <= y)
    }
    #[inline(always)]
    fn blend(self, o: Self, mask: Self) -> Self {
        let mut out = self.0;
        for ((x, y), m) in out.iter_mut().zip(o.0).zip(mask.0) {
            if m.is_sign_negative() {
                *x = y;
            }
        }
        Portable(out)
    }
    #[inline(always)]
    fn movemask(self) -> u32 {
        let signs = self.0.iter().enumerate();
        signs.fold(0, |m, (i, x)| m | (x.is_sign_negative() as u32) << i)
    }
}
