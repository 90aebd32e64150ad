//! Procedural shapes: sphere tessellations (uv and ico) and the plane's two
//! triangles, in object space, counter-clockwise seen from the front.
//!
//! The rasterizer and `render --tessellate` both take their triangles from
//! here, so the ray caster can trace the very mesh the rasterizer draws.

use std::collections::HashMap;

use glam::DVec3;

use super::obj::{TriMesh, NO_MATERIAL};
use super::Tessellation;

/// The plane's frame: `u = normalize(X - (X.n) n)` with X the world +x axis,
/// or +z when `|n.X| > 0.999`; `v = n x u`.
pub fn plane_frame(n: DVec3) -> (DVec3, DVec3) {
    let x = if n.x.abs() > 0.999 {
        DVec3::Z
    } else {
        DVec3::X
    };
    let u = (x - n * x.dot(n)).normalize();
    (u, n.cross(u))
}

/// The plane as the triangles (--, +-, ++) and (--, ++, -+).
pub fn plane(center: DVec3, normal: DVec3, size: [f64; 2]) -> TriMesh {
    let (u, v) = plane_frame(normal);
    let (hw, hh) = (size[0] * 0.5, size[1] * 0.5);
    let corner = |a: f64, b: f64| center + u * (a * hw) + v * (b * hh);
    let positions = vec![
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ];
    let indices = vec![[0, 1, 2], [0, 2, 3]];
    TriMesh {
        positions,
        normals: vec![normal],
        normal_indices: vec![[0; 3]; 2],
        indices,
        materials: vec![NO_MATERIAL; 2],
    }
}

/// A sphere tessellated as asked, with exact radial unit normals.
pub fn sphere(center: DVec3, radius: f64, tessellation: Tessellation) -> TriMesh {
    let (dirs, indices) = match tessellation {
        Tessellation::Uv { stacks, slices } => uv_sphere(stacks, slices),
        Tessellation::Ico { subdivisions } => icosphere(subdivisions),
    };
    let count = indices.len();
    TriMesh {
        positions: dirs.iter().map(|d| center + *d * radius).collect(),
        normals: dirs,
        normal_indices: indices.clone(),
        indices,
        materials: vec![NO_MATERIAL; count],
    }
}

/// Orders a triangle of unit-sphere points counter-clockwise from outside.
fn outward(dirs: &[DVec3], t: [u32; 3]) -> [u32; 3] {
    let [a, b, c] = t.map(|i| dirs[i as usize]);
    if (b - a).cross(c - a).dot(a + b + c) < 0.0 {
        [t[0], t[2], t[1]]
    } else {
        t
    }
}

/// Poles on the y axis, `stacks - 1` rings of `slices` vertices; the caps are
/// fans, so no triangle is degenerate. `2 * slices * (stacks - 1)` triangles.
fn uv_sphere(stacks: u32, slices: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut dirs = vec![DVec3::Y, -DVec3::Y];
    for k in 1..stacks {
        let theta = std::f64::consts::PI * k as f64 / stacks as f64;
        for j in 0..slices {
            let phi = std::f64::consts::TAU * j as f64 / slices as f64;
            dirs.push(DVec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ));
        }
    }
    let ring = |k: u32, j: u32| 2 + (k - 1) * slices + (j % slices);
    let mut tris = Vec::new();
    for j in 0..slices {
        tris.push([0, ring(1, j), ring(1, j + 1)]);
        tris.push([1, ring(stacks - 1, j + 1), ring(stacks - 1, j)]);
        for k in 1..stacks - 1 {
            tris.push([ring(k, j), ring(k + 1, j), ring(k + 1, j + 1)]);
            tris.push([ring(k, j), ring(k + 1, j + 1), ring(k, j + 1)]);
        }
    }
    let tris = tris.into_iter().map(|t| outward(&dirs, t)).collect();
    (dirs, tris)
}

/// The icosahedron subdivided `levels` times, vertices projected to the unit
/// sphere: `20 * 4^levels` triangles, shared vertices (watertight).
fn icosphere(levels: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut dirs: Vec<DVec3> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = HashMap::new();
        let mut midpoint = |a: u32, b: u32, dirs: &mut Vec<DVec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                dirs.push(((dirs[a as usize] + dirs[b as usize]) * 0.5).normalize());
                (dirs.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for [a, b, c] in tris {
            let ab = midpoint(a, b, &mut dirs);
            let bc = midpoint(b, c, &mut dirs);
            let ca = midpoint(c, a, &mut dirs);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    let tris = tris.into_iter().map(|t| outward(&dirs, t)).collect();
    (dirs, tris)
}
