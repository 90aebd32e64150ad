//! The GPU the GPU tests run on, or a printed reason why they skip.
//!
//! Without an adapter the tests skip, each with a line on stderr that says
//! why; with `PHONGREF_REQUIRE_GPU` set (CI sets it) they fail instead.

use std::io::Write;
use std::sync::OnceLock;

use phongref::gpu::Gpu;

pub use super::{gpu_required as required, REQUIRE_GPU as REQUIRE};

/// The test binary's GPU (opened once), or `None` after printing why
/// `test` skips; panics instead when [`REQUIRE`] is set.
pub fn gpu(test: &str) -> Option<&'static Gpu> {
    static GPU: OnceLock<Result<Gpu, String>> = OnceLock::new();
    match GPU.get_or_init(|| Gpu::new(None).map_err(|e| e.to_string())) {
        Ok(gpu) => Some(gpu),
        Err(e) if required() => panic!("{test}: {REQUIRE} is set but there is no GPU: {e}"),
        Err(e) => {
            // Straight to stderr, past the test harness's capture, so the
            // skip is seen.
            let _ = writeln!(
                std::io::stderr(),
                "skipped {test}: {e} (set {REQUIRE}=1 to fail instead)"
            );
            None
        }
    }
}
