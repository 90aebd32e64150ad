// Phong shading: positions and normals interpolated perspective-correctly,
// the normal renormalised (the triangle's geometric normal where it
// vanishes), one evaluation per pixel. Drawn with the triangles as the
// index buffer.

struct PhongVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) @interpolate(flat) material: u32,
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> PhongVarying {
    let vert = vertices[index];
    var out: PhongVarying;
    out.clip = frame.view_projection * vec4<f32>(vert.position, 1.0);
    out.world = vert.position;
    out.normal = vert.normal;
    out.material = vert.material;
    return out;
}

@fragment
fn fs_main(in: PhongVarying, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // The plane of the triangle, from the screen derivatives (taken in
    // uniform control flow), for the rare normal that cancels.
    let across = direction(cross(dpdx(in.world), dpdy(in.world)));
    var n = direction(in.normal);
    if (all(n == vec3<f32>(0.0))) {
        // Oriented by the winding: a front face's geometric normal points
        // toward the eye. This holds whichever way the API's y runs.
        let toward_eye = dot(across, frame.eye - in.world) > 0.0;
        n = select(-across, across, toward_eye == front);
    }
    if (frame.two_sided != 0u && !front) {
        n = -n;
    }
    return vec4<f32>(shade(in.world, n, view_vector(in.world), in.material), 1.0);
}
