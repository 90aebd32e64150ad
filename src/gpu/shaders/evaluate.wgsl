// The equation at arbitrary shading points, in a compute shader: how
// tests hold the shaders' `shade` against lighting::shade::<f32>.

// One shading point: world position, unit normal, unit view vector.
struct Point {
    p: vec3<f32>,
    material: u32,
    n: vec3<f32>,
    v: vec3<f32>,
}

@group(0) @binding(4) var<storage, read> points: array<Point>;
@group(0) @binding(7) var<storage, read_write> colors: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&points)) {
        return;
    }
    let q = points[i];
    colors[i] = vec4<f32>(shade(q.p, q.n, q.v, q.material), 0.0);
}
