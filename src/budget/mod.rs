//! Memory budgets: how many bytes a command will allocate, estimated from
//! the validated scene (or an image's header) before anything large is
//! allocated, against how many this process may have. Work that cannot
//! fit is refused with [`Error::Memory`] and the estimate, instead of an
//! allocation failure that aborts the process halfway.
//!
//! An [`Estimate`] is a list of [`Part`]s: buffers that are *kept* to the
//! end of the work, and *passing* ones (build scratch, the tiles of a
//! render, the copies a write makes) that come and go one stage at a time.
//! Its [`peak`](Estimate::peak) is every kept part plus the largest
//! passing one. Each part is a count (triangles, vertices, pixels) times a
//! per-item cost taken from the very structs the renderers allocate
//! (`size_of`), with the slack of vectors that grow by doubling where one
//! loop builds them; the only measured figure is the scratch of the obvhs
//! BVH builder, whose structs are its own ([`BVH_BUILD_SCRATCH`]).
//! `docs/benchmarks.md` ("Memory") compares estimates with the peak
//! resident memory of real runs, and `tests/resources.rs` asserts that
//! the estimate covers the peak without exceeding it by much.
//!
//! What the process may have is [`available`]'s: the least of the
//! system's available memory, the cgroup's room and `RLIMIT_AS`'s
//! (`available.rs`).

mod available;

pub use available::{available, peak_resident, Available, Limit};

use std::fmt::Write;
use std::mem::size_of;
use std::path::Path;

use crate::accel::wide::{Node8, Tri4};
use crate::error::{Error, Result};
use crate::geometry::Triangle;
use crate::raycast::RenderOptions;
use crate::scene::{Scene, Shape, Tessellation};

/// Bytes the BVH build allocates per triangle beyond the f32 triangles
/// and boxes phongref hands it and the finished tree: obvhs' PLOC and
/// reinsertion scratch, its binary tree, and the collapse's tables. Its
/// structs are obvhs' own, so this is measured, not derived: the peak
/// resident memory of `render --tessellate` less everything else came to
/// 213 B on uv spheres of 1 and 4 million triangles and 232 B on the
/// Stanford dragon (871,414 triangles) on 2026-12-16 (docs/benchmarks.md,
/// "Memory"); rounded up.
pub const BVH_BUILD_SCRATCH: u64 = 240;

/// The 8-wide BVH's bytes per triangle: a block of four triangles
/// ([`Tri4`]) per three triangles and an inner node ([`Node8`]) per 32
/// (measured: 0.285 to 0.297 blocks and 0.020 to 0.021 nodes per triangle
/// on uv spheres, the Stanford bunny and dragon, and the teapot).
fn wide_bvh_per_triangle() -> f64 {
    size_of::<Tri4>() as f64 / 3.0 + size_of::<Node8>() as f64 / 32.0
}

/// What the program occupies before any of the estimated buffers: its
/// code, its threads' stacks, the allocator's own, small buffers (the
/// peak resident memory of a 64 x 48 render is 9 MiB).
const PROGRAM: u64 = 24 << 20;

/// One buffer of an estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// What it is, in words (`"world triangles: 67076096 x 152 B"`).
    pub what: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Kept until the peak (else it passes: freed before the next stage).
    pub kept: bool,
}

/// What a command will allocate.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The work estimated (`"render"`, `"raster"`, `"report"`, `"compare"`).
    pub work: &'static str,
    /// Its buffers.
    pub parts: Vec<Part>,
}

/// `count` items of `size` bytes, saturating.
fn times(count: u64, size: usize) -> u64 {
    count.saturating_mul(size as u64)
}

/// `count` items of `per` bytes (a fractional per-item cost), rounded up.
fn times_f(count: u64, per: f64) -> u64 {
    (count as f64 * per).ceil().min(u64::MAX as f64) as u64
}

/// The capacity a vector reaches when grown from empty by pushes to `n`.
fn grown(n: u64) -> u64 {
    n.checked_next_power_of_two().unwrap_or(u64::MAX)
}

/// Bytes of a hashbrown `HashMap` made with room for `reserved` entries
/// and holding `entries` entries of `entry` bytes (and a control byte):
/// its table, and the old one too when it had to grow (both are alive
/// during the last resize).
fn hash_map(entries: u64, reserved: u64, entry: usize) -> u64 {
    let table = |n: u64| times(grown(n.saturating_mul(8) / 7 + 1), entry + 1);
    if entries <= reserved {
        table(reserved)
    } else {
        table(entries).saturating_add(table(entries) / 2)
    }
}

/// A byte count for people: `1.50 GiB`, `340.0 MiB`, `12 KiB`.
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    const KIB: f64 = 1024.0;
    if b >= KIB * KIB * KIB {
        format!("{:.2} GiB", b / (KIB * KIB * KIB))
    } else if b >= KIB * KIB {
        format!("{:.1} MiB", b / (KIB * KIB))
    } else {
        format!("{:.0} KiB", (b / KIB).ceil())
    }
}

/// The triangles and vertices one object becomes in the world geometry
/// (spheres only when tessellated), saturating.
fn object_size(shape: &Shape, tessellate: bool) -> (u64, u64) {
    match shape {
        Shape::Mesh(m) => (m.len() as u64, m.positions.len() as u64),
        Shape::Plane { .. } => (2, 4),
        Shape::Sphere { .. } if !tessellate => (0, 0),
        Shape::Sphere {
            tessellation: Tessellation::Uv { stacks, slices },
            ..
        } => {
            let (st, sl) = (u64::from(*stacks), u64::from(*slices));
            (2 * sl * (st - 1), 2 + (st - 1) * sl)
        }
        Shape::Sphere {
            tessellation: Tessellation::Ico { subdivisions },
            ..
        } => {
            let f = 1u64.checked_shl(2 * subdivisions).unwrap_or(u64::MAX);
            (f.saturating_mul(20), f.saturating_mul(10).saturating_add(2))
        }
    }
}

/// What building one object's triangles allocates on the way
/// (`scene::shapes` for generated shapes, then `Geometry::add_mesh`): the
/// shape's own mesh (vertex directions and triangles grown by pushes,
/// positions, normal indices, materials) and the transformed positions
/// and normals.
fn build_scratch(shape: &Shape, tris: u64, verts: u64) -> u64 {
    let v3 = size_of::<glam::DVec3>();
    let idx = size_of::<[u32; 3]>();
    let transformed = times(verts, 2 * v3);
    let generated = match shape {
        Shape::Sphere { .. } => {
            times(grown(verts), v3)
                + times(verts, v3)
                + times(grown(tris), idx)
                + times(tris, idx + size_of::<u32>())
        }
        _ => 0,
    };
    transformed.saturating_add(generated)
}

impl Estimate {
    fn new(work: &'static str) -> Estimate {
        Estimate {
            work,
            parts: Vec::new(),
        }
    }

    fn kept(&mut self, what: impl Into<String>, bytes: u64) {
        self.push(what.into(), bytes, true);
    }

    fn passing(&mut self, what: impl Into<String>, bytes: u64) {
        self.push(what.into(), bytes, false);
    }

    fn push(&mut self, what: String, bytes: u64, kept: bool) {
        if bytes > 0 {
            self.parts.push(Part { what, bytes, kept });
        }
    }

    /// Every kept part plus the largest passing one, saturating.
    pub fn peak(&self) -> u64 {
        let kept = self
            .parts
            .iter()
            .filter(|p| p.kept)
            .fold(0u64, |s, p| s.saturating_add(p.bytes));
        let passing = self.parts.iter().filter(|p| !p.kept).map(|p| p.bytes);
        kept.saturating_add(passing.max().unwrap_or(0))
    }

    /// The world triangles of `scene` and their build: the geometry both
    /// renderers draw from.
    fn geometry(&mut self, scene: &Scene, tessellate: bool) -> (u64, u64) {
        let (mut tris, mut verts, mut scratch) = (0u64, 0u64, 0u64);
        for o in &scene.objects {
            let (t, v) = object_size(&o.shape, tessellate);
            tris = tris.saturating_add(t);
            verts = verts.saturating_add(v);
            scratch = scratch.max(build_scratch(&o.shape, t, v));
        }
        let per = size_of::<Triangle>();
        self.kept(
            format!("{tris} world triangles x {per} B"),
            times(tris, per),
        );
        self.passing("building an object's triangles", scratch);
        (tris, verts)
    }

    /// Pixels of the image, saturating.
    fn pixels(scene: &Scene) -> u64 {
        u64::from(scene.camera.width) * u64::from(scene.camera.height)
    }

    /// The program itself, the film, and what writing it copies: the
    /// EXR's channels are copied out of the film, then the PNG's bytes are
    /// made whole before encoding (and encoded into at most as many).
    fn film(&mut self, pixels: u64, aov_channels: u64) {
        self.kept("the program itself", PROGRAM);
        let channel = size_of::<f32>() as u64;
        let film = (4 + aov_channels) * channel;
        self.kept(
            format!("the film: {pixels} pixels x {film} B"),
            pixels.saturating_mul(film),
        );
        self.passing("writing the EXR", pixels.saturating_mul(film));
        self.passing("writing the PNG", pixels.saturating_mul(6));
    }

    /// A ray-cast render of `scene` with `options` on `threads` threads:
    /// world triangles (spheres among them with `tessellate`), the BVH and
    /// its build, the tiles, the AOVs, the shadow rays traced ahead per
    /// light sample, the film and its writing.
    pub fn render(
        scene: &Scene,
        tessellate: bool,
        options: &RenderOptions,
        threads: usize,
    ) -> Estimate {
        let mut e = Estimate::new("render");
        let (tris, _) = e.geometry(scene, tessellate);
        e.bvh(tris);
        let pixels = Estimate::pixels(scene);
        let a = options.aovs;
        let channels = u64::from(a.depth) + 3 * u64::from(a.normal) + 2 * u64::from(a.prim);
        // Tiles: colour and coverage per pixel, then (with AOVs) what each
        // pixel's first sample saw, kept per tile and then for the image.
        let tile = size_of::<([f32; 3], f32)>() as u64;
        let sample = if a.any() {
            2 * size_of::<crate::aov::AovSample>() as u64
        } else {
            0
        };
        e.passing(
            format!("the tiles: {pixels} pixels x {} B", tile + sample),
            pixels.saturating_mul(tile + sample),
        );
        if a.prim {
            // Surface ids: a union-find over the primitives and a map of
            // the triangles' edges (a closed mesh has 1.5 per triangle).
            let edge = size_of::<([[u64; 3]; 2], u32)>();
            let map = hash_map(tris.saturating_mul(3) / 2, 0, edge);
            e.passing(
                "the surface ids' edge map",
                map.saturating_add(times(tris, 4)),
            );
        }
        e.film(pixels, channels);
        e.ahead(scene, tris, options, threads);
        e
    }

    /// The wide BVH over `tris` triangles (kept) and its build (passing):
    /// the f32 triangles and padded boxes handed to obvhs and everything
    /// else the build allocates ([`BVH_BUILD_SCRATCH`]).
    fn bvh(&mut self, tris: u64) {
        if tris == 0 {
            return;
        }
        let wide = times_f(tris, wide_bvh_per_triangle());
        self.kept(format!("the BVH of {tris} triangles"), wide);
        let inputs = size_of::<[glam::Vec3; 3]>() + size_of::<obvhs::aabb::Aabb>();
        let build = times(tris, inputs).saturating_add(tris.saturating_mul(BVH_BUILD_SCRATCH));
        self.passing("building the BVH", build);
    }

    /// Shadow rays traced ahead of shading: per thread, one visibility row
    /// of a packet per sample of each light, kept between pixels (and
    /// grown by pushes), when packets are traced at all.
    fn ahead(&mut self, scene: &Scene, tris: u64, options: &RenderOptions, threads: usize) {
        let shadows = scene.render.shadows && !options.no_shadows;
        if !shadows || options.single_rays || tris < crate::raycast::PACKET_TRIANGLES as u64 {
            return;
        }
        let rows: u64 = scene
            .lights
            .iter()
            .map(|l| match options.light_samples {
                Some(n) if l.is_area() => grown(u64::from(n)),
                _ if l.is_area() => grown(u64::from(l.samples)),
                _ => 1,
            })
            .fold(0, u64::saturating_add);
        let row = size_of::<[Option<bool>; crate::accel::wide::PACKET]>();
        self.kept(
            format!("shadow rays traced ahead: {rows} light samples x {row} B x {threads} threads"),
            times(rows, row).saturating_mul(threads as u64),
        );
    }

    /// The rasterizer's indexed mesh of `tris` world triangles (kept) and
    /// the map that merges their corners (passing); gives the distinct
    /// corners. Distinct corners: a smooth object's vertices (each shared
    /// by its triangles); every corner of a flat one (its face normal
    /// differs from its neighbours').
    fn indexed_mesh(&mut self, scene: &Scene, tris: u64) -> u64 {
        let corners: u64 = scene
            .objects
            .iter()
            .map(|o| {
                let (t, v) = object_size(&o.shape, true);
                match &o.shape {
                    Shape::Mesh(m) if o.smooth => {
                        (v.max(m.normals.len() as u64)).min(t.saturating_mul(3))
                    }
                    _ if o.smooth => v,
                    _ => t.saturating_mul(3),
                }
            })
            .fold(0, u64::saturating_add);
        let start = tris / 2 + 16;
        let key = size_of::<([u64; 8], u32)>();
        self.passing(
            format!("merging {corners} distinct corners"),
            hash_map(corners, start, key),
        );
        let vertex = size_of::<crate::raster::Vertex>() + size_of::<glam::DVec3>();
        let per_tri = size_of::<[u32; 3]>() + size_of::<u32>() + 1;
        let capacity = if corners > start {
            grown(corners)
        } else {
            start
        };
        self.kept(
            format!("the indexed mesh: {corners} vertices, {tris} triangles"),
            times(capacity, vertex).saturating_add(times(tris, per_tri)),
        );
        corners
    }

    /// `raster --backend wgpu` of `scene`: the CPU rasterizer's world
    /// triangles and indexed mesh (both freed once uploaded), the buffers
    /// uploaded (built in memory, copied by wgpu into a staging buffer and
    /// into the device's: three copies, as a software adapter such as
    /// lavapipe keeps its device memory in the process), the colour and
    /// depth targets, the read-back buffer and its copy, the film and its
    /// writing.
    #[cfg(feature = "gpu")]
    pub fn raster_gpu(scene: &Scene) -> Estimate {
        let mut e = Estimate::new("raster --backend wgpu");
        let (tris, _) = e.geometry(scene, true);
        let corners = e.indexed_mesh(scene, tris);
        e.gpu_frame(scene, tris, corners);
        e.film(Estimate::pixels(scene), 0);
        e
    }

    /// What a GPU frame of `tris` triangles and `corners` vertices holds:
    /// the scene's buffers three times over (see [`Estimate::raster_gpu`];
    /// the first copy grown by doubling)
    /// and, per pixel, the colour target (16 B), the depth target (4 B),
    /// the read-back buffer (16 B) and its copy (16 B).
    #[cfg(feature = "gpu")]
    fn gpu_frame(&mut self, scene: &Scene, tris: u64, corners: u64) {
        use crate::gpu::buffers::{FACE_SIZE, VERTEX_SIZE};
        // Vertices, faces and indices: byte vectors grown by pushes, then
        // wgpu's staging copy and the device's, of the exact sizes.
        let sizes = [
            times(corners, VERTEX_SIZE),
            times(tris, FACE_SIZE),
            times(tris, 3 * size_of::<u32>()),
        ];
        let built = sizes
            .iter()
            .map(|&b| grown(b))
            .fold(0u64, u64::saturating_add);
        let exact = sizes.iter().fold(0u64, |s, &b| s.saturating_add(b));
        self.kept(
            format!("the GPU's buffers: {corners} vertices, {tris} triangles, three copies"),
            built.saturating_add(exact.saturating_mul(2)),
        );
        let per_pixel = 16 + 4 + 16 + 16;
        let pixels = Estimate::pixels(scene);
        self.kept(
            format!("the GPU's targets: {pixels} pixels x {per_pixel} B"),
            pixels.saturating_mul(per_pixel),
        );
    }

    /// A rasterizer frame of `scene`: world triangles (spheres
    /// tessellated), the indexed mesh and its vertex map, the per-frame
    /// buffers (transformed vertices, the triangles binned by bands of
    /// rows, each thread's depth keys of one band), the area-light
    /// samples, the film and its writing.
    pub fn raster(scene: &Scene) -> Estimate {
        let mut e = Estimate::new("raster");
        let (tris, _) = e.geometry(scene, true);
        let corners = e.indexed_mesh(scene, tris);
        // A frame, once the mesh is built: the transformed vertices (and
        // Gouraud's vertex colours, two sides, with their flags), each
        // triangle's entry in the bin of a band of rows (one band at
        // least), and per thread the depth keys of one band, which it
        // rasterizes and shades in place: nothing per pixel of the image
        // but the film.
        let clip = size_of::<crate::raster::ClipVertex>() + size_of::<[f64; 3]>();
        let colours = 2 * size_of::<[f32; 3]>() + 2;
        let pixels = Estimate::pixels(scene);
        let threads = rayon::current_num_threads() as u64;
        let band = (crate::raster::BAND as u64).saturating_mul(u64::from(scene.camera.width));
        let keys = times(threads.saturating_mul(band), size_of::<u64>());
        let frame = times(corners, clip + colours)
            .saturating_add(times(tris, size_of::<u32>()))
            .saturating_add(keys);
        e.passing(
            format!(
                "a frame: {corners} vertices x {} B, {tris} triangles x 4 B, \
                 {threads} x {band} depth keys x 8 B",
                clip + colours,
            ),
            frame,
        );
        let samples: u64 = scene
            .lights
            .iter()
            .filter(|l| l.is_area())
            .map(|l| u64::from(l.samples))
            .fold(0, u64::saturating_add);
        e.kept(
            format!("{samples} area-light sample positions"),
            times(samples, size_of::<[f32; 2]>()),
        );
        e.film(pixels, 0);
        e
    }

    /// `phongref report` on `scene`: the larger of the analytic reference
    /// renders and the finest tessellation level (its scene, ray cast and
    /// rasterized), plus the images every stage keeps for comparison.
    pub fn report(scene: &Scene, config: &crate::report::Config) -> Estimate {
        let mut e = Estimate::new("report");
        let reference = RenderOptions {
            light_samples: Some(config.area_reference_samples),
            ..RenderOptions::default()
        };
        let threads = rayon::current_num_threads();
        let analytic = Estimate::render(scene, false, &reference, threads);
        let finest = config.levels.iter().copied().max().unwrap_or(2);
        let level = crate::report::sweep::tessellated(scene, finest, config.plane_grid(finest));
        let mut fine = Estimate::render(&level, true, &reference, threads);
        fine.parts.extend(Estimate::raster(&level).parts);
        let (tris, verts) = level
            .objects
            .iter()
            .map(|o| object_size(&o.shape, true))
            .fold((0u64, 0u64), |(t, v), (a, b)| (t + a, v + b));
        let mesh = times(tris, 2 * size_of::<[u32; 3]>() + 4)
            .saturating_add(times(verts, 2 * size_of::<glam::DVec3>()));
        fine.kept(format!("the level's scene: {tris} triangles"), mesh);
        fine.mesh_levels(scene, config);
        #[cfg(feature = "gpu")]
        if config.gpu {
            // The wgpu rows: the GPU rasterizer's own indexed mesh while it
            // uploads, its buffers and targets, beside the CPU's.
            let corners = fine.indexed_mesh(&level, tris);
            fine.gpu_frame(&level, tris, corners);
        }
        let larger = if fine.peak() > analytic.peak() {
            fine
        } else {
            analytic
        };
        e.parts = larger.parts;
        let film = size_of::<f32>() as u64 * 4;
        let kept = 8 * Estimate::pixels(scene).saturating_mul(film);
        e.kept("images kept for comparison (8 films)", kept);
        if config.gpu && cfg!(feature = "gpu") {
            let gpu = 3 * Estimate::pixels(scene).saturating_mul(film);
            e.kept("the wgpu rows' images (3 films)", gpu);
        }
        e
    }

    /// The report's levels of detail of the scene's OBJ meshes: every
    /// level of every mesh, kept through the sweep (a `TriMesh` of about
    /// the level's share of the mesh's vertices and triangles, the full
    /// one included), and the simplifier's working copies of one mesh
    /// (`report::lod`: f64 and f32 positions and normals, the welding
    /// map, the triangles of a material group, the kept ones and the
    /// result).
    fn mesh_levels(&mut self, scene: &Scene, config: &crate::report::Config) {
        let ratios = crate::report::sweep::mesh_ratios(scene, config);
        let (v3, idx) = (size_of::<glam::DVec3>(), size_of::<[u32; 3]>());
        let (mut levels, mut scratch) = (0u64, 0u64);
        for o in &scene.objects {
            let Shape::Mesh(m) = &o.shape else { continue };
            let (tris, verts) = (
                m.len() as u64,
                m.positions.len().max(m.normals.len()) as u64,
            );
            if tris == 0 {
                continue;
            }
            let bytes = times(verts, 2 * v3).saturating_add(times(tris, 2 * idx + 4));
            let least = config.lod_floor.min(m.len()) as f64 / m.len() as f64;
            let share: f64 = ratios.iter().map(|&r| r.clamp(least, 1.0)).sum();
            levels = levels.saturating_add(times_f(bytes, share));
            let welded = verts.min(tris.saturating_mul(3));
            let per_vertex = 2 * v3 + 2 * size_of::<[f32; 3]>();
            let simplify = times(welded, per_vertex)
                .saturating_add(hash_map(welded, 0, size_of::<((u32, u32), u32)>()))
                .saturating_add(times(tris, 4 * idx + 4));
            scratch = scratch.max(simplify);
        }
        self.kept("the meshes' levels of detail", levels);
        self.passing("simplifying a mesh", scratch);
    }

    /// `phongref compare` of image files of the declared sizes: per image,
    /// its decoded channels and its film; FLIP's working images; the
    /// heatmap.
    pub fn compare(images: &[(&Path, (u32, u32))]) -> Estimate {
        let mut e = Estimate::new("compare");
        e.kept("the program itself", PROGRAM);
        let mut largest = 0;
        for &(path, (w, h)) in images {
            let pixels = u64::from(w) * u64::from(h);
            largest = largest.max(pixels);
            // Decoded: at most four f32 channels (an EXR's) or 16-bit RGBA
            // plus its f32 RGB (a PNG's); then the film.
            let decoded = 4 * size_of::<f32>() as u64;
            let film = 4 * size_of::<f32>() as u64;
            e.kept(
                format!("{}: {w} x {h} pixels", path.display()),
                pixels.saturating_mul(decoded + film),
            );
        }
        // FLIP: both images as 8-bit sRGB, its float working images (a few
        // three-channel ones) and the error map; the heatmap's film.
        let flip = 2 * 3 + 4 * size_of::<[f32; 3]>() as u64 + 4;
        e.passing("FLIP and the heatmap", largest.saturating_mul(flip + 16));
        e
    }

    /// The estimate in words: its peak and its parts, largest first.
    pub fn describe(&self) -> String {
        let mut parts = self.parts.clone();
        parts.sort_by_key(|p| std::cmp::Reverse(p.bytes));
        let mut s = format!("{} at its peak", human(self.peak()));
        let listed: Vec<String> = parts
            .iter()
            .take(4)
            .map(|p| format!("{} {}", human(p.bytes), p.what))
            .collect();
        let _ = write!(s, " ({}", listed.join("; "));
        if parts.len() > 4 {
            let _ = write!(s, "; ...");
        }
        s.push(')');
        s
    }

    /// Refuses the work if its peak exceeds what the process may have
    /// ([`available`]).
    pub fn check(&self) -> Result<()> {
        self.check_within(&available())
    }

    /// Refuses the work if its peak exceeds `available`.
    pub fn check_within(&self, available: &Available) -> Result<()> {
        if self.peak() <= available.bytes {
            return Ok(());
        }
        let hint = match self.work {
            "compare" => "",
            _ => "; fewer triangles (a coarser tessellation), pixels, light samples or AOVs need less",
        };
        Err(Error::Memory(format!(
            "{} needs an estimated {}, more than the {} available ({}){hint}",
            self.work,
            self.describe(),
            human(available.bytes),
            available.limit
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The figures of docs/rendering.md, "Memory".
    #[test]
    fn the_documented_costs() {
        assert_eq!(size_of::<Triangle>(), 152);
        assert_eq!((size_of::<Tri4>(), size_of::<Node8>()), (160, 256));
        assert!((wide_bvh_per_triangle() - 61.33).abs() < 0.01);
        let inputs = size_of::<[glam::Vec3; 3]>() + size_of::<obvhs::aabb::Aabb>();
        assert_eq!(inputs, 68);
        assert_eq!(
            size_of::<crate::raster::Vertex>() + size_of::<glam::DVec3>(),
            104
        );
        let frame = size_of::<crate::raster::ClipVertex>() + size_of::<[f64; 3]>();
        assert_eq!(frame + 2 * size_of::<[f32; 3]>() + 2, 82);
        assert_eq!(size_of::<crate::aov::AovSample>(), 20);
        // The sphere, ray cast: 521 B per triangle at the peak.
        let src = "[camera]\neye = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\n\
                   up = [0.0, 1.0, 0.0]\nfov_y = 40.0\nwidth = 1\nheight = 1\n\
                   near = 0.1\nfar = 100.0\n[[object]]\nshape = \"sphere\"\n\
                   tessellation = { kind = \"uv\", stacks = 4096, slices = 8192 }\n";
        let scene = Scene::from_source(Path::new("s.toml"), src).unwrap();
        let e = Estimate::render(&scene, true, &RenderOptions::default(), 2);
        let per = (e.peak() - PROGRAM) as f64 / 67_092_480.0;
        assert!((per - 521.3).abs() < 0.1, "{per}");
        assert!(
            e.peak() > 32 << 30 && e.peak() < 33 << 30,
            "{}",
            human(e.peak())
        );
    }

    /// A scene of one uv sphere (`smooth` or not) at `w` x `h`.
    fn sphere_scene(stacks: u32, smooth: bool, (w, h): (u32, u32)) -> Scene {
        let src = format!(
            "[camera]\neye = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\n\
             up = [0.0, 1.0, 0.0]\nfov_y = 40.0\nwidth = {w}\nheight = {h}\n\
             near = 0.1\nfar = 100.0\n[[object]]\nshape = \"sphere\"\nsmooth = {smooth}\n\
             tessellation = {{ kind = \"uv\", stacks = {stacks}, slices = {} }}\n",
            2 * stacks
        );
        Scene::from_source(Path::new("s.toml"), &src).unwrap()
    }

    /// The per-triangle and per-pixel figures of docs/rendering.md,
    /// "Memory".
    #[test]
    fn the_documented_totals() {
        let tris = 2.0 * 1024.0 * 511.0;
        let per_triangle = |e: Estimate| (e.peak() - PROGRAM) as f64 / tris;
        let smooth = per_triangle(Estimate::raster(&sphere_scene(512, true, (1, 1))));
        let flat = per_triangle(Estimate::raster(&sphere_scene(512, false, (1, 1))));
        assert!((smooth - 297.0).abs() < 3.0, "{smooth}");
        assert!((flat - 1025.0).abs() < 3.0, "{flat}");
        let pixels = (2048 * 2048) as f64;
        let per_pixel = |e: Estimate| (e.peak() - PROGRAM) as f64 / pixels;
        let film = sphere_scene(2, true, (2048, 2048));
        let plain = RenderOptions::default();
        let every = RenderOptions {
            aovs: crate::aov::AovSet::parse("depth,normal,prim").unwrap(),
            ..plain.clone()
        };
        let render = per_pixel(Estimate::render(&film, false, &plain, 2));
        let aovs = per_pixel(Estimate::render(&film, false, &every, 2));
        let raster = per_pixel(Estimate::raster(&film));
        assert!((render - 32.0).abs() < 0.1, "{render}");
        assert!((aovs - 96.0).abs() < 0.1, "{aovs}");
        assert!((raster - 32.0).abs() < 0.1, "{raster}");
    }

    /// The GPU figures of docs/rendering.md, "Memory".
    #[cfg(feature = "gpu")]
    #[test]
    fn the_documented_gpu_costs() {
        use crate::gpu::buffers::{FACE_SIZE, VERTEX_SIZE};
        assert_eq!((VERTEX_SIZE, FACE_SIZE), (48, 32));
        // 2^20 vertices and triangles: 48, 32 and 12 MiB of vertices,
        // faces and indices, built in vectors grown to 64, 32 and 16 MiB,
        // then two exact copies (wgpu's staging and the device's).
        let (tris, corners) = (1u64 << 20, 1u64 << 20);
        let scene = sphere_scene(2, true, (1024, 1024));
        let mut e = Estimate::new("test");
        e.gpu_frame(&scene, tris, corners);
        let mib = 1u64 << 20;
        assert_eq!(
            e.parts[0].bytes,
            (64 + 32 + 16) * mib + 2 * (48 + 32 + 12) * mib
        );
        // Within the documented 3 x (48 per vertex + 44 per triangle) and
        // a third more for the growth.
        let documented = 3 * (48 * corners + 44 * tris);
        assert!((documented..documented * 4 / 3).contains(&e.parts[0].bytes));
        assert_eq!(e.parts[1].bytes, 52 << 20);
        // Per pixel at the peak of a frame: the targets, the film and the
        // EXR's copy of it.
        let pixels = (2048 * 2048) as f64;
        let film = sphere_scene(2, true, (2048, 2048));
        let per_pixel = (Estimate::raster_gpu(&film).peak() - PROGRAM) as f64 / pixels;
        assert!((per_pixel - 84.0).abs() < 0.1, "{per_pixel}");
    }

    #[test]
    fn peak_is_the_kept_parts_and_the_largest_passing_one() {
        let mut e = Estimate::new("test");
        e.kept("a", 100);
        e.passing("b", 30);
        e.passing("c", 50);
        e.kept("d", 7);
        assert_eq!(e.peak(), 157);
        let roomy = Available {
            bytes: 157,
            limit: Limit::System,
        };
        assert!(e.check_within(&roomy).is_ok());
        let tight = Available {
            bytes: 156,
            ..roomy
        };
        let err = e.check_within(&tight).unwrap_err().to_string();
        assert!(
            err.starts_with("test needs an estimated 1 KiB at its peak (1 KiB a; "),
            "{err}"
        );
        assert!(
            err.contains("more than the 1 KiB available (the system's available memory)"),
            "{err}"
        );
    }

    #[test]
    fn sizes_saturate_instead_of_overflowing() {
        assert_eq!(grown(5), 8);
        assert_eq!(grown(u64::MAX), u64::MAX);
        assert_eq!(times(u64::MAX, 8), u64::MAX);
        assert_eq!(human(3 << 30), "3.00 GiB");
        assert_eq!(human(340 << 20), "340.0 MiB");
        assert_eq!(human(1), "1 KiB");
    }
}
