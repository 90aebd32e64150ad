//! The packet traversal answers each lane exactly as the single-ray
//! traversal answers that ray: the same hit, at the same distance, bit for
//! bit; whole batches (packets and streams mixed) likewise; and the
//! renderer's f64-decided packets give the same hits as its single queries,
//! ties included.

use glam::{DVec3, Vec3};
use phongref::accel::wide::{coherent, Hit32, Wide, PACKET};
use phongref::accel::{Accel, Hit, Prim, Ray32, Ray64};
use phongref::bvhbench::{self, Lcg, Mesh};
use phongref::geometry::{Geometry, Sphere, Triangle};

/// The f32 wide BVH of `mesh`, as the benchmark builds it.
fn wide(mesh: &Mesh) -> Wide {
    Accel::build(&bvhbench::geometry(mesh), 4.0)
        .triangles()
        .clone()
}

/// Packets of every size from 1 to [`PACKET`], cut from `rays` in order.
fn packets(rays: &[Ray32]) -> Vec<&[Ray32]> {
    let mut out = vec![];
    let mut at = 0;
    for k in 0.. {
        let n = 1 + k % PACKET;
        if at + n > rays.len() {
            break;
        }
        out.push(&rays[at..at + n]);
        at += n;
    }
    out
}

/// Camera rays, shadow rays, incoherent rays, and camera rays cut short
/// (ranges that end inside the mesh) of the benchmark's workloads.
fn ray_sets(mesh: &Mesh) -> Vec<(&'static str, Vec<Ray32>)> {
    let w = bvhbench::Workloads::new(mesh);
    let reach = (w.frame.c - w.frame.eye()).length();
    // The middle band of the image, where the mesh is.
    let middle = &w.primary[500_000..560_000];
    let short: Vec<Ray32> = middle[..40_000]
        .iter()
        .enumerate()
        .map(|(k, r)| Ray32 {
            tmin: reach * 0.3 * (k % 3) as f32,
            tmax: reach * (0.8 + 0.1 * (k % 5) as f32),
            ..*r
        })
        .collect();
    vec![
        ("primary", middle.to_vec()),
        ("shadow", w.shadow),
        ("incoherent", w.incoherent[..20_000].to_vec()),
        ("short", short),
    ]
}

#[test]
fn each_lane_of_a_packet_is_the_single_ray_answer() {
    for mesh in [bvhbench::icosphere(3), bvhbench::noisy_grid(30)] {
        let wide = wide(&mesh);
        let (mut hits, mut occluded) = (0, 0);
        for (name, rays) in ray_sets(&mesh) {
            for packet in packets(&rays) {
                let mut closest = [Hit32::MISS; PACKET];
                let mut any = [false; PACKET];
                wide.closest_packet(packet, &mut closest[..packet.len()]);
                wide.occluded_packet(packet, &mut any[..packet.len()]);
                for (l, r) in packet.iter().enumerate() {
                    let one = wide
                        .closest(r)
                        .map_or(Hit32::MISS, |(t, id)| Hit32 { t, id });
                    assert_eq!(closest[l], one, "{name}: lane {l} of {}", packet.len());
                    assert_eq!(any[l], wide.occluded(r), "{name}: lane {l}");
                    hits += one.t.is_finite() as u32;
                    occluded += any[l] as u32;
                }
            }
        }
        // The sets exercise hits and misses alike.
        assert!(
            hits > 10_000 && occluded > 10_000,
            "{hits} hits, {occluded} occluded"
        );
    }
}

#[test]
fn batches_of_packets_and_streams_equal_single_rays() {
    let mesh = bvhbench::noisy_grid(30);
    let wide = wide(&mesh);
    for (name, rays) in ray_sets(&mesh) {
        let mut hits = vec![Hit32::MISS; rays.len()];
        wide.closest_batch(&rays, &mut hits);
        let mut occluded = vec![false; rays.len()];
        wide.occluded_batch(&rays, &mut occluded);
        for (k, r) in rays.iter().enumerate() {
            let one = wide
                .closest(r)
                .map_or(Hit32::MISS, |(t, id)| Hit32 { t, id });
            assert_eq!(hits[k], one, "{name}: ray {k}");
            assert_eq!(occluded[k], wide.occluded(r), "{name}: ray {k}");
        }
    }
}

#[test]
fn camera_and_shadow_rays_are_coherent_and_random_rays_are_not() {
    let mesh = bvhbench::icosphere(2);
    let w = bvhbench::Workloads::new(&mesh);
    let share = |rays: &[Ray32]| {
        let groups: Vec<_> = rays.chunks(PACKET).collect();
        groups.iter().filter(|g| coherent(g)).count() as f64 / groups.len() as f64
    };
    assert_eq!(share(&w.primary), 1.0);
    assert!(share(&w.shadow) > 0.95, "{}", share(&w.shadow));
    assert_eq!(share(&w.incoherent), 0.0);
    assert!(!coherent(&w.primary[..1]), "one ray is not a packet");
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
