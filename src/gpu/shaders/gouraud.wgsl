// Gouraud shading: one evaluation per vertex with its unit normal (the
// negated one too when two-sided), the colours interpolated
// perspective-correctly. Drawn with the triangles as the index buffer.

struct GouraudVarying {
    @builtin(position) clip: vec4<f32>,
    // The vertex's colour for a front face and for a back face.
    @location(0) front: vec3<f32>,
    @location(1) back: vec3<f32>,
}

// A colour beyond f32 held at the largest finite value, so that a vertex
// of weight 0 adds 0 to a pixel, not 0 * inf = NaN.
fn held(c: vec3<f32>) -> vec3<f32> {
    return clamp(c, vec3<f32>(-F32_MAX), vec3<f32>(F32_MAX));
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> GouraudVarying {
    let vert = vertices[index];
    var out: GouraudVarying;
    out.clip = frame.view_projection * vec4<f32>(vert.position, 1.0);
    let v = view_vector(vert.position);
    out.front = held(shade(vert.position, vert.unit_normal, v, vert.material));
    out.back = out.front;
    if (frame.two_sided != 0u) {
        out.back = held(shade(vert.position, -vert.unit_normal, v, vert.material));
    }
    return out;
}

@fragment
fn fs_main(in: GouraudVarying, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    return vec4<f32>(select(in.back, in.front, front), 1.0);
}
