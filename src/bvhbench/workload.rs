//! The three workloads of the BVH benchmark (docs/bvh-bench.md: primary,
//! shadow, incoherent), defined in the frame of a mesh.
//!
//! Promise: the rays are those of the definition, in its order, the same
//! for every backend (`tests/bvh.rs` checks them against its text).

use glam::Vec3;

use super::{peers, Backend, Mesh};
use crate::accel::Ray32;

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
        let mut t = vec![f32::INFINITY; primary.len()];
        exact.closest_all(&primary, &mut t);
        Workloads {
            shadow: shadow_rays(&frame, &primary, &t),
            frame,
            primary,
            incoherent: incoherent_rays(&frame),
        }
    }
}
