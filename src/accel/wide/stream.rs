//! The stream scheduler: many rays' single-ray traversals interleaved a
//! node visit at a time, each step prefetching the node it goes to next
//! and yielding to the others, so that [`STREAM`] cache misses are in
//! flight at once instead of one (the memory-level parallelism an
//! incoherent ray alone cannot offer).
//!
//! Promise: each ray's answer is the one its own traversal gives
//! ([`Closest`], [`Occluded`]); only the order of the work changes.

use super::batch::Hit32;
use super::kernels::{Job, Kernels};
use super::prep::{Prep, Ray32};
use super::traverse::{Closest, Occluded};
use super::Wide;

/// Rays traced at once by the stream traversal.
pub(crate) const STREAM: usize = 16;

/// One traversal of a stream: started, advanced a step at a time, and
/// read out when over.
pub(crate) trait StreamLane: Sized {
    /// The answer for one ray.
    type Answer;
    /// A traversal of ray `p` from the root.
    fn start(p: &Prep) -> Self;
    /// Starts over, for ray `p`.
    fn restart(&mut self, p: &Prep);
    /// One step; false when over.
    fn step<K: Kernels>(&mut self, k: K, w: &Wide) -> bool;
    /// The node or leaf the next step visits.
    fn next(&self) -> u32;
    /// The answer, once over.
    fn answer(&self, w: &Wide) -> Self::Answer;
}

impl StreamLane for Closest {
    type Answer = Hit32;
    fn start(p: &Prep) -> Self {
        Closest::new(p, 0)
    }
    fn restart(&mut self, p: &Prep) {
        self.reset(p)
    }
    #[inline(always)]
    fn step<K: Kernels>(&mut self, k: K, w: &Wide) -> bool {
        Closest::step::<K, false>(self, k, w, &mut |_, t| Some(t))
    }
    fn next(&self) -> u32 {
        Closest::next(self)
    }
    fn answer(&self, w: &Wide) -> Hit32 {
        self.result(w)
            .map_or(Hit32::MISS, |(t, id)| Hit32 { t, id })
    }
}

impl StreamLane for Occluded {
    type Answer = bool;
    fn start(p: &Prep) -> Self {
        Occluded::new(p, 0)
    }
    fn restart(&mut self, p: &Prep) {
        self.reset(p)
    }
    #[inline(always)]
    fn step<K: Kernels>(&mut self, k: K, w: &Wide) -> bool {
        Occluded::step::<K, false>(self, k, w, &mut |_, _| true)
    }
    fn next(&self) -> u32 {
        Occluded::next(self)
    }
    fn answer(&self, _: &Wide) -> bool {
        self.hit()
    }
}

/// The answers of `rays` (one or more) into `out`, [`STREAM`] traversals
/// of kind `L` interleaved, as a [`Job`].
pub(crate) struct StreamJob<'a, L: StreamLane> {
    pub w: &'a Wide,
    pub rays: &'a [Ray32],
    pub out: &'a mut [L::Answer],
}

impl<L: StreamLane> Job for StreamJob<'_, L> {
    type Out = ();
    #[inline(always)]
    fn run<K: Kernels>(self, k: K) {
        let (w, rays) = (self.w, self.rays);
        let n = rays.len().min(STREAM);
        let mut lanes: [(usize, L); STREAM] =
            std::array::from_fn(|l| (l, L::start(&Prep::new(&rays[l.min(rays.len() - 1)]))));
        let mut next = n;
        let mut active = n;
        while active > 0 {
            for (i, s) in lanes[..n].iter_mut() {
                if *i == usize::MAX {
                    continue;
                }
                if s.step(k, w) {
                    k.prefetch(w, s.next());
                    continue;
                }
                self.out[*i] = s.answer(w);
                if next < rays.len() {
                    *i = next;
                    s.restart(&Prep::new(&rays[next]));
                    next += 1;
                } else {
                    *i = usize::MAX;
                    active -= 1;
                }
            }
        }
    }
}
