// Flat shading: one evaluation per triangle, at its centroid with its
// geometric normal (negated on a back face when two-sided). Drawn
// without an index buffer, three vertices per triangle in order.

// One triangle's centroid and unit geometric normal (zero if degenerate).
struct Face {
    centroid: vec3<f32>,
    material: u32,
    normal: vec3<f32>,
}

// The vertex indices of every triangle, three a triangle.
@group(0) @binding(5) var<storage, read> triangles: array<u32>;
@group(0) @binding(6) var<storage, read> faces: array<Face>;

struct FlatVarying {
    @builtin(position) clip: vec4<f32>,
    // The triangle's colour seen from its front and from its back.
    @location(0) @interpolate(flat) front: vec3<f32>,
    @location(1) @interpolate(flat) back: vec3<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> FlatVarying {
    let vert = vertices[triangles[index]];
    let face = faces[index / 3u];
    var out: FlatVarying;
    out.clip = frame.view_projection * vec4<f32>(vert.position, 1.0);
    // Every corner computes the same colour, so whichever vertex the API
    // takes flat values from (WebGPU the first, GL the last) gives it.
    let v = view_vector(face.centroid);
    out.front = shade(face.centroid, face.normal, v, face.material);
    out.back = out.front;
    if (frame.two_sided != 0u) {
        out.back = shade(face.centroid, -face.normal, v, face.material);
    }
    return out;
}

@fragment
fn fs_main(in: FlatVarying, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    return vec4<f32>(select(in.back, in.front, front), 1.0);
}
