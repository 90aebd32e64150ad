//! Arbitrary output variables: what the ray caster saw at each pixel
//! besides its colour, written as extra EXR channels on request
//! (`render --aov depth,normal,prim`).
//!
//! | AOV | EXR channels | per pixel |
//! |---|---|---|
//! | `depth` | `Z` (f32) | the view depth of the hit: its distance along the camera's forward axis; 0 where nothing was hit |
//! | `normal` | `N.X`, `N.Y`, `N.Z` (f32) | the unit world-space shading normal the equation used (negated on two-sided back faces); 0 where nothing was hit |
//! | `prim` | `prim.id`, `prim.surface` (u32) | the primitive hit (triangles in scene order, then analytic spheres) and its surface: triangles sharing an edge (the same two vertex positions) have the same surface id; [`NO_PRIM`] where nothing was hit |
//!
//! They describe the pixel's first sample: its centre at one sample per
//! pixel. `compare --mask interior` uses them to keep only pixels away from
//! edges between surfaces, depth discontinuities and uncovered pixels.

use std::collections::HashMap;

use crate::error::{Error, Result};
use crate::geometry::Geometry;

/// The id of no primitive and no surface: an uncovered pixel.
pub const NO_PRIM: u32 = u32::MAX;

/// Which AOVs a render writes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AovSet {
    /// View depth.
    pub depth: bool,
    /// Shading normal.
    pub normal: bool,
    /// Primitive and surface ids.
    pub prim: bool,
}

impl AovSet {
    /// Parses a comma-separated list of `depth`, `normal` and `prim`.
    pub fn parse(list: &str) -> Result<AovSet> {
        let mut set = AovSet::default();
        for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            match name {
                "depth" => set.depth = true,
                "normal" => set.normal = true,
                "prim" => set.prim = true,
                _ => {
                    return Err(Error::Usage(format!(
                        "unknown AOV `{name}`: expected depth, normal or prim"
                    )))
                }
            }
        }
        Ok(set)
    }

    /// True when any AOV is asked for.
    pub fn any(&self) -> bool {
        self.depth || self.normal || self.prim
    }

    /// The names of the AOVs asked for, in the order depth, normal, prim
    /// (what [`AovSet::parse`] reads back).
    pub fn names(&self) -> Vec<&'static str> {
        [
            (self.depth, "depth"),
            (self.normal, "normal"),
            (self.prim, "prim"),
        ]
        .into_iter()
        .filter_map(|(on, name)| on.then_some(name))
        .collect()
    }
}

/// The AOV channels of an image, each present or not.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Aovs {
    /// View depth per pixel (`Z`).
    pub depth: Option<Vec<f32>>,
    /// Shading normal per pixel, three values each (`N.X`, `N.Y`, `N.Z`).
    pub normal: Option<Vec<f32>>,
    /// Primitive id per pixel (`prim.id`).
    pub prim: Option<Vec<u32>>,
    /// Surface id per pixel (`prim.surface`).
    pub surface: Option<Vec<u32>>,
}

/// What one pixel's first sample saw, for the AOVs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AovSample {
    pub depth: f32,
    pub normal: [f32; 3],
    pub prim: u32,
}

impl AovSample {
    /// A pixel whose first sample hit nothing.
    pub const MISS: AovSample = AovSample {
        depth: 0.0,
        normal: [0.0; 3],
        prim: NO_PRIM,
    };
}

impl Aovs {
    /// The channels `set` asks for, from the samples of every pixel
    /// (row-major) and the surface of each primitive.
    pub(crate) fn from_samples(set: AovSet, samples: &[AovSample], surfaces: &[u32]) -> Aovs {
        let surface_of = |p: u32| surfaces.get(p as usize).copied().unwrap_or(NO_PRIM);
        Aovs {
            depth: set.depth.then(|| samples.iter().map(|s| s.depth).collect()),
            normal: set
                .normal
                .then(|| samples.iter().flat_map(|s| s.normal).collect()),
            prim: set.prim.then(|| samples.iter().map(|s| s.prim).collect()),
            surface: set
                .prim
                .then(|| samples.iter().map(|s| surface_of(s.prim)).collect()),
        }
    }
}

/// The surface id of every primitive of `geometry` (triangles, then
/// spheres): triangles joined through shared edges, an edge being the same
/// two vertex positions bit for bit; each sphere is its own surface. Ids
/// are the smallest primitive index of each surface, so they do not depend
/// on the order edges are met.
pub(crate) fn surfaces(geometry: &Geometry) -> Vec<u32> {
    let n = geometry.triangles.len();
    let mut parent: Vec<u32> = (0..(n + geometry.spheres.len()) as u32).collect();
    let mut first_with_edge: HashMap<[[u64; 3]; 2], u32> = HashMap::new();
    for (t, tri) in geometry.triangles.iter().enumerate() {
        let key = |p: glam::DVec3| p.to_array().map(f64::to_bits);
        for k in 0..3 {
            let (a, b) = (key(tri.p[k]), key(tri.p[(k + 1) % 3]));
            let edge = if a <= b { [a, b] } else { [b, a] };
            let other = *first_with_edge.entry(edge).or_insert(t as u32);
            union(&mut parent, t as u32, other);
        }
    }
    (0..parent.len() as u32)
        .map(|i| root(&mut parent, i))
        .collect()
}

/// The root of `i`, halving the path on the way.
fn root(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let up = parent[parent[i as usize] as usize];
        parent[i as usize] = up;
        i = up;
    }
    i
}

/// Joins the sets of `a` and `b` under the smaller root.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (root(parent, a), root(parent, b));
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_parse_and_unknown_names_are_refused() {
        let set = AovSet::parse("depth, prim").unwrap();
        assert!(set.depth && set.prim && !set.normal);
        assert!(!AovSet::parse("").unwrap().any());
        assert!(AovSet::parse("depth,albedo").is_err());
    }
}
