//! The single-precision traversal core: an 8-wide BVH with uncompressed
//! f32 boxes and triangles stored in leaf order, four to a block, with the
//! vertices laid out for a SIMD watertight test; traced one ray at a time,
//! as streams of rays, or as packets, on AVX2+FMA kernels where the CPU
//! has them (detected at run time) and portable ones otherwise.
//!
//! The tree is built by obvhs (PLOC, reinsertion) and collapsed to eight
//! wide by an SAH-optimal dynamic program. One job per file:
//!
//! | file | job |
//! | --- | --- |
//! | `node.rs` | the layout ([`Node8`](node::Node8), [`Tri4`](node::Tri4), leaf references) and the build |
//! | `collapse.rs` | the binary tree to the 8-wide one |
//! | `median.rs` | the depth-bounded fallback for subtrees the collapse would make deeper than the stack |
//! | `prep.rs` | a ray's preparation for the tests ([`Prep`]) and the error bounds |
//! | `lanes.rs` | the lane operations the tests are written in, and portable lanes |
//! | `kernels.rs` | the box and triangle tests of one ray, over the lanes |
//! | `watertight.rs` | the one watertight triangle test |
//! | `simd.rs` | AVX2 lanes, behind a witness of the CPU feature: the only `unsafe` here |
//! | `traverse.rs` | the single-ray closest-hit and any-hit traversals |
//! | `stream.rs` | many single-ray traversals interleaved |
//! | `packet.rs` | eight coherent rays traversed together (AVX2) |
//! | `batch.rs` | many rays over the threads: packets where coherent, streams otherwise |
//!
//! Promise: every entry point answers as [`Wide::closest`] and
//! [`Wide::occluded`] do for each ray on its own, bit for bit, whichever
//! traversal and kernels trace it.

mod batch;
mod collapse;
mod kernels;
mod lanes;
mod median;
mod node;
#[cfg(target_arch = "x86_64")]
mod packet;
mod prep;
// The AVX2 intrinsics, behind the witness that the CPU has them.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod simd;
mod stream;
mod traverse;
mod watertight;

#[cfg(test)]
mod tests;

pub(crate) use batch::{coherent, Hit32};
pub(crate) use node::BuildParams;
pub(crate) use node::{Node8, Tri4};
pub(crate) use prep::Prep;
pub use prep::Ray32;

use kernels::Job;
use lanes::Scalar;
#[cfg(target_arch = "x86_64")]
use simd::{Avx2, OnAvx2};
use stream::StreamJob;
#[cfg(test)]
pub(crate) use traverse::STACK;
use traverse::{Closest, ClosestJob, Occluded, OccludedJob};

/// Rays traced together by the packet traversal ([`Wide::closest_packet`]).
pub(crate) const PACKET: usize = 8;

/// The wide BVH over triangles.
#[derive(Clone, Debug, Default)]
pub(crate) struct Wide {
    /// Inner nodes; the root is `nodes[0]`.
    nodes: Vec<Node8>,
    /// Triangle blocks in leaf order.
    blocks: Vec<Tri4>,
    /// The largest coordinate magnitude of any box (for the packet
    /// traversal's rounding bound).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    reach: f32,
    /// Subtrees the build emitted by the median fallback (`median.rs`),
    /// because the SAH collapse made them deeper than the stack.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) repaired: u32,
}

/// The kernels this CPU runs.
#[derive(Clone, Copy)]
enum Cpu {
    /// AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    Avx2(Avx2),
    /// Anything else.
    Portable,
}

impl Cpu {
    /// The fastest kernels this CPU has (std caches the detection).
    #[inline]
    fn detect() -> Cpu {
        #[cfg(target_arch = "x86_64")]
        if let Some(cpu) = Avx2::detect() {
            return Cpu::Avx2(cpu);
        }
        Cpu::Portable
    }

    /// Runs `job` on these kernels.
    #[inline]
    fn run<J: Job>(self, job: J) -> J::Out {
        match self {
            #[cfg(target_arch = "x86_64")]
            Cpu::Avx2(cpu) => cpu.run(OnAvx2(job)),
            Cpu::Portable => job.run(Scalar),
        }
    }
}

impl Wide {
    /// Closest hit: `(t, primitive id)` with `t` in (`tmin`, `tmax`), by
    /// the watertight f32 test.
    pub(crate) fn closest(&self, ray: &Ray32) -> Option<(f32, u32)> {
        self.closest_with::<false>(&Prep::new(ray), |_, t| Some(t))
    }

    /// True if any triangle lies along the ray within its range.
    pub(crate) fn occluded(&self, ray: &Ray32) -> bool {
        self.occluded_with::<false>(&Prep::new(ray), |_, _| true)
    }

    /// Closest-hit traversal where `accept(id, t)` decides each candidate
    /// nearer than the current closest: `Some(t')` takes it (and makes `t'`
    /// the new limit), `None` rejects it. With `CONSERVATIVE`, candidates
    /// include every triangle within the error bound `p.delta`.
    pub(crate) fn closest_with<const CONSERVATIVE: bool>(
        &self,
        p: &Prep,
        accept: impl FnMut(u32, f32) -> Option<f32>,
    ) -> Option<(f32, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let job = ClosestJob::<_, CONSERVATIVE> { w: self, p, accept };
        Cpu::detect().run(job)
    }

    /// Any-hit traversal: true at the first candidate `accept(id, t)` takes.
    pub(crate) fn occluded_with<const CONSERVATIVE: bool>(
        &self,
        p: &Prep,
        accept: impl FnMut(u32, f32) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let job = OccludedJob::<_, CONSERVATIVE> { w: self, p, accept };
        Cpu::detect().run(job)
    }

    /// Closest hits of `rays`, several traversals interleaved (one thread).
    pub(crate) fn closest_stream(&self, rays: &[Ray32], out: &mut [Hit32]) {
        assert_eq!(rays.len(), out.len(), "one result per ray");
        if self.nodes.is_empty() || rays.is_empty() {
            out.fill(Hit32::MISS);
            return;
        }
        Cpu::detect().run(StreamJob::<Closest> { w: self, rays, out })
    }

    /// Any hits of `rays`, several traversals interleaved (one thread).
    pub(crate) fn occluded_stream(&self, rays: &[Ray32], out: &mut [bool]) {
        assert_eq!(rays.len(), out.len(), "one result per ray");
        if self.nodes.is_empty() || rays.is_empty() {
            out.fill(false);
            return;
        }
        Cpu::detect().run(StreamJob::<Occluded> { w: self, rays, out })
    }

    /// Closest hits of up to [`PACKET`] rays traced together: fastest for
    /// rays that go the same way (the packet traversal of
    /// `wide/packet.rs`); any rays are answered as [`Wide::closest`] would.
    pub(crate) fn closest_packet(&self, rays: &[Ray32], out: &mut [Hit32]) {
        assert!(
            rays.len() <= PACKET && rays.len() == out.len(),
            "one result per ray"
        );
        let mut hits = [None; PACKET];
        self.closest_packet_with::<false>(rays, None, |_, _, t| Some(t), &mut hits);
        for (o, h) in out.iter_mut().zip(hits) {
            *o = h.map_or(Hit32::MISS, |(t, id)| Hit32 { t, id });
        }
    }

    /// Any hits of up to [`PACKET`] rays traced together (see
    /// [`Wide::closest_packet`]).
    pub(crate) fn occluded_packet(&self, rays: &[Ray32], out: &mut [bool]) {
        assert!(
            rays.len() <= PACKET && rays.len() == out.len(),
            "one result per ray"
        );
        let mask = self.occluded_packet_with::<false>(rays, None, |_, _, _| true);
        for (l, o) in out.iter_mut().enumerate() {
            *o = mask & (1 << l) != 0;
        }
    }

    /// [`Wide::closest_with`] for `rays` (at most [`PACKET`]; with
    /// `reach`, prepared with [`Prep::with_error`]), traced as a packet
    /// where the CPU and the rays allow: `accept(lane, id, t)` decides lane
    /// `lane`'s candidates; lane `l`'s answer goes to `out[l]`. A lone ray
    /// is traced on its own (as a packet it would be at once).
    pub(crate) fn closest_packet_with<const CONSERVATIVE: bool>(
        &self,
        rays: &[Ray32],
        reach: Option<f32>,
        mut accept: impl FnMut(usize, u32, f32) -> Option<f32>,
        out: &mut [Option<(f32, u32)>],
    ) {
        if self.nodes.is_empty() {
            out.fill(None);
            return;
        }
        #[cfg(target_arch = "x86_64")]
        {
            let job = packet::PacketClosestJob::<_, CONSERVATIVE>(self, rays, reach, &mut accept);
            if let Some(h) = packet(rays, job) {
                for (l, o) in out.iter_mut().take(rays.len()).enumerate() {
                    *o = self.found(h.t[l], h.best[l]);
                }
                return;
            }
        }
        for (l, (r, o)) in rays.iter().zip(out.iter_mut()).enumerate() {
            let p = Prep::of(r, reach);
            *o = self.closest_with::<CONSERVATIVE>(&p, |id, t| accept(l, id, t));
        }
    }

    /// [`Wide::occluded_with`] for `rays`, as a packet where possible (see
    /// [`Wide::closest_packet_with`]): bit `l` of the answer is lane `l`'s.
    pub(crate) fn occluded_packet_with<const CONSERVATIVE: bool>(
        &self,
        rays: &[Ray32],
        reach: Option<f32>,
        mut accept: impl FnMut(usize, u32, f32) -> bool,
    ) -> u32 {
        if self.nodes.is_empty() {
            return 0;
        }
        #[cfg(target_arch = "x86_64")]
        {
            let job = packet::PacketOccludedJob::<_, CONSERVATIVE>(self, rays, reach, &mut accept);
            if let Some(mask) = packet(rays, job) {
                return mask;
            }
        }
        lane_mask(rays.len(), |l| {
            let p = Prep::of(&rays[l], reach);
            self.occluded_with::<CONSERVATIVE>(&p, |id, t| accept(l, id, t))
        })
    }

    /// [`Wide::closest`] by the portable kernels, whatever the CPU.
    #[cfg(test)]
    pub(crate) fn closest_scalar(&self, ray: &Ray32) -> Option<(f32, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let p = Prep::new(ray);
        ClosestJob::<_, false> {
            w: self,
            p: &p,
            accept: |_, t| Some(t),
        }
        .run(Scalar)
    }

    /// [`Wide::occluded`] by the portable kernels, whatever the CPU.
    #[cfg(test)]
    pub(crate) fn occluded_scalar(&self, ray: &Ray32) -> bool {
        let p = Prep::new(ray);
        !self.nodes.is_empty()
            && OccludedJob::<_, false> {
                w: self,
                p: &p,
                accept: |_, _| true,
            }
            .run(Scalar)
    }
}

/// Runs `job`, the packet traversal of `rays`, where the CPU has it and
/// the rays are more than one (a lone ray would leave the packet at once
/// for the single-ray traversal); `None` if not, or if the rays make no
/// packet.
#[cfg(target_arch = "x86_64")]
#[inline]
fn packet<T>(rays: &[Ray32], job: impl simd::Avx2Job<Out = Option<T>>) -> Option<T> {
    match (Cpu::detect(), rays.len()) {
        (Cpu::Avx2(cpu), 2..) => cpu.run(job),
        _ => None,
    }
}

/// The mask of the lanes `0..n` for which `f` is true (bit `l` for lane `l`).
#[inline]
pub(crate) fn lane_mask(n: usize, mut f: impl FnMut(usize) -> bool) -> u32 {
    (0..n).fold(0, |m, l| if f(l) { m | 1 << l } else { m })
}
