// The visibility buffer: for every texel of a cube face, which (instance, triangle) is nearest.
// Vertices are pulled from storage buffers, so one draw per instance needs no vertex layout and
// the triangle id is simply vertex_index / 3.

@group(0) @binding(0) var<storage, read> vertices: array<Vertex>;
@group(0) @binding(1) var<storage, read> indices: array<u32>;
@group(0) @binding(2) var<storage, read> instances: array<Instance>;
@group(0) @binding(6) var<storage, read> camera_positions: array<vec4<f32>>;

struct Face {
    index: u32,
    near: f32,
    _pad0: u32,
    _pad1: u32,
}
@group(1) @binding(0) var<uniform> face: Face;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) id: vec2<u32>,
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VertexOut {
    let index = indices[instances[ii].first_index + vi];
    let p = camera_positions[instances[ii].camera_base + index].xyz;
    let f = vec3(dot(FACE_RIGHT[face.index], p), dot(FACE_DOWN[face.index], p), dot(FACE_FORWARD[face.index], p));
    var out: VertexOut;
    // A 90° frustum with reversed, infinite depth: depth = near / z, 1 at the near plane, → 0 far away.
    out.clip = vec4(f.x, -f.y, face.near, f.z);
    out.id = vec2(ii + 1u, vi / 3u);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec2<u32> {
    return in.id;
}
