//! The worker pool every parallel job runs on.
//!
//! Renders, rasterizer frames and benchmarks use rayon's current pool; this
//! is the one place that makes a pool of a chosen size. Images do not depend
//! on the thread count (each pixel is a pure function of the scene), only
//! run times do.

use std::num::NonZeroUsize;

use crate::error::{Error, Result};

/// Runs `f` on a pool of `threads` workers (all cores when `None`) and
/// returns its result with the number of workers the pool had.
pub fn with_threads<T: Send>(
    threads: Option<NonZeroUsize>,
    f: impl FnOnce() -> T + Send,
) -> Result<(T, usize)> {
    let pool = pool(threads)?;
    let n = pool.current_num_threads();
    Ok((pool.install(f), n))
}

/// A pool of `threads` workers (all cores when `None`), for callers that
/// run several jobs on the same pool.
pub fn pool(threads: Option<NonZeroUsize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n.get());
    }
    builder
        .build()
        .map_err(|e| Error::Internal(format!("cannot start {threads:?} worker threads: {e}")))
}

/// The number of cores this process may use (1 if unknown).
pub fn available() -> usize {
    std::thread::available_parallelism().map_or(1, NonZeroUsize::get)
}
