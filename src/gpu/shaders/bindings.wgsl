// The scene as the shaders read it: one uniform and storage buffers, in
// bind group 0. docs/gpu.md gives every byte offset; src/gpu/buffers.rs
// writes them.

// Per frame: the camera and the scene-wide terms of the equation.
struct Frame {
    // Clip from world: WebGPU's projection (depth in [0, 1], y up) times
    // gluLookAt's view. A GL program puts GL's matrix here instead.
    view_projection: mat4x4<f32>,
    // The eye, in world space.
    eye: vec3<f32>,
    // 0: Blinn-Phong, (N.H)^n; 1: Phong, (R.V)^n.
    model: u32,
    // I_a.
    ambient: vec3<f32>,
    // 1: back faces are lit with the negated normal (GL_LIGHT_MODEL_TWO_SIDE).
    two_sided: u32,
    // The view vector at the eye itself, where eye - p has no direction:
    // normalize(eye - look_at).
    view_fallback: vec3<f32>,
    // How many entries of `lights` are used.
    light_count: u32,
}

// One light. Spots are point lights with a cone; area lights are the
// average of point lights at their fixed sample points.
struct Light {
    // Point and spot: the position. Directional: the unit vector toward
    // the light. Area: unused.
    position: vec3<f32>,
    // 0: point (and spot), 1: directional, 2: area (rect, disk, sphere).
    kind: u32,
    // I_l per channel.
    color: vec3<f32>,
    // Area lights: how many sample points; 1 for the others.
    samples: u32,
    // [k0, k1, k2]: f_att = 1 / (k0 + k1 d + k2 d^2). Unused by
    // directional lights.
    attenuation: vec3<f32>,
    // Area lights: the index of the first sample point in `light_samples`.
    first_sample: u32,
    // The cone's unit axis, the way the light travels.
    axis: vec3<f32>,
    // 1 when the light has a cone (a spot with cutoff below 180).
    has_cone: u32,
    // cos(cutoff); the edge is inside the cone.
    cos_cutoff: f32,
    // The spot exponent.
    exponent: f32,
}

// One material.
struct Material {
    ka: vec3<f32>,
    shininess: f32,
    kd: vec3<f32>,
    ks: vec3<f32>,
    emission: vec3<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> lights: array<Light>;
// World positions of the area lights' sample points (w unused), each
// light's run starting at its `first_sample`.
@group(0) @binding(2) var<storage, read> light_samples: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> materials: array<Material>;
