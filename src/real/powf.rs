//! `x^y` in f32 with the bits of glibc's `powf` (glibc 2.28 and later, as
//! x86-64 runs it on a CPU with FMA), on every platform and in lanes.
//!
//! The rasterizer's specular and spot powers used to be the C library's
//! `powf`, which is fast but cannot be vectorised from Rust, and whose bits
//! depend on the library (musl's, Apple's and glibc's differ, and so do
//! glibc's variants with and without FMA). This is the same algorithm as
//! glibc's, from Arm's optimized-routines (`math/powf.c`, MIT OR
//! Apache-2.0 WITH LLVM-exception): `log2 x` from a 16-entry table and a
//! polynomial, times `y`, then `2^t` from a 32-entry table and a
//! polynomial, in f64 throughout, each `a * b + c` of the C source a fused
//! multiply-add as GCC compiles it for FMA. The tables and coefficients
//! are that library's, as stored in glibc's `libm.so.6`.
//!
//! [`powf`] is one power; [`powf_lanes`] is `N` powers of one exponent in
//! arrays of lanes, so that it vectorises, with the bits of [`powf`] in
//! every lane. Both agree with glibc bit for bit, except that they never
//! set `errno`: the tests compare them with the C library where it is
//! glibc's FMA variant, on a sample of bases in [0, 1] for the exponents
//! of the example scenes and on random pairs over the whole range, and an
//! ignored test on every base in [0, 1] (docs/benchmarks.md).
//!
//! Where the CPU has no FMA, `f64::mul_add` is a correctly rounded
//! software fused multiply-add: the same bits, more slowly.

use std::array::from_fn;

/// Bits of `log2` and `exp2`'s tables (16 and 32 entries).
const LOG2_BITS: u32 = 4;
const EXP2_BITS: u32 = 5;

/// Per sixteenth of `[OFF, 2 OFF)` (as f32s: [0.699, 1.398)), the bits of
/// `1/c` and `log2(c)` for a `c` near its centre.
const LOG2_TABLE: [(u64, u64); 16] = [
    (0x3ff661ec79f8f3be, 0xbfdefec65b963019),
    (0x3ff571ed4aaf883d, 0xbfdb0b6832d4fca4),
    (0x3ff49539f0f010b0, 0xbfd7418b0a1fb77b),
    (0x3ff3c995b0b80385, 0xbfd39de91a6dcf7b),
    (0x3ff30d190c8864a5, 0xbfd01d9bf3f2b631),
    (0x3ff25e227b0b8ea0, 0xbfc97c1d1b3b7af0),
    (0x3ff1bb4a4a1a343f, 0xbfc2f9e393af3c9f),
    (0x3ff12358f08ae5ba, 0xbfb960cbbf788d5c),
    (0x3ff0953f419900a7, 0xbfaa6f9db6475fce),
    (0x3ff0000000000000, 0x0000000000000000),
    (0x3fee608cfd9a47ac, 0x3fb338ca9f24f53d),
    (0x3feca4b31f026aa0, 0x3fc476a9543891ba),
    (0x3feb2036576afce6, 0x3fce840b4ac4e4d2),
    (0x3fe9c2d163a1aa2d, 0x3fd40645f0c6651c),
    (0x3fe886e6037841ed, 0x3fd88e9c2c1b9ff8),
    (0x3fe767dcf5534862, 0x3fdce0a44eb17bcc),
];

/// `log2(1 + r)`'s polynomial, highest degree first.
const LOG2_POLY: [u64; 5] = [
    0x3fd27616c9496e0b,
    0xbfd71969a075c67a,
    0x3fdec70a6ca7badd,
    0xbfe7154748bef6c8,
    0x3ff71547652ab82b,
];

/// `2^(i/32)` with the exponent bits of `i` taken out (added back from
/// the integer part of the argument).
const EXP2_TABLE: [u64; 32] = [
    0x3ff0000000000000,
    0x3fefd9b0d3158574,
    0x3fefb5586cf9890f,
    0x3fef9301d0125b51,
    0x3fef72b83c7d517b,
    0x3fef54873168b9aa,
    0x3fef387a6e756238,
    0x3fef1e9df51fdee1,
    0x3fef06fe0a31b715,
    0x3feef1a7373aa9cb,
    0x3feedea64c123422,
    0x3feece086061892d,
    0x3feebfdad5362a27,
    0x3feeb42b569d4f82,
    0x3feeab07dd485429,
    0x3feea47eb03a5585,
    0x3feea09e667f3bcd,
    0x3fee9f75e8ec5f74,
    0x3feea11473eb0187,
    0x3feea589994cce13,
    0x3feeace5422aa0db,
    0x3feeb737b0cdc5e5,
    0x3feec49182a3f090,
    0x3feed503b23e255d,
    0x3feee89f995ad3ad,
    0x3feeff76f2fb5e47,
    0x3fef199bdd85529c,
    0x3fef3720dcef9069,
    0x3fef5818dcfba487,
    0x3fef7c97337b9b5f,
    0x3fefa4afa2a490da,
    0x3fefd0765b6e4540,
];

/// `2^r`'s polynomial for `|r| <= 1/64`: `C0 r^3 + C1 r^2 + C2 r + 1`.
const EXP2_POLY: [u64; 3] = [0x3fac6af84b912394, 0x3fcebfce50fac4f3, 0x3fe62e42ff0c52d6];

/// `0x1.8p52 / 32` (`0x1.8p47`): adding it rounds to a multiple of 1/32.
const SHIFT: u64 = 0x42e8000000000000;

/// `0x1.fffffffd1d571p+6`: beyond this `y log2 x`, `x^y` overflows.
const OVERFLOW: u64 = 0x405fffffffd1d571;

/// `(1 + r)`'s table offset: `0x3f330000` is about `1/sqrt(2)`, so that
/// `r` stays small.
const OFF: u32 = 0x3f33_0000;

fn f(bits: u64) -> f64 {
    f64::from_bits(bits)
}

/// `log2` of the positive normal f32s of bits `ix`, in f64 (glibc's
/// `log2_inline`), a step at a time over the lanes.
#[inline(always)]
fn log2<const N: usize>(ix: [u32; N]) -> [f64; N] {
    let a = LOG2_POLY.map(f);
    let tmp = ix.map(|i| i.wrapping_sub(OFF));
    let i = tmp.map(|t| ((t >> (23 - LOG2_BITS)) % 16) as usize);
    let top = tmp.map(|t| t & 0xff80_0000);
    let z: [f64; N] = from_fn(|j| f64::from(f32::from_bits(ix[j].wrapping_sub(top[j]))));
    let k = top.map(|t| f64::from((t as i32) >> 23));
    let r: [f64; N] = from_fn(|j| z[j].mul_add(f(LOG2_TABLE[i[j]].0), -1.0));
    let y0: [f64; N] = from_fn(|j| f(LOG2_TABLE[i[j]].1) + k[j]);
    let r2 = r.map(|r| r * r);
    let y = r.map(|r| a[0].mul_add(r, a[1]));
    let p = r.map(|r| a[2].mul_add(r, a[3]));
    let r4 = r2.map(|r2| r2 * r2);
    let q: [f64; N] = from_fn(|j| a[4].mul_add(r[j], y0[j]));
    let q: [f64; N] = from_fn(|j| p[j].mul_add(r2[j], q[j]));
    from_fn(|j| y[j].mul_add(r4[j], q[j]))
}

/// `2^xd` for `|xd| < 150` or so (glibc's `exp2_inline`), a step at a
/// time over the lanes, before its rounding to f32; garbage for other
/// `xd`, which [`exp2_f32`] does not use.
#[inline(always)]
fn exp2<const N: usize>(xd: [f64; N]) -> [f64; N] {
    let (shift, c) = (f(SHIFT), EXP2_POLY.map(f));
    let kd = xd.map(|x| x + shift);
    let ki = kd.map(f64::to_bits);
    let r: [f64; N] = from_fn(|j| xd[j] - (kd[j] - shift));
    let t = ki.map(|k| EXP2_TABLE[(k % 32) as usize]);
    let s: [f64; N] = from_fn(|j| f(t[j].wrapping_add(ki[j] << (52 - EXP2_BITS))));
    let z = r.map(|r| c[0].mul_add(r, c[1]));
    let r2 = r.map(|r| r * r);
    let y = r.map(|r| c[2].mul_add(r, 1.0));
    let y: [f64; N] = from_fn(|j| z[j].mul_add(r2[j], y[j]));
    from_fn(|j| y[j] * s[j])
}

/// `2^ylogx` in f32: [`exp2`] inside its range, and outside it infinity
/// above [`OVERFLOW`], 0 at -150 and below, the least subnormal between
/// -150 and -149 (glibc's `__math_oflowf`, `__math_uflowf` and
/// `__math_may_uflowf`). The choices are made per lane in f64, whose masks
/// have the lanes' width, before the rounding to f32, which keeps each of
/// those values.
///
/// glibc gives a negative power (a negative base, an odd exponent) the
/// sign bit in `exp2`'s scale or in those three: the negation of this,
/// bit for bit.
#[inline(always)]
fn exp2_f32<const N: usize>(ylogx: [f64; N]) -> [f32; N] {
    let p = exp2(ylogx);
    let least = f64::from(f32::from_bits(1));
    let p: [f64; N] = from_fn(|j| if ylogx[j] < -149.0 { least } else { p[j] });
    let p: [f64; N] = from_fn(|j| if ylogx[j] <= -150.0 { 0.0 } else { p[j] });
    let big = f(OVERFLOW);
    let p: [f64; N] = from_fn(|j| if ylogx[j] > big { f64::INFINITY } else { p[j] });
    p.map(|v| v as f32)
}

/// 0 if `iy` is not an integer's bits, 1 if an odd one's, 2 if an even
/// one's (glibc's `checkint`).
fn checkint(iy: u32) -> u32 {
    let e = (iy >> 23) & 0xff;
    if e < 0x7f {
        return 0;
    }
    if e > 0x7f + 23 {
        return 2;
    }
    let unit = 1u32 << (0x7f + 23 - e);
    if iy & (unit - 1) != 0 {
        0
    } else if iy & unit != 0 {
        1
    } else {
        2
    }
}

/// Whether `2 * i - 1 >= 2 * 0x7f800000 - 1`: the f32 of bits `i` is
/// zero, infinite or NaN.
fn zero_inf_nan(i: u32) -> bool {
    i.wrapping_mul(2).wrapping_sub(1) >= 2 * 0x7f80_0000 - 1
}

/// Whether the f32 of bits `i` is a signalling NaN.
fn signalling(i: u32) -> bool {
    (i ^ 0x0040_0000).wrapping_mul(2) > 2 * 0x7fc0_0000
}

/// `x^y` with the bits of glibc's `powf` (special cases as C99's Annex F
/// has them, NaN for a negative base and a non-integer exponent).
pub fn powf(x: f32, y: f32) -> f32 {
    let (mut ix, iy) = (x.to_bits(), y.to_bits());
    let mut negative = false;
    if ix.wrapping_sub(0x0080_0000) >= 0x7f80_0000 - 0x0080_0000 || zero_inf_nan(iy) {
        if zero_inf_nan(iy) {
            return special_exponent(x, y);
        }
        if zero_inf_nan(ix) {
            let mut x2 = x * x;
            if ix & 0x8000_0000 != 0 && checkint(iy) == 1 {
                x2 = -x2;
            }
            return if iy & 0x8000_0000 != 0 { 1.0 / x2 } else { x2 };
        }
        // x and y are non-zero and finite.
        if ix & 0x8000_0000 != 0 {
            match checkint(iy) {
                0 => return invalid(x),
                1 => negative = true,
                _ => {}
            }
            ix &= 0x7fff_ffff;
        }
        if ix < 0x0080_0000 {
            // A subnormal x, normalised: its exponent becomes negative.
            ix = (f32::from_bits(ix) * f32::from_bits(0x4b00_0000)).to_bits();
            ix &= 0x7fff_ffff;
            ix = ix.wrapping_sub(23 << 23);
        }
    }
    let p = exp2_f32([f64::from(y) * log2([ix])[0]])[0];
    if negative {
        -p
    } else {
        p
    }
}

/// glibc's `__math_invalidf` for a finite `x`: the default NaN of `0 / 0`.
#[allow(clippy::eq_op)]
fn invalid(x: f32) -> f32 {
    (x - x) / (x - x)
}

/// `x^y` for a `y` that is zero, infinite or NaN.
fn special_exponent(x: f32, y: f32) -> f32 {
    let (ix, iy) = (x.to_bits(), y.to_bits());
    if iy.wrapping_mul(2) == 0 {
        return if signalling(ix) { x + y } else { 1.0 };
    }
    if ix == 0x3f80_0000 {
        return if signalling(iy) { x + y } else { 1.0 };
    }
    if ix.wrapping_mul(2) > 2 * 0x7f80_0000 || iy.wrapping_mul(2) > 2 * 0x7f80_0000 {
        return x + y;
    }
    if ix.wrapping_mul(2) == 2 * 0x3f80_0000 {
        return 1.0;
    }
    if (ix.wrapping_mul(2) < 2 * 0x3f80_0000) == (iy & 0x8000_0000 == 0) {
        // |x| < 1 and y = inf, or |x| > 1 and y = -inf.
        return 0.0;
    }
    y * y
}

/// [`powf`] of `N` bases and one exponent, in arrays of lanes so that it
/// vectorises: lane `j` has the bits of `powf(x[j], y)`. Positive normal
/// bases, and +0 with `y > 0`, take the vector path; any other base, or a
/// zero, infinite or NaN `y`, takes [`powf`] lane by lane.
#[inline(always)]
pub fn powf_lanes<const N: usize>(x: [f32; N], y: f32) -> [f32; N] {
    if zero_inf_nan(y.to_bits()) {
        return x.map(|x| powf(x, y));
    }
    let ix = x.map(f32::to_bits);
    let normal: [bool; N] = from_fn(|j| ix[j].wrapping_sub(0x0080_0000) < 0x7f00_0000);
    // +0 to a positive power is +0 (glibc's `x * x`).
    let zero: [bool; N] = from_fn(|j| (ix[j] == 0) & (y > 0.0));
    // Other lanes compute the power of 1, which nobody uses.
    let ix: [u32; N] = from_fn(|j| if normal[j] { ix[j] } else { 0x3f80_0000 });
    let p = exp2_f32(log2(ix).map(|l| f64::from(y) * l));
    let mut out: [f32; N] = from_fn(|j| if zero[j] { 0.0 } else { p[j] });
    let alone: [bool; N] = from_fn(|j| !normal[j] & !zero[j]);
    if alone.iter().any(|&a| a) {
        for j in 0..N {
            if alone[j] {
                out[j] = powf(x[j], y);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests;
