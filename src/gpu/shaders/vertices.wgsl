// The mesh the rasterizer draws, as storage buffers the vertex shaders
// pull from (src/raster/mesh.rs: bit-identical corners merged).

// One distinct vertex.
struct Vertex {
    // World position.
    position: vec3<f32>,
    // Index into `materials` (every corner of a triangle has its
    // triangle's material).
    material: u32,
    // The shading normal as the geometry gives it (not unit): Phong
    // shading interpolates these.
    normal: vec3<f32>,
    // The unit normal Gouraud shading lights the vertex with.
    unit_normal: vec3<f32>,
}

@group(0) @binding(4) var<storage, read> vertices: array<Vertex>;
