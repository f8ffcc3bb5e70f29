// The visibility buffer: for every texel of a cube face, which (instance, triangle) is nearest.
// Vertices are pulled from storage buffers, so one draw per instance needs no vertex layout and
// the triangle id is simply vertex_index / 3 (vertex_index / 6 for the edges' lines; the corners'
// points look theirs up in `corners`).

@group(0) @binding(0) var<storage, read> vertices: array<Vertex>;
@group(0) @binding(1) var<storage, read> indices: array<u32>;
@group(0) @binding(2) var<storage, read> instances: array<Instance>;
@group(0) @binding(6) var<storage, read> camera_positions: array<vec4<f32>>;
// Per mesh, for each vertex, the first place in its index list that names it (3 · triangle + corner).
@group(0) @binding(7) var<storage, read> corners: array<u32>;

struct Face {
    index: u32,
    near: f32,
    // The view's epoch (shared.wgsl).
    epoch: u32,
    _pad: u32,
}
@group(1) @binding(0) var<uniform> face: Face;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) id: vec2<u32>,
}

// Triangle k of the instance's draw, corner c (0..3), projected onto the current face.
fn corner(ii: u32, k: u32, c: u32) -> VertexOut {
    let index = indices[instances[ii].first_index + 3u * k + c];
    let p = camera_positions[instances[ii].camera_base + index].xyz;
    let f = vec3(dot(FACE_RIGHT[face.index], p), dot(FACE_DOWN[face.index], p), dot(FACE_FORWARD[face.index], p));
    var out: VertexOut;
    // A 90° frustum with reversed, infinite depth: depth = near / z, 1 at the near plane, → 0 far away.
    out.clip = vec4(f.x, -f.y, face.near, f.z);
    out.id = vec2(tag_epoch(ii + 1u, face.epoch), k);
    return out;
}

// Filled triangles: a texel shows the nearest triangle that covers its centre.
@vertex
fn vs_main(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VertexOut {
    return corner(ii, vi / 3u, vi % 3u);
}

// The same triangles' edges as lines, and their corners as points, into a second layer after the
// fill (the texel's blue and alpha), depth-tested against it: a triangle thinner than a texel (a pole, a lane mark far away)
// covers no texel centre, but the line rule gives its edges a fragment in every texel row or
// column they cross, and a triangle smaller than a texel still gets one at each corner. Without
// them the exact resolve never sees such a triangle among its candidates. A layer of their own,
// because in the fill's layer they would hide the surface behind a thin object from the texels
// that are the only ones to show it (a road's far edge behind a pole).
//
// Their depth is pushed back by a relative EDGE_DEPTH_BIAS, so that an edge of the surface the
// fill already shows mostly loses the depth test and leaves its texel empty: in the default
// parking lot 3 % of pixels see any edge candidate. The test compares depths at two points (the
// fill's at the texel centre, the edge's on the line), up to half a texel apart, so on a steep
// surface (ground seen at a grazing angle) some of its own edges pass, which only costs resolve
// time, and a thin object just above it (a lane mark 1 cm over the road, about 1 % nearer at
// 20 m) can lose in a texel where the surface under the centre is nearer: a known limit.
const EDGE_DEPTH_BIAS: f32 = 1e-4;

@vertex
fn vs_edge(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VertexOut {
    let edge = vi / 2u;
    return behind(corner(ii, edge / 3u, (edge % 3u + vi % 2u) % 3u));
}

// One point per vertex, for the first triangle that has it: the same vertex drawn for a later
// triangle has the same depth and loses to the first.
@vertex
fn vs_corner(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VertexOut {
    let q = corners[instances[ii].first_corner + vi];
    return behind(corner(ii, q / 3u, q % 3u));
}

fn behind(v: VertexOut) -> VertexOut {
    var out = v;
    // depth = clip.z / clip.w = near / z: scaling clip.z scales the depth, as if z grew by 10⁻⁴.
    out.clip.z *= 1.0 - EDGE_DEPTH_BIAS;
    return out;
}

// The fill's id goes to red and green, the edge layer's to blue and alpha (each pipeline's write
// mask keeps the other's): one texel holds both, so the resolve loads each texel once.
@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<u32> {
    return vec4(in.id, 0u, 0u);
}

@fragment
fn fs_edge(in: VertexOut) -> @location(0) vec4<u32> {
    return vec4(0u, 0u, in.id);
}
