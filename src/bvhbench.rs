//! The BVH traversal benchmark (docs/bvh-bench.md): three fixed ray
//! workloads (primary, shadow, incoherent) over an OBJ mesh, run by every
//! backend — the renderer's own accelerator, obvhs' BVHs, the `bvh` crate
//! and (with the `embree` feature) Embree 3 — with their hit counts judged
//! against those of phongref's exact backend, `accel-f64`.
//!
//! Everything is single precision, as the workload definition says. Every
//! backend sees the same rays in the same order, split into the same chunks
//! over the same threads, so only the traversal differs.

use std::num::NonZeroUsize;
use std::time::Instant;

use rayon::prelude::*;

use crate::accel::Ray32;
use crate::error::{Error, Result};

// A C library's FFI.
#[cfg(feature = "embree")]
#[allow(unsafe_code)]
mod embree;
mod mesh;
mod peers;
mod workload;

pub use mesh::{icosphere, noisy_grid, Mesh};
// For the accelerator's unit tests, which build on the benchmark's meshes.
#[cfg(test)]
pub(crate) use peers::geometry;
pub use workload::{
    incoherent_ray, incoherent_rays, primary_ray, primary_rays, shadow_rays, tile_pixel, Frame,
    Lcg, Workloads, INCOHERENT_RAYS, RESOLUTION, TILE,
};

/// A traversal engine under test.
pub trait Backend: Send + Sync {
    /// Closest hit of each ray: its distance, or infinity on a miss.
    fn closest(&self, rays: &[Ray32], t: &mut [f32]);
    /// Any hit: whether anything lies along each ray within its range.
    fn occluded(&self, rays: &[Ray32], hit: &mut [bool]);
    /// A whole workload on the current rayon pool: by default in chunks
    /// of [`CHUNK`] rays, in order. A backend may trace them in any order
    /// it likes; that is part of what is measured.
    fn closest_all(&self, rays: &[Ray32], t: &mut [f32]) {
        rays.par_chunks(CHUNK)
            .zip(t.par_chunks_mut(CHUNK))
            .for_each(|(r, t)| self.closest(r, t));
    }
    /// [`Backend::closest_all`] for any hits.
    fn occluded_all(&self, rays: &[Ray32], hit: &mut [bool]) {
        rays.par_chunks(CHUNK)
            .zip(hit.par_chunks_mut(CHUNK))
            .for_each(|(r, h)| self.occluded(r, h));
    }
}

/// Backend names, in the order `all` runs them.
pub const BACKENDS: &[&str] = &[
    "cwbvh",
    "accel-f64",
    "obvhs-cwbvh",
    "bvh2",
    "bvh-crate",
    #[cfg(feature = "embree")]
    "embree",
];

/// Builds backend `name` over `mesh` on the current rayon pool (`threads`
/// is its size, for libraries with their own pools).
pub fn build(name: &str, mesh: &Mesh, threads: usize) -> Result<Box<dyn Backend>> {
    let _ = threads;
    let reach = Frame::of(mesh).reach();
    Ok(match name {
        "cwbvh" => Box::new(peers::WideBvh::build(mesh)),
        "accel-f64" => Box::new(peers::Renderer::build(mesh, reach)),
        "obvhs-cwbvh" => Box::new(peers::ObvhsCw::build(mesh)),
        "bvh2" => Box::new(peers::ObvhsBvh2::build(mesh)),
        "bvh-crate" => Box::new(peers::BvhCrate::build(mesh)),
        #[cfg(feature = "embree")]
        "embree" => Box::new(embree::Embree::build(mesh, threads)?),
        #[cfg(not(feature = "embree"))]
        "embree" => {
            return Err(Error::Usage(
                "the embree backend needs a build with `--features embree`".into(),
            ))
        }
        other => {
            return Err(Error::Usage(format!(
                "unknown backend `{other}` (known: {}, all)",
                BACKENDS.join(", ")
            )))
        }
    })
}

/// Figures of one backend at one thread count.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// Backend name.
    pub backend: String,
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Threads the rays were traced on.
    pub threads: usize,
    /// Seconds to build the BVH (on all the benchmark's threads).
    pub build_s: f64,
    /// Primary rays, Mrays/s.
    pub primary_mrays: f64,
    /// Shadow rays, Mrays/s.
    pub shadow_mrays: f64,
    /// Incoherent rays, Mrays/s.
    pub incoherent_mrays: f64,
    /// Primary rays that hit.
    pub primary_hits: u64,
    /// Shadow rays that found an occluder.
    pub shadow_occluded: u64,
    /// Incoherent rays that hit.
    pub incoherent_hits: u64,
    /// Whether the hit counts agree with [`REFERENCE`]'s within
    /// [`TOLERANCE`].
    pub agrees: bool,
    /// Why not, when they do not agree: each count that differs too much,
    /// against the reference's.
    pub disagreement: Option<String>,
}

/// Rays per work item: large enough to make scheduling free, small enough
/// to balance two threads.
pub const CHUNK: usize = 4096;

/// Traces `rays` for closest hits on the current pool; returns distances
/// and seconds.
fn time_closest(b: &dyn Backend, rays: &[Ray32]) -> (Vec<f32>, f64) {
    let mut t = vec![f32::INFINITY; rays.len()];
    let start = Instant::now();
    b.closest_all(rays, &mut t);
    (t, start.elapsed().as_secs_f64())
}

fn time_occluded(b: &dyn Backend, rays: &[Ray32]) -> (Vec<bool>, f64) {
    let mut hit = vec![false; rays.len()];
    let start = Instant::now();
    b.occluded_all(rays, &mut hit);
    (hit, start.elapsed().as_secs_f64())
}

/// One run of the three workloads on `backend` on the current pool:
/// seconds and hit counts per workload.
fn sample(backend: &dyn Backend, w: &Workloads) -> ([f64; 3], [u64; 3]) {
    let hits = |t: &[f32]| t.iter().filter(|t| t.is_finite()).count() as u64;
    let (t, p) = time_closest(backend, &w.primary);
    let primary = hits(&t);
    let (occluded, s) = time_occluded(backend, &w.shadow);
    let shadow = occluded.iter().filter(|&&h| h).count() as u64;
    let (t, i) = time_closest(backend, &w.incoherent);
    ([p, s, i], [primary, shadow, hits(&t)])
}

/// The median throughputs of several [`sample`]s.
fn summarize(w: &Workloads, samples: &[([f64; 3], [u64; 3])]) -> Measured {
    let median_of = |k: usize| {
        let mut seconds: Vec<f64> = samples.iter().map(|s| s.0[k]).collect();
        crate::timing::median(&mut seconds)
    };
    let mrays = |n: usize, s: f64| n as f64 / s / 1e6;
    Measured {
        primary_mrays: mrays(w.primary.len(), median_of(0)),
        shadow_mrays: mrays(w.shadow.len(), median_of(1)),
        incoherent_mrays: mrays(w.incoherent.len(), median_of(2)),
        counts: samples.last().map_or([0; 3], |s| s.1),
    }
}

/// Throughputs (Mrays/s) and hit counts of one measurement.
#[derive(Clone, Copy, Debug)]
pub struct Measured {
    /// Primary Mrays/s.
    pub primary_mrays: f64,
    /// Shadow Mrays/s.
    pub shadow_mrays: f64,
    /// Incoherent Mrays/s.
    pub incoherent_mrays: f64,
    /// Primary hits, shadow rays occluded, incoherent hits.
    pub counts: [u64; 3],
}

/// Relative tolerances of the hit counts: primary, shadow, incoherent.
pub const TOLERANCE: [f64; 3] = [1e-4, 1e-3, 1e-3];

/// The backend every other is judged against: phongref's exact one, whose
/// answers are those of an all-f64 traversal.
pub const REFERENCE: &str = "accel-f64";

/// phongref's own backends: a disagreement among them is a bug in phongref
/// and fails the run; a peer's is a finding about the peer, reported.
pub const OWN: &[&str] = &["cwbvh", "accel-f64"];

/// The names of the three counts, for reasons.
const COUNT_NAMES: [&str; 3] = ["primary hits", "shadow rays occluded", "incoherent hits"];

/// The largest relative difference of each count from the reference's,
/// and whether all are within [`TOLERANCE`].
pub fn agreement(counts: [u64; 3], reference: [u64; 3]) -> ([f64; 3], bool) {
    let rel: [f64; 3] = std::array::from_fn(|k| {
        counts[k].abs_diff(reference[k]) as f64 / reference[k].max(1) as f64
    });
    (rel, (0..3).all(|k| rel[k] <= TOLERANCE[k]))
}

/// How one backend's counts compare with [`REFERENCE`]'s.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// The largest relative difference of the three counts.
    pub rel: f64,
    /// Whether every count is within [`TOLERANCE`].
    pub agrees: bool,
    /// When not: each count beyond its tolerance, with the reference's.
    pub disagreement: Option<String>,
}

/// Judges `counts` against the reference's `reference`.
pub fn judge(counts: [u64; 3], reference: [u64; 3]) -> Verdict {
    let (rel, agrees) = agreement(counts, reference);
    let reasons: Vec<String> = (0..3)
        .filter(|&k| rel[k] > TOLERANCE[k])
        .map(|k| {
            format!(
                "{} {} against {REFERENCE}'s {} ({:.1e} relative, tolerance {:.0e})",
                COUNT_NAMES[k], counts[k], reference[k], rel[k], TOLERANCE[k]
            )
        })
        .collect();
    Verdict {
        rel: rel.into_iter().fold(0.0, f64::max),
        agrees,
        disagreement: (!agrees).then(|| reasons.join("; ")),
    }
}

/// The reference's hit counts on `w`, traced once, untimed, on the current
/// pool (for runs that do not measure [`REFERENCE`] itself).
fn reference_counts(mesh: &Mesh, w: &Workloads) -> Result<[u64; 3]> {
    Ok(sample(build(REFERENCE, mesh, 1)?.as_ref(), w).1)
}

/// Runs on a new pool of `threads` workers.
fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Result<T> {
    Ok(pool(threads)?.install(f))
}

/// A pool of exactly `threads` workers (at least one).
fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    crate::threads::pool(Some(
        NonZeroUsize::new(threads).unwrap_or(NonZeroUsize::MIN),
    ))
}

/// Builds `name` on `threads` threads, returning it with the build seconds.
fn timed_build(name: &str, mesh: &Mesh, threads: usize) -> Result<(Box<dyn Backend>, f64)> {
    on_threads(threads, || {
        let start = Instant::now();
        build(name, mesh, threads).map(|b| (b, start.elapsed().as_secs_f64()))
    })?
}

/// One backend's results: built once, measured on one thread and on all.
#[derive(Clone, Debug)]
pub struct Row {
    /// Backend name.
    pub backend: String,
    /// Triangles.
    pub triangles: usize,
    /// Build seconds (on `threads` threads).
    pub build_s: f64,
    /// Threads of the multi-threaded measurement.
    pub threads: usize,
    /// One-thread figures, when measured.
    pub single: Option<Measured>,
    /// Figures on `threads` threads.
    pub multi: Measured,
    /// Its counts against [`REFERENCE`]'s.
    pub verdict: Verdict,
}

impl Row {
    /// The JSON report of the `threads`-thread measurement.
    pub fn report(&self) -> Report {
        let m = &self.multi;
        Report {
            backend: self.backend.clone(),
            triangles: self.triangles,
            threads: self.threads,
            build_s: self.build_s,
            primary_mrays: m.primary_mrays,
            shadow_mrays: m.shadow_mrays,
            incoherent_mrays: m.incoherent_mrays,
            primary_hits: m.counts[0],
            shadow_occluded: m.counts[1],
            incoherent_hits: m.counts[2],
            agrees: self.verdict.agrees,
            disagreement: self.verdict.disagreement.clone(),
        }
    }
}

/// The backends `spec` names: a name, several separated by commas, or
/// `all`.
pub fn resolve(spec: &str) -> Result<Vec<String>> {
    if spec == "all" {
        return Ok(BACKENDS.iter().map(|s| s.to_string()).collect());
    }
    let mut names: Vec<String> = Vec::new();
    for name in spec.split(',').map(str::trim) {
        if name != "embree" && !BACKENDS.contains(&name) {
            return Err(Error::Usage(format!(
                "unknown backend `{name}` (known: {}, all)",
                BACKENDS.join(", ")
            )));
        }
        if !names.iter().any(|n| n == name) {
            names.push(name.to_string());
        }
    }
    Ok(names)
}

/// Builds each of `names` over `mesh`, then measures them: on one thread
/// too when `single`, and on `threads` threads. The repetitions take turns
/// between the backends, so that a change of load on the machine during
/// the run falls on all of them alike.
pub fn run(
    mesh: &Mesh,
    names: &[String],
    threads: usize,
    single: bool,
    reps: usize,
    mut progress: impl FnMut(&str),
) -> Result<Vec<Row>> {
    let (one, all) = (pool(1)?, pool(threads)?);
    let w = all.install(|| Workloads::new(mesh));
    let mut built = Vec::new();
    for name in names {
        progress(&format!("building {name}"));
        built.push(timed_build(name, mesh, threads)?);
    }
    let mut samples = vec![(vec![], vec![]); built.len()];
    for rep in 0..reps.max(1) {
        progress(&format!("repetition {} of {}", rep + 1, reps.max(1)));
        for ((b, _), (s1, sn)) in built.iter().zip(samples.iter_mut()) {
            if single {
                s1.push(one.install(|| sample(b.as_ref(), &w)));
            }
            sn.push(all.install(|| sample(b.as_ref(), &w)));
        }
    }
    let multi: Vec<Measured> = samples.iter().map(|(_, sn)| summarize(&w, sn)).collect();
    let reference = match names.iter().position(|n| n == REFERENCE) {
        Some(k) => multi[k].counts,
        None => all.install(|| reference_counts(mesh, &w))?,
    };
    Ok(names
        .iter()
        .zip(built.iter().zip(&samples).zip(multi))
        .map(|(name, (((_, build_s), (s1, _)), multi))| Row {
            backend: name.clone(),
            triangles: mesh.len(),
            build_s: *build_s,
            threads,
            single: single.then(|| summarize(&w, s1)),
            verdict: judge(multi.counts, reference),
            multi,
        })
        .collect())
}

/// Whether phongref's own backends ([`OWN`]) among `rows` agree with the
/// reference: the run's pass or fail. Peers' verdicts do not count.
pub fn own_backends_agree(rows: &[Row]) -> bool {
    rows.iter()
        .filter(|r| OWN.contains(&r.backend.as_str()))
        .all(|r| r.verdict.agrees)
}

/// The human-readable table, with throughput ratios to Embree when it ran.
pub fn table(rows: &[Row]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<12} {:>9} {:>8} {:>3} | {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8} | agree",
        "backend", "tris", "build s", "thr", "prim/1", "shad/1", "inco/1", "prim/N", "shad/N", "inco/N",
        "p hits", "s occl", "i hits"
    );
    let fmt = |m: Option<&Measured>| match m {
        Some(m) => format!(
            "{:>8.2} {:>8.2} {:>8.2}",
            m.primary_mrays, m.shadow_mrays, m.incoherent_mrays
        ),
        None => format!("{:>8} {:>8} {:>8}", "-", "-", "-"),
    };
    for r in rows {
        let c = r.multi.counts;
        let _ = writeln!(
            s,
            "{:<12} {:>9} {:>8.3} {:>3} | {} | {} | {:>8} {:>8} {:>8} | {} ({:.1e})",
            r.backend,
            r.triangles,
            r.build_s,
            r.threads,
            fmt(r.single.as_ref()),
            fmt(Some(&r.multi)),
            c[0],
            c[1],
            c[2],
            if r.verdict.agrees { "yes" } else { "NO" },
            r.verdict.rel
        );
    }
    for r in rows {
        if let Some(why) = &r.verdict.disagreement {
            let _ = writeln!(s, "{} disagrees with {REFERENCE}: {why}", r.backend);
        }
    }
    if let Some(e) = rows.iter().find(|r| r.backend == "embree") {
        let _ = writeln!(
            s,
            "\nthroughput / Embree's (primary, shadow, incoherent); build time / Embree's:"
        );
        for r in rows {
            let ratio = |a: Option<&Measured>, b: Option<&Measured>| match (a, b) {
                (Some(a), Some(b)) => format!(
                    "{:.2} {:.2} {:.2}",
                    a.primary_mrays / b.primary_mrays,
                    a.shadow_mrays / b.shadow_mrays,
                    a.incoherent_mrays / b.incoherent_mrays
                ),
                _ => "-".into(),
            };
            let _ = writeln!(
                s,
                "{:<12} 1 thread: {}   {} threads: {}   build: {:.2}",
                r.backend,
                ratio(r.single.as_ref(), e.single.as_ref()),
                r.threads,
                ratio(Some(&r.multi), Some(&e.multi)),
                r.build_s / e.build_s
            );
        }
    }
    for r in rows {
        if let Some(one) = &r.single {
            let _ = writeln!(
                s,
                "{:<12} scaling 1 -> {} threads: {:.2} {:.2} {:.2}",
                r.backend,
                r.threads,
                r.multi.primary_mrays / one.primary_mrays,
                r.multi.shadow_mrays / one.shadow_mrays,
                r.multi.incoherent_mrays / one.incoherent_mrays
            );
        }
    }
    s
}
