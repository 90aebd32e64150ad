//! The f32 fast path's guarantees: watertight on a closed mesh (AVX2 and
//! portable kernels alike); each lane of a packet answers as its ray
//! traced alone, bit for bit; whole batches (packets and streams mixed)
//! likewise; and which runs of rays count as coherent.

use glam::{DVec3, Vec3};

use super::{coherent, Hit32, Ray32, Wide, PACKET};
use crate::accel::{Accel, Ray64};
use crate::bvhbench::{self, Lcg, Mesh};

/// The f32 wide BVH of `mesh`, as the benchmark builds it.
fn wide(mesh: &Mesh) -> Wide {
    Accel::build(&bvhbench::geometry(mesh), 4.0)
        .triangles()
        .clone()
}

/// Rays from outside aimed exactly at every vertex and every edge midpoint
/// of the closed icosphere, from roughly above the point (a ray at a point
/// on the silhouette may graze past it, legitimately).
fn rays_at_vertices_and_edges(mesh: &Mesh) -> Vec<(DVec3, DVec3)> {
    let mut targets = vec![];
    for tri in &mesh.indices {
        for k in 0..3 {
            let a = Vec3::from(mesh.positions[tri[k] as usize]).as_dvec3();
            let b = Vec3::from(mesh.positions[tri[(k + 1) % 3] as usize]).as_dvec3();
            targets.push(a);
            targets.push((a + b) / 2.0);
        }
    }
    let mut g = Lcg(7);
    targets
        .into_iter()
        .map(|t| {
            let jitter = DVec3::new(
                g.next_f32() as f64 - 0.5,
                g.next_f32() as f64 - 0.5,
                g.next_f32() as f64 - 0.5,
            );
            let o = t.normalize() * 3.0 + jitter;
            (o, (t - o).normalize())
        })
        .collect()
}

#[test]
fn fast_path_is_watertight_on_a_closed_mesh() {
    let mesh = bvhbench::icosphere(3);
    let g = bvhbench::geometry(&mesh);
    let accel = Accel::build(&g, 5.0);
    let wide = accel.triangles();
    let mut misses = [0; 5];
    for (o, d) in rays_at_vertices_and_edges(&mesh) {
        let r32 = Ray32 {
            origin: o.as_vec3().to_array(),
            dir: d.as_vec3().to_array(),
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        misses[0] += wide.closest(&r32).is_none() as u32;
        misses[1] += wide.closest_scalar(&r32).is_none() as u32;
        misses[2] += !wide.occluded(&r32) as u32;
        misses[3] += !wide.occluded_scalar(&r32) as u32;
        let ray = Ray64::new(o, d);
        misses[4] += accel.closest(&g, &ray, 0.0, f64::INFINITY).is_none() as u32;
    }
    assert_eq!(
        misses, [0; 5],
        "f32 closest (AVX2, scalar), f32 any hit (AVX2, scalar), f64 closest"
    );
}

#[test]
fn stream_traversal_equals_one_ray_at_a_time() {
    let mesh = bvhbench::noisy_grid(30);
    let wide = wide(&mesh);
    let w = bvhbench::Workloads::new(&mesh);
    for rays in [&w.primary[..50_000], &w.shadow[..], &w.incoherent[..50_000]] {
        let mut hits = vec![Hit32::MISS; rays.len()];
        wide.closest_batch(rays, &mut hits);
        let mut occluded = vec![false; rays.len()];
        wide.occluded_batch(rays, &mut occluded);
        for (k, r) in rays.iter().enumerate() {
            let one = wide.closest(r);
            assert_eq!(one.map(|h| h.0), hits[k].t.is_finite().then_some(hits[k].t));
            assert_eq!(wide.occluded(r), occluded[k], "ray {k}");
        }
    }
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

#[test]
fn the_median_build_fits_the_stack_for_every_addressable_count() {
    use super::median::peak;
    use super::STACK;
    // A tree of 16 * 8^L triangles has L full levels of eight-way nodes
    // over leaves of 16: the root holds 8 entries, each level below 7 more
    // (one taken), so 7 L + 1 at the deepest node.
    for levels in 1..=8u32 {
        assert_eq!(peak(16 * 8usize.pow(levels)), 7 * levels as usize + 1);
    }
    assert_eq!(peak(1), 1);
    assert_eq!(peak(16), 1);
    assert_eq!(peak(17), 2);
    // Leaf references address 2^27 blocks of four: 2^29 triangles.
    assert!(peak(1 << 29) <= STACK, "{}", peak(1 << 29));
}
