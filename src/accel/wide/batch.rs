//! Many rays at once, on the current rayon pool: the stream entry points.
//!
//! Each worker traces its share of the rays [`STREAM`](super::STREAM) at a
//! time, interleaved a node visit at a time (see
//! [`Wide::closest_stream`]). Measured on the benchmark meshes, this beats
//! the one-ray-at-a-time loop on every workload: by about 2x on
//! incoherent rays, which wait on memory, and by about 10% on coherent
//! ones, whose independent instruction chains overlap. Sorting incoherent
//! rays (by octant and origin) first was measured too, and lost.

use rayon::prelude::*;

use super::{Ray32, Wide};

/// Rays per work item.
const CHUNK: usize = 4096;

/// The closest hit of one ray: distance and primitive id, or
/// (infinity, `u32::MAX`) for a miss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit32 {
    /// Distance.
    pub t: f32,
    /// Primitive id.
    pub id: u32,
}

impl Hit32 {
    /// No hit.
    pub const MISS: Hit32 = Hit32 {
        t: f32::INFINITY,
        id: u32::MAX,
    };
}

impl Wide {
    /// Closest hits of all `rays` into `out`, in parallel.
    pub fn closest_batch(&self, rays: &[Ray32], out: &mut [Hit32]) {
        assert_eq!(rays.len(), out.len(), "one result per ray");
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| self.closest_stream(r, o));
    }

    /// Whether anything lies along each of `rays`, in parallel.
    pub fn occluded_batch(&self, rays: &[Ray32], out: &mut [bool]) {
        assert_eq!(rays.len(), out.len(), "one result per ray");
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| self.occluded_stream(r, o));
    }
}
