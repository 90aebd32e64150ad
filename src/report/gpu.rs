//! The report's wgpu rows: each mode drawn on the GPU at every level, when
//! an adapter is present; otherwise one line saying why there are none.

use serde::Serialize;

use super::sweep::Timing;
use crate::cancel::Cancel;
use crate::error::Result;
use crate::film::{Film, Repairs};
use crate::geometry::Geometry;
#[cfg(feature = "gpu")]
use crate::raster::Mode;
use crate::scene::Scene;

/// The GPU of the wgpu rows, or why there are none.
#[derive(Clone, Debug, Default, Serialize)]
pub struct GpuNote {
    /// The adapter (`name (api)`), when there are wgpu rows.
    pub adapter: Option<String>,
    /// How the wgpu rows are timed.
    pub timing: Option<String>,
    /// Why there are no wgpu rows (or why they stop).
    pub missing: Option<String>,
}

impl GpuNote {
    /// One line for the report's text.
    pub fn text(&self) -> String {
        match (&self.adapter, &self.missing) {
            (Some(a), None) => format!(
                "The wgpu rows are drawn on {a}; {}.",
                self.timing.as_deref().unwrap_or_default()
            ),
            (Some(a), Some(m)) => format!("The wgpu rows, drawn on {a}, stop: {m}."),
            (None, m) => format!(
                "No wgpu rows: {}.",
                m.as_deref().unwrap_or("no GPU was asked for")
            ),
        }
    }
}

/// One mode drawn on the GPU: its name, image, what the image needed, and
/// its timing.
pub(super) type GpuRow = (String, Film, Repairs, Timing);

/// The GPU the report draws on, if any.
pub(super) struct GpuRows {
    #[cfg(feature = "gpu")]
    gpu: Option<crate::gpu::Gpu>,
    pub note: GpuNote,
}

impl GpuRows {
    /// Opens wgpu's usual adapter when `wanted`.
    pub fn open(wanted: bool) -> GpuRows {
        if !wanted {
            return GpuRows::none("the sweep was run without them");
        }
        #[cfg(feature = "gpu")]
        match crate::gpu::Gpu::new(None) {
            Ok(gpu) => GpuRows {
                note: GpuNote {
                    adapter: Some(gpu.info().label()),
                    ..GpuNote::default()
                },
                gpu: Some(gpu),
            },
            Err(e) => GpuRows::none(&e.to_string()),
        }
        #[cfg(not(feature = "gpu"))]
        GpuRows::none(crate::gpu::NOT_BUILT)
    }

    fn none(why: &str) -> GpuRows {
        GpuRows {
            #[cfg(feature = "gpu")]
            gpu: None,
            note: GpuNote {
                missing: Some(why.to_string()),
                ..GpuNote::default()
            },
        }
    }

    /// Every mode of `scene` on the GPU (none without one), each after
    /// one unseen frame, timed over `runs(warm-up seconds)` frames. A GPU
    /// that fails ends the wgpu rows with a note, not the report; `cancel`
    /// (checked between frames) ends the report with
    /// [`crate::Error::Cancelled`].
    #[allow(unused_variables, unused_mut)]
    pub fn draw(
        &mut self,
        scene: &Scene,
        geometry: &Geometry,
        runs: impl Fn(f64) -> u32,
        cancel: &Cancel,
    ) -> Result<Vec<GpuRow>> {
        #[cfg(feature = "gpu")]
        if let Some(gpu) = &self.gpu {
            match draw_all(gpu, scene, geometry, runs, cancel) {
                Ok((rows, timing)) => {
                    self.note.timing = Some(timing);
                    return Ok(rows);
                }
                Err(crate::Error::Cancelled) => return Err(crate::Error::Cancelled),
                Err(e) => {
                    self.note.missing = Some(e.to_string());
                    self.gpu = None;
                }
            }
        }
        Ok(Vec::new())
    }
}

#[cfg(feature = "gpu")]
fn draw_all(
    gpu: &crate::gpu::Gpu,
    scene: &Scene,
    geometry: &Geometry,
    runs: impl Fn(f64) -> u32,
    cancel: &Cancel,
) -> Result<(Vec<GpuRow>, String)> {
    cancel.check()?;
    let rasterizer = crate::gpu::GpuRasterizer::new(gpu, scene, geometry)?;
    let mut rows = Vec::new();
    let mut how = String::new();
    for mode in Mode::ALL {
        cancel.check()?;
        let start = std::time::Instant::now();
        rasterizer.prepare(mode)?;
        let n = runs(start.elapsed().as_secs_f64());
        let frames = rasterizer.draw_timed_cancellable(mode, n, &|| {}, cancel)?;
        how = format!(
            "times are {} ({}), median of the timed frames after one unseen frame",
            match frames.timing {
                crate::gpu::FrameTiming::Timestamps => "GPU time of the render pass",
                crate::gpu::FrameTiming::SubmitToIdle => "wall time from submit to idle",
            },
            frames.timing.name()
        );
        let timing = Timing {
            ms: frames.frame_ms,
            min_ms: frames.min_ms,
            runs: n,
        };
        rows.push((
            format!("wgpu_{mode}"),
            frames.film,
            frames.stats.repairs,
            timing,
        ));
    }
    Ok((rows, how))
}
