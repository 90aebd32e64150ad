//! The bytes of the buffers the shaders read (`shaders/bindings.wgsl`,
//! `vertices.wgsl`, `flat.wgsl`): WGSL's storage and uniform layout, every
//! `vec3<f32>` aligned to 16 bytes with the next scalar in its fourth word.
//! docs/gpu.md lists the offsets; a test checks them against naga's own
//! layout of the shaders.

use glam::DVec3;

use crate::light::{Emitter, Light};
use crate::lighting::{Material, Model};
use crate::real::V3;

/// Bytes of one `Frame` (uniform).
pub const FRAME_SIZE: usize = 112;
/// Bytes of one `Light`.
pub const LIGHT_SIZE: usize = 80;
/// Bytes of one `Material`.
pub const MATERIAL_SIZE: usize = 64;
/// Bytes of one `Vertex`.
pub const VERTEX_SIZE: usize = 48;
/// Bytes of one `Face`.
pub const FACE_SIZE: usize = 32;
/// Bytes of one `Point` of the evaluation shader.
pub const POINT_SIZE: usize = 48;

/// `Light.kind` of point and spot lights.
const KIND_POINT: u32 = 0;
/// `Light.kind` of directional lights.
const KIND_DIRECTIONAL: u32 = 1;
/// `Light.kind` of rect, disk and sphere lights.
const KIND_AREA: u32 = 2;

/// Little-endian words, written in a struct's member order.
#[derive(Default)]
pub(crate) struct Words(Vec<u8>);

impl Words {
    fn f32(&mut self, x: f32) -> &mut Self {
        self.0.extend_from_slice(&x.to_le_bytes());
        self
    }
    fn u32(&mut self, x: u32) -> &mut Self {
        self.0.extend_from_slice(&x.to_le_bytes());
        self
    }
    /// A `vec3<f32>`: 12 bytes, on a 16-byte boundary.
    fn vec3(&mut self, v: [f32; 3]) -> &mut Self {
        debug_assert_eq!(self.0.len() % 16, 0, "vec3 off its alignment");
        for x in v {
            self.f32(x);
        }
        self
    }
    /// Zeros up to the next multiple of `size`: the end of a struct.
    fn end(&mut self, size: usize) -> &mut Self {
        let len = self.0.len().next_multiple_of(size);
        self.0.resize(len, 0);
        self
    }
    /// Zeros up to the next 16-byte boundary (before a `vec3` that does
    /// not follow a `vec3`'s fourth word).
    fn align16(&mut self) -> &mut Self {
        self.end(16)
    }
    /// The bytes.
    pub fn bytes(self) -> Vec<u8> {
        self.0
    }
}

fn v(v: V3<f32>) -> [f32; 3] {
    [v.x, v.y, v.z]
}

/// A world-space f64 vector in f32, saturating (as `V3::cast` does).
fn d(p: DVec3) -> [f32; 3] {
    v(V3::<f32>::from_dvec(p))
}

/// The scene-wide inputs of the `Frame` uniform.
pub(crate) struct FrameData {
    /// Clip from world, column-major.
    pub view_projection: [f32; 16],
    pub eye: [f32; 3],
    pub model: Model,
    pub ambient: [f32; 3],
    pub two_sided: bool,
    pub view_fallback: [f32; 3],
    pub light_count: u32,
}

/// The `Frame` uniform.
pub(crate) fn frame(f: &FrameData) -> Vec<u8> {
    let mut w = Words::default();
    for x in f.view_projection {
        w.f32(x);
    }
    let model = match f.model {
        Model::Blinn => 0,
        Model::Phong => 1,
    };
    w.vec3(f.eye).u32(model);
    w.vec3(f.ambient).u32(f.two_sided as u32);
    w.vec3(f.view_fallback).u32(f.light_count);
    w.end(FRAME_SIZE);
    w.bytes()
}

/// The `lights` and `light_samples` buffers: every light, and for an area
/// light the world points of its samples, `sample_uv(light, s)` mapped onto
/// it by [`Light::sample_point`] in f32, as the CPU's f32 evaluation maps
/// them at every shading point.
pub(crate) fn lights(
    lights: &[Light<f32>],
    sample_uv: impl Fn(usize, u32) -> [f32; 2],
) -> (Vec<u8>, Vec<u8>) {
    let mut w = Words::default();
    let mut samples = Words::default();
    let mut first = 0u32;
    for (i, light) in lights.iter().enumerate() {
        let (kind, position, count) = match light.emitter {
            Emitter::Point { position } => (KIND_POINT, v(position), 1),
            Emitter::Directional { to_light } => (KIND_DIRECTIONAL, v(to_light), 1),
            _ => (KIND_AREA, [0.0; 3], light.samples.max(1)),
        };
        if kind == KIND_AREA {
            for s in 0..count {
                let q = light.sample_point(sample_uv(i, s)).unwrap_or_else(V3::zero);
                samples.vec3(v(q)).f32(1.0);
            }
        }
        let cone = light.cone.and_then(|c| c.cos_cutoff.map(|cc| (c, cc)));
        let [k0, k1, k2] = light.attenuation.k;
        w.vec3(position).u32(kind);
        w.vec3(v(light.color)).u32(count);
        w.vec3([k0, k1, k2]).u32(first);
        match cone {
            Some((c, cos_cutoff)) => {
                w.vec3(v(c.axis)).u32(1).f32(cos_cutoff).f32(c.exponent);
            }
            None => {
                w.vec3([0.0; 3]).u32(0).f32(0.0).f32(0.0);
            }
        }
        w.end(LIGHT_SIZE);
        if kind == KIND_AREA {
            first += count;
        }
    }
    (w.bytes(), samples.bytes())
}

/// The `materials` buffer.
pub(crate) fn materials(materials: &[Material<f32>]) -> Vec<u8> {
    let mut w = Words::default();
    for m in materials {
        w.vec3(v(m.ka)).f32(m.shininess);
        w.vec3(v(m.kd)).align16();
        w.vec3(v(m.ks)).align16();
        w.vec3(v(m.emission)).end(MATERIAL_SIZE);
    }
    w.bytes()
}

/// One `Vertex`: position, material, raw normal, unit normal.
pub(crate) fn vertex(w: &mut Words, p: DVec3, material: u32, n: DVec3, unit: DVec3) {
    w.vec3(d(p)).u32(material);
    w.vec3(d(n)).align16();
    w.vec3(d(unit)).end(VERTEX_SIZE);
}

/// One `Face`: centroid, material, unit geometric normal.
pub(crate) fn face(w: &mut Words, centroid: DVec3, material: u32, normal: DVec3) {
    w.vec3(d(centroid)).u32(material);
    w.vec3(d(normal)).end(FACE_SIZE);
}

/// One `Point` of the evaluation shader.
pub(crate) fn point(w: &mut Words, p: V3<f32>, material: u32, n: V3<f32>, view: V3<f32>) {
    w.vec3(v(p)).u32(material);
    w.vec3(v(n)).align16();
    w.vec3(v(view)).end(POINT_SIZE);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each struct's size and member offsets as naga lays out the WGSL.
    fn layout(source: &str, name: &str) -> (usize, Vec<(String, usize)>) {
        let module = naga::front::wgsl::parse_str(source).expect("the WGSL parses");
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("naga lays it out");
        let (handle, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .expect("the struct exists");
        let naga::TypeInner::Struct { members, .. } = &ty.inner else {
            panic!("{name} is a struct");
        };
        let offsets = members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
            .collect();
        (layouter[handle].size as usize, offsets)
    }

    fn names(offsets: &[(String, usize)]) -> Vec<(&str, usize)> {
        offsets.iter().map(|(n, o)| (n.as_str(), *o)).collect()
    }

    /// The sizes and offsets the writers above use are WGSL's.
    #[test]
    fn writers_match_the_wgsl_layouts() {
        use crate::gpu::wgsl;
        let render = wgsl::mode_module(crate::raster::Mode::Flat);
        let (size, o) = layout(&render, "Frame");
        assert_eq!(size, FRAME_SIZE);
        assert_eq!(
            names(&o),
            [
                ("view_projection", 0),
                ("eye", 64),
                ("model", 76),
                ("ambient", 80),
                ("two_sided", 92),
                ("view_fallback", 96),
                ("light_count", 108)
            ]
        );
        let (size, o) = layout(&render, "Light");
        assert_eq!(size, LIGHT_SIZE);
        assert_eq!(
            names(&o),
            [
                ("position", 0),
                ("kind", 12),
                ("color", 16),
                ("samples", 28),
                ("attenuation", 32),
                ("first_sample", 44),
                ("axis", 48),
                ("has_cone", 60),
                ("cos_cutoff", 64),
                ("exponent", 68)
            ]
        );
        let (size, o) = layout(&render, "Material");
        assert_eq!(size, MATERIAL_SIZE);
        assert_eq!(
            names(&o),
            [
                ("ka", 0),
                ("shininess", 12),
                ("kd", 16),
                ("ks", 32),
                ("emission", 48)
            ]
        );
        let (size, o) = layout(&render, "Vertex");
        assert_eq!(size, VERTEX_SIZE);
        assert_eq!(
            names(&o),
            [
                ("position", 0),
                ("material", 12),
                ("normal", 16),
                ("unit_normal", 32)
            ]
        );
        let (size, o) = layout(&render, "Face");
        assert_eq!(size, FACE_SIZE);
        assert_eq!(
            names(&o),
            [("centroid", 0), ("material", 12), ("normal", 16)]
        );
        let (size, o) = layout(&wgsl::evaluate_module(), "Point");
        assert_eq!(size, POINT_SIZE);
        assert_eq!(
            names(&o),
            [("p", 0), ("material", 12), ("n", 16), ("v", 32)]
        );
    }

    /// The writers put each value at its member's offset.
    #[test]
    fn values_land_at_their_offsets() {
        let word = |b: &[u8], at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap());
        let f = |b: &[u8], at: usize| f32::from_bits(word(b, at));
        let m = Material::<f32> {
            ka: V3::splat(0.1),
            kd: V3::splat(0.2),
            ks: V3::splat(0.3),
            shininess: 7.0,
            emission: V3::splat(0.4),
        };
        let b = materials(&[m, m]);
        assert_eq!(b.len(), 2 * MATERIAL_SIZE);
        let at = MATERIAL_SIZE;
        assert_eq!(
            [
                f(&b, at),
                f(&b, at + 12),
                f(&b, at + 16),
                f(&b, at + 32),
                f(&b, at + 56)
            ],
            [0.1, 7.0, 0.2, 0.3, 0.4]
        );
        let mut w = Words::default();
        vertex(&mut w, DVec3::X, 5, DVec3::Y * 2.0, DVec3::Y);
        let b = w.bytes();
        assert_eq!(b.len(), VERTEX_SIZE);
        assert_eq!(
            (f(&b, 0), word(&b, 12), f(&b, 20), f(&b, 36)),
            (1.0, 5, 2.0, 1.0)
        );
    }
}
