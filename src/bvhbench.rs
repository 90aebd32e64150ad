//! The BVH traversal benchmark of `docs/bvh-bench.md`: three fixed ray
//! workloads (primary, shadow, incoherent) over an OBJ mesh, run by every
//! backend — the renderer's own accelerator, obvhs' BVHs, the `bvh` crate
//! and (with the `embree` feature) Embree 3 — with their hit counts checked
//! against each other.
//!
//! Everything is single precision, as the workload definition says. Every
//! backend sees the same rays in the same order, split into the same chunks
//! over the same threads, so only the traversal differs.

use std::path::Path;
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use crate::accel::Ray32;
use crate::error::{Error, Result};

#[cfg(feature = "embree")]
mod embree;
mod peers;

pub use peers::geometry;

/// A triangle mesh in single precision, as the benchmark traces it.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Three vertex indices per triangle.
    pub indices: Vec<[u32; 3]>,
}

impl Mesh {
    /// Loads an OBJ, fan-triangulating its polygons (all objects merged).
    pub fn load_obj(path: &Path) -> Result<Mesh> {
        if !path.exists() {
            return Err(Error::in_file(path, "no such mesh file"));
        }
        if !path.is_file() {
            return Err(Error::in_file(path, "not a regular file"));
        }
        let options = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ignore_points: true,
            ignore_lines: true,
        };
        let (models, _materials) = tobj::load_obj(path, &options)
            .map_err(|e| Error::in_file(path, format!("cannot read OBJ: {e}")))?;
        let mut mesh = Mesh::default();
        for model in models {
            let m = model.mesh;
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(
                m.positions
                    .chunks_exact(3)
                    .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32]),
            );
            mesh.indices.extend(
                m.indices
                    .chunks_exact(3)
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
        }
        if mesh.indices.is_empty() {
            return Err(Error::in_file(path, "the OBJ has no faces"));
        }
        Ok(mesh)
    }

    /// Builds a mesh from a renderer triangle mesh (rounded to f32).
    pub fn from_trimesh(m: &crate::scene::TriMesh) -> Mesh {
        Mesh {
            positions: m.positions.iter().map(|p| p.as_vec3().to_array()).collect(),
            indices: m.indices.clone(),
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// True if there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// The three corners of triangle `i`.
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        self.indices[i].map(|k| Vec3::from(self.positions[k as usize]))
    }

    /// The bounding box of the referenced vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.indices
            .iter()
            .flatten()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &k| {
                let p = Vec3::from(self.positions[k as usize]);
                (lo.min(p), hi.max(p))
            })
    }
}

/// The scene frame the workloads are defined in: box, centre, radius.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Box minimum.
    pub bmin: Vec3,
    /// Box maximum.
    pub bmax: Vec3,
    /// Centre, `(bmin + bmax) / 2`.
    pub c: Vec3,
    /// Radius, `|bmax - bmin| / 2`.
    pub r: f32,
}

impl Frame {
    /// The frame of `mesh`.
    pub fn of(mesh: &Mesh) -> Frame {
        let (bmin, bmax) = mesh.bounds();
        Frame {
            bmin,
            bmax,
            c: (bmin + bmax) / 2.0,
            r: (bmax - bmin).length() / 2.0,
        }
    }

    /// The camera position.
    pub fn eye(&self) -> Vec3 {
        self.c + self.r * Vec3::new(0.0, 0.3, 2.5)
    }

    /// The point light of the shadow workload.
    pub fn light(&self) -> Vec3 {
        self.c + self.r * Vec3::new(1.5, 2.5, 1.5)
    }

    /// The largest coordinate magnitude of any ray origin or vertex.
    pub fn reach(&self) -> f32 {
        [self.bmin, self.bmax, self.eye(), self.light()]
            .iter()
            .fold(0.0, |m, p| m.max(p.abs().max_element()))
    }
}

/// Image size of the primary workload (square).
pub const RESOLUTION: u32 = 1024;

/// Rays in the incoherent workload.
pub const INCOHERENT_RAYS: usize = 1 << 20;

fn ray(o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Ray32 {
    Ray32 {
        origin: o.to_array(),
        dir: d.to_array(),
        tmin,
        tmax,
    }
}

/// The camera ray through the centre of pixel (`i`, `j`).
pub fn primary_ray(f: &Frame, i: u32, j: u32) -> Ray32 {
    let eye = f.eye();
    let forward = (f.c - eye).normalize();
    let right = forward.cross(Vec3::Y).normalize();
    let up = right.cross(forward);
    let n = RESOLUTION as f32;
    let x = 2.0 * (i as f32 + 0.5) / n - 1.0;
    let y = 1.0 - 2.0 * (j as f32 + 0.5) / n;
    let s = 22.5f32.to_radians().tan();
    let dir = (forward + x * s * right + y * s * up).normalize();
    ray(eye, dir, 0.0, f32::INFINITY)
}

/// Tile edge of the order the primary rays are traced in: all backends get
/// the rays tile by tile (8x8 pixels, tiles row-major), a common order that
/// no backend is told about.
pub const TILE: u32 = 8;

/// Pixel (`i`, `j`) of the `k`-th ray in tile order.
pub fn tile_pixel(k: u32) -> (u32, u32) {
    let per_tile = TILE * TILE;
    let tiles_x = RESOLUTION / TILE;
    let (t, w) = (k / per_tile, k % per_tile);
    (
        (t % tiles_x) * TILE + w % TILE,
        (t / tiles_x) * TILE + w / TILE,
    )
}

/// The 1,048,576 primary rays, in tile order ([`tile_pixel`]).
pub fn primary_rays(f: &Frame) -> Vec<Ray32> {
    (0..RESOLUTION * RESOLUTION)
        .map(|k| {
            let (i, j) = tile_pixel(k);
            primary_ray(f, i, j)
        })
        .collect()
}

/// The shadow rays: one from each primary hit (`t[k]` finite) toward the
/// light, in the order of the primary rays.
pub fn shadow_rays(f: &Frame, primary: &[Ray32], t: &[f32]) -> Vec<Ray32> {
    let light = f.light();
    primary
        .iter()
        .zip(t)
        .filter(|(_, t)| t.is_finite())
        .map(|(p, &t)| {
            let o = Vec3::from(p.origin) + t * Vec3::from(p.dir);
            let to = light - o;
            let len = to.length();
            ray(o, to.normalize(), 1e-4 * f.r, len * (1.0 - 1e-4))
        })
        .collect()
}

/// The linear congruential generator of the incoherent workload.
pub struct Lcg(pub u32);

impl Lcg {
    /// The generator of ray `i`.
    pub fn for_ray(i: u32) -> Lcg {
        Lcg(0x9E37_79B9 ^ i.wrapping_mul(2_654_435_761))
    }
    /// The next uniform in [0, 1): the top 24 bits of the new state.
    pub fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (self.0 >> 8) as f32 / (1u32 << 24) as f32
    }
}

/// Incoherent ray `i`: a uniform direction from a uniform point of the box.
pub fn incoherent_ray(f: &Frame, i: u32) -> Ray32 {
    let mut g = Lcg::for_ray(i);
    let z = 2.0 * g.next_f32() - 1.0;
    let phi = 2.0 * std::f32::consts::PI * g.next_f32();
    let size = f.bmax - f.bmin;
    let ox = f.bmin.x + size.x * g.next_f32();
    let oy = f.bmin.y + size.y * g.next_f32();
    let oz = f.bmin.z + size.z * g.next_f32();
    let s = (1.0 - z * z).sqrt();
    let dir = Vec3::new(s * phi.cos(), s * phi.sin(), z);
    ray(Vec3::new(ox, oy, oz), dir, 0.0, f32::INFINITY)
}

/// The 1,048,576 incoherent rays.
pub fn incoherent_rays(f: &Frame) -> Vec<Ray32> {
    (0..INCOHERENT_RAYS as u32)
        .map(|i| incoherent_ray(f, i))
        .collect()
}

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

/// What each backend is, in one line (docs/bvh-bench.md says more).
pub fn describe(name: &str) -> &'static str {
    match name {
        "cwbvh" => "the renderer's wide BVH (crate::accel::Wide) in f32: packets and streams",
        "accel-f64" => "the renderer's Accel queries: conservative f32 packets/rays, f64 decisions",
        "obvhs-cwbvh" => "plain obvhs CWBVH, its own triangle test, index indirection",
        "bvh2" => "obvhs BVH2 (PLOC, reinsertion, collapse), its own triangle test",
        "bvh-crate" => "the bvh crate (SAH binned BVH2, nearest-first iterator)",
        "embree" => "Embree 3, RTC_BUILD_QUALITY_HIGH, rtcIntersect1/rtcOccluded1",
        _ => "unknown",
    }
}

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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The rays of the three workloads for one mesh.
pub struct Workloads {
    /// The frame they are defined in.
    pub frame: Frame,
    /// Primary rays.
    pub primary: Vec<Ray32>,
    /// Shadow rays, the same for every backend: from the exact primary
    /// hits (the f64 closest hit of each f32 primary ray, its `t` rounded
    /// to f32), so that no backend's rounding moves another's origins.
    pub shadow: Vec<Ray32>,
    /// Incoherent rays.
    pub incoherent: Vec<Ray32>,
}

impl Workloads {
    /// The workloads of `mesh` (the exact primary hits are traced on the
    /// current rayon pool).
    pub fn new(mesh: &Mesh) -> Workloads {
        let frame = Frame::of(mesh);
        let primary = primary_rays(&frame);
        let exact = peers::Renderer::build(mesh, frame.reach());
        let (t, _) = time_closest(&exact, &primary);
        Workloads {
            shadow: shadow_rays(&frame, &primary, &t),
            frame,
            primary,
            incoherent: incoherent_rays(&frame),
        }
    }
}

/// One run of the three workloads on `backend` on the current pool:
/// seconds and hit counts per workload.
pub fn sample(backend: &dyn Backend, w: &Workloads) -> ([f64; 3], [u64; 3]) {
    let hits = |t: &[f32]| t.iter().filter(|t| t.is_finite()).count() as u64;
    let (t, p) = time_closest(backend, &w.primary);
    let primary = hits(&t);
    let (occluded, s) = time_occluded(backend, &w.shadow);
    let shadow = occluded.iter().filter(|&&h| h).count() as u64;
    let (t, i) = time_closest(backend, &w.incoherent);
    ([p, s, i], [primary, shadow, hits(&t)])
}

/// The median throughputs of several [`sample`]s.
pub fn summarize(w: &Workloads, samples: &[([f64; 3], [u64; 3])]) -> Measured {
    let median_of = |k: usize| median(samples.iter().map(|s| s.0[k]).collect());
    let mrays = |n: usize, s: f64| n as f64 / s / 1e6;
    Measured {
        primary_mrays: mrays(w.primary.len(), median_of(0)),
        shadow_mrays: mrays(w.shadow.len(), median_of(1)),
        incoherent_mrays: mrays(w.incoherent.len(), median_of(2)),
        counts: samples.last().map_or([0; 3], |s| s.1),
    }
}

/// Runs the three workloads on `backend`, `reps` times each on the current
/// pool, and reports the median throughputs.
pub fn measure(backend: &dyn Backend, w: &Workloads, reps: usize) -> Measured {
    let samples: Vec<_> = (0..reps.max(1)).map(|_| sample(backend, w)).collect();
    summarize(w, &samples)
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

/// The largest relative difference of each count from the reference's,
/// and whether all are within [`TOLERANCE`].
pub fn agreement(counts: [u64; 3], reference: [u64; 3]) -> ([f64; 3], bool) {
    let rel: [f64; 3] = std::array::from_fn(|k| {
        counts[k].abs_diff(reference[k]) as f64 / reference[k].max(1) as f64
    });
    (rel, (0..3).all(|k| rel[k] <= TOLERANCE[k]))
}

/// Runs on a new pool of `threads` workers.
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Usage(format!("cannot start threads: {e}")))?;
    Ok(pool.install(f))
}

/// Builds `name` on `threads` threads, returning it with the build seconds.
pub fn timed_build(name: &str, mesh: &Mesh, threads: usize) -> Result<(Box<dyn Backend>, f64)> {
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
    let pool = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Error::Usage(format!("cannot start threads: {e}")))
    };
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
    Ok(names
        .iter()
        .zip(built.iter().zip(&samples))
        .map(|(name, ((_, build_s), (s1, sn)))| Row {
            backend: name.clone(),
            triangles: mesh.len(),
            build_s: *build_s,
            threads,
            single: single.then(|| summarize(&w, s1)),
            multi: summarize(&w, sn),
        })
        .collect())
}

/// Whether each row's hit counts agree with the first row's, and the
/// largest relative difference.
pub fn check(rows: &[Row]) -> Vec<(f64, bool)> {
    let Some(first) = rows.first() else {
        return vec![];
    };
    rows.iter()
        .map(|r| {
            let (rel, ok) = agreement(r.multi.counts, first.multi.counts);
            (rel.into_iter().fold(0.0, f64::max), ok)
        })
        .collect()
}

/// The human-readable table, with throughput ratios to Embree when it ran.
pub fn table(rows: &[Row]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let agree = check(rows);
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
    for (r, (rel, ok)) in rows.iter().zip(&agree) {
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
            if *ok { "yes" } else { "NO" },
            rel
        );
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

/// A closed unit icosphere of `20 * 4^levels` triangles (shared vertices):
/// the procedural mesh of the tests and benches.
pub fn icosphere(levels: u32) -> Mesh {
    let m = crate::scene::shapes::sphere(
        glam::DVec3::ZERO,
        1.0,
        crate::scene::Tessellation::Ico {
            subdivisions: levels,
        },
    );
    Mesh::from_trimesh(&m)
}

/// An `n` x `n` grid of quads (two triangles each) over [-1, 1]^2 in the
/// xz plane, heights jittered by a fixed LCG: a terrain-like open mesh.
pub fn noisy_grid(n: u32) -> Mesh {
    let mut g = Lcg(12345);
    let mut positions = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            let x = 2.0 * i as f32 / n as f32 - 1.0;
            let z = 2.0 * j as f32 / n as f32 - 1.0;
            let y = 0.2 * (3.0 * x).sin() * (2.0 * z).cos() + 0.02 * g.next_f32();
            positions.push([x, y, z]);
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut indices = Vec::with_capacity(2 * (n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            indices.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            indices.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    Mesh { positions, indices }
}
