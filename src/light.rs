//! Light sources: what reaches a point from each light.
//!
//! Every light answers one question through [`Light::incident`]: for a
//! shading point `p` (and, for area lights, a sample position `uv` in the unit
//! square) it gives the intensity arriving after attenuation and spot falloff,
//! the unit direction from `p` toward the light and the distance to it. The
//! same answer serves the lighting equation and the shadow ray.

use crate::real::{v3, Real, V3};

/// Attenuation denominators `k0 + k1 d + k2 d^2` are clamped below at this
/// value, so a light touching a surface (possible when `k0 = 0`) gives the
/// finite factor `1 / MIN_ATTENUATION_DENOMINATOR` instead of infinity.
pub const MIN_ATTENUATION_DENOMINATOR: f64 = 1e-12;

/// What reaches a shading point from one light (or one sample of an area
/// light).
#[derive(Clone, Copy, Debug)]
pub struct Incident<R> {
    /// `I_l * f_att(d) * f_spot`, per channel; never NaN, at most `R::MAX`.
    pub intensity: V3<R>,
    /// Unit vector from the shading point toward the light; the zero vector
    /// when the light sits exactly on the point (no direction exists, so the
    /// light contributes nothing there).
    pub dir: V3<R>,
    /// Distance to the light; infinite for a directional light.
    pub dist: R,
}

/// Distance attenuation `f_att = 1 / (k0 + k1 d + k2 d^2)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attenuation<R> {
    /// `[k0, k1, k2]`, each >= 0 and not all zero (checked by the scene loader).
    pub k: [R; 3],
}

impl<R: Real> Attenuation<R> {
    /// `f_att(d)`, with the denominator clamped at
    /// [`MIN_ATTENUATION_DENOMINATOR`].
    pub fn factor(&self, d: R) -> R {
        let [k0, k1, k2] = self.k;
        let denom = k0 + d * (k1 + d * k2);
        R::one() / denom.max(R::of(MIN_ATTENUATION_DENOMINATOR))
    }
    /// True when the factor is 1 at every distance.
    pub fn is_none(&self) -> bool {
        self.k == [R::one(), R::zero(), R::zero()]
    }
    fn cast<S: Real>(&self) -> Attenuation<S> {
        Attenuation {
            k: self.k.map(|x| S::saturating(x.to_f64())),
        }
    }
}

/// A spotlight's cone: `f_spot = cos(phi)^exponent` inside, 0 outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone<R> {
    /// Unit axis, the way the light travels.
    pub axis: V3<R>,
    /// `cos(cutoff)`; `None` for cutoff 180 (no cone, `f_spot = 1`).
    pub cos_cutoff: Option<R>,
    /// The spot exponent `a_l >= 0`.
    pub exponent: R,
}

impl<R: Real> Cone<R> {
    /// `f_spot` for the unit direction `to_light` from the point to the light.
    pub fn factor(&self, to_light: V3<R>) -> R {
        let Some(cos_cutoff) = self.cos_cutoff else {
            return R::one();
        };
        let cos_phi = -to_light.dot(self.axis);
        // The edge is inside the cone; x^0 = 1 including 0^0 (pow agrees).
        if cos_phi >= cos_cutoff {
            cos_phi.max(R::zero()).power(self.exponent)
        } else {
            R::zero()
        }
    }
}

/// The shape of a light: a point, a direction, or a surface sampled uniformly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Emitter<R> {
    /// A point light at `position`.
    Point {
        /// World position.
        position: V3<R>,
    },
    /// A light at infinity; `to_light` is the unit direction toward it.
    Directional {
        /// Unit vector toward the light (the negated travel direction).
        to_light: V3<R>,
    },
    /// The parallelogram `corner + s * edge_u + t * edge_v`, s, t in [0, 1].
    Rect {
        /// One corner.
        corner: V3<R>,
        /// First edge.
        edge_u: V3<R>,
        /// Second edge.
        edge_v: V3<R>,
    },
    /// A disk of `radius` about `center`, spanned by the unit vectors `u`, `v`.
    Disk {
        /// Centre.
        center: V3<R>,
        /// Unit vector in the disk's plane.
        u: V3<R>,
        /// Unit vector in the disk's plane, orthogonal to `u`.
        v: V3<R>,
        /// Radius.
        radius: R,
    },
    /// The whole surface of a sphere.
    Sphere {
        /// Centre.
        center: V3<R>,
        /// Radius.
        radius: R,
    },
}

/// One light of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light<R> {
    /// Where the light is and how it is sampled.
    pub emitter: Emitter<R>,
    /// `I_l` per channel.
    pub color: V3<R>,
    /// Distance attenuation (1 for directional lights).
    pub attenuation: Attenuation<R>,
    /// The spot cone, for spotlights.
    pub cone: Option<Cone<R>>,
    /// Samples per shading point: 1 for point-like lights.
    pub samples: u32,
}

impl<R: Real> Light<R> {
    /// True for rect, disk and sphere lights, which are estimated with
    /// [`Light::samples`] points.
    pub fn is_area(&self) -> bool {
        matches!(
            self.emitter,
            Emitter::Rect { .. } | Emitter::Disk { .. } | Emitter::Sphere { .. }
        )
    }

    /// The point on the light for the sample position `uv` in [0, 1)^2
    /// (uniform over the surface); `None` for a directional light.
    /// Inlined: the rasterizer's lanes call it per group of pixels, where
    /// a point or a directional light is a constant.
    #[inline]
    pub fn sample_point(&self, uv: [R; 2]) -> Option<V3<R>> {
        let [s, t] = uv;
        let two_pi = R::PI() + R::PI();
        match self.emitter {
            Emitter::Point { position } => Some(position),
            Emitter::Directional { .. } => None,
            Emitter::Rect {
                corner,
                edge_u,
                edge_v,
            } => Some(corner + edge_u * s + edge_v * t),
            Emitter::Disk {
                center,
                u,
                v,
                radius,
            } => {
                let (a, b) = concentric_disk(s, t);
                Some(center + u * (a * radius) + v * (b * radius))
            }
            Emitter::Sphere { center, radius } => {
                let z = R::one() - (s + s);
                let r = (R::one() - z * z).max(R::zero()).sqrt();
                let phi = two_pi * t;
                Some(center + v3(r * phi.cos(), r * phi.sin(), z) * radius)
            }
        }
    }

    /// The unit direction from `p` toward this light's sample `uv` and its
    /// distance ([`Incident::dir`] and [`Incident::dist`], without the
    /// intensity): what a shadow ray needs.
    #[inline(always)]
    pub(crate) fn toward(&self, p: V3<R>, uv: [R; 2]) -> (V3<R>, R) {
        let Some(q) = self.sample_point(uv) else {
            return self.toward_infinity();
        };
        let (dist, dir) = (q - p).length_and_unit();
        (dir.unwrap_or_else(V3::zero), dist)
    }

    /// [`Light::toward`] for a light without a sample point (a directional
    /// one): the same direction from every point, and an infinite distance.
    #[inline(always)]
    pub(crate) fn toward_infinity(&self) -> (V3<R>, R) {
        let Emitter::Directional { to_light } = self.emitter else {
            unreachable!("only directional lights have no sample point")
        };
        (to_light, R::infinity())
    }

    /// What reaches `p` from this light's sample `uv` (ignored by point,
    /// spot and directional lights).
    pub fn incident(&self, p: V3<R>, uv: [R; 2]) -> Incident<R> {
        self.incident_with(p, uv, true, true)
    }

    /// [`Light::incident`], skipping the spot cone unless `spot` and the
    /// attenuation unless `attenuation`: the scene plan passes `false` only
    /// where the factor is exactly 1, so the result is the same.
    #[inline(always)]
    pub(crate) fn incident_with(
        &self,
        p: V3<R>,
        uv: [R; 2],
        spot: bool,
        attenuation: bool,
    ) -> Incident<R> {
        let (dir, dist) = self.toward(p, uv);
        self.incident_toward(dir, dist, spot, attenuation)
    }

    /// [`Light::incident_with`] from the direction and distance
    /// [`Light::toward`] gave.
    #[inline(always)]
    pub(crate) fn incident_toward(
        &self,
        dir: V3<R>,
        dist: R,
        spot: bool,
        attenuation: bool,
    ) -> Incident<R> {
        if let Emitter::Directional { .. } = self.emitter {
            // Neither attenuated nor in a cone.
            return Incident {
                intensity: self.color,
                dir,
                dist,
            };
        }
        let mut scale = if attenuation {
            self.attenuation.factor(dist)
        } else {
            R::one()
        };
        if let (true, Some(cone)) = (spot, &self.cone) {
            scale = scale * cone.factor(dir);
        }
        Incident {
            intensity: self.scaled(scale),
            dir,
            dist,
        }
    }

    /// The light's colour times `scale` (its attenuation and cone factor),
    /// saturated instead of overflowing, so that a zero coefficient later
    /// gives 0, never inf * 0 = NaN.
    #[inline(always)]
    pub(crate) fn scaled(&self, scale: R) -> V3<R> {
        let big = R::max_value();
        (self.color * scale).map(|c| c.min(big))
    }

    /// The same light in another precision.
    pub fn cast<S: Real>(&self) -> Light<S> {
        let emitter = match self.emitter {
            Emitter::Point { position } => Emitter::Point {
                position: position.cast(),
            },
            Emitter::Directional { to_light } => Emitter::Directional {
                to_light: to_light.cast(),
            },
            Emitter::Rect {
                corner,
                edge_u,
                edge_v,
            } => Emitter::Rect {
                corner: corner.cast(),
                edge_u: edge_u.cast(),
                edge_v: edge_v.cast(),
            },
            Emitter::Disk {
                center,
                u,
                v,
                radius,
            } => Emitter::Disk {
                center: center.cast(),
                u: u.cast(),
                v: v.cast(),
                radius: S::saturating(radius.to_f64()),
            },
            Emitter::Sphere { center, radius } => Emitter::Sphere {
                center: center.cast(),
                radius: S::saturating(radius.to_f64()),
            },
        };
        Light {
            emitter,
            color: self.color.cast(),
            attenuation: self.attenuation.cast(),
            cone: self.cone.map(|c| Cone {
                axis: c.axis.cast(),
                cos_cutoff: c.cos_cutoff.map(|x| S::saturating(x.to_f64())),
                exponent: S::saturating(c.exponent.to_f64()),
            }),
            samples: self.samples,
        }
    }
}

impl<R: Real> V3<R> {
    /// Applies `f` to each component.
    pub fn map(self, f: impl Fn(R) -> R) -> Self {
        v3(f(self.x), f(self.y), f(self.z))
    }
}

/// Shirley and Chiu's concentric map from the unit square to the unit disk:
/// area-preserving, so stratified squares stay stratified on the disk.
fn concentric_disk<R: Real>(s: R, t: R) -> (R, R) {
    let two = R::one() + R::one();
    let a = two * s - R::one();
    let b = two * t - R::one();
    if a == R::zero() && b == R::zero() {
        return (R::zero(), R::zero());
    }
    let quarter_pi = R::FRAC_PI_4();
    let (r, theta) = if a.abs() > b.abs() {
        (a, quarter_pi * (b / a))
    } else {
        (b, R::FRAC_PI_2() - quarter_pi * (a / b))
    };
    (r * theta.cos(), r * theta.sin())
}
