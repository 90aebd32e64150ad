//! The scenes a report sweeps and how each render is timed.
//!
//! - [`tessellated`]: the scene at one tessellation level: every analytic
//!   sphere as a uv sphere of `stacks` x `2 stacks`, every plane as a grid;
//! - [`level_plan`] and [`MeshLevels`]: the levels of a scene with OBJ
//!   meshes, each mesh at a fraction of its triangles, combined level by
//!   level with the tessellation of the analytic shapes;
//! - [`with_area_light`]: the scene with an area light, for the light-sample
//!   convergence series;
//! - [`resized`]: the scene's camera at a smaller image size, for the
//!   convergence series;
//! - `Meter`: warm-up, repeated timed runs, their median, and progress.

use std::time::Instant;

use glam::DVec3;

use super::lod;
use super::Config;
use crate::cancel::Cancel;
use crate::error::Result;
use crate::light::{Emitter, Light};
use crate::real::V3;
use crate::scene::shapes::plane_frame;
use crate::scene::{Scene, Shape, Tessellation, TriMesh, NO_MATERIAL};
use crate::timing::median;

/// The scene with spheres tessellated as uv spheres of `stacks` stacks and
/// `2 * stacks` slices and planes as `grid` x `grid` quads (two triangles
/// each, split as the plane's own two triangles are).
pub fn tessellated(scene: &Scene, stacks: u32, grid: u32) -> Scene {
    let mut s = scene.clone();
    for object in &mut s.objects {
        match &mut object.shape {
            Shape::Sphere { tessellation, .. } => {
                *tessellation = Tessellation::Uv {
                    stacks,
                    slices: 2 * stacks,
                };
            }
            Shape::Plane {
                center,
                normal,
                size,
            } => {
                object.shape = Shape::Mesh(plane_grid(*center, *normal, *size, grid.max(1)));
            }
            Shape::Mesh(_) => {}
        }
    }
    s
}

/// One level of the report: uv stacks for the analytic shapes and, in a
/// scene with OBJ meshes, the fraction of each mesh's triangles kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedLevel {
    /// uv stacks of every sphere.
    pub stacks: u32,
    /// Index into the mesh ratios (`None`: the scene has no OBJ mesh).
    pub lod: Option<usize>,
}

/// The fractions of their triangles the OBJ meshes of `scene` are swept
/// at, coarsest first (empty when the scene has no mesh): the config's,
/// or halvings of the largest mesh down to its floor (`--quick`: the
/// coarsest, one between, and the full mesh).
pub fn mesh_ratios(scene: &Scene, config: &Config) -> Vec<f64> {
    let largest = scene
        .objects
        .iter()
        .filter_map(|o| match &o.shape {
            Shape::Mesh(m) => Some(m.len()),
            _ => None,
        })
        .max();
    let Some(largest) = largest else {
        return Vec::new();
    };
    let mut ratios = match &config.lod_ratios {
        Some(r) => r.clone(),
        None => lod::default_ratios(largest, config.lod_floor),
    };
    ratios.sort_by(f64::total_cmp);
    ratios.dedup();
    if config.quick && config.lod_ratios.is_none() && ratios.len() > 3 {
        ratios = vec![ratios[0], ratios[ratios.len() / 2], 1.0];
    }
    ratios
}

/// The report's levels, coarse to fine: the tessellation levels for a
/// scene without OBJ meshes, the mesh levels for one without analytic
/// shapes, and for a scene with both the longer list, the other paired
/// with it in proportion.
pub fn level_plan(scene: &Scene, config: &Config) -> Vec<PlannedLevel> {
    let ratios = mesh_ratios(scene, config).len();
    let analytic = scene
        .objects
        .iter()
        .any(|o| !matches!(o.shape, Shape::Mesh(_)));
    let stacks = &config.levels;
    let n = match (ratios, analytic) {
        (0, _) => stacks.len(),
        (r, false) => r,
        (r, true) => r.max(stacks.len()),
    };
    let pick = |len: usize, i: usize| {
        if n > 1 {
            i * (len - 1) / (n - 1)
        } else {
            len - 1
        }
    };
    (0..n)
        .map(|i| PlannedLevel {
            stacks: stacks[pick(stacks.len(), i)],
            lod: (ratios > 0).then(|| pick(ratios, i)),
        })
        .collect()
}

/// The levels of detail of each OBJ mesh object of a scene at the plan's
/// ratios.
pub struct MeshLevels {
    /// The ratios, coarsest first.
    pub ratios: Vec<f64>,
    /// Per mesh object (by index in the scene), its level per ratio.
    objects: Vec<(usize, Vec<lod::Level>)>,
    /// Wall time of every simplification, seconds.
    pub seconds: f64,
}

impl MeshLevels {
    /// Simplifies every mesh of `scene` at `ratios`, no mesh below `floor`
    /// triangles (or its own count, if smaller); `cancel` is checked
    /// between meshes ([`crate::Error::Cancelled`]).
    pub fn build(
        scene: &Scene,
        ratios: &[f64],
        floor: usize,
        cancel: &Cancel,
    ) -> Result<MeshLevels> {
        let start = Instant::now();
        let mut objects = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            let Shape::Mesh(m) = &o.shape else { continue };
            if m.is_empty() {
                continue;
            }
            cancel.check()?;
            let least = floor.min(m.len()) as f64 / m.len() as f64;
            let own: Vec<f64> = ratios.iter().map(|&r| r.max(least)).collect();
            objects.push((i, lod::levels(m, &own)));
        }
        Ok(MeshLevels {
            ratios: ratios.to_vec(),
            objects,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Puts level `k` of every mesh into `scene`; gives the meshes'
    /// triangles at that level and whether any stalled short of its target.
    pub fn apply(&self, scene: &mut Scene, k: usize) -> (u64, bool) {
        let (mut triangles, mut stalled) = (0, false);
        for (i, levels) in &self.objects {
            let level = &levels[k];
            triangles += level.mesh.len() as u64;
            stalled |= level.stalled;
            scene.objects[*i].shape = Shape::Mesh(level.mesh.clone());
        }
        (triangles, stalled)
    }

    /// Per mesh object: its index in the scene and its triangles per level.
    pub fn triangle_counts(&self) -> Vec<(usize, Vec<usize>)> {
        self.objects
            .iter()
            .map(|(i, levels)| (*i, levels.iter().map(|l| l.mesh.len()).collect()))
            .collect()
    }
}

/// A plane as `n` x `n` quads, each split (--, +-, ++), (--, ++, -+) like
/// `shapes::plane`, counter-clockwise seen from the front.
pub fn plane_grid(center: DVec3, normal: DVec3, size: [f64; 2], n: u32) -> TriMesh {
    let (u, v) = plane_frame(normal);
    let (hw, hh) = (size[0] * 0.5, size[1] * 0.5);
    let mut positions = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            let a = 2.0 * f64::from(i) / f64::from(n) - 1.0;
            let b = 2.0 * f64::from(j) / f64::from(n) - 1.0;
            positions.push(center + u * (a * hw) + v * (b * hh));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut indices = Vec::with_capacity((2 * n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let (mm, pm, pp, mp) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            indices.push([mm, pm, pp]);
            indices.push([mm, pp, mp]);
        }
    }
    let count = indices.len();
    TriMesh {
        positions,
        normals: vec![normal],
        normal_indices: vec![[0; 3]; count],
        indices,
        materials: vec![NO_MATERIAL; count],
    }
}

/// Triangles of a uv sphere of `stacks` x `2 stacks`.
pub fn uv_triangles(stacks: u32) -> u64 {
    2 * u64::from(2 * stacks) * u64::from(stacks - 1)
}

/// The scene for the light-sample series, and what was done to it: the
/// scene itself when it has an area light; otherwise its first point (or
/// else spot) light becomes a square rect light of the same colour and
/// attenuation centred where it was, facing the camera's target, with sides
/// a fifth of its distance to it; with neither, a rect light is added above
/// the target.
pub fn with_area_light(scene: &Scene) -> (Scene, String) {
    if scene.lights.iter().any(Light::is_area) {
        return (scene.clone(), "the scene's own area lights".into());
    }
    let mut s = scene.clone();
    let target = scene.camera.look_at;
    let point_at = |spot: bool| {
        s.lights
            .iter()
            .position(|l| matches!(l.emitter, Emitter::Point { .. }) && l.cone.is_some() == spot)
    };
    let found = point_at(false).or_else(|| point_at(true));
    let (index, position, light) = match found {
        Some(i) => {
            let Emitter::Point { position } = s.lights[i].emitter else {
                unreachable!("found a point emitter")
            };
            (i, dvec(position), s.lights[i])
        }
        None => {
            let d = (scene.camera.eye - target).length();
            let light = Light {
                emitter: Emitter::Point {
                    position: V3::zero(),
                },
                color: V3::splat(0.5),
                attenuation: crate::light::Attenuation { k: [1.0, 0.0, 0.0] },
                cone: None,
                samples: 1,
            };
            s.lights.push(light);
            (s.lights.len() - 1, target + DVec3::Y * d, light)
        }
    };
    let dist = (target - position).length().max(1e-9);
    let side = 0.2 * dist;
    let axis = (target - position) / dist;
    let (eu, ev) = plane_frame(axis);
    let corner = position - (eu + ev) * (side / 2.0);
    s.lights[index] = Light {
        emitter: Emitter::Rect {
            corner: v3(corner),
            edge_u: v3(eu * side),
            edge_v: v3(ev * side),
        },
        cone: None,
        samples: 16,
        ..light
    };
    let what = if found.is_some() {
        format!(
            "light {index} replaced by a {side:.3} x {side:.3} rect light centred at ({:.3}, {:.3}, {:.3})",
            position.x, position.y, position.z
        )
    } else {
        format!("a {side:.3} x {side:.3} rect light added above the camera's target")
    };
    (s, what)
}

fn dvec(v: V3<f64>) -> DVec3 {
    DVec3::from(v.to_f64())
}

fn v3(v: DVec3) -> V3<f64> {
    V3::from_dvec(v)
}

/// The scene with its image scaled to about `pixels` pixels (never larger
/// than it was), the field of view unchanged.
pub fn resized(scene: &Scene, pixels: u32) -> Scene {
    let mut s = scene.clone();
    let (w, h) = (
        f64::from(scene.camera.width),
        f64::from(scene.camera.height),
    );
    let k = (f64::from(pixels) / (w * h)).sqrt().min(1.0);
    s.camera.width = ((w * k).round() as u32).max(1);
    s.camera.height = ((h * k).round() as u32).max(1);
    s
}

/// Work units of one ray-cast run: pixels x spp x (1 + light samples, the
/// camera ray plus one shading sample and shadow ray per light sample).
pub(crate) fn raycast_cost(scene: &Scene, spp: u32, light_samples: Option<u32>) -> u64 {
    let pixels = u64::from(scene.camera.width) * u64::from(scene.camera.height);
    pixels * u64::from(spp) * (1 + light_work(scene, light_samples))
}

/// Shading samples per camera ray.
pub(crate) fn light_work(scene: &Scene, light_samples: Option<u32>) -> u64 {
    scene
        .lights
        .iter()
        .map(|l| match light_samples {
            Some(n) if l.is_area() => u64::from(n.max(1)),
            _ => u64::from(l.samples.max(1)),
        })
        .sum()
}

/// Work units of one rasterized frame (a fraction of a ray cast's).
pub(crate) fn raster_cost(scene: &Scene) -> u64 {
    (u64::from(scene.camera.width) * u64::from(scene.camera.height)).div_ceil(4)
}

/// How long something took: the median of `runs` timed runs after one
/// warm-up run.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Timing {
    /// Median wall time of the timed runs, milliseconds.
    pub ms: f64,
    /// Fastest timed run, milliseconds.
    pub min_ms: f64,
    /// Timed runs (after the warm-up).
    pub runs: u32,
}

/// Times renders and reports progress in work units.
pub(crate) struct Meter<'a> {
    /// Called with work units done.
    pub progress: &'a (dyn Fn(u64) + Sync),
    /// Timed runs after the warm-up: at most this many.
    pub max_runs: u32,
}

impl Meter<'_> {
    /// Runs `f` once as a warm-up (its result is returned), then times more
    /// runs: `3 max_runs` when the warm-up took under 10 ms (millisecond
    /// renders are the most disturbed by other processes), `max_runs` under
    /// 0.1 s, and at most three otherwise. `f` is passed the progress
    /// callback for work units; `cost` is the units one run reports, so
    /// runs not made are reported as done.
    pub fn time<T>(&self, cost: u64, mut f: impl FnMut(&(dyn Fn(u64) + Sync)) -> T) -> (T, Timing) {
        let start = Instant::now();
        let result = f(self.progress);
        let runs = self.runs(start.elapsed().as_secs_f64());
        let mut times = Vec::with_capacity(runs as usize);
        for _ in 0..runs {
            let start = Instant::now();
            let r = f(self.progress);
            times.push(start.elapsed().as_secs_f64() * 1e3);
            drop(r);
        }
        (self.progress)(cost * u64::from(3 * self.max_runs - runs));
        let min_ms = times.iter().copied().fold(f64::INFINITY, f64::min);
        let timing = Timing {
            ms: median(&mut times),
            min_ms,
            runs,
        };
        (result, timing)
    }

    /// Timed runs after a warm-up of `warm` seconds (see [`Meter::time`]).
    pub fn runs(&self, warm: f64) -> u32 {
        if warm < 0.01 {
            3 * self.max_runs
        } else if warm < 0.1 {
            self.max_runs
        } else {
            self.max_runs.min(3)
        }
    }

    /// Runs `f` once, timed, for renders that are only references.
    pub fn once<T>(&self, f: impl FnOnce(&(dyn Fn(u64) + Sync)) -> T) -> (T, Timing) {
        let start = Instant::now();
        let result = f(self.progress);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        (
            result,
            Timing {
                ms,
                min_ms: ms,
                runs: 1,
            },
        )
    }

    /// The work units `time` reports for a job of `cost` per run.
    pub(crate) fn planned(&self, cost: u64) -> u64 {
        cost * u64::from(1 + 3 * self.max_runs)
    }
}

/// Least-squares slope of `ln y` against `ln x` over the points with both
/// positive and finite; NaN with fewer than two.
pub(crate) fn log_log_slope(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law() {
        let pts: Vec<(f64, f64)> = [1.0, 4.0, 16.0, 64.0]
            .iter()
            .map(|&n: &f64| (n, 3.0 * n.powf(-0.75)))
            .collect();
        assert!((log_log_slope(&pts) + 0.75).abs() < 1e-12);
        assert!(log_log_slope(&pts[..1]).is_nan());
    }

    #[test]
    fn grid_has_two_triangles_per_quad_facing_the_normal() {
        let n = DVec3::Y;
        let g = plane_grid(DVec3::ZERO, n, [2.0, 4.0], 3);
        assert_eq!(g.len(), 18);
        assert_eq!(g.positions.len(), 16);
        for t in &g.indices {
            let [a, b, c] = t.map(|i| g.positions[i as usize]);
            assert!((b - a).cross(c - a).dot(n) > 0.0);
        }
        let one = plane_grid(DVec3::ZERO, n, [2.0, 4.0], 1);
        let plane = crate::scene::shapes::plane(DVec3::ZERO, n, [2.0, 4.0]);
        let corners = |m: &TriMesh| -> Vec<[DVec3; 3]> {
            m.indices
                .iter()
                .map(|t| t.map(|i| m.positions[i as usize]))
                .collect()
        };
        assert_eq!(corners(&one), corners(&plane));
    }
}
