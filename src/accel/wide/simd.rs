//! AVX2 + FMA behind a witness: [`Avx2`] is made only by [`Avx2::detect`],
//! on a CPU that has both, and the lanes [`F4`] (`__m128`) and [`F8`]
//! (`__m256`) only from an [`Avx2`], so every operation on them is safe to
//! call. [`Avx2::run`] runs a traversal compiled for these features, so
//! that the kernels inline into it.
//!
//! Promise: all of the tree's `unsafe` but the OS calls is here, and each
//! block rests on one of two facts: the witness exists (so the CPU has the
//! features), or the layout of [`Node8`], [`Tri4`] and [`Ray32`] (so a
//! load reads within, and aligned to, what it names).

use std::arch::x86_64::*;

use super::kernels::{Job, Kernels};
use super::lanes::Lanes;
use super::node::{is_leaf, leaf_range, Node8, Tri4};
use super::prep::{Axis, Ray32};
use super::Wide;

/// Proof that this CPU has AVX2 and FMA.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx2 {
    _detected: (),
}

impl Avx2 {
    /// The proof, if this CPU has AVX2 and FMA (std caches the answer).
    #[inline]
    pub(crate) fn detect() -> Option<Avx2> {
        let yes = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        yes.then_some(Avx2 { _detected: () })
    }

    /// Runs `job` compiled for AVX2 and FMA: the kernels it calls, always
    /// inlined, inline into it.
    #[inline]
    pub(crate) fn run<J: Avx2Job>(self, job: J) -> J::Out {
        // SAFETY: `self` exists only where the CPU has AVX2 and FMA.
        unsafe { run_avx2(self, job) }
    }
}

#[target_feature(enable = "avx2,fma")]
fn run_avx2<J: Avx2Job>(cpu: Avx2, job: J) -> J::Out {
    job.run(cpu)
}

/// Work for these kernels only (the packet traversal), or any [`Job`]
/// ([`OnAvx2`]).
pub(crate) trait Avx2Job {
    /// Its answer.
    type Out;
    /// Runs it; implementations are `#[inline(always)]` (see [`Job`]).
    fn run(self, cpu: Avx2) -> Self::Out;
}

/// A [`Job`] for any kernels, on these.
pub(crate) struct OnAvx2<J>(pub J);

impl<J: Job> Avx2Job for OnAvx2<J> {
    type Out = J::Out;
    #[inline(always)]
    fn run(self, cpu: Avx2) -> J::Out {
        self.0.run(cpu)
    }
}

/// Runs `$e` (an intrinsic call) where an [`Avx2`] or a lane value made
/// from one exists.
macro_rules! detected {
    ($e:expr) => {
        // SAFETY: a value of `Avx2`, `F4` or `F8` exists only where the CPU
        // has AVX2 and FMA (`Avx2::detect`), and this call takes one.
        unsafe { $e }
    };
}

/// Four lanes (one ray, four triangles).
#[derive(Clone, Copy, Debug)]
pub(crate) struct F4(__m128);

/// Eight lanes (one ray, eight boxes; eight rays of a packet).
#[derive(Clone, Copy, Debug)]
pub(crate) struct F8(__m256);

/// Implements [`Lanes`] for a lane type from its intrinsics: each
/// operation is one intrinsic on the vectors inside.
macro_rules! lanes {
    ($t:ident, $n:literal, splat: $set1:ident, store: $store:ident, blend: $blend:ident,
     movemask: $movemask:ident, binary: { $($op:ident: $f:expr),* },
     ternary: { $($op3:ident: $f3:ident),* }) => {
        impl Lanes for $t {
            type Cpu = Avx2;
            type Array = [f32; $n];
            const ALL: u32 = (1 << $n) - 1;
            #[inline(always)]
            fn splat(_: Avx2, x: f32) -> Self {
                $t(detected!($set1(x)))
            }
            #[inline(always)]
            fn to_array(self) -> [f32; $n] {
                let mut out = [0.0; $n];
                // SAFETY: (also) `out` holds the lanes; the store is unaligned.
                detected!($store(out.as_mut_ptr(), self.0));
                out
            }
            #[inline(always)]
            fn blend(self, o: Self, mask: Self) -> Self {
                $t(detected!($blend(self.0, o.0, mask.0)))
            }
            #[inline(always)]
            fn movemask(self) -> u32 {
                detected!($movemask(self.0)) as u32
            }
            $(
                #[inline(always)]
                fn $op(self, o: Self) -> Self {
                    $t(detected!($f(self.0, o.0)))
                }
            )*
            $(
                #[inline(always)]
                fn $op3(self, b: Self, c: Self) -> Self {
                    $t(detected!($f3(self.0, b.0, c.0)))
                }
            )*
        }
    };
}

lanes!(F4, 4, splat: _mm_set1_ps, store: _mm_storeu_ps, blend: _mm_blendv_ps,
    movemask: _mm_movemask_ps,
    binary: {
        add: _mm_add_ps, sub: _mm_sub_ps, mul: _mm_mul_ps, div: _mm_div_ps,
        min: _mm_min_ps, max: _mm_max_ps, and: _mm_and_ps, or: _mm_or_ps,
        andnot: _mm_andnot_ps, xor: _mm_xor_ps, lt: _mm_cmplt_ps, le: _mm_cmple_ps
    },
    ternary: { fnmadd: _mm_fnmadd_ps, fmadd: _mm_fmadd_ps, fmsub: _mm_fmsub_ps });

lanes!(F8, 8, splat: _mm256_set1_ps, store: _mm256_storeu_ps, blend: _mm256_blendv_ps,
    movemask: _mm256_movemask_ps,
    binary: {
        add: _mm256_add_ps, sub: _mm256_sub_ps, mul: _mm256_mul_ps, div: _mm256_div_ps,
        min: _mm256_min_ps, max: _mm256_max_ps, and: _mm256_and_ps, or: _mm256_or_ps,
        andnot: _mm256_andnot_ps, xor: _mm256_xor_ps,
        lt: _mm256_cmp_ps::<_CMP_LT_OQ>, le: _mm256_cmp_ps::<_CMP_LE_OQ>
    },
    ternary: { fnmadd: _mm256_fnmadd_ps, fmadd: _mm256_fmadd_ps, fmsub: _mm256_fmsub_ps });

impl Kernels for Avx2 {
    type F4 = F4;
    type F8 = F8;

    #[inline(always)]
    fn plane(self, n: &Node8, k: usize) -> F8 {
        let plane: &[f32; 8] = &n.b[k];
        // SAFETY: AVX2 (the witness); a node is 64-byte aligned and its
        // planes 32 bytes each, so `plane` is 32-byte aligned.
        F8(detected!(_mm256_load_ps(plane.as_ptr())))
    }

    #[inline(always)]
    fn vertex(self, b: &Tri4, i: usize, axis: Axis) -> F4 {
        let lanes: &[f32; 4] = &b.v[i][axis.get()];
        // SAFETY: AVX2 (the witness); a block is 16-byte aligned and its
        // lanes 16 bytes each, so `lanes` is 16-byte aligned.
        F4(detected!(_mm_load_ps(lanes.as_ptr())))
    }

    #[inline(always)]
    fn prefetch(self, w: &Wide, r: u32) {
        // Both addresses, then a choice without a branch: whether a child
        // is a leaf is what a branch predictor cannot guess.
        let (first, _) = leaf_range(r);
        let leaf = w.blocks.as_ptr().wrapping_add(first) as *const i8;
        let node = w.nodes.as_ptr().wrapping_add(r as usize) as *const i8;
        let p = if is_leaf(r) { leaf } else { node };
        for line in 0..4 {
            // SAFETY: a prefetch is a hint for any address; it never faults.
            detected!(_mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64 * line)));
        }
    }
}

/// A reduction of the eight lanes by `$op` (and `$op_ss` on the last
/// pair), halving the width each step.
macro_rules! horizontal {
    ($name:ident, $op:ident, $op_ss:ident, $doc:literal) => {
        #[doc = $doc]
        #[inline(always)]
        pub(crate) fn $name(self) -> f32 {
            let v = self.0;
            detected!({
                let m = $op(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
                let m = $op(m, _mm_movehl_ps(m, m));
                _mm_cvtss_f32($op_ss(m, _mm_shuffle_ps::<1>(m, m)))
            })
        }
    };
}

impl F8 {
    /// The lanes of `x`.
    #[inline(always)]
    pub(crate) fn new(_: Avx2, x: &[f32; 8]) -> F8 {
        F8(detected!(_mm256_loadu_ps(x.as_ptr())))
    }

    /// A mask of the lanes whose bit in `bits` is clear.
    #[inline(always)]
    pub(crate) fn clear_bits(_: Avx2, bits: u32) -> F8 {
        detected!({
            let lane_bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
            let set = _mm256_and_si256(_mm256_set1_epi32(bits as i32), lane_bits);
            F8(_mm256_castsi256_ps(_mm256_cmpeq_epi32(
                set,
                _mm256_setzero_si256(),
            )))
        })
    }

    horizontal!(hmin, _mm_min_ps, _mm_min_ss, "The smallest lane.");
    horizontal!(hmax, _mm_max_ps, _mm_max_ss, "The largest lane.");

    /// Eight rays (eight floats each) as eight lanes of one field each,
    /// in the field order of [`Ray32`].
    #[inline(always)]
    pub(crate) fn transpose(_: Avx2, rays: &[Ray32; 8]) -> [F8; 8] {
        let base = rays.as_ptr() as *const f32;
        // SAFETY: AVX2 (the witness); a `Ray32` is eight floats (`repr(C)`),
        // so ray `i` is the eight floats at `base + 8 i`.
        let r: [__m256; 8] = detected!([
            _mm256_loadu_ps(base),
            _mm256_loadu_ps(base.add(8)),
            _mm256_loadu_ps(base.add(16)),
            _mm256_loadu_ps(base.add(24)),
            _mm256_loadu_ps(base.add(32)),
            _mm256_loadu_ps(base.add(40)),
            _mm256_loadu_ps(base.add(48)),
            _mm256_loadu_ps(base.add(56)),
        ]);
        detected!(transpose8(r)).map(F8)
    }
}

/// The transpose of eight vectors of eight floats.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn transpose8(r: [__m256; 8]) -> [__m256; 8] {
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    [
        _mm256_permute2f128_ps::<0x20>(s0, s4),
        _mm256_permute2f128_ps::<0x20>(s1, s5),
        _mm256_permute2f128_ps::<0x20>(s2, s6),
        _mm256_permute2f128_ps::<0x20>(s3, s7),
        _mm256_permute2f128_ps::<0x31>(s0, s4),
        _mm256_permute2f128_ps::<0x31>(s1, s5),
        _mm256_permute2f128_ps::<0x31>(s2, s6),
        _mm256_permute2f128_ps::<0x31>(s3, s7),
    ]
}
