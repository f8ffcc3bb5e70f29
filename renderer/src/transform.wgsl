// Per view: every instance's vertices into the camera frame, once, so that neither the raster nor
// the resolve multiplies a matrix per corner.

@group(0) @binding(0) var<storage, read> vertices: array<Vertex>;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
// The instance each camera-space vertex belongs to.
@group(0) @binding(2) var<storage, read> owners: array<u32>;
@group(0) @binding(3) var<storage, read_write> camera_positions: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x + gid.y * 65535u * 64u;
    if (i >= arrayLength(&owners)) {
        return;
    }
    let inst = instances[owners[i]];
    let local = vertex_position(vertices[inst.base_vertex + i - inst.camera_base]);
    camera_positions[i] = vec4((inst.model * vec4(local, 1.0)).xyz, 1.0);
}
