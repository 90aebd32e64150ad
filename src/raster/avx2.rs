//! The band tasks, and the lighting equation in lanes, compiled for AVX2
//! where the CPU has it: their loops, always inlined, inline into
//! [`on_avx2`] and run on four f64 lanes instead of baseline x86-64's two.
//! The same bits either way: the same operations, and Rust fuses no
//! multiply and add it is not told to. FMA is enabled too, for the fused
//! multiply-adds [`crate::real::powf`] asks for (elsewhere a correctly
//! rounded call, the same bits).

/// Work to run on the widest lanes there are.
pub(super) trait Task {
    /// Its answer.
    type Out;
    /// Runs it; implementations are `#[inline(always)]`, so that what they
    /// call inlines into the caller compiled for AVX2.
    fn run(self) -> Self::Out;
}

/// Runs `task`, compiled for AVX2 and FMA if this CPU has them (std caches
/// the answer).
#[inline]
pub(super) fn run<T: Task>(task: T) -> T::Out {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: this CPU has AVX2 and FMA.
        return unsafe { on_avx2(task) };
    }
    task.run()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn on_avx2<T: Task>(task: T) -> T::Out {
    task.run()
}
