//! The renderer's single-ray traversal (`cwbvh`, one ray at a time, one
//! thread) on the three workloads of docs/bvh-bench.md over the two
//! procedural meshes, in fixed passes of 2^16 rays each: the time per ray
//! (fastest and median pass) and a checksum of the answers.
//!
//! A fixed amount of work, unlike criterion's, so that the instructions it
//! executes can be counted (valgrind's callgrind) and compared between two
//! versions however busy the machine is: the figures of docs/benchmarks.md
//! ("Traversal state in registers") come from this file run in both.
//!
//!     cargo bench --bench traversal -- [PASSES]
//!     valgrind --tool=callgrind target/release/deps/traversal-HASH 1

use std::time::Instant;

use phongref::bvhbench::{self, Mesh, Workloads};

/// Rays per pass, from the middle of each workload's ray list.
const RAYS: usize = 1 << 16;

fn main() {
    let passes = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(20)
        .max(1);
    let meshes = [
        ("icosphere-82k", bvhbench::icosphere(6)),
        ("grid-80k", bvhbench::noisy_grid(200)),
    ];
    for (name, mesh) in &meshes {
        run_mesh(name, mesh, passes);
    }
}

fn run_mesh(name: &str, mesh: &Mesh, passes: usize) {
    let w = Workloads::new(mesh);
    let bvh = match bvhbench::build("cwbvh", mesh, 1) {
        Ok(bvh) => bvh,
        Err(e) => {
            eprintln!("cwbvh: {e}");
            std::process::exit(1);
        }
    };
    for (kind, rays) in [
        ("primary", &w.primary),
        ("shadow", &w.shadow),
        ("incoherent", &w.incoherent),
    ] {
        let n = rays.len().min(RAYS);
        let start = (rays.len() - n) / 2;
        let rays = &rays[start..start + n];
        let mut t = vec![0.0; n];
        let mut hit = vec![false; n];
        let mut times: Vec<f64> = (0..passes)
            .map(|_| {
                let t0 = Instant::now();
                if kind == "shadow" {
                    bvh.occluded(rays, &mut hit)
                } else {
                    bvh.closest(rays, &mut t)
                }
                t0.elapsed().as_secs_f64() * 1e9 / n as f64
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let finite: f64 = t.iter().filter(|x| x.is_finite()).map(|&x| x as f64).sum();
        let hits = hit.iter().filter(|&&h| h).count();
        println!(
            "{name}/{kind}: {:.1} ns/ray fastest, {:.1} median; checksum {finite:.3} + {hits} hits",
            times[0],
            times[times.len() / 2],
        );
    }
}
