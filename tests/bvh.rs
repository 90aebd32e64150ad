//! The BVH benchmark from outside: its workloads follow the definition,
//! its backends agree, and the command line reports as documented. (The
//! fast path's own guarantees are unit tests of `accel`.)

use approx::assert_abs_diff_eq;
use glam::{DVec3, Vec3};
use phongref::accel::Ray32;
use phongref::bvhbench::{self, Backend, Frame, Lcg, Mesh};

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
        let mut reference = None;
        for name in bvhbench::BACKENDS {
            let b = bvhbench::build(name, &mesh, 1).unwrap();
            let c = counts(b.as_ref(), &w, n);
            assert!(c[0] > 0 && c[2] > 0, "{name}: {c:?}");
            let r = *reference.get_or_insert(c);
            let (rel, ok) = bvhbench::agreement(c, r);
            assert!(ok, "{name}: {c:?} vs {r:?} ({rel:?})");
        }
    }
}

#[test]
fn a_missing_mesh_is_a_clear_error_with_exit_code_2() {
    let err = Mesh::load_obj(std::path::Path::new("/nonexistent/mesh.obj")).unwrap_err();
    assert!(err.to_string().contains("/nonexistent/mesh.obj"), "{err}");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_phongref"))
        .args(["bvh-bench", "/nonexistent/mesh.obj"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("No such file or directory"));
}

#[test]
fn json_has_exactly_the_keys_of_the_definition() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grid.obj");
    let mesh = bvhbench::noisy_grid(8);
    let mut text = String::new();
    for p in &mesh.positions {
        text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in &mesh.indices {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(&path, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_phongref"))
        .args(["bvh-bench", "--json", "--backend", "cwbvh", "--reps", "1"])
        .args(["--threads", "1"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
    keys.sort();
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
    ];
    want.sort();
    assert_eq!(keys, want);
    assert_eq!(v["triangles"], 128);
    assert_eq!(v["backend"], "cwbvh");
}
