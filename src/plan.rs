//! The scene plan: what a scene needs, decided before rendering, so the
//! renderers run a kernel without the terms and passes it rules out.
//!
//! Every rule is conservative: a term is left out only where it is exactly
//! zero (or exactly one) for every shading point, so the lean kernel gives
//! the same bits as the general one. `tests/plan.rs` proves it on every
//! reference scene.

use std::fmt::Write;

use crate::geometry::Geometry;
use crate::lighting::{Kernel, Model, Terms};
use crate::scene::{Scene, Shape};

/// What the scene needs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    /// Some used material has `ks > 0`.
    pub specular: bool,
    /// Some light is a spot with a cone (cutoff < 180).
    pub spot: bool,
    /// Some light's attenuation is not `[1, 0, 0]`.
    pub attenuation: bool,
    /// Some light is an area light (rect, disk, sphere).
    pub area: bool,
    /// Per light: can a shadow ray toward it ever be blocked?
    pub occludable: Vec<bool>,
    /// Some used material has `ka * I_a > 0`.
    pub ambient: bool,
    /// Some used material has `kd > 0`.
    pub diffuse: bool,
    /// Some used material emits.
    pub emission: bool,
    /// More than one sample per pixel.
    pub supersampling: bool,
    /// Some object is smooth-shaded, so vertex normals are kept.
    pub vertex_normals: bool,
    /// The specular model (matters only with `specular`).
    pub model: Model,
    /// Why each decision was made, in words.
    pub reasons: Vec<String>,
}

impl Plan {
    /// Analyses `scene` as it will be rendered over `geometry` (`shadows`
    /// and `spp` after command-line overrides).
    pub fn new(scene: &Scene, geometry: &Geometry, shadows: bool, spp: u32) -> Plan {
        let used = used_materials(scene);
        let any = |f: &dyn Fn(&crate::lighting::Material<f64>) -> bool| {
            used.iter().any(|&m| f(&scene.materials[m]))
        };
        let ambient_light = !scene.render.ambient.is_zero();
        let lights = &scene.lights;
        let mut plan = Plan {
            specular: any(&|m| !m.ks.is_zero()) && !lights.is_empty(),
            spot: lights
                .iter()
                .any(|l| l.cone.is_some_and(|c| c.cos_cutoff.is_some())),
            attenuation: lights
                .iter()
                .any(|l| !l.attenuation.is_none() && !is_directional(l)),
            area: lights.iter().any(|l| l.is_area()),
            occludable: vec![false; lights.len()],
            ambient: ambient_light && any(&|m| !m.ka.is_zero()),
            diffuse: any(&|m| !m.kd.is_zero()) && !lights.is_empty(),
            emission: any(&|m| !m.emission.is_zero()),
            supersampling: spp > 1,
            vertex_normals: scene
                .objects
                .iter()
                .any(|o| o.smooth && !matches!(o.shape, Shape::Plane { .. })),
            model: scene.render.model,
            reasons: Vec::new(),
        };
        let (can_shadow, why) = shadows_possible(scene, geometry);
        if !shadows {
            plan.reasons.push("shadows are off: no shadow rays".into());
        } else if !can_shadow {
            plan.reasons.push(format!("no shadow can occur: {why}"));
        } else {
            plan.occludable = vec![true; lights.len()];
        }
        plan
    }

    /// The plan that keeps everything: the general path, for proofs and
    /// benchmarks.
    pub fn general(scene: &Scene, geometry: &Geometry, shadows: bool, spp: u32) -> Plan {
        let mut plan = Plan::new(scene, geometry, shadows, spp);
        plan.specular = true;
        plan.spot = true;
        plan.attenuation = true;
        plan.area = true;
        plan.occludable = vec![shadows; scene.lights.len()];
        plan.reasons = vec!["the general path was forced: every term and every shadow ray".into()];
        plan
    }

    /// True if any light needs shadow rays.
    pub fn shadows(&self) -> bool {
        self.occludable.iter().any(|&o| o)
    }

    /// Calls `job` with the kernel type for this plan's terms.
    pub(crate) fn dispatch<J: KernelJob>(&self, job: J) -> J::Output {
        dispatch1(self, job)
    }

    /// The plan in words: what is kept, what is left out, and why.
    pub fn explain(&self) -> String {
        let mut s = String::from("scene plan:\n");
        let line = |s: &mut String, kept: bool, what: &str, why_kept: &str, why_not: &str| {
            let _ = writeln!(
                s,
                "  {} {what}: {}",
                if kept { "keep" } else { "skip" },
                if kept { why_kept } else { why_not }
            );
        };
        line(
            &mut s,
            self.ambient,
            "ambient term",
            "some material has ka > 0 and I_a > 0",
            "ka * I_a is 0 everywhere (computed anyway: one multiply-add)",
        );
        line(
            &mut s,
            self.diffuse,
            "diffuse term",
            "some material has kd > 0",
            "no material has kd > 0, or there are no lights",
        );
        line(
            &mut s,
            self.specular,
            "specular term",
            "some material has ks > 0",
            "no material has ks > 0: no powers evaluated",
        );
        line(
            &mut s,
            self.spot,
            "spot cones",
            "a spotlight has a cutoff below 180",
            "no spotlight with a cone: no cone maths",
        );
        line(
            &mut s,
            self.attenuation,
            "distance attenuation",
            "a light's attenuation is not [1, 0, 0]",
            "every attenuation is [1, 0, 0]: f_att = 1",
        );
        line(
            &mut s,
            self.area,
            "area-light sampling",
            "the scene has rect, disk or sphere lights",
            "no area lights: one evaluation per light",
        );
        line(
            &mut s,
            self.shadows(),
            "shadow rays",
            "some light can be occluded",
            "no light can be occluded",
        );
        line(
            &mut s,
            self.supersampling,
            "supersampling",
            "samples_per_pixel > 1",
            "one ray through each pixel centre",
        );
        line(
            &mut s,
            self.emission,
            "emission",
            "some material emits",
            "no material emits (added anyway: one add)",
        );
        line(
            &mut s,
            self.vertex_normals,
            "vertex normals",
            "some object is smooth-shaded",
            "every object is flat: face normals only",
        );
        if self.specular {
            let _ = writeln!(s, "  model: {:?}", self.model);
        }
        for r in &self.reasons {
            let _ = writeln!(s, "  note: {r}");
        }
        s
    }
}

fn is_directional(l: &crate::light::Light<f64>) -> bool {
    matches!(l.emitter, crate::light::Emitter::Directional { .. })
}

/// Indices of the materials some geometry uses.
fn used_materials(scene: &Scene) -> Vec<usize> {
    let mut used = vec![false; scene.materials.len()];
    for o in &scene.objects {
        match (&o.shape, o.material) {
            (_, Some(m)) => used[m as usize] = true,
            (Shape::Mesh(mesh), None) => {
                for &m in &mesh.materials {
                    let m = if m == crate::scene::NO_MATERIAL {
                        scene.default_material()
                    } else {
                        m
                    };
                    used[m as usize] = true;
                }
            }
            (_, None) => used[scene.default_material() as usize] = true,
        }
    }
    (0..used.len()).filter(|&i| used[i]).collect()
}

/// Whether any shadow ray can be blocked, conservatively. Only points with
/// N.L > 0 ask. A plane alone never blocks (a segment starting on it cannot
/// cross it again). A sphere alone never blocks a point seen from outside:
/// there N is the outward normal, the light lies beyond the tangent plane
/// and the sphere behind it. A back face seen from inside (or through the
/// near plane) with `two_sided` has the inward normal, and a light outside
/// could then be blocked by the far wall; the rule excludes that case. A
/// tessellated sphere is a mesh (its smooth normals see past its facets).
fn shadows_possible(scene: &Scene, geometry: &Geometry) -> (bool, String) {
    match scene.objects.as_slice() {
        [] => (false, "the scene has no geometry".into()),
        [one] => match &one.shape {
            Shape::Plane { .. } => (false, "a single plane cannot shadow itself".into()),
            Shape::Sphere { center, radius, .. } => {
                let c = one.transform.point(*center);
                let r = radius * one.transform.linear.x_axis.length();
                let analytic = geometry.spheres.len() == 1 && geometry.triangles.is_empty();
                if analytic && (!scene.render.two_sided || sees_only_outside(scene, c, r)) {
                    (
                        false,
                        "a single sphere seen from outside cannot shadow itself where N.L > 0"
                            .into(),
                    )
                } else {
                    (true, String::new())
                }
            }
            Shape::Mesh(_) => (true, String::new()),
        },
        _ => (true, String::new()),
    }
}

/// True if no primary ray can reach the inside of the sphere (c, r): the
/// eye is outside it by more than the farthest the near plane reaches
/// (near / cos of the image corner's angle).
fn sees_only_outside(scene: &Scene, c: glam::DVec3, r: f64) -> bool {
    let cam = &scene.camera;
    let t = (cam.fov_y.to_radians() * 0.5).tan();
    let corner = (1.0 + t * t * (cam.aspect() * cam.aspect() + 1.0)).sqrt();
    (cam.eye - c).length() - r > cam.near * corner * (1.0 + 1e-9)
}

/// Work that runs with a kernel chosen at run time.
pub(crate) trait KernelJob {
    /// What the work returns.
    type Output;
    /// Runs the work with kernel `K`.
    fn run<K: Kernel>(self) -> Self::Output;
}

// One plain two-way choice per flag: the compiler instantiates the 32
// kernels, no macro needed.
fn dispatch1<J: KernelJob>(p: &Plan, j: J) -> J::Output {
    if p.specular {
        dispatch2::<J, true>(p, j)
    } else {
        dispatch2::<J, false>(p, j)
    }
}
fn dispatch2<J: KernelJob, const S: bool>(p: &Plan, j: J) -> J::Output {
    if p.spot {
        dispatch3::<J, S, true>(p, j)
    } else {
        dispatch3::<J, S, false>(p, j)
    }
}
fn dispatch3<J: KernelJob, const S: bool, const P: bool>(p: &Plan, j: J) -> J::Output {
    if p.attenuation {
        dispatch4::<J, S, P, true>(p, j)
    } else {
        dispatch4::<J, S, P, false>(p, j)
    }
}
fn dispatch4<J: KernelJob, const S: bool, const P: bool, const A: bool>(
    p: &Plan,
    j: J,
) -> J::Output {
    if p.area {
        dispatch5::<J, S, P, A, true>(p, j)
    } else {
        dispatch5::<J, S, P, A, false>(p, j)
    }
}
fn dispatch5<J: KernelJob, const S: bool, const P: bool, const A: bool, const R: bool>(
    p: &Plan,
    j: J,
) -> J::Output {
    if p.shadows() {
        j.run::<Terms<S, P, A, R, true>>()
    } else {
        j.run::<Terms<S, P, A, R, false>>()
    }
}
