//! `sqrt(x^2 + y^2)` in f64 with the bits of glibc's `hypot` (glibc 2.35
//! and later, as x86-64 builds it), on every platform and inlined.
//!
//! The reference's lengths used to be the C library's `hypot`, an opaque
//! call (a quarter of a rect-light render's time in one profile,
//! docs/benchmarks.md) whose bits depend on the library: musl's, Apple's and glibc's before
//! 2.35 are other algorithms, and glibc on a target with a fused
//! multiply-add in its baseline (aarch64) builds another kernel. This is
//! the algorithm glibc 2.35 adopted, Borges' correction of `sqrt(x^2 +
//! y^2)` by one Newton-like step ("An Improved Algorithm for hypot(a,
//! b)", 2019), in the form without FMA that x86-64's glibc runs: the same
//! operations in the same order, so the same bits, except that `errno` is
//! never set. The tests compare it with the C library where that is
//! x86-64 glibc, and everywhere with a double-double reference.

/// Inputs above this are scaled down before squaring (2^511).
const LARGE: f64 = f64::from_bits(0x5fe0_0000_0000_0000);
/// Inputs below this are scaled up before squaring (2^-459).
const TINY: f64 = f64::from_bits(0x2340_0000_0000_0000);
/// The scale factor (2^-600).
const SCALE: f64 = f64::from_bits(0x1a70_0000_0000_0000);
/// A smaller input below this fraction of the larger one cannot change
/// the result's rounding (2^-54).
const EPS: f64 = f64::from_bits(0x3c90_0000_0000_0000);

/// `hypot(x, y)` with glibc's bits (module doc).
#[inline(always)]
pub fn hypot(x: f64, y: f64) -> f64 {
    if !x.is_finite() || !y.is_finite() {
        // An infinity wins over a NaN, as IEEE 754 and C specify.
        if x.is_infinite() || y.is_infinite() {
            return f64::INFINITY;
        }
        return x + y;
    }
    let (x, y) = (x.abs(), y.abs());
    let (big, small) = if x < y { (y, x) } else { (x, y) };
    if big > LARGE {
        if small <= big * EPS {
            return big + small;
        }
        return kernel(big * SCALE, small * SCALE) / SCALE;
    }
    if small < TINY {
        if big >= small / EPS {
            return big + small;
        }
        return kernel(big / SCALE, small / SCALE) * SCALE;
    }
    if small <= big * EPS {
        return big + small;
    }
    kernel(big, small)
}

/// The rounded root of `big^2 + small^2` (`big >= small > 0`, neither
/// too large nor too small to square), corrected by the residual of its
/// square computed exactly enough in two pieces.
#[inline(always)]
fn kernel(big: f64, small: f64) -> f64 {
    let h = (big * big + small * small).sqrt();
    let (t1, t2) = if h <= 2.0 * small {
        let delta = h - small;
        (
            big * (2.0 * delta - big),
            (delta - 2.0 * (big - small)) * delta,
        )
    } else {
        let delta = h - big;
        (
            2.0 * delta * (big - 2.0 * small),
            (4.0 * delta - small) * small + delta * delta,
        )
    };
    h - (t1 + t2) / (2.0 * h)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::real::test_bits::Bits;

    /// `hypot(x, y)` in double-double: the head is within a quarter of an
    /// ulp of the true value for inputs in a moderate range.
    fn reference(x: f64, y: f64) -> f64 {
        let sq = |a: f64| {
            let h = a * a;
            (h, a.mul_add(a, -h))
        };
        let ((xh, xl), (yh, yl)) = (sq(x), sq(y));
        let s = xh + yh;
        let e = if xh.abs() >= yh.abs() {
            xh - s + yh
        } else {
            yh - s + xh
        };
        let (s, lo) = (s, e + xl + yl);
        let r = s.sqrt();
        // One Newton step on the double-double square.
        let resid = (-r).mul_add(r, s) + lo;
        r + resid / (2.0 * r)
    }

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn special_values_follow_c() {
        assert_eq!(hypot(f64::INFINITY, f64::NAN), f64::INFINITY);
        assert_eq!(hypot(f64::NAN, f64::NEG_INFINITY), f64::INFINITY);
        assert!(hypot(f64::NAN, 1.0).is_nan());
        assert_eq!(hypot(-0.0, 0.0).to_bits(), 0);
        assert_eq!(hypot(3.0, -4.0), 5.0);
        assert_eq!(hypot(f64::MAX, f64::MAX), f64::INFINITY);
        assert_eq!(hypot(f64::MAX, 1.0), f64::MAX);
        assert_eq!(hypot(5e-324, 0.0), 5e-324);
    }

    #[test]
    fn within_one_ulp_of_a_double_double_reference() {
        let mut bits = Bits(0x9e37_79b9_7f4a_7c15);
        for _ in 0..200_000 {
            let (x, y) = (bits.near_one(200), bits.near_one(200));
            let (h, r) = (hypot(x, y), reference(x, y));
            assert!(
                ulps(h, r) <= 1,
                "hypot({x:e}, {y:e}) = {h:e}, reference {r:e}"
            );
        }
    }

    /// glibc's own `hypot` is what `f64::hypot` calls on x86-64 GNU/Linux;
    /// the other C libraries are other algorithms.
    #[cfg(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu"))]
    #[test]
    fn the_bits_of_glibc() {
        let mut bits = Bits(0x2545_f491_4f6c_dd1d);
        let check = |x: f64, y: f64| {
            let (ours, libm) = (hypot(x, y), x.hypot(y));
            assert_eq!(ours.to_bits(), libm.to_bits(), "hypot({x:e}, {y:e})");
        };
        for _ in 0..200_000 {
            // Both kernel branches, and ratios of every size.
            let (x, y) = (bits.near_one(4), bits.near_one(4));
            check(x, y);
            check(x, y * 0.57735);
            // Every scaling path and the shortcuts.
            check(bits.any_finite(), bits.any_finite());
            let x = bits.any_finite();
            check(
                x,
                x * f64::from_bits(0x3c90_0000_0000_0000 + bits.next() % 4 - 2),
            );
        }
        for &(x, y) in &[(LARGE, LARGE), (TINY, TINY), (TINY, 1.0), (LARGE, 1e200)] {
            check(x, y);
            check(x.next_up(), y);
            check(x.next_down(), y.next_down());
        }
    }
}
