// Declarations shared by the visibility and resolve shaders (prepended to both by the Rust side).

// One vertex: position, normal, uv, in the instance's local frame.
struct Vertex {
    px: f32, py: f32, pz: f32,
    nx: f32, ny: f32, nz: f32,
    u: f32, v: f32,
}

// One instance, with its transform relative to the camera being rendered (so that every
// position the shaders see is small and f32 stays exact enough for 1e-5 relative distance).
struct Instance {
    model: mat4x4<f32>,     // local → camera frame; rigid, so it also turns normals
    base_vertex: u32,
    first_index: u32,
    triangle_count: u32,
    material: u32,
    label: u32,             // class | instance id << 8
    camera_base: u32,       // this instance's first vertex in the per-view camera-space positions
    first_corner: u32,      // its mesh's first entry in the corner list (visibility.wgsl)
    _pad0: u32,
}

// Cube faces around the camera centre, as rows (right, down, forward) in the camera frame.
// Order: +Z, +X, −X, +Y, −Y, −Z, so that a lens with θ_max < 125.26° needs only the first five.
const FACE_RIGHT = array<vec3<f32>, 6>(
    vec3(1.0, 0.0, 0.0), vec3(0.0, 0.0, -1.0), vec3(0.0, 0.0, 1.0),
    vec3(1.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), vec3(-1.0, 0.0, 0.0));
const FACE_DOWN = array<vec3<f32>, 6>(
    vec3(0.0, 1.0, 0.0), vec3(0.0, 1.0, 0.0), vec3(0.0, 1.0, 0.0),
    vec3(0.0, 0.0, -1.0), vec3(0.0, 0.0, 1.0), vec3(0.0, 1.0, 0.0));
const FACE_FORWARD = array<vec3<f32>, 6>(
    vec3(0.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), vec3(-1.0, 0.0, 0.0),
    vec3(0.0, 1.0, 0.0), vec3(0.0, -1.0, 0.0), vec3(0.0, 0.0, -1.0));

fn vertex_position(v: Vertex) -> vec3<f32> {
    return vec3(v.px, v.py, v.pz);
}

// A visibility texel's instance id (red, and blue for the edge layer) carries in its top bits the
// epoch of the view that drew it, so that the targets need no clear between views: ids of an
// earlier view read as empty. Instance ids stay below 2^16 (scenes' MAX_INSTANCES).
const EPOCH_SHIFT: u32 = 24u;

fn tag_epoch(instance: u32, epoch: u32) -> u32 {
    return instance | (epoch << EPOCH_SHIFT);
}

// The (instance, triangle) id if it is of this epoch, else (0, 0): empty.
fn of_epoch(id: vec2<u32>, epoch: u32) -> vec2<u32> {
    let current = (id.x >> EPOCH_SHIFT) == epoch;
    return select(vec2(0u), vec2(id.x & ((1u << EPOCH_SHIFT) - 1u), id.y), current);
}
