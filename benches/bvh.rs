//! Criterion benchmarks of the BVH: build, and the three workloads of
//! docs/bvh-bench.md (a slice of each, so an iteration stays short) on
//! procedural meshes, and on `$PHONGREF_BENCH_MESH` when it names an OBJ.
//! The renderer's fast path (`cwbvh`) runs always; Embree too with
//! `--features embree`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use phongref::accel::Ray32;
use phongref::bvhbench::{self, Backend, Mesh, Workloads};

/// Rays per iteration, from the middle of each workload's ray list.
const SLICE: usize = 1 << 14;

fn meshes() -> Vec<(String, Mesh)> {
    let mut m = vec![
        ("icosphere-82k".to_string(), bvhbench::icosphere(6)),
        ("grid-80k".to_string(), bvhbench::noisy_grid(200)),
    ];
    if let Ok(path) = std::env::var("PHONGREF_BENCH_MESH") {
        match Mesh::load_obj(std::path::Path::new(&path)) {
            Ok(mesh) => m.push((path, mesh)),
            Err(e) => eprintln!("PHONGREF_BENCH_MESH: {e}"),
        }
    }
    m
}

fn backends() -> Vec<&'static str> {
    bvhbench::BACKENDS
        .iter()
        .copied()
        .filter(|b| matches!(*b, "cwbvh" | "embree"))
        .collect()
}

fn middle(rays: &[Ray32]) -> &[Ray32] {
    let start = rays.len().saturating_sub(SLICE) / 2;
    &rays[start..(start + SLICE).min(rays.len())]
}

fn bench(c: &mut Criterion) {
    for (name, mesh) in meshes() {
        let w = Workloads::new(&mesh);
        let mut g = c.benchmark_group(format!("bvh/{name}"));
        g.sample_size(10);
        for backend in backends() {
            g.bench_function(BenchmarkId::new("build", backend), |b| {
                b.iter(|| bvhbench::build(backend, &mesh, 1).expect("backend builds"))
            });
            let bvh = bvhbench::build(backend, &mesh, 1).expect("backend builds");
            workloads(&mut g, backend, bvh.as_ref(), &w);
        }
        g.finish();
    }
}

fn workloads(
    g: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    backend: &str,
    bvh: &dyn Backend,
    w: &Workloads,
) {
    for (kind, rays) in [
        ("primary", middle(&w.primary)),
        ("shadow", middle(&w.shadow)),
        ("incoherent", middle(&w.incoherent)),
    ] {
        g.throughput(Throughput::Elements(rays.len() as u64));
        let mut t = vec![0.0; rays.len()];
        let mut hit = vec![false; rays.len()];
        g.bench_function(BenchmarkId::new(kind, backend), |b| {
            b.iter(|| {
                if kind == "shadow" {
                    bvh.occluded(rays, &mut hit)
                } else {
                    bvh.closest(rays, &mut t)
                }
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
