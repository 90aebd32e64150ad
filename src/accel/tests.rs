//! The renderer's queries against brute force: closest hit = the nearest
//! exact hit of all triangles, any hit with exclusion = brute force, and
//! packets = single queries, ties between triangles included.

use approx::assert_abs_diff_eq;
use glam::{DVec3, Vec3};

use super::wide::PACKET;
use super::{Accel, Hit, Prim, Ray32, Ray64};
use crate::bvhbench::{self, Lcg};
use crate::geometry::{Geometry, Sphere, Triangle};

/// The mesh of most tests: a closed icosphere (1280 triangles).
fn sphere() -> bvhbench::Mesh {
    bvhbench::icosphere(3)
}

fn random_rays(n: usize, seed: u32) -> Vec<Ray64> {
    let mut g = Lcg(seed);
    let mut u = || 2.0 * g.next_f32() as f64 - 1.0;
    (0..n)
        .map(|_| {
            let o = DVec3::new(u(), u(), u()) * 1.5;
            let d = DVec3::new(u(), u(), u()).normalize();
            Ray64::new(o, d)
        })
        .collect()
}

#[test]
fn closest_hit_equals_brute_force() {
    for mesh in [sphere(), bvhbench::noisy_grid(24)] {
        let g = bvhbench::geometry(&mesh);
        let accel = Accel::build(&g, 2.0);
        for ray in random_rays(4000, 99) {
            let brute = g
                .triangles
                .iter()
                .filter_map(|t| ray.triangle(&t.p, 0.0, f64::INFINITY))
                .map(|(t, _)| t)
                .fold(f64::INFINITY, f64::min);
            let hit = accel.closest(&g, &ray, 0.0, f64::INFINITY);
            match hit {
                None => assert!(brute.is_infinite(), "missed a hit at {brute}"),
                Some(h) => {
                    assert_eq!(h.t, brute);
                    let Prim::Triangle(i) = h.prim else {
                        panic!("not a triangle")
                    };
                    let again = ray.triangle(&g.triangles[i as usize].p, 0.0, f64::INFINITY);
                    assert_eq!(again.map(|x| x.0), Some(h.t));
                }
            }
            // The f32 fast path, AVX2 and portable, to f32 accuracy.
            let r32 = Ray32 {
                origin: ray.origin.as_vec3().to_array(),
                dir: ray.dir.as_vec3().to_array(),
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            let wide = accel.triangles();
            for t32 in [wide.closest(&r32), wide.closest_scalar(&r32)] {
                match t32 {
                    Some((t, _)) => assert_abs_diff_eq!(t as f64, brute, epsilon = 1e-4),
                    None => assert!(brute.is_infinite(), "f32 missed a hit at {brute}"),
                }
            }
        }
    }
}

#[test]
fn any_hit_with_exclusion_equals_brute_force() {
    let mesh = bvhbench::noisy_grid(24);
    let g = bvhbench::geometry(&mesh);
    let accel = Accel::build(&g, 2.0);
    for (k, ray) in random_rays(4000, 5).into_iter().enumerate() {
        let t_max = 0.5 + (k % 7) as f64 * 0.3;
        let skip = (k % 3 == 0).then_some(Prim::Triangle((k % g.triangles.len()) as u32));
        let brute = g.triangles.iter().enumerate().any(|(i, t)| {
            Some(Prim::Triangle(i as u32)) != skip && ray.triangle(&t.p, 0.0, t_max).is_some()
        });
        assert_eq!(accel.occluded(&g, &ray, 0.0, t_max, skip), brute, "ray {k}");
    }
}

#[test]
fn a_shadow_ray_from_a_surface_skips_its_own_triangle() {
    let mesh = sphere();
    let g = bvhbench::geometry(&mesh);
    let accel = Accel::build(&g, 5.0);
    let tri = &g.triangles[17];
    let p = (tri.p[0] + tri.p[1] + tri.p[2]) / 3.0;
    let n = tri.cross().normalize();
    let own = Some(Prim::Triangle(17));
    // Outward: nothing; inward: the far side of the sphere.
    assert!(!accel.occluded(&g, &Ray64::new(p, n), 0.0, 10.0, own));
    assert!(accel.occluded(&g, &Ray64::new(p, -n), 0.0, 10.0, own));
}

/// A flat grid of `n` x `n` cells in the plane z = 0, two triangles each,
/// plus a sphere above it: rays aimed at grid vertices hit up to six
/// triangles at exactly the same distance.
fn flat_scene(n: usize) -> Geometry {
    let p = |i: usize, j: usize| DVec3::new(i as f64 / n as f64, j as f64 / n as f64, 0.0);
    let mut triangles = vec![];
    for i in 0..n {
        for j in 0..n {
            let corners = [p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)];
            for t in [[0, 1, 2], [0, 2, 3]] {
                triangles.push(Triangle {
                    p: t.map(|k| corners[k]),
                    n: [DVec3::Z; 3],
                    material: 0,
                });
            }
        }
    }
    let spheres = vec![Sphere {
        center: DVec3::new(0.7, 0.7, 0.3),
        radius: 0.1,
        material: 0,
    }];
    Geometry { triangles, spheres }
}

#[test]
fn renderer_packets_equal_single_queries_ties_included() {
    let n = 16;
    let g = flat_scene(n);
    let accel = Accel::build(&g, 4.0);
    let eye = DVec3::new(0.45, 0.55, 2.0);
    let mut rng = Lcg(3);
    // Rays at grid vertices (ties between triangles), at random points, and
    // at the sphere.
    let mut targets = vec![];
    for i in 0..=n {
        for j in 0..=n {
            targets.push(DVec3::new(i as f64, j as f64, 0.0) / n as f64);
            let (u, v) = (rng.next_f32() as f64, rng.next_f32() as f64);
            targets.push(DVec3::new(u, v, 0.0));
        }
    }
    targets.push(DVec3::new(0.7, 0.7, 0.3));
    let rays: Vec<(Ray64, f64, f64)> = targets
        .iter()
        .map(|&t| (Ray64::new(eye, (t - eye).normalize()), 0.0, f64::INFINITY))
        .collect();
    let (mut ties, mut spheres) = (0, 0);
    for group in rays.chunks(PACKET) {
        let mut out = vec![None; group.len()];
        accel.closest_packet(&g, group, &mut out);
        for ((ray, t0, t1), packet) in group.iter().zip(&out) {
            let single: Option<Hit> = accel.closest(&g, ray, *t0, *t1);
            let (a, b) = (
                packet.expect("every ray hits"),
                single.expect("every ray hits"),
            );
            assert_eq!((a.t, a.prim, a.bary), (b.t, b.prim, b.bary));
            match a.prim {
                Prim::Sphere(_) => spheres += 1,
                Prim::Triangle(id) => {
                    // The lowest id among the triangles hit at that distance.
                    let tied: Vec<usize> = (0..g.triangles.len())
                        .filter(|&k| {
                            ray.triangle(&g.triangles[k].p, 0.0, f64::INFINITY)
                                .is_some_and(|h| h.0 == a.t)
                        })
                        .collect();
                    assert_eq!(tied[0], id as usize);
                    ties += (tied.len() > 1) as u32;
                }
            }
        }
    }
    assert!(ties > 100, "only {ties} rays met tied triangles");
    assert!(spheres > 0);
    // A packet from a point inside the grid's plane, along it, finds
    // nothing it should not.
    let along = Ray64::new(DVec3::new(0.5, 0.5, 0.0), Vec3::X.as_dvec3());
    let mut out = [None];
    accel.closest_packet(&g, &[(along, 0.0, 10.0)], &mut out);
    assert_eq!(
        out[0].map(|h| h.t),
        accel.closest(&g, &along, 0.0, 10.0).map(|h| h.t)
    );
}

/// `mesh`'s triangles times `scale`, moved by `offset`.
fn placed(mesh: &bvhbench::Mesh, scale: f64, offset: DVec3) -> Vec<Triangle> {
    let mut g = bvhbench::geometry(mesh);
    for t in &mut g.triangles {
        t.p = t.p.map(|p| p * scale + offset);
    }
    g.triangles
}

/// The geometry the SAH collapse made a chain of, deeper than the
/// traversal stack (an index-out-of-bounds panic before the median
/// fallback): a grid at scale 1e-26, whose f32 box areas underflow to
/// zero; and a finely tessellated sphere of radius 1e-12 on a grid of
/// size 1, whose 5120 triangles all get the same padded box. With the
/// point each set of rays is aimed at.
fn degenerate_scenes() -> Vec<(&'static str, Geometry, DVec3, f64)> {
    let grid = bvhbench::noisy_grid(60);
    let tiny_sphere = DVec3::new(0.1, 0.5, -0.2);
    let mut mixed = placed(&grid, 1.0, DVec3::ZERO);
    mixed.extend(placed(&bvhbench::icosphere(4), 1e-12, tiny_sphere));
    vec![
        (
            "grid at 1e-26",
            geometry(placed(&grid, 1e-26, DVec3::ZERO)),
            DVec3::ZERO,
            1e-26,
        ),
        ("tiny sphere on a grid", geometry(mixed), tiny_sphere, 1e-12),
    ]
}

fn geometry(triangles: Vec<Triangle>) -> Geometry {
    Geometry {
        triangles,
        spheres: vec![],
    }
}

#[test]
fn degenerate_chains_stay_within_the_stack_and_answer_as_brute_force() {
    use super::wide::STACK;
    for (name, g, at, size) in degenerate_scenes() {
        let accel = Accel::build(&g, 4.0 * size.max(1e-26));
        let wide = accel.triangles();
        assert!(wide.repaired > 0, "{name}: the fallback did not run");
        assert!(wide.stack_peak() <= STACK, "{name}: {}", wide.stack_peak());
        // Rays from above at points spread over the object: single, packet
        // and any-hit queries (each traversal indexes its stack, bounds
        // checked) against brute force.
        let mut rng = Lcg(11);
        let mut u = || 2.0 * rng.next_f32() as f64 - 1.0;
        let rays: Vec<(Ray64, f64, f64)> = (0..512)
            .map(|_| {
                let target = at + DVec3::new(u(), u(), u()) * size;
                let o = at + DVec3::new(u() * 0.3, 3.0, u() * 0.3) * size;
                (Ray64::new(o, (target - o).normalize()), 0.0, f64::INFINITY)
            })
            .collect();
        let mut hits = 0;
        for group in rays.chunks(PACKET) {
            let mut packet = vec![None; group.len()];
            accel.closest_packet(&g, group, &mut packet);
            let queries: Vec<_> = group
                .iter()
                .map(|&(r, _, _)| (r, 0.0, 1e300, None))
                .collect();
            let occluded = accel.occluded_packet(&g, &queries);
            for (l, (ray, t0, t1)) in group.iter().enumerate() {
                let brute = g
                    .triangles
                    .iter()
                    .filter_map(|t| ray.triangle(&t.p, *t0, *t1))
                    .map(|(t, _)| t)
                    .fold(f64::INFINITY, f64::min);
                let single = accel
                    .closest(&g, ray, *t0, *t1)
                    .map_or(f64::INFINITY, |h| h.t);
                assert_eq!(single, brute, "{name}: ray {l}");
                assert_eq!(packet[l].map_or(f64::INFINITY, |h| h.t), brute, "{name}");
                let any = accel.occluded(&g, ray, 0.0, 1e300, None);
                assert_eq!(any, brute.is_finite(), "{name}");
                assert_eq!(occluded & (1 << l) != 0, any, "{name}");
                hits += brute.is_finite() as u32;
            }
        }
        assert!(hits > 100, "{name}: only {hits} rays hit");
    }
}

#[test]
fn ordinary_meshes_keep_the_sah_tree() {
    for mesh in [sphere(), bvhbench::noisy_grid(60)] {
        let accel = Accel::build(&bvhbench::geometry(&mesh), 4.0);
        assert_eq!(accel.triangles().repaired, 0);
        assert!(accel.triangles().stack_peak() <= 32);
    }
}
