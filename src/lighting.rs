//! The lighting equation of docs/scene-format.md, and nothing else.
//!
//! ```text
//! color = emission + ka * I_a
//!       + sum_l  vis_l * f_att(d) * f_spot * I_l * ( kd * max(0, N.L) + spec )
//! spec  = ks * max(0, N.H)^n,  H = normalize(L + V)      (blinn)
//! spec  = ks * max(0, R.V)^n,  R = 2 (N.L) N - L         (phong)
//! spec  = 0 where N.L <= 0
//! ```
//!
//! Generic over [`Real`]: the ray caster calls it in `f64`, the rasterizer in
//! `f32`. Visibility is a callback, so the ray caster traces shadow rays and
//! the rasterizer answers 1.
//!
//! `shade_lanes` is the same equation at several points at once, step by
//! step in arrays of lanes so that it vectorises: the rasterizer's, with the
//! bits of `shade_with` in every lane (`lighting/tests.rs`).

use std::array::from_fn;

use crate::light::{Emitter, Incident, Light};
use crate::real::{Lanes3, Real, V3};

/// Which specular term the scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Blinn-Phong: `(N.H)^n`.
    #[default]
    Blinn,
    /// Phong: `(R.V)^n`.
    Phong,
}

/// Surface coefficients of the empirical model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material<R> {
    /// Ambient reflectance `k_a`.
    pub ka: V3<R>,
    /// Diffuse reflectance `k_d`.
    pub kd: V3<R>,
    /// Specular reflectance `k_s`.
    pub ks: V3<R>,
    /// Specular exponent `n >= 0`.
    pub shininess: R,
    /// Emitted colour, added unlit.
    pub emission: V3<R>,
}

impl<R: Real> Material<R> {
    /// OpenGL's default material: ka 0.2, kd 0.8, ks 0, n 0, no emission.
    pub fn opengl_default() -> Self {
        Material {
            ka: V3::splat(R::of(0.2)),
            kd: V3::splat(R::of(0.8)),
            ks: V3::zero(),
            shininess: R::zero(),
            emission: V3::zero(),
        }
    }
    /// The same material in another precision.
    pub fn cast<S: Real>(&self) -> Material<S> {
        Material {
            ka: self.ka.cast(),
            kd: self.kd.cast(),
            ks: self.ks.cast(),
            shininess: S::saturating(self.shininess.to_f64()),
            emission: self.emission.cast(),
        }
    }
}

/// The specular factor `max(0, N.H)^n` or `max(0, R.V)^n` for unit `n`, `v`,
/// `l` with `n_dot_l = N.L > 0`.
///
/// Where `L = -V` the halfway vector has no direction; the factor is then 0.
pub fn specular_factor<R: Real>(
    model: Model,
    n: V3<R>,
    v: V3<R>,
    l: V3<R>,
    n_dot_l: R,
    shininess: R,
) -> R {
    match specular_cosine(model, n, v, l, n_dot_l) {
        Some(cosine) => cosine.power(shininess),
        None => R::zero(),
    }
}

/// The cosine [`specular_factor`] raises to the power `n`, `N.H` or
/// `R.V` held in [0, 1]; `None` where `L = -V`.
#[inline(always)]
fn specular_cosine<R: Real>(model: Model, n: V3<R>, v: V3<R>, l: V3<R>, n_dot_l: R) -> Option<R> {
    let cosine = match model {
        Model::Blinn => n.dot((l + v).try_normalize()?),
        Model::Phong => {
            let two = R::one() + R::one();
            let r = n * (two * n_dot_l) - l;
            r.dot(v)
        }
    };
    // Rounding can push a cosine of unit vectors just past 1; clamp so a huge
    // exponent cannot overflow.
    Some(cosine.max(R::zero()).min(R::one()))
}

/// `kd max(0, N.L) + spec`, times the incident intensity: the unshadowed
/// contribution of one light sample. Zero where `N.L <= 0`.
pub fn direct<R: Real>(
    m: &Material<R>,
    model: Model,
    n: V3<R>,
    v: V3<R>,
    inc: &Incident<R>,
) -> V3<R> {
    direct_with(m, model, n, v, inc, true)
}

/// [`direct`], with the specular term left out unless `specular`.
///
/// Always inlined: called per pixel by the rasterizer's Phong mode, where
/// a call costs a quarter of the frame (docs/benchmarks.md, "The
/// restructuring of issue 14"); inlining changes no operation, so no bit.
#[inline(always)]
fn direct_with<R: Real>(
    m: &Material<R>,
    model: Model,
    n: V3<R>,
    v: V3<R>,
    inc: &Incident<R>,
    specular: bool,
) -> V3<R> {
    let n_dot_l = n.dot(inc.dir);
    if n_dot_l <= R::zero() {
        return V3::zero();
    }
    if !specular {
        return (m.kd * n_dot_l).mul_elem(inc.intensity);
    }
    let spec = if m.ks.is_zero() {
        R::zero()
    } else {
        specular_factor(model, n, v, inc.dir, n_dot_l, m.shininess)
    };
    reflected(m, n_dot_l, spec, inc.intensity)
}

/// `(kd N.L + ks spec) I`: what a light sample reflects, given its cosine,
/// specular factor and intensity.
#[inline(always)]
fn reflected<R: Real>(m: &Material<R>, n_dot_l: R, spec: R, intensity: V3<R>) -> V3<R> {
    let reflect = m.kd * n_dot_l + m.ks * spec;
    reflect.mul_elem(intensity)
}

/// Everything the equation needs about the point being shaded.
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint<R> {
    /// World position.
    pub p: V3<R>,
    /// Unit shading normal, already flipped for two-sided back faces.
    pub n: V3<R>,
    /// Unit vector from the point toward the eye.
    pub v: V3<R>,
}

/// Where the lighting of one evaluation comes from.
pub struct Environment<'a, R> {
    /// All lights of the scene.
    pub lights: &'a [Light<R>],
    /// The scene's ambient light `I_a`.
    pub ambient: V3<R>,
    /// The specular model.
    pub model: Model,
}

/// Which terms of the equation a kernel evaluates: the scene plan picks a
/// kernel whose terms the scene needs, and the compiler removes the rest.
/// Every kernel computes the same bits wherever its terms suffice.
pub(crate) trait Kernel: Send + Sync + 'static {
    /// Evaluate the specular term (some material has `ks > 0`).
    const SPECULAR: bool;
    /// Evaluate spot cones (some light is a spot).
    const SPOT: bool;
    /// Evaluate distance attenuation (some light's is not `[1, 0, 0]`).
    const ATTENUATION: bool;
    /// Sample area lights (some light is a rect, disk or sphere).
    const AREA: bool;
    /// Ask for visibility (some light can be occluded).
    const SHADOWS: bool;
}

/// A kernel with the given terms.
pub(crate) struct Terms<
    const SPECULAR: bool,
    const SPOT: bool,
    const ATTENUATION: bool,
    const AREA: bool,
    const SHADOWS: bool,
>;

impl<const S: bool, const P: bool, const A: bool, const R: bool, const V: bool> Kernel
    for Terms<S, P, A, R, V>
{
    const SPECULAR: bool = S;
    const SPOT: bool = P;
    const ATTENUATION: bool = A;
    const AREA: bool = R;
    const SHADOWS: bool = V;
}

/// The general kernel: every term.
pub(crate) type General = Terms<true, true, true, true, true>;

/// The full equation at one point, every term evaluated.
///
/// `sample_uv(light, sample)` gives the position in [0, 1)^2 of area-light
/// sample `sample` of light `light` (it is not called for other lights);
/// `visibility(light, sample, incident)` gives `vis` in [0, 1] (`sample`
/// is 0 but for area lights) and is called only
/// where the unshadowed contribution is non-zero, so no shadow ray is wasted
/// on a light that cannot contribute.
///
/// The result is the equation's own value: it may be infinite where the
/// products overflow `R` (light intensities are held at `R::MAX`, so a zero
/// coefficient still gives 0, never `inf * 0`), and for validated input it
/// is never NaN. Whoever stores it into an image repairs and counts what the
/// image cannot hold ([`crate::film::Repairs`]).
pub fn shade<R: Real>(
    sp: &ShadingPoint<R>,
    m: &Material<R>,
    env: &Environment<R>,
    mut sample_uv: impl FnMut(usize, u32) -> [R; 2],
    visibility: impl FnMut(usize, u32, &Incident<R>) -> R,
) -> V3<R> {
    let uv = |l, s| Some(sample_uv(l, s));
    shade_with::<R, General>(sp, m, env, uv, |_, _| None, visibility)
}

/// The equation with only the terms of kernel `K`: identical to [`shade`]
/// for a scene that needs no more than those terms. `sample_uv` may
/// answer `None` to stop sampling a light (cancelled work, whose value is
/// then thrown away). `toward(light, sample)` may give the direction and
/// distance to that sample from `sp.p` if the caller has them already
/// (from [`crate::light::Light::toward`], so the same values); `None`
/// computes them.
pub(crate) fn shade_with<R: Real, K: Kernel>(
    sp: &ShadingPoint<R>,
    m: &Material<R>,
    env: &Environment<R>,
    mut sample_uv: impl FnMut(usize, u32) -> Option<[R; 2]>,
    mut toward: impl FnMut(usize, u32) -> Option<(V3<R>, R)>,
    mut visibility: impl FnMut(usize, u32, &Incident<R>) -> R,
) -> V3<R> {
    let mut color = m.emission + m.ka.mul_elem(env.ambient);
    for (index, light) in env.lights.iter().enumerate() {
        let area = K::AREA && light.is_area();
        let count = if area { light.samples.max(1) } else { 1 };
        let mut sum = V3::zero();
        for s in 0..count {
            let uv = if area {
                // No position: the caller gives up (its work was
                // cancelled), so the value no longer matters.
                let Some(uv) = sample_uv(index, s) else {
                    break;
                };
                uv
            } else {
                [R::zero(); 2]
            };
            let (dir, dist) = toward(index, s).unwrap_or_else(|| light.toward(sp.p, uv));
            let inc = light.incident_toward(dir, dist, K::SPOT, K::ATTENUATION);
            let c = direct_with(m, env.model, sp.n, sp.v, &inc, K::SPECULAR);
            if c.is_zero() {
                continue;
            }
            let vis = if K::SHADOWS {
                visibility(index, s, &inc)
            } else {
                R::one()
            };
            if vis > R::zero() {
                sum = sum + c * vis;
            }
        }
        color = color + sum / R::of(count as f64);
    }
    // Not saturated here: a value beyond the image's range (or a NaN, which
    // validated input never gives) is repaired and counted where it is
    // stored ([`crate::film::Repairs`]).
    color
}

/// `N` shading points in lanes ([`ShadingPoint`]'s fields, lane by lane).
#[derive(Clone, Copy, Debug)]
pub(crate) struct PointLanes<R, const N: usize> {
    /// World positions.
    pub p: Lanes3<R, N>,
    /// Unit shading normals.
    pub n: Lanes3<R, N>,
    /// Unit vectors toward the eye.
    pub v: Lanes3<R, N>,
}

impl<R: Real, const N: usize> Default for PointLanes<R, N> {
    fn default() -> Self {
        let zero = Lanes3::default();
        PointLanes {
            p: zero,
            n: zero,
            v: zero,
        }
    }
}

/// [`shade_with`] at `N` points of one material at once, unshadowed (every
/// visibility 1) and with the same area-light samples for every point (the
/// rasterizer's case): lane `j` of the result has the bits [`shade_with`]
/// gives for lane `j` of `pts`. The straight-line arithmetic runs on all
/// lanes, where it vectorises; each branch of the scalar equation becomes
/// a choice per lane, made after the lane has computed both sides; the
/// specular powers of the lanes are taken at once ([`Real::power_lanes`]).
#[inline(always)]
pub(crate) fn shade_lanes<R: Real, K: Kernel, const N: usize>(
    pts: &PointLanes<R, N>,
    m: &Material<R>,
    env: &Environment<R>,
    mut sample_uv: impl FnMut(usize, u32) -> [R; 2],
) -> Lanes3<R, N> {
    let mut color = Lanes3::splat(m.emission + m.ka.mul_elem(env.ambient));
    for (index, light) in env.lights.iter().enumerate() {
        let area = K::AREA && light.is_area();
        let count = if area { light.samples.max(1) } else { 1 };
        let mut sum = Lanes3::<R, N>::default();
        for s in 0..count {
            let uv = if area {
                sample_uv(index, s)
            } else {
                [R::zero(); 2]
            };
            let c = direct_lanes::<R, K, N>(pts, m, env.model, light, uv);
            // The scalar equation skips a zero contribution; adding it
            // changes no bit, as a sum that starts at +0 is never -0.
            sum = sum.add(&c);
        }
        let count = [R::of(count as f64); N];
        color = color.add(&sum.div(&count));
    }
    color
}

/// [`Light::incident_with`] and [`direct_with`] at `N` points for one
/// light sample `uv`, lane by lane, in arrays of lanes so that it
/// vectorises: each step the operations of the scalar one, in its order.
#[inline(always)]
fn direct_lanes<R: Real, K: Kernel, const N: usize>(
    pts: &PointLanes<R, N>,
    m: &Material<R>,
    model: Model,
    light: &Light<R>,
    uv: [R; 2],
) -> Lanes3<R, N> {
    // Light::toward, lane by lane.
    let (dir, dist) = match light.sample_point(uv) {
        Some(q) => {
            let (len, _, unit) = pts.p.to(q).length_and_unit();
            (unit, len)
        }
        None => {
            let (dir, dist) = light.toward_infinity();
            (Lanes3::splat(dir), [dist; N])
        }
    };
    let n_dot_l = pts.n.dot(&dir);
    let intensity = incident_lanes::<R, K, N>(light, &dir, &dist);
    let mut spec = [R::zero(); N];
    if K::SPECULAR && !m.ks.is_zero() {
        let (cosine, some) = specular_cosine_lanes(model, pts, &dir, &n_dot_l);
        // The lanes where the scalar equation takes the power; the others
        // (it returns early) take 0's, which nobody uses.
        let dark: [bool; N] = from_fn(|j| n_dot_l[j] <= R::zero());
        let lit: [bool; N] = from_fn(|j| !dark[j] & some[j]);
        let base: [R; N] = from_fn(|j| if lit[j] { cosine[j] } else { R::zero() });
        let power = R::power_lanes(base, m.shininess);
        spec = from_fn(|j| if lit[j] { power[j] } else { R::zero() });
    }
    // reflected, or kd N.L I without the specular term; zero where the
    // scalar equation returns early.
    let c = |kd: R, ks: R, i: &[R; N]| -> [R; N] {
        from_fn(|j| {
            let r = if K::SPECULAR {
                kd * n_dot_l[j] + ks * spec[j]
            } else {
                kd * n_dot_l[j]
            };
            if n_dot_l[j] <= R::zero() {
                R::zero()
            } else {
                r * i[j]
            }
        })
    };
    Lanes3 {
        x: c(m.kd.x, m.ks.x, &intensity.x),
        y: c(m.kd.y, m.ks.y, &intensity.y),
        z: c(m.kd.z, m.ks.z, &intensity.z),
    }
}

/// [`specular_cosine`] lane by lane: the cosines, and whether each lane
/// has one.
#[inline(always)]
fn specular_cosine_lanes<R: Real, const N: usize>(
    model: Model,
    pts: &PointLanes<R, N>,
    l: &Lanes3<R, N>,
    n_dot_l: &[R; N],
) -> ([R; N], [bool; N]) {
    let (cosine, some) = match model {
        Model::Blinn => {
            let (_, some, h) = l.add(&pts.v).length_and_unit();
            (pts.n.dot(&h), some)
        }
        Model::Phong => {
            let two = R::one() + R::one();
            let s: [R; N] = from_fn(|j| two * n_dot_l[j]);
            let r = pts.n.scale(&s).sub(l);
            (r.dot(&pts.v), [true; N])
        }
    };
    (from_fn(|j| cosine[j].max(R::zero()).min(R::one())), some)
}

/// [`Light::incident_toward`]'s intensity at `N` points, lane by lane.
#[inline(always)]
fn incident_lanes<R: Real, K: Kernel, const N: usize>(
    light: &Light<R>,
    dir: &Lanes3<R, N>,
    dist: &[R; N],
) -> Lanes3<R, N> {
    if let Emitter::Directional { .. } = light.emitter {
        return Lanes3::splat(light.color);
    }
    let mut scale = [R::one(); N];
    if K::ATTENUATION {
        scale = from_fn(|j| light.attenuation.factor(dist[j]));
    }
    if let (true, Some(cone)) = (K::SPOT, &light.cone) {
        for (j, s) in scale.iter_mut().enumerate() {
            *s = *s * cone.factor(dir.get(j));
        }
    }
    let big = R::max_value();
    let c = |c: R| from_fn(|j| (c * scale[j]).min(big));
    Lanes3 {
        x: c(light.color.x),
        y: c(light.color.y),
        z: c(light.color.z),
    }
}

#[cfg(test)]
mod tests;
