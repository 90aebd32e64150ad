//! Many rays at once, on the current rayon pool: the batch entry points.
//!
//! Each worker takes its share of the rays in order. Runs of [`PACKET`]
//! consecutive rays that point the same way go through the packet
//! traversal (see [`Wide::closest_packet`]); the others are traced
//! [`STREAM`](super::stream::STREAM) at a time, interleaved a node visit
//! at a time (see [`Wide::closest_stream`]). Both choices were measured on
//! the benchmark meshes (`docs/benchmarks.md`): packets are the faster
//! for camera and shadow rays, streams for the rest, because incoherent
//! rays wait on memory and a stream overlaps their cache misses. Sorting
//! incoherent rays (by octant and origin) first was measured too, and
//! lost.
//!
//! Promise: every ray's answer is the one it gets traced alone, whatever
//! the thread count and chunking.

use glam::Vec3;
use rayon::prelude::*;

use super::{Ray32, Wide, PACKET};

/// Rays per work item.
const CHUNK: usize = 4096;

/// The closest hit of one ray: distance and primitive id, or
/// (infinity, `u32::MAX`) for a miss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Hit32 {
    /// Distance.
    pub(crate) t: f32,
    /// Primitive id.
    pub(crate) id: u32,
}

impl Hit32 {
    /// No hit.
    pub(crate) const MISS: Hit32 = Hit32 {
        t: f32::INFINITY,
        id: u32::MAX,
    };
}

impl Wide {
    /// Closest hits of all `rays` into `out`, in parallel.
    pub(crate) fn closest_batch(&self, rays: &[Ray32], out: &mut [Hit32]) {
        assert_eq!(rays.len(), out.len(), "one result per ray");
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| {
                self.each_group(
                    r,
                    o,
                    Hit32::MISS,
                    Wide::closest_packet,
                    Wide::closest_stream,
                )
            });
    }

    /// Whether anything lies along each of `rays`, in parallel.
    pub(crate) fn occluded_batch(&self, rays: &[Ray32], out: &mut [bool]) {
        assert_eq!(rays.len(), out.len(), "one result per ray");
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| {
                self.each_group(r, o, false, Wide::occluded_packet, Wide::occluded_stream)
            });
    }

    /// Traces `rays` (one thread) into `out`: each run of [`PACKET`]
    /// consecutive rays that go the same way ([`coherent`]) as a packet,
    /// the others together as a stream.
    fn each_group<T: Copy>(
        &self,
        rays: &[Ray32],
        out: &mut [T],
        none: T,
        packet: fn(&Wide, &[Ray32], &mut [T]),
        stream: fn(&Wide, &[Ray32], &mut [T]),
    ) {
        let mut rest = Vec::new();
        let mut rest_at = Vec::new();
        for (k, (r, o)) in rays.chunks(PACKET).zip(out.chunks_mut(PACKET)).enumerate() {
            if coherent(r) {
                packet(self, r, o);
            } else {
                rest.extend_from_slice(r);
                rest_at.extend((0..r.len()).map(|i| k * PACKET + i));
            }
        }
        if rest.is_empty() {
            return;
        }
        let mut answers = vec![none; rest.len()];
        stream(self, &rest, &mut answers);
        for (&i, a) in rest_at.iter().zip(answers) {
            out[i] = a;
        }
    }
}

/// True if `rays` point within a few degrees of one another (their cosines
/// to the first are at least 0.99, about 8 degrees): camera rays of
/// neighbouring pixels, shadow rays from neighbouring points toward one
/// light. Their packet visits little more than each ray would alone.
pub(crate) fn coherent(rays: &[Ray32]) -> bool {
    let Some(first) = rays.first() else {
        return false;
    };
    let d0 = Vec3::from(first.dir).normalize_or_zero();
    rays.len() > 1
        && rays.iter().all(|r| {
            let d = Vec3::from(r.dir);
            d.dot(d0) >= COHERENT_COS * d.length()
        })
}

/// See [`coherent`]: about 8 degrees, chosen by measurement (camera rays of
/// eight neighbouring pixels span a fraction of a degree).
const COHERENT_COS: f32 = 0.99;
