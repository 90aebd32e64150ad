//! The WGSL lighting equation (`src/gpu/shaders/equation.wgsl`), run in a
//! compute shader on thousands of shading points, against
//! `lighting::shade::<f32>` on the CPU: every light kind, both specular
//! models, shininess 0 to 1e4, and the points where the contract defines
//! what WGSL leaves undefined (0^0, the spot cone's edge).
//!
//! # The tolerance
//!
//! Both sides evaluate the same f32 expression from the same f32 inputs;
//! they differ only in rounding (the GPU may fuse multiply-adds, and its
//! division, square root, `exp2` and `log2` are not correctly rounded).
//! With ε = 2^-24, per channel:
//!
//! - every product and sum carries a relative error of at most K ε
//!   (K = 32) of the magnitude of the terms summed: `K ε (|emission| +
//!   |ka I_a| + Σ |contribution|)`;
//! - a cosine of unit vectors (N.L, N.H, R.V, the spot's cos φ) is off by
//!   at most δ = 32 ε absolute, and `x^n` is conditioned by it: the power
//!   can be anywhere in `[(x - δ)^n, (x + δ)^n]` (clamped to [0, 1]), which
//!   near x = 1 is a width of about 2 δ n, 0.04 at n = 1e4 (an f32 cosine
//!   cannot resolve such a highlight better). `pow`'s own error adds P ε
//!   absolute (P = 32): with a log2 and exp2 of a few ulps, the absolute
//!   error of `x^n` stays below a few ε for every n, since
//!   `n |ln x| x^n <= 1/e`;
//! - where N.L is within δ of 0, the gate `N.L > 0` may fall either way:
//!   the whole specular term (≤ ks I) and `kd δ I` are allowed; likewise,
//!   on a spot's cone edge (cos φ within δ of cos(cutoff)) the whole
//!   light, except on edges constructed to be exact (cutoff 90, a light
//!   direction with a zero component), where both sides compute cos φ = 0
//!   exactly and must agree to rounding.
//!
//! The points where the contract defines 0^0 = 1 (shininess 0 with a zero
//! specular cosine, spot exponent 0 on the edge) are built so the cosine
//! is exactly 0 on both sides, and are checked to rounding.

#![cfg(feature = "gpu")]

use crate::common;

use phongref::light::{Attenuation, Cone, Emitter, Light};
use phongref::lighting::{self, Environment, Material, Model, ShadingPoint};
use phongref::real::{v3, V3};

const EPS: f64 = f32::EPSILON as f64 / 2.0;
const K: f64 = 32.0;
const DELTA: f64 = 32.0 * EPS;
const P: f64 = 32.0;

/// splitmix64: a small deterministic generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn point(&mut self, r: f64) -> V3<f32> {
        V3::of([self.range(-r, r), self.range(-r, r), self.range(-r, r)])
    }
    /// A unit vector, uniform on the sphere, rounded to f32.
    fn dir(&mut self) -> V3<f32> {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        V3::of([r * phi.cos(), r * phi.sin(), z])
    }
    fn color(&mut self, lo: f64, hi: f64) -> V3<f32> {
        V3::of([self.range(lo, hi), self.range(lo, hi), self.range(lo, hi)])
    }
    /// Shininess from 0 to 1e4: 0, 1 and 1e4 exactly, or log-uniform.
    fn shininess(&mut self) -> f32 {
        match self.next() % 6 {
            0 => 0.0,
            1 => 1.0,
            2 => 1e4,
            _ => 10f64.powf(self.range(-2.0, 4.0)) as f32,
        }
    }
}

/// A light of the given emitter with random colour and attenuation.
fn light(rng: &mut Rng, emitter: Emitter<f32>, samples: u32) -> Light<f32> {
    let attenuation = match rng.next() % 3 {
        0 => [1.0, 0.0, 0.0],
        1 => [1.0, 0.1, 0.02],
        _ => [0.2, 0.0, 0.3],
    };
    Light {
        emitter,
        color: rng.color(0.2, 1.5),
        attenuation: Attenuation {
            k: attenuation.map(|k: f64| k as f32),
        },
        cone: None,
        samples,
    }
}

/// One random light of each kind: point, directional, spot, rect, disk,
/// sphere (`kind` 0 to 5).
fn random_light(rng: &mut Rng, kind: u64) -> Light<f32> {
    let samples = 1 + (rng.next() % 9) as u32;
    match kind {
        0 => {
            let position = rng.point(4.0);
            light(rng, Emitter::Point { position }, 1)
        }
        1 => {
            let to_light = rng.dir();
            Light {
                attenuation: Attenuation { k: [1.0, 0.0, 0.0] },
                ..light(rng, Emitter::Directional { to_light }, 1)
            }
        }
        2 => {
            let position = rng.point(4.0);
            let cutoff = match rng.next() % 4 {
                0 => 90.0f64,
                1 => 180.0,
                _ => rng.range(5.0, 89.0),
            };
            let exponent = [0.0, 1.0, 8.0, 100.0][(rng.next() % 4) as usize];
            Light {
                cone: Some(Cone {
                    axis: rng.dir(),
                    cos_cutoff: (cutoff < 180.0).then(|| cos_cutoff(cutoff)),
                    exponent,
                }),
                ..light(rng, Emitter::Point { position }, 1)
            }
        }
        3 => {
            let corner = rng.point(4.0);
            let (u, v) = (rng.dir(), rng.dir());
            light(
                rng,
                Emitter::Rect {
                    corner,
                    edge_u: u * 1.5,
                    edge_v: v * 0.7,
                },
                samples,
            )
        }
        4 => {
            let center = rng.point(4.0);
            let u = rng.dir();
            let w = u
                .cross(rng.dir())
                .try_normalize()
                .unwrap_or(v3(0.0, 0.0, 1.0));
            let v = w.cross(u);
            light(
                rng,
                Emitter::Disk {
                    center,
                    u,
                    v,
                    radius: 0.8,
                },
                samples,
            )
        }
        _ => {
            let center = rng.point(4.0);
            light(
                rng,
                Emitter::Sphere {
                    center,
                    radius: 0.5,
                },
                samples,
            )
        }
    }
}

/// cos(cutoff) in f32, exactly 0 at 90 degrees as the scene loader gives.
fn cos_cutoff(degrees: f64) -> f32 {
    if degrees == 90.0 {
        0.0
    } else {
        degrees.to_radians().cos() as f32
    }
}

fn random_material(rng: &mut Rng) -> Material<f32> {
    Material {
        ka: rng.color(0.0, 0.3),
        kd: rng.color(0.0, 0.9),
        ks: if rng.next().is_multiple_of(5) {
            V3::zero()
        } else {
            rng.color(0.0, 1.0)
        },
        shininess: rng.shininess(),
        emission: if rng.next().is_multiple_of(4) {
            rng.color(0.0, 0.2)
        } else {
            V3::zero()
        },
    }
}

/// One comparison: lights, materials and points, and whether the
/// decisions at the points are exact (no flip allowed).
struct Case {
    name: String,
    model: Model,
    ambient: V3<f32>,
    lights: Vec<Light<f32>>,
    materials: Vec<Material<f32>>,
    points: Vec<(ShadingPoint<f32>, u32)>,
    exact: bool,
}

/// The rasterizer's fixed sample positions (any fixed set would do: both
/// sides get the same).
fn sample_uv(lights: &[Light<f32>]) -> Vec<Vec<[f32; 2]>> {
    lights
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let n = l.samples.max(1);
            (0..n)
                .map(|s| phongref::raster::light_sample_uv(i, s, n).map(|x| x as f32))
                .collect()
        })
        .collect()
}

fn cpu(case: &Case, uv: &[Vec<[f32; 2]>]) -> Vec<V3<f32>> {
    let env = Environment {
        lights: &case.lights,
        ambient: case.ambient,
        model: case.model,
    };
    case.points
        .iter()
        .map(|(sp, m)| {
            lighting::shade(
                sp,
                &case.materials[*m as usize],
                &env,
                |l, s| uv[l][s as usize],
                |_, _, _| 1.0,
            )
        })
        .collect()
}

/// The width of the interval `x^n` can take for a base within `DELTA` of
/// `x` (all clamped to [0, 1]), plus pow's own `P ε`.
fn pow_spread(x: f64, n: f64) -> f64 {
    if n == 0.0 {
        return 0.0;
    }
    let x = x.clamp(0.0, 1.0);
    let at = x.powf(n);
    let lo = (x - DELTA).max(0.0).powf(n);
    let hi = (x + DELTA).min(1.0).powf(n);
    (at - lo).max(hi - at) + P * EPS
}

/// The tolerance of the module documentation, per channel, at one point.
fn tolerance(case: &Case, uv: &[Vec<[f32; 2]>], sp: &ShadingPoint<f32>, m: u32) -> [f64; 3] {
    let m: Material<f64> = case.materials[m as usize].cast();
    let (p, n, view) = (sp.p.cast::<f64>(), sp.n.cast::<f64>(), sp.v.cast::<f64>());
    let ambient = case.ambient.cast::<f64>();
    let mut tol = (m.emission.map(f64::abs) + m.ka.mul_elem(ambient).map(f64::abs)) * (K * EPS);
    for (i, light32) in case.lights.iter().enumerate() {
        let light: Light<f64> = light32.cast();
        let count = if light.is_area() {
            light.samples.max(1)
        } else {
            1
        };
        let mut sum = V3::zero();
        for s in 0..count {
            let [a, b] = uv[i][s as usize];
            let inc = light.incident(p, [f64::from(a), f64::from(b)]);
            // The intensity without the cone, and the cone's cosine.
            let (unconed, cone) = match (&light.cone, light.sample_point([0.0; 2])) {
                (Some(c), Some(_)) => {
                    let q = light.sample_point([f64::from(a), f64::from(b)]).unwrap();
                    let d = (q - p).length();
                    let i0 = light.color * light.attenuation.factor(d);
                    (
                        i0,
                        c.cos_cutoff
                            .map(|cc| (-inc.dir.dot(c.axis), cc, c.exponent)),
                    )
                }
                _ => (inc.intensity, None),
            };
            let ndl = n.dot(inc.dir);
            let spec = if ndl > 0.0 && !m.ks.is_zero() {
                lighting::specular_factor(case.model, n, view, inc.dir, ndl, m.shininess)
            } else {
                0.0
            };
            let cosine = specular_cosine(case.model, n, view, inc.dir, ndl);
            let reflect = m.kd * ndl.max(0.0) + m.ks * spec;
            let mut t = reflect.mul_elem(inc.intensity) * (K * EPS);
            if ndl > -DELTA {
                t = t + m.ks.mul_elem(inc.intensity) * pow_spread(cosine, m.shininess);
            }
            if ndl.abs() <= DELTA {
                t = t + (m.kd * DELTA + m.ks).mul_elem(inc.intensity);
            }
            if let Some((cos_phi, cos_cutoff, exponent)) = cone {
                if cos_phi >= cos_cutoff - DELTA {
                    let whole = (m.kd * ndl.max(0.0) + m.ks).mul_elem(unconed);
                    t = t + whole * pow_spread(cos_phi, exponent);
                    if !case.exact && (cos_phi - cos_cutoff).abs() <= DELTA {
                        t = t + whole * (1.0 + K * EPS);
                    }
                }
            }
            sum = sum + t;
        }
        tol = tol + sum / count as f64;
    }
    [tol.x, tol.y, tol.z]
}

/// The cosine the specular power takes (before clamping).
fn specular_cosine(model: Model, n: V3<f64>, v: V3<f64>, l: V3<f64>, ndl: f64) -> f64 {
    match model {
        Model::Blinn => (l + v).try_normalize().map_or(0.0, |h| n.dot(h)),
        Model::Phong => (n * (2.0 * ndl) - l).dot(v),
    }
}

/// Runs a case on both sides and checks every channel of every point;
/// gives the largest difference and the largest share of the tolerance.
fn check(gpu: &phongref::gpu::Gpu, case: &Case) -> (f64, f64) {
    let uv = sample_uv(&case.lights);
    let env = Environment {
        lights: &case.lights,
        ambient: case.ambient,
        model: case.model,
    };
    let got = phongref::gpu::evaluate(
        gpu,
        &env,
        &case.materials,
        |l, s| uv[l][s as usize],
        &case.points,
    )
    .expect("the GPU evaluates");
    let want = cpu(case, &uv);
    let (mut worst, mut share) = (0.0f64, 0.0f64);
    for (k, ((sp, m), (g, c))) in case.points.iter().zip(got.iter().zip(&want)).enumerate() {
        let tol = tolerance(case, &uv, sp, *m);
        let (g, c) = (g.to_f64(), c.to_f64());
        for ch in 0..3 {
            let diff = (g[ch] - c[ch]).abs();
            assert!(
                diff <= tol[ch],
                "{}: point {k} ({sp:?}, material {m}) channel {ch}: GPU {} CPU {} differ by {diff:.3e} > {:.3e}",
                case.name,
                g[ch],
                c[ch],
                tol[ch]
            );
            worst = worst.max(diff);
            share = share.max(diff / tol[ch]);
        }
    }
    (worst, share)
}

fn random_case(seed: u64, kinds: &[u64], model: Model, points: usize) -> Case {
    let mut rng = Rng(seed);
    let lights: Vec<Light<f32>> = kinds.iter().map(|&k| random_light(&mut rng, k)).collect();
    let materials: Vec<Material<f32>> = (0..8).map(|_| random_material(&mut rng)).collect();
    let points = (0..points)
        .map(|_| {
            let sp = ShadingPoint {
                p: rng.point(2.0),
                n: rng.dir(),
                v: rng.dir(),
            };
            (sp, (rng.next() % 8) as u32)
        })
        .collect();
    Case {
        name: format!("kinds {kinds:?}, {model:?}, seed {seed}"),
        model,
        ambient: rng.color(0.0, 0.3),
        lights,
        materials,
        points,
        exact: false,
    }
}

/// Thousands of random points: each light kind alone and all together,
/// both models.
#[test]
fn the_wgsl_equation_matches_the_cpu_at_random_points() {
    let Some(gpu) = common::gpu::gpu("the_wgsl_equation_matches_the_cpu_at_random_points") else {
        return;
    };
    let sets: [&[u64]; 7] = [&[0], &[1], &[2], &[3], &[4], &[5], &[0, 1, 2, 3, 4, 5]];
    let (mut worst, mut share, mut points) = (0.0f64, 0.0f64, 0);
    for (i, kinds) in sets.iter().enumerate() {
        for (j, model) in [Model::Blinn, Model::Phong].into_iter().enumerate() {
            let case = random_case(1 + 2 * i as u64 + j as u64, kinds, model, 1500);
            let (w, s) = check(gpu, &case);
            (worst, share, points) = (worst.max(w), share.max(s), points + case.points.len());
        }
    }
    println!("{points} points: largest difference {worst:.3e}, largest share of the tolerance {share:.3}");
    assert!(points >= 20_000);
}

/// Points on spot cones' edges: random axes and cutoffs (where the
/// rounding of cos φ may put the point on either side), and the exact
/// edges of 90-degree cones, with exponent 0 (0^0 = 1: fully lit) and 3
/// (0^3 = 0: dark).
#[test]
fn spot_cone_edges_follow_the_contract() {
    let Some(gpu) = common::gpu::gpu("spot_cone_edges_follow_the_contract") else {
        return;
    };
    let mut rng = Rng(99);
    let materials: Vec<Material<f32>> = (0..4).map(|_| random_material(&mut rng)).collect();
    // Random edges.
    for model in [Model::Blinn, Model::Phong] {
        for _ in 0..200 {
            let spot = random_light(&mut rng, 2);
            let Some(cone) = spot.cone.filter(|c| c.cos_cutoff.is_some()) else {
                continue;
            };
            let Emitter::Point { position } = spot.emitter else {
                unreachable!("a spot is a point light")
            };
            // A direction at exactly the cutoff angle from the axis.
            let axis = cone.axis.cast::<f64>();
            let side = axis.cross(rng.dir().cast()).try_normalize().unwrap();
            let c = f64::from(cone.cos_cutoff.unwrap());
            let d = axis * c + side * (1.0 - c * c).max(0.0).sqrt();
            let points = (0..10)
                .map(|_| {
                    let p = (position.cast::<f64>() + d * rng.range(0.5, 3.0)).cast();
                    let n = (position - p).try_normalize().unwrap();
                    (ShadingPoint { p, n, v: rng.dir() }, (rng.next() % 4) as u32)
                })
                .collect();
            let case = Case {
                name: format!("random cone edge, {model:?}"),
                model,
                ambient: V3::zero(),
                lights: vec![spot],
                materials: materials.clone(),
                points,
                exact: false,
            };
            check(gpu, &case);
        }
    }
    // Exact edges: a cone of 90 degrees pointing down, points level with
    // the light, so that L.y = 0 and cos φ = 0 = cos(cutoff) on both sides.
    for (exponent, lit) in [(0.0f32, true), (3.0, false)] {
        let spot = Light {
            emitter: Emitter::Point {
                position: v3(0.0, 2.0, 0.0),
            },
            color: V3::splat(1.0),
            attenuation: Attenuation { k: [1.0, 0.0, 0.0] },
            cone: Some(Cone {
                axis: v3(0.0, -1.0, 0.0),
                cos_cutoff: Some(0.0),
                exponent,
            }),
            samples: 1,
        };
        let points: Vec<(ShadingPoint<f32>, u32)> = (0..500)
            .map(|_| {
                let p = v3(
                    rng.range(-3.0, 3.0) as f32,
                    2.0,
                    rng.range(-3.0, 3.0) as f32,
                );
                let n = (spot_position() - p + v3(0.0, 0.5, 0.0))
                    .try_normalize()
                    .unwrap();
                (ShadingPoint { p, n, v: rng.dir() }, (rng.next() % 4) as u32)
            })
            .collect();
        let case = Case {
            name: format!("exact 90-degree edge, exponent {exponent}"),
            model: Model::Blinn,
            ambient: V3::zero(),
            lights: vec![spot],
            materials: materials.clone(),
            points,
            exact: true,
        };
        check(gpu, &case);
        // The CPU's values are the contract's: lit (0^0 = 1) or only the
        // material's emission (ambient is 0).
        let uv = sample_uv(&case.lights);
        let lit_points = cpu(&case, &uv)
            .iter()
            .zip(&case.points)
            .filter(|(c, (_, m))| **c != case.materials[*m as usize].emission)
            .count();
        if lit {
            assert!(lit_points > 400, "{lit_points} of 500 lit");
        } else {
            assert_eq!(lit_points, 0);
        }
    }
}

fn spot_position() -> V3<f32> {
    v3(0.0, 2.0, 0.0)
}

/// Shininess 0 where the specular cosine is exactly 0: the contract's
/// 0^0 = 1 gives the whole `ks I` on both sides (WGSL's pow(0, 0) is
/// undefined, exp2(0 * -inf) = NaN on many GPUs).
#[test]
fn zero_to_the_zero_is_one_in_both_models() {
    let Some(gpu) = common::gpu::gpu("zero_to_the_zero_is_one_in_both_models") else {
        return;
    };
    let l = v3(0.6f32, 0.0, 0.8);
    let light = Light {
        emitter: Emitter::Directional { to_light: l },
        color: v3(1.0, 0.8, 0.6),
        attenuation: Attenuation { k: [1.0, 0.0, 0.0] },
        cone: None,
        samples: 1,
    };
    let material = Material {
        ka: V3::zero(),
        kd: V3::splat(0.25),
        ks: V3::splat(0.5),
        shininess: 0.0,
        emission: V3::zero(),
    };
    let n = v3(0.0, 0.0, 1.0);
    // Blinn: L + V has no z, so N.H = 0. Phong: R = (-0.6, 0, 0.8), so
    // R.V = 0 for V = y.
    for (model, v) in [
        (Model::Blinn, v3(0.6, 0.0, -0.8)),
        (Model::Phong, v3(0.0, 1.0, 0.0)),
    ] {
        let mut rng = Rng(7);
        let points = (0..100)
            .map(|_| {
                (
                    ShadingPoint {
                        p: rng.point(2.0),
                        n,
                        v,
                    },
                    0,
                )
            })
            .collect();
        let case = Case {
            name: format!("0^0, {model:?}"),
            model,
            ambient: V3::zero(),
            lights: vec![light],
            materials: vec![material],
            points,
            exact: true,
        };
        check(gpu, &case);
        let env = Environment {
            lights: &case.lights,
            ambient: V3::zero(),
            model,
        };
        let uv = sample_uv(&case.lights);
        let got = phongref::gpu::evaluate(
            gpu,
            &env,
            &case.materials,
            |a, s| uv[a][s as usize],
            &case.points,
        )
        .unwrap();
        // (kd N.L + ks 0^0) I = (0.25 * 0.8 + 0.5) I, to f32 rounding.
        for g in got {
            let want = light.color * (0.25 * 0.8 + 0.5);
            for (a, b) in g.to_f64().iter().zip(want.to_f64()) {
                assert!((a - b).abs() < 1e-6, "{model:?}: {a} against {b}");
            }
        }
    }
}
