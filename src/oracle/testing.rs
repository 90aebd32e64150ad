//! A helper for tests of renderers: compare, and panic with the whole
//! report (and a heatmap on disk) when the images differ beyond tolerance.

use std::path::Path;

use super::{compare, report, write_heatmap, Metrics, Options, Verdict};
use crate::film::Film;

/// Test helper: compares and panics with the full report when the verdict
/// is `FAILURE`, after writing the error heatmap to `heatmap` (its scale
/// runs from 0 to the largest error). Returns the metrics otherwise.
///
/// ```no_run
/// # use phongref::{film::Film, oracle::{self, Metric, Options, Thresholds}};
/// # let (reference, image) = (Film::new(1, 1), Film::new(1, 1));
/// let tolerances = Thresholds::default()
///     .limit(Metric::Rmse, 0.01)
///     .limit(Metric::MaxAbs, 0.1);
/// oracle::assert_close(&reference, &image, &Options::with_thresholds(tolerances),
///                      "out/failure-heatmap.png");
/// ```
pub fn assert_close(
    reference: &Film,
    image: &Film,
    options: &Options,
    heatmap: impl AsRef<Path>,
) -> Metrics {
    let metrics = match compare(reference, image, options) {
        Ok(m) => m,
        Err(e) => panic!("oracle::assert_close: cannot compare: {e}"),
    };
    if metrics.verdict != Verdict::Failure {
        return metrics;
    }
    let heatmap = heatmap.as_ref();
    let written = match write_heatmap(heatmap, reference, image, &options.mask, None) {
        Ok(()) => format!("heatmap: {}", heatmap.display()),
        Err(e) => format!("heatmap not written: {e}"),
    };
    panic!(
        "images differ beyond tolerance\n{}{written}",
        report(&metrics, "reference", "image")
    );
}
