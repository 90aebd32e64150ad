//! The equation in lanes against the scalar equation: the same bits,
//! lane by lane, for every kind of light, both specular models, zero and
//! non-zero specular coefficients, points that face a light and points
//! that do not.

use super::*;
use crate::bvhbench::Lcg;
use crate::light::{Attenuation, Cone};
use crate::real::v3;

struct Gen(Lcg);

impl Gen {
    fn u(&mut self) -> f64 {
        self.0.next_f32() as f64
    }
    fn signed(&mut self) -> f64 {
        2.0 * self.u() - 1.0
    }
    fn vec<R: Real>(&mut self, scale: f64) -> V3<R> {
        v3(self.signed(), self.signed(), self.signed())
            .map(|c: f64| c * scale)
            .cast()
    }
    fn unit<R: Real>(&mut self) -> V3<R> {
        let v: V3<f64> = self.vec(1.0);
        v.try_normalize().unwrap_or(v3(0.0, 0.0, 1.0)).cast()
    }
    fn light<R: Real>(&mut self, kind: u32) -> Light<R> {
        let emitter = match kind {
            0 => Emitter::Point {
                position: self.vec(3.0),
            },
            1 => Emitter::Directional {
                to_light: self.unit(),
            },
            2 => Emitter::Rect {
                corner: self.vec(3.0),
                edge_u: self.vec(1.0),
                edge_v: self.vec(1.0),
            },
            _ => Emitter::Sphere {
                center: self.vec(3.0),
                radius: R::of(0.5),
            },
        };
        let spot = kind == 0 && self.u() < 0.5;
        Light {
            emitter,
            color: v3(self.u() * 2.0, self.u(), 5.0 * self.u()).cast(),
            attenuation: Attenuation {
                k: [1.0, self.u(), self.u()].map(R::of),
            },
            cone: spot.then(|| Cone {
                axis: self.unit(),
                cos_cutoff: Some(R::of(self.signed())),
                exponent: R::of(8.0 * self.u()),
            }),
            samples: if kind >= 2 { 3 } else { 1 },
        }
    }
    fn material<R: Real>(&mut self) -> Material<R> {
        let shininess = [0.0, 1.0, 7.5, 200.0][(self.u() * 4.0) as usize % 4];
        let ks = if self.u() < 0.3 { 0.0 } else { self.u() };
        Material {
            ka: V3::splat(R::of(self.u())),
            kd: v3(self.u(), self.u(), self.u()).cast(),
            ks: V3::splat(R::of(ks)),
            shininess: R::of(shininess),
            emission: V3::splat(R::of(0.1 * self.u())),
        }
    }
}

/// Lane `j` of `shade_lanes` against `shade_with` at point `j`, for
/// `cases` random scenes.
fn lanes_match_scalar<R: Real, K: Kernel, const N: usize>(cases: u32) {
    let mut g = Gen(Lcg(7));
    for case in 0..cases {
        let lights: Vec<Light<R>> = (0..1 + case % 3)
            .map(|_| {
                let kind = (g.u() * 4.0) as u32;
                g.light(kind)
            })
            .collect();
        let env = Environment {
            lights: &lights,
            ambient: V3::splat(R::of(0.2)),
            model: if case % 2 == 0 {
                Model::Blinn
            } else {
                Model::Phong
            },
        };
        let m = g.material();
        let mut pts = PointLanes::<R, N>::default();
        for j in 0..N {
            pts.p.set(j, g.vec(1.0));
            pts.n.set(j, g.unit());
            pts.v.set(j, g.unit());
        }
        let uv = |l: usize, s: u32| [R::of((l as f64 + 0.25) / 4.0), R::of(s as f64 / 3.0)];
        let lanes = shade_lanes::<R, K, N>(&pts, &m, &env, uv);
        for j in 0..N {
            let sp = ShadingPoint {
                p: pts.p.get(j),
                n: pts.n.get(j),
                v: pts.v.get(j),
            };
            let one = shade_with::<R, K>(
                &sp,
                &m,
                &env,
                |l, s| Some(uv(l, s)),
                |_, _| None,
                |_, _, _| R::one(),
            );
            let bits = |v: V3<R>| v.to_f64().map(f64::to_bits);
            assert_eq!(
                bits(lanes.get(j)),
                bits(one),
                "case {case} lane {j}: {:?} against {one:?}",
                lanes.get(j)
            );
        }
    }
}

#[test]
fn lanes_give_the_scalar_bits_in_f32() {
    lanes_match_scalar::<f32, General, 4>(3000);
    lanes_match_scalar::<f32, General, 1>(1000);
    lanes_match_scalar::<f32, Terms<true, false, true, false, false>, 4>(500);
    lanes_match_scalar::<f32, Terms<false, false, false, false, false>, 4>(500);
}

#[test]
fn lanes_give_the_scalar_bits_in_f64() {
    lanes_match_scalar::<f64, General, 4>(3000);
}

/// A test that could not fail would prove nothing: the scenes above do
/// light their points, with and without specular highlights.
#[test]
fn the_random_scenes_are_lit() {
    let mut g = Gen(Lcg(7));
    let lights = [g.light::<f32>(0), g.light(1)];
    let env = Environment {
        lights: &lights,
        ambient: V3::zero(),
        model: Model::Blinn,
    };
    let m = g.material();
    let mut lit = 0;
    for _ in 0..200 {
        let sp = ShadingPoint {
            p: g.vec(1.0),
            n: g.unit(),
            v: g.unit(),
        };
        let c = shade_with::<f32, General>(
            &sp,
            &m,
            &env,
            |_, _| Some([0.5; 2]),
            |_, _| None,
            |_, _, _| 1.0,
        );
        lit += (c.x > m.emission.x) as u32;
    }
    assert!(lit > 20, "{lit} of 200 points lit");
}
