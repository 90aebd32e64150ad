//! The BVH benchmark from outside: its workloads follow the definition,
//! its backends agree with the exact one, a peer's disagreement is
//! reported and only phongref's own fails the run, and the command line
//! reports as documented. (The fast path's own guarantees are unit tests of
//! `accel`.)

use crate::common;

use approx::assert_abs_diff_eq;
use glam::{DVec3, Vec3};
use phongref::accel::Ray32;
use phongref::bvhbench::{self, Backend, Frame, Lcg, Measured, Mesh, Row};

use common::{json_object, phongref, stderr, stdout};

/// The mesh of most tests: a closed icosphere (1280 triangles).
fn sphere() -> Mesh {
    bvhbench::icosphere(3)
}

#[test]
fn first_incoherent_rays_follow_the_definition() {
    let mesh = sphere();
    let f = Frame::of(&mesh);
    for i in [0u32, 1, 12345] {
        // The LCG by hand, in u64 arithmetic reduced mod 2^32.
        let mut s = 0x9E37_79B9u64 ^ ((i as u64 * 2_654_435_761) % (1 << 32));
        let mut draw = || {
            s = (s * 1_664_525 + 1_013_904_223) % (1 << 32);
            (s >> 8) as f32 / 16_777_216.0
        };
        let z = 2.0 * draw() - 1.0;
        let phi = 2.0 * std::f32::consts::PI * draw();
        let size = f.bmax - f.bmin;
        let o = [
            f.bmin.x + size.x * draw(),
            f.bmin.y + size.y * draw(),
            f.bmin.z + size.z * draw(),
        ];
        let r = (1.0 - z * z).sqrt();
        let d = [r * phi.cos(), r * phi.sin(), z];
        let ray = bvhbench::incoherent_ray(&f, i);
        assert_eq!(ray.origin, o, "ray {i}");
        assert_eq!(ray.dir, d, "ray {i}");
        assert_eq!((ray.tmin, ray.tmax), (0.0, f32::INFINITY));
    }
    assert_eq!(Lcg::for_ray(0).0, 0x9E37_79B9);
    assert_eq!(bvhbench::incoherent_rays(&f).len(), 1 << 20);
}

#[test]
fn primary_rays_follow_the_definition() {
    let mesh = sphere();
    let f = Frame::of(&mesh);
    // The camera in f64, from the text of docs/bvh-bench.md.
    let (c, r) = (f.c.as_dvec3(), f.r as f64);
    let eye = c + r * DVec3::new(0.0, 0.3, 2.5);
    let fwd = (c - eye).normalize();
    let right = fwd.cross(DVec3::Y).normalize();
    let up = right.cross(fwd);
    let tan = 22.5f64.to_radians().tan();
    for (i, j) in [(0, 0), (1023, 0), (511, 700), (1023, 1023)] {
        let x = 2.0 * (i as f64 + 0.5) / 1024.0 - 1.0;
        let y = 1.0 - 2.0 * (j as f64 + 0.5) / 1024.0;
        let d = (fwd + x * tan * right + y * tan * up).normalize();
        let ray = bvhbench::primary_ray(&f, i, j);
        let origin = Vec3::from(ray.origin).as_dvec3();
        assert_abs_diff_eq!(origin, eye, epsilon = 1e-5 * r);
        let dir = Vec3::from(ray.dir).as_dvec3();
        assert_abs_diff_eq!(dir, d, epsilon = 1e-6);
        assert_eq!((ray.tmin, ray.tmax), (0.0, f32::INFINITY));
    }
    // Tile order visits every pixel once.
    let mut seen = vec![false; 1 << 20];
    for k in 0..1u32 << 20 {
        let (i, j) = bvhbench::tile_pixel(k);
        assert!(!std::mem::replace(&mut seen[(j * 1024 + i) as usize], true));
    }
    assert_eq!(bvhbench::primary_rays(&f).len(), 1 << 20);
}

#[test]
fn shadow_rays_follow_the_definition() {
    let mesh = sphere();
    let f = Frame::of(&mesh);
    let p = bvhbench::primary_ray(&f, 512, 512);
    let shadow = bvhbench::shadow_rays(&f, &[p, p], &[2.0, f32::INFINITY]);
    assert_eq!(shadow.len(), 1, "only hits cast shadow rays");
    let o = Vec3::from(p.origin) + 2.0 * Vec3::from(p.dir);
    let light = f.c + f.r * Vec3::new(1.5, 2.5, 1.5);
    let s = shadow[0];
    assert_abs_diff_eq!(Vec3::from(s.origin), o, epsilon = 1e-6);
    let dir = (light - o).normalize();
    assert_abs_diff_eq!(Vec3::from(s.dir), dir, epsilon = 1e-6);
    assert_eq!(s.tmin, 1e-4 * f.r);
    let tmax = (light - o).length() * (1.0 - 1e-4);
    assert_abs_diff_eq!(s.tmax, tmax, epsilon = 1e-5);
}

/// Hit counts of `b` over the first `n` rays of each workload.
fn counts(b: &dyn Backend, w: &bvhbench::Workloads, n: usize) -> [u64; 3] {
    let closest = |rays: &[Ray32]| {
        let n = n.min(rays.len());
        let mut t = vec![0.0; n];
        b.closest(&rays[..n], &mut t);
        t.iter().filter(|t| t.is_finite()).count() as u64
    };
    let mut occ = vec![false; n.min(w.shadow.len())];
    b.occluded(&w.shadow[..occ.len()], &mut occ);
    [
        closest(&w.primary),
        occ.iter().filter(|&&h| h).count() as u64,
        closest(&w.incoherent),
    ]
}

#[test]
fn backends_agree_on_procedural_meshes() {
    for mesh in [sphere(), bvhbench::noisy_grid(40)] {
        let w = bvhbench::Workloads::new(&mesh);
        let n = 1 << 20;
        let exact = bvhbench::build(bvhbench::REFERENCE, &mesh, 1).unwrap();
        let r = counts(exact.as_ref(), &w, n);
        for name in bvhbench::BACKENDS {
            let b = bvhbench::build(name, &mesh, 1).unwrap();
            let c = counts(b.as_ref(), &w, n);
            assert!(c[0] > 0 && c[2] > 0, "{name}: {c:?}");
            let v = bvhbench::judge(c, r);
            assert!(v.agrees, "{name}: {c:?} vs {r:?} ({v:?})");
            assert_eq!(v.disagreement, None);
        }
    }
}

#[test]
fn judging_names_each_count_beyond_its_tolerance() {
    // Primary within 1e-4 (1 in 10^5), shadow exactly at 1e-3 (agrees),
    // incoherent 2e-3 off.
    let v = bvhbench::judge([100_001, 1_001, 998], [100_000, 1_000, 1_000]);
    assert!(!v.agrees);
    assert_eq!(v.rel, 2e-3);
    let why = v.disagreement.unwrap();
    assert_eq!(
        why,
        "incoherent hits 998 against accel-f64's 1000 (2.0e-3 relative, tolerance 1e-3)"
    );
    let same = bvhbench::judge([5, 6, 7], [5, 6, 7]);
    assert_eq!(
        (same.agrees, same.rel, same.disagreement),
        (true, 0.0, None)
    );
    // A reference count of zero: any hit is a disagreement.
    assert!(!bvhbench::judge([0, 1, 0], [0, 0, 0]).agrees);
}

/// A benchmark row of `backend` with hit counts `c`, judged against `r`.
fn row(backend: &str, c: [u64; 3], r: [u64; 3]) -> Row {
    let multi = Measured {
        primary_mrays: 1.0,
        shadow_mrays: 1.0,
        incoherent_mrays: 1.0,
        counts: c,
    };
    Row {
        backend: backend.into(),
        triangles: 1,
        build_s: 0.0,
        threads: 1,
        single: None,
        multi,
        verdict: bvhbench::judge(c, r),
    }
}

#[test]
fn only_phongrefs_own_backends_fail_the_run() {
    let r = [1000, 1000, 1000];
    let off = [1000, 900, 1000];
    let agreeing = [row("accel-f64", r, r), row("cwbvh", r, r)];
    assert!(bvhbench::own_backends_agree(&agreeing));
    let mut peer_off = agreeing.to_vec();
    peer_off.push(row("obvhs-cwbvh", off, r));
    peer_off.push(row("embree", off, r));
    assert!(bvhbench::own_backends_agree(&peer_off));
    let table = bvhbench::table(&peer_off);
    assert!(
        table.contains("obvhs-cwbvh disagrees with accel-f64: shadow rays occluded 900"),
        "{table}"
    );
    for own in bvhbench::OWN {
        let mut own_off = peer_off.clone();
        own_off.push(row(own, off, r));
        assert!(!bvhbench::own_backends_agree(&own_off), "{own}");
    }
}

/// `mesh` with every coordinate times `s`.
fn scaled(mut mesh: Mesh, s: f32) -> Mesh {
    for p in &mut mesh.positions {
        *p = p.map(|c| c * s);
    }
    mesh
}

/// `mesh` as OBJ text (Rust prints f32s round-trip exact, so the file
/// loads as `mesh`).
fn obj_text(mesh: &Mesh) -> String {
    let mut text = String::new();
    for [x, y, z] in &mesh.positions {
        text += &format!("v {x} {y} {z}\n");
    }
    for t in &mesh.indices {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    text
}

/// Runs `phongref bvh-bench` on one thread, one repetition, over `obj`.
fn bench_cli(obj: &str, extra: &[&str]) -> std::process::Output {
    let dir = common::temp_folder(&[("mesh.obj", obj)]);
    let path = dir.path().join("mesh.obj");
    let mut args = vec!["bvh-bench", "--reps", "1", "--threads", "1"];
    args.extend_from_slice(extra);
    args.push(path.to_str().unwrap());
    phongref(&args)
}

#[test]
fn a_peers_disagreement_is_reported_and_the_run_succeeds() {
    // A grid of radius about 1.4e-3: obvhs' CWBVH clamps every box entry
    // to an absolute 1e-4 (7 % of the radius), so it misses the incoherent
    // rays' nearby hits, which start inside the mesh's box.
    let mesh = scaled(bvhbench::noisy_grid(40), 1e-3);
    let obj = obj_text(&mesh);
    let backends = "cwbvh,obvhs-cwbvh";
    let out = bench_cli(&obj, &["--json", "--backend", backends]);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(rows[0]["backend"], "cwbvh");
    assert_eq!(rows[0]["agrees"], true);
    assert_eq!(rows[0]["disagreement"], serde_json::Value::Null);
    // The reference counts, traced here through the library.
    let w = bvhbench::Workloads::new(&mesh);
    let exact = bvhbench::build("accel-f64", &mesh, 1).unwrap();
    let r = counts(exact.as_ref(), &w, usize::MAX);
    let peer = &rows[1];
    assert_eq!(peer["backend"], "obvhs-cwbvh");
    assert_eq!(peer["agrees"], false, "{peer}");
    let found = peer["incoherent_hits"].as_u64().unwrap();
    assert!(found < r[2], "obvhs finds {found}, accel-f64 {}", r[2]);
    let why = peer["disagreement"].as_str().unwrap();
    let want = format!("incoherent hits {found} against accel-f64's {}", r[2]);
    assert!(why.contains(&want), "{why}");
    assert!(stderr(&out).contains("obvhs-cwbvh disagrees with accel-f64"));
    // The table says it too, and the run still succeeds.
    let out = bench_cli(&obj, &["--backend", backends]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = stdout(&out);
    let line = format!("obvhs-cwbvh disagrees with accel-f64: {want}");
    assert!(table.contains(&line), "{table}");
}

#[test]
fn a_missing_mesh_is_a_clear_error_with_exit_code_2() {
    let err = Mesh::load_obj(std::path::Path::new("/nonexistent/mesh.obj")).unwrap_err();
    assert!(err.to_string().contains("/nonexistent/mesh.obj"), "{err}");
    let out = phongref(&["bvh-bench", "/nonexistent/mesh.obj"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("No such file or directory"));
}

#[test]
fn json_has_exactly_the_keys_of_the_definition() {
    let obj = obj_text(&bvhbench::noisy_grid(8));
    let out = bench_cli(&obj, &["--json", "--backend", "cwbvh"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v = json_object(&out);
    let keys = common::sorted_keys(&v);
    let mut want = vec![
        "backend",
        "triangles",
        "threads",
        "build_s",
        "primary_mrays",
        "shadow_mrays",
        "incoherent_mrays",
        "primary_hits",
        "shadow_occluded",
        "incoherent_hits",
        "agrees",
        "disagreement",
    ];
    want.sort();
    assert_eq!(keys, want);
    assert_eq!(v["triangles"], 128);
    assert_eq!(v["backend"], "cwbvh");
    // Judged against accel-f64, which did not run: traced for the verdict.
    assert_eq!(v["agrees"], true);
    assert_eq!(v["disagreement"], serde_json::Value::Null);
}
