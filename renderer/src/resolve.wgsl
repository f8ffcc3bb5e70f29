// The exact resolve: for every fisheye pixel, the exact ray from the lens's ray table, the
// candidate triangles that the cube's visibility buffer holds around that direction, and an
// exact ray–triangle intersection. Distance, class and instance come from the pixel-centre ray;
// colour from one sample filtered over the pixel's footprint where the pixel shows one surface,
// else from jittered rays. Five passes (`cs_main` and the four over pixel lists, at the end).

@group(0) @binding(0) var<storage, read> vertices: array<Vertex>;
@group(0) @binding(1) var<storage, read> indices: array<u32>;
@group(0) @binding(2) var<storage, read> instances: array<Instance>;

struct Material {
    base_color: vec4<f32>,
    texel_offset: u32,
    width: u32,
    height: u32,
    // Mip levels, stored after level 0 in `texels` (mip.rs).
    levels: u32,
}
@group(0) @binding(3) var<storage, read> materials: array<Material>;
@group(0) @binding(4) var<storage, read> texels: array<u32>;
// Per triangle corner k: the triangle across the edge opposite that corner (0xffffffff: none).
@group(0) @binding(5) var<storage, read> adjacency: array<u32>;

// Every instance's vertices in this view's camera frame (transform.wgsl), so that an intersection
// reads three positions and multiplies no matrices.
@group(0) @binding(6) var<storage, read> camera_positions: array<vec4<f32>>;

const NO_NEIGHBOUR: u32 = 0xffffffffu;
const MAX_WALK: u32 = 64u;
// Instances this small (a pole, a sign, a box) are intersected whole where a walk would be
// needed: on a box the walk starts from a face seen edge-on and can leave the face it needs.
const WHOLE_TEST_TRIANGLES: u32 = 32u;

struct Params {
    width: u32,
    height: u32,
    face_size: u32,
    face_count: u32,
    samples: u32,
    near: f32,
    // The view's epoch: texels of others read as empty (shared.wgsl).
    epoch: u32,
    _pad: u32,
    sun_direction: vec4<f32>,   // camera frame, towards the sun
    sun_color: vec4<f32>,
    ambient: vec4<f32>,
    sky_color: vec4<f32>,
    jitter: array<vec4<f32>, MAX_SAMPLES>,
    srgb_to_linear: array<vec4<f32>, 64>,
}
@group(1) @binding(0) var<uniform> params: Params;
// Colour rays per pixel at most (renderer.rs's MAX_SAMPLES).
const MAX_SAMPLES: u32 = 16u;
@group(1) @binding(1) var<storage, read> rays: array<vec4<f32>>;
@group(1) @binding(2) var visibility: texture_2d_array<u32>;
// Per pixel: distance (f32 bits), label (class | instance << 8 | valid << 24), colour (RGBA8).
@group(1) @binding(3) var<storage, read_write> output: array<u32>;
// The pixels each later pass takes: [k] counts list k's pixels, which follow from
// 4 + k · width · height.
@group(1) @binding(4) var<storage, read_write> lists: array<atomic<u32>>;
// The indirect dispatches (x, 1, 1) of `cs_further` and of `cs_color`, one workgroup per
// LIST_GROUP listed pixels. Groups of their own: a pass that takes its dispatch from a buffer
// must not bind it.
@group(2) @binding(0) var<storage, read_write> later_dispatch: array<atomic<u32>, 6>;
// The indirect dispatch of the pass next in line, which takes the pixels this one hands off:
// `cs_general`'s, counted by `cs_main`, and `cs_slow`'s, counted by `cs_general`.
@group(3) @binding(0) var<storage, read_write> next_dispatch: array<atomic<u32>, 3>;
// Renderer::check_view refuses an image whose lists could need more workgroups than one dispatch
// may have (`max_compute_workgroups_per_dimension`, 65 535 on lavapipe: 16.7 megapixels).
const LIST_GROUP: u32 = 256u;
// The lists: pixels for the further search, for the walk, for jittered colour, and for the
// general resolve.
const FURTHER: u32 = 0u;
const SLOW: u32 = 1u;
const COLOR: u32 = 2u;
const GENERAL: u32 = 3u;

struct Hit {
    t: f32,
    instance: u32,   // index + 1; 0 = nothing
    triangle: u32,
    b1: f32,
    b2: f32,
}

fn no_hit() -> Hit {
    return Hit(3.4e38, 0u, 0u, 0.0, 0.0);
}

fn corner(first_index: u32, camera_base: u32, triangle: u32, k: u32) -> vec3<f32> {
    return camera_positions[camera_base + indices[first_index + 3u * triangle + k]].xyz;
}

// Where the ray meets the triangle's plane: Möller–Trumbore with the ray starting at the camera
// centre (the origin of every position here), barycentrics kept even outside the triangle.
// `t` is infinite when the ray is parallel to the plane.
fn plane_hit(id: vec2<u32>, d: vec3<f32>) -> Hit {
    let first = instances[id.x - 1u].first_index;
    let base = instances[id.x - 1u].camera_base;
    let v0 = corner(first, base, id.y, 0u);
    let e1 = corner(first, base, id.y, 1u) - v0;
    let e2 = corner(first, base, id.y, 2u) - v0;
    let p = cross(d, e2);
    let det = dot(e1, p);
    if (abs(det) < 1e-30) {
        return no_hit();
    }
    let inv = 1.0 / det;
    let s = -v0;
    let q = cross(s, e1);
    return Hit(dot(e2, q) * inv, id.x, id.y, dot(s, p) * inv, dot(d, q) * inv);
}

// A hair of tolerance so that rays along shared edges hit one of the two triangles.
const EDGE_EPS: f32 = 1e-6;

fn inside(h: Hit) -> bool {
    return h.b1 >= -EDGE_EPS && h.b2 >= -EDGE_EPS && h.b1 + h.b2 <= 1.0 + EDGE_EPS && h.t > params.near && h.t < 3.0e38;
}

fn intersect(id: vec2<u32>, d: vec3<f32>) -> Hit {
    if (id.x == 0u) {
        return no_hit();
    }
    let h = plane_hit(id, d);
    if (inside(h)) {
        return h;
    }
    return no_hit();
}

// From a triangle the ray misses, step across the edge on the far side of the ray's crossing
// of its plane until a triangle contains the crossing: exact where the cube's texels are coarser
// than the triangles (the ground near the horizon, slivers at a pole).
//
// Each step depends on the triangle alone, so a walk that comes back to a triangle goes round
// that cycle, none of whose triangles holds the crossing, until MAX_WALK: it ends there as a miss
// at once (Brent's check against the triangle at the last power-of-two step). Most walks that
// miss are such cycles, round a mesh the ray passes by: on the default parking lot this took the
// steps walked per camera from about 3 million to 0.4 million.
fn walk(start: vec2<u32>, d: vec3<f32>) -> Hit {
    var id = start;
    var mark = start.y;
    for (var step = 0u; step < MAX_WALK; step++) {
        if (step > 0u && id.y == mark) {
            return no_hit();
        }
        if ((step & (step - 1u)) == 0u) {
            mark = id.y;
        }
        let h = plane_hit(id, d);
        if (!(h.t > params.near && h.t < 3.0e38)) {
            return no_hit();
        }
        if (inside(h)) {
            return h;
        }
        let b0 = 1.0 - h.b1 - h.b2;
        var k = 0u;
        if (h.b1 < b0 && h.b1 <= h.b2) {
            k = 1u;
        } else if (h.b2 < b0 && h.b2 < h.b1) {
            k = 2u;
        }
        let next = adjacency[instances[id.x - 1u].first_index + 3u * id.y + k];
        if (next == NO_NEIGHBOUR) {
            return no_hit();
        }
        id = vec2(id.x, next);
    }
    return no_hit();
}

fn face_of(d: vec3<f32>) -> u32 {
    let a = abs(d);
    if (a.z >= a.x && a.z >= a.y) {
        return select(5u, 0u, d.z > 0.0);
    }
    if (a.x >= a.y) {
        return select(2u, 1u, d.x > 0.0);
    }
    return select(4u, 3u, d.y > 0.0);
}

// The distinct (instance, triangle) ids that the 3×3 visibility texels around a direction show:
// `ids[0..fill)` from the face's fill layer (each texel's red and green), `ids[fill..count)`
// from its edge layer (blue and alpha)
// (visibility.wgsl), which holds mostly what lies in front of the fill and is empty almost
// everywhere. At most 9, as many as the fill alone can give (so where the fill already shows 9
// distinct triangles, edge candidates are dropped): with room for 18, lavapipe's resolve
// took 1.2–1.4× as long (measured against 9 with `bench --bin render`), even where few are used.
const MAX_CANDIDATES: u32 = 9u;
struct Candidates {
    ids: array<vec2<u32>, MAX_CANDIDATES>,
    fill: u32,
    count: u32,
    // Whether a fill texel of the window shows nothing (sky or void).
    open: bool,
}

fn gather(d: vec3<f32>) -> Candidates {
    var c: Candidates;
    c.count = 0u;
    c.fill = 0u;
    c.open = false;
    let w = window(d);
    // The fill layer's ids first, then the edge layer's.
    add(&c, w[0].xy, true);
    add(&c, w[1].xy, true);
    add(&c, w[2].xy, true);
    add(&c, w[3].xy, true);
    add(&c, w[4].xy, true);
    add(&c, w[5].xy, true);
    add(&c, w[6].xy, true);
    add(&c, w[7].xy, true);
    add(&c, w[8].xy, true);
    c.fill = c.count;
    add(&c, w[0].zw, false);
    add(&c, w[1].zw, false);
    add(&c, w[2].zw, false);
    add(&c, w[3].zw, false);
    add(&c, w[4].zw, false);
    add(&c, w[5].zw, false);
    add(&c, w[6].zw, false);
    add(&c, w[7].zw, false);
    add(&c, w[8].zw, false);
    return c;
}

// The 3×3 visibility texels around a direction, row by row, clamped to the face: at its border
// some texels come again after their first visit, which adds no candidate and keeps their order.
// All empty where the direction meets no face the lens has. Written out with fixed indices, so
// that the texels stay in registers.
fn window(d: vec3<f32>) -> array<vec4<u32>, 9> {
    let f = face_of(d);
    if (f >= params.face_count) {
        return array<vec4<u32>, 9>();
    }
    let z = dot(FACE_FORWARD[f], d);
    let n = f32(params.face_size);
    let s = (dot(FACE_RIGHT[f], d) / z + 1.0) * 0.5 * n;
    let t = (dot(FACE_DOWN[f], d) / z + 1.0) * 0.5 * n;
    let last = i32(params.face_size) - 1;
    let cx = clamp(i32(floor(s)), 0, last);
    let cy = clamp(i32(floor(t)), 0, last);
    return array(
        texel_ids(f, cx - 1, cy - 1),
        texel_ids(f, cx, cy - 1),
        texel_ids(f, cx + 1, cy - 1),
        texel_ids(f, cx - 1, cy),
        texel_ids(f, cx, cy),
        texel_ids(f, cx + 1, cy),
        texel_ids(f, cx - 1, cy + 1),
        texel_ids(f, cx, cy + 1),
        texel_ids(f, cx + 1, cy + 1),
    );
}

// Whether the window's nine fill texels all show one id (or all nothing) and its edge layer is
// empty; then the candidates `gather` gives are that id alone (none for (0, 0)), and the pixel
// shows that one surface: 94–96 % of the pixels of the default parking lot, sky included.
struct OneId {
    one: bool,
    // (0, 0) where not `one`.
    id: vec2<u32>,
}

fn one_id(d: vec3<f32>) -> OneId {
    let w = window(d);
    let id = w[4].xy;
    let same = all(w[0].xy == id) && all(w[1].xy == id) && all(w[2].xy == id) && all(w[3].xy == id)
        && all(w[5].xy == id) && all(w[6].xy == id) && all(w[7].xy == id) && all(w[8].xy == id);
    let edges = w[0].z | w[1].z | w[2].z | w[3].z | w[4].z | w[5].z | w[6].z | w[7].z | w[8].z;
    let one = same && edges == 0u;
    return OneId(one, select(vec2(0u), id, one));
}

// Texel (x, y) of face f, clamped to it: the fill's id and the edge layer's, each empty unless
// this view drew it.
fn texel_ids(f: u32, x: i32, y: i32) -> vec4<u32> {
    let last = i32(params.face_size) - 1;
    let t = textureLoad(visibility, vec2(clamp(x, 0, last), clamp(y, 0, last)), i32(f), 0);
    return vec4(of_epoch(t.xy, params.epoch), of_epoch(t.zw, params.epoch));
}

// One texel's id into the candidates, unless it is empty (from the fill: the window is open) or
// there already, or they are full.
fn add(c: ptr<function, Candidates>, id: vec2<u32>, fill: bool) {
    if (id.x == 0u) {
        (*c).open = (*c).open || fill;
        return;
    }
    // Written out with fixed indices: lavapipe keeps the candidates in registers then, where a
    // loop over them indexes the array per lane (the window and this test written out took the
    // resolve from 447–469 to 346–364 ms per 1280×966 camera, `bench --bin render`). Unused slots
    // hold (0, 0), which no id equals.
    let n = (*c).count;
    let ids = (*c).ids;
    let repeated = all(ids[0] == id) || all(ids[1] == id) || all(ids[2] == id) || all(ids[3] == id)
        || all(ids[4] == id) || all(ids[5] == id) || all(ids[6] == id) || all(ids[7] == id) || all(ids[8] == id);
    if (!repeated && n < MAX_CANDIDATES) {
        (*c).ids[0] = select(ids[0], id, n == 0u);
        (*c).ids[1] = select(ids[1], id, n == 1u);
        (*c).ids[2] = select(ids[2], id, n == 2u);
        (*c).ids[3] = select(ids[3], id, n == 3u);
        (*c).ids[4] = select(ids[4], id, n == 4u);
        (*c).ids[5] = select(ids[5], id, n == 5u);
        (*c).ids[6] = select(ids[6], id, n == 6u);
        (*c).ids[7] = select(ids[7], id, n == 7u);
        (*c).ids[8] = select(ids[8], id, n == 8u);
        (*c).count = n + 1u;
    }
}

fn small(instance: u32) -> bool {
    return instances[instance - 1u].triangle_count <= WHOLE_TEST_TRIANGLES;
}

// Whether `nearest(c, d, true)` could find more than `hit`: a candidate it would search further
// (`missed`: the candidates the ray misses, from `intersections`). True for about 1.3 % of the
// pixels of the default parking lot, which are listed for `cs_further`, so that the general
// pass's own code stays the lean search.
fn needs_further(c: Candidates, missed: u32, hit: Hit) -> bool {
    for (var k = 0u; k < c.count; k++) {
        if (searched_further(c, k, hit.instance) && (missed & (1u << k)) != 0u) {
            return true;
        }
    }
    return false;
}

// Candidate k, if the ray misses it, is searched further: it comes from the edge layer, or from a
// small instance other than the one hit.
fn searched_further(c: Candidates, k: u32, hit_instance: u32) -> bool {
    let id = c.ids[k];
    return k >= c.fill || (id.x != hit_instance && small(id.x));
}

// The nearest of the candidates the ray hits, and which it misses (bit k: candidate k).
struct Intersections {
    hit: Hit,
    missed: u32,
}

fn intersections(c: Candidates, d: vec3<f32>) -> Intersections {
    var best = no_hit();
    var missed = 0u;
    for (var k = 0u; k < c.count; k++) {
        let h = intersect(c.ids[k], d);
        if (h.t < best.t) {
            best = h;
        }
        if (h.instance == 0u) {
            missed |= 1u << k;
        }
    }
    return Intersections(best, missed);
}

// Whether the ray misses every fill candidate, so that `nearest` walks the mesh from them, even
// if an edge candidate is hit: that one may be a farther surface of the same object.
fn needs_walk(c: Candidates, missed: u32) -> bool {
    let fill_missed = (1u << c.fill) - 1u;
    return c.fill > 0u && (missed & fill_missed) == fill_missed;
}

// The nearest exact hit among the candidates; where the ray falls between the fill's
// candidates, the nearest surface a mesh walk from each reaches.
//
// `thorough` (the pixel-centre ray of a pixel that `needs_further` picks, in `cs_further`) goes
// further for the candidates that the ray misses, where they come from the edge layer, or from a
// small instance other than the hit (a pole's outline): a thin object's texels show whichever of
// its triangles owns its nearest edge, often a side seen edge-on, where a walk in that plane
// wanders off. So small instances (a pole, a sign) are intersected whole, and larger ones walked
// from that triangle's three neighbours, where the face the ray meets usually is one step away.
fn nearest(c: Candidates, d: vec3<f32>, thorough: bool) -> Hit {
    return nearest_after(c, d, intersections(c, d), thorough);
}

// `nearest`, given the candidates' `intersections` already computed.
fn nearest_after(c: Candidates, d: vec3<f32>, first: Intersections, thorough: bool) -> Hit {
    var best = first.hit;
    let missed = first.missed;
    if (needs_walk(c, missed)) {
        for (var k = 0u; k < c.fill; k++) {
            let h = walk(c.ids[k], d);
            if (h.t < best.t) {
                best = h;
            }
        }
    }
    if (!thorough) {
        return best;
    }
    // Which missed candidates to search further, and whether whole (small instances).
    var further = 0u;
    var whole = 0u;
    for (var k = 0u; k < c.count; k++) {
        let id = c.ids[k];
        if ((missed & (1u << k)) != 0u && searched_further(c, k, best.instance)) {
            further |= 1u << k;
            // Each small instance once.
            var seen = false;
            for (var j = 0u; j < k; j++) {
                seen = seen || ((whole & (1u << j)) != 0u && c.ids[j].x == id.x);
            }
            if (small(id.x) && !seen) {
                whole |= 1u << k;
            }
        }
    }
    for (var k = 0u; k < c.count; k++) {
        if ((further & (1u << k)) == 0u) {
            continue;
        }
        let id = c.ids[k];
        let inst = instances[id.x - 1u];
        if (small(id.x)) {
            let count = select(0u, inst.triangle_count, (whole & (1u << k)) != 0u);
            for (var t = 0u; t < count; t++) {
                let h = intersect(vec2(id.x, t), d);
                if (h.t < best.t) {
                    best = h;
                }
            }
            continue;
        }
        for (var e = 0u; e < 3u; e++) {
            let next = adjacency[inst.first_index + 3u * id.y + e];
            if (next != NO_NEIGHBOUR) {
                let h = walk(vec2(id.x, next), d);
                if (h.t < best.t) {
                    best = h;
                }
            }
        }
    }
    return best;
}

// An 8-bit sRGB value in linear light, from the table in the parameters (no pow per texel).
fn decode(c: u32) -> f32 {
    return params.srgb_to_linear[c >> 2u][c & 3u];
}

fn linear_to_srgb(c: f32) -> f32 {
    let x = clamp(c, 0.0, 1.0);
    if (x <= 0.0031308) {
        return x * 12.92;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

// i mod n in [0, n) (repeat wrap) without `%` on a negative operand, which WGSL defines but
// GLSL leaves undefined: on OpenGL adapters it picked wrong texels at every left and top edge.
fn wrap(i: i32, n: i32) -> i32 {
    var r = i - i32(floor(f32(i) / f32(n))) * n;
    if (r < 0) {
        r += n;
    }
    if (r >= n) {
        r -= n;
    }
    return r;
}

// One mip level of a material's texture: where its texels start, and its size.
struct Level {
    offset: u32,
    width: i32,
    height: i32,
}

// Level k: each side halved k times, at least 1, stored after the levels before it (mip.rs).
fn level(m: Material, k: u32) -> Level {
    var l = Level(m.texel_offset, i32(m.width), i32(m.height));
    for (var j = 0u; j < k; j++) {
        l = next_level(l);
    }
    return l;
}

fn next_level(l: Level) -> Level {
    return Level(l.offset + u32(l.width * l.height), max(l.width >> 1u, 1), max(l.height >> 1u, 1));
}

fn select_level(a: Level, b: Level, second: bool) -> Level {
    return Level(select(a.offset, b.offset, second), select(a.width, b.width, second), select(a.height, b.height, second));
}

// Texel (xi, yi) of a level, both within it.
fn texel_at(l: Level, xi: i32, yi: i32) -> vec4<f32> {
    let p = texels[l.offset + u32(yi * l.width + xi)];
    return vec4(decode(p & 0xffu), decode((p >> 8u) & 0xffu), decode((p >> 16u) & 0xffu), f32(p >> 24u) / 255.0);
}

// Bilinear, with repeat wrap, in linear colour; texel centres at ((i + 0.5)/W, (j + 0.5)/H).
fn sample_level(l: Level, uv: vec2<f32>) -> vec4<f32> {
    let x = uv.x * f32(l.width) - 0.5;
    let y = uv.y * f32(l.height) - 0.5;
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    // One wrap per axis: the next texel is the wrapped one's neighbour, or the first.
    let i0 = wrap(i32(x0), l.width);
    let j0 = wrap(i32(y0), l.height);
    let i1 = select(i0 + 1, 0, i0 + 1 >= l.width);
    let j1 = select(j0 + 1, 0, j0 + 1 >= l.height);
    let top = mix(texel_at(l, i0, j0), texel_at(l, i1, j0), fx);
    let bottom = mix(texel_at(l, i0, j1), texel_at(l, i1, j1), fx);
    return mix(top, bottom, fy);
}

// More trilinear samples along the footprint's long axis than this, and the footprint is blurred
// across it instead.
const MAX_ANISOTROPY: f32 = 4.0;

// How a pixel's footprint is sampled: `n` trilinear samples at level `lod`, spaced along `axis`
// (the footprint's long axis in uv) about its centre.
struct Footprint {
    n: f32,
    lod: f32,
    axis: vec2<f32>,
}

// One sample of level 0: the exact answer where a texel covers the footprint.
fn point_footprint() -> Footprint {
    return Footprint(1.0, 0.0, vec2(0.0));
}

// One sample of the last level: the texture's mean, for an unbounded footprint.
fn mean_footprint(m: Material) -> Footprint {
    return Footprint(1.0, f32(m.levels), vec2(0.0));
}

// The footprint given as the change of uv over one pixel step in each image direction (gx, gy):
// a line of trilinear samples along its major axis, at the level of its minor axis (the usual
// anisotropic approximation of the footprint's ellipse).
fn footprint(m: Material, gx: vec2<f32>, gy: vec2<f32>) -> Footprint {
    let size = vec2(f32(m.width), f32(m.height));
    let lx = length(gx * size);
    let ly = length(gy * size);
    let major = max(lx, ly);
    let minor = min(lx, ly);
    if (major <= 1.0) {
        // Magnified.
        return point_footprint();
    }
    if (!(major < 1e30)) {
        return mean_footprint(m);
    }
    let n = clamp(ceil(major / max(minor, 1e-20)), 1.0, MAX_ANISOTROPY);
    return Footprint(n, log2(max(major / n, 1e-20)), select(gy, gx, lx >= ly));
}

// The texture filtered over the footprint: the mean of `n` trilinear samples, each between the
// two levels around `lod` (0 = full resolution), or of the one level where `lod` is whole.
//
// One loop over (sample, level) pairs, with one copy of the texel code in it: lavapipe runs every
// branch for every lane, so a trilinear sample written as two level samples cost every lane both,
// and its separate branches each a copy.
fn sample_footprint(m: Material, uv: vec2<f32>, f: Footprint) -> vec4<f32> {
    let l = clamp(f.lod, 0.0, f32(m.levels - 1u));
    let k = floor(l);
    let levels = select(2u, 1u, l == k);
    // The two levels around `lod`, found once: `level` walks the chain from level 0.
    let l0 = level(m, u32(k));
    let l1 = next_level(l0);
    var c = vec4(0.0);
    var near = vec4(0.0);
    for (var q = 0u; q < u32(f.n) * levels; q++) {
        let i = f32(q / levels);
        let s = sample_level(select_level(l0, l1, q % levels == 1u), uv + f.axis * ((i + 0.5) / f.n - 0.5));
        if (levels == 1u) {
            c += s;
        } else if (q % 2u == 0u) {
            near = s;
        } else {
            c += mix(near, s, l - k);
        }
    }
    return c / f.n;
}

fn barycentric(h: Hit) -> vec3<f32> {
    return vec3(1.0 - h.b1 - h.b2, h.b1, h.b2);
}

// Linear radiance seen along d: base colour × texture × (ambient + sun·N·L), or the sky.
//
// The texture is filtered over the ray's footprint: (ddx, ddy) step the direction by one pixel
// (the lens's own ray table, so the footprint is the fisheye's, not a pinhole's), scaled by
// `scale` (a jittered ray stands for 1/N of the pixel). Where the ray table has no neighbour
// (ddx or ddy zero), the texture is sampled at full resolution.
fn shade(d: vec3<f32>, hit: Hit, ddx: vec3<f32>, ddy: vec3<f32>, scale: f32) -> vec3<f32> {
    if (hit.instance == 0u) {
        return params.sky_color.xyz;
    }
    let inst = instances[hit.instance - 1u];
    let id = vec2(hit.instance, hit.triangle);
    // The neighbouring rays' crossings of the hit's plane, barycentrics outside it allowed.
    let hx = plane_hit(id, normalize(d + ddx));
    let hy = plane_hit(id, normalize(d + ddy));
    let w = barycentric(hit);
    let wx = barycentric(hx);
    let wy = barycentric(hy);
    var uv = vec2(0.0);
    var uvx = vec2(0.0);
    var uvy = vec2(0.0);
    var normal = vec3(0.0);
    for (var k = 0u; k < 3u; k++) {
        let index = indices[inst.first_index + 3u * hit.triangle + k];
        let v = vertices[inst.base_vertex + index];
        let t = vec2(v.u, v.v);
        uv += w[k] * t;
        uvx += wx[k] * t;
        uvy += wy[k] * t;
        normal += w[k] * vec3(v.nx, v.ny, v.nz);
    }
    var n = normalize((inst.model * vec4(normal, 0.0)).xyz);
    if (dot(n, d) > 0.0) {
        n = -n;
    }
    let m = materials[inst.material];
    var f = point_footprint();
    if (all(ddx == vec3(0.0)) || all(ddy == vec3(0.0))) {
        // No neighbouring ray: full resolution.
    } else if (hx.t > 0.0 && hx.t < 3.0e38 && hy.t > 0.0 && hy.t < 3.0e38) {
        f = footprint(m, (uvx - uv) * scale, (uvy - uv) * scale);
    } else {
        // A neighbour that misses the plane (past its horizon): the footprint is unbounded, and
        // the texture's mean is what the pixel sees.
        f = mean_footprint(m);
    }
    let albedo = m.base_color * sample_footprint(m, uv, f);
    let light = params.ambient.xyz + params.sun_color.xyz * max(dot(n, params.sun_direction.xyz), 0.0);
    return albedo.xyz * light;
}

fn ray_at(u: u32, v: u32) -> vec4<f32> {
    return rays[v * params.width + u];
}

// The ray through a sub-pixel position, interpolated between the four surrounding pixel-centre
// rays (colour anti-aliasing only; ground truth always uses the exact centre ray).
fn jittered_ray(u: u32, v: u32, offset: vec2<f32>, centre: vec3<f32>) -> vec3<f32> {
    let x = clamp(f32(u) + offset.x, 0.0, f32(params.width - 1u));
    let y = clamp(f32(v) + offset.y, 0.0, f32(params.height - 1u));
    let x0 = u32(floor(x));
    let y0 = u32(floor(y));
    let x1 = min(x0 + 1u, params.width - 1u);
    let y1 = min(y0 + 1u, params.height - 1u);
    let r00 = ray_at(x0, y0);
    let r10 = ray_at(x1, y0);
    let r01 = ray_at(x0, y1);
    let r11 = ray_at(x1, y1);
    if (r00.w * r10.w * r01.w * r11.w == 0.0) {
        return centre;
    }
    let fx = x - floor(x);
    let fy = y - floor(y);
    return normalize(mix(mix(r00.xyz, r10.xyz, fx), mix(r01.xyz, r11.xyz, fx), fy));
}

// The change of direction from this pixel's ray to the next one along (du, dv): forward where
// that pixel has a ray, else backward, mirrored; zero where neither has one.
fn pixel_step(u: u32, v: u32, du: u32, dv: u32, d: vec3<f32>) -> vec3<f32> {
    if (u + du < params.width && v + dv < params.height) {
        let r = ray_at(u + du, v + dv);
        if (r.w > 0.0) {
            return r.xyz - d;
        }
    }
    if (u >= du && v >= dv) {
        let r = ray_at(u - du, v - dv);
        if (r.w > 0.0) {
            return d - r.xyz;
        }
    }
    return vec3(0.0);
}

// Whether everything the cube shows around the pixel is the hit's own instance, with no sky
// beside it and no edge in front of it (the edge layer is empty there), or nothing at all: then the jittered colour rays
// meet the surface the centre ray meets, or nothing, and one filtered sample gives the colour.
fn one_surface(c: Candidates, hit: Hit) -> bool {
    if (c.count == 0u) {
        return true;
    }
    if (hit.instance == 0u || c.open || c.fill != c.count) {
        return false;
    }
    for (var k = 0u; k < c.count; k++) {
        if (c.ids[k].x != hit.instance) {
            return false;
        }
    }
    return true;
}

fn write_pixel(pixel: u32, hit: Hit) {
    var distance = 0.0;
    var label = 0u;
    if (hit.instance != 0u) {
        distance = hit.t;
        label = instances[hit.instance - 1u].label | (1u << 24u);
    }
    output[3u * pixel] = bitcast<u32>(distance);
    output[3u * pixel + 1u] = label;
}

fn write_color(pixel: u32, color: vec3<f32>) {
    let srgb = vec4(linear_to_srgb(color.x), linear_to_srgb(color.y), linear_to_srgb(color.z), 1.0);
    output[3u * pixel + 2u] = pack4x8unorm(srgb);
}

fn list_length(k: u32) -> u32 {
    return atomicLoad(&lists[k]);
}

// Where entry i of list k lies in `lists`.
fn list_index(k: u32, i: u32) -> u32 {
    return 4u + k * params.width * params.height + i;
}

fn listed(k: u32, i: u32) -> u32 {
    return atomicLoad(&lists[list_index(k, i)]);
}

// Appends a pixel to list k; true where it opens a new workgroup of that list's pass, whose
// dispatch the caller counts up.
fn append(k: u32, pixel: u32) -> bool {
    let slot = atomicAdd(&lists[k], 1u);
    atomicStore(&lists[list_index(k, slot)], pixel);
    return slot % LIST_GROUP == 0u;
}

// To FURTHER or COLOR.
fn list_later(k: u32, pixel: u32) {
    if (append(k, pixel)) {
        atomicAdd(&later_dispatch[select(0u, 3u, k == COLOR)], 1u);
    }
}

// To the pass next in line: GENERAL from `cs_main`, SLOW from `cs_general`.
fn hand_off(k: u32, pixel: u32) {
    if (append(k, pixel)) {
        atomicAdd(&next_dispatch[0], 1u);
    }
}

// A pixel whose centre hit is known: its distance and label, the further search if it needs one,
// and its colour where one filtered sample gives it, else a place on the colour list.
fn finish(gid: vec2<u32>, c: Candidates, d: vec3<f32>, first: Intersections, hit: Hit) {
    let pixel = gid.y * params.width + gid.x;
    write_pixel(pixel, hit);
    if (needs_further(c, first.missed, hit)) {
        list_later(FURTHER, pixel);
    }
    if (params.samples <= 1u || one_surface(c, hit)) {
        write_filtered(gid, d, hit);
    } else {
        list_later(COLOR, pixel);
    }
}

// The texture filtered over the footprint as the pixel's colour, where the jittered rays would
// all meet the surface the centre ray meets.
fn write_filtered(gid: vec2<u32>, d: vec3<f32>, hit: Hit) {
    let ddx = pixel_step(gid.x, gid.y, 1u, 0u, d);
    let ddy = pixel_step(gid.x, gid.y, 0u, 1u, d);
    write_color(gid.y * params.width + gid.x, shade(d, hit, ddx, ddy, 1.0));
}

// The resolve runs as passes over lists of pixels, each with as little code as it can: lavapipe
// (Mesa 22) runs both sides of every branch for all lanes, merely masked, so code that few pixels
// need costs every pixel unless it lives in a pass of its own (measured with `bench --bin
// render`: the whole shader with every lane masked off took 45 % of its full time).
//
// The main pass: the pixels whose window shows one id (`one_id`), which is then the pixel's
// only candidate. Where the ray hits it, that is the pixel's hit, and one filtered sample its
// colour; where the ray meets no face or the window shows nothing, the sky. Every other pixel
// goes to `cs_general`: the candidates' dedup alone, in the main pass, took 45 ms per 1280×966
// camera.
@compute @workgroup_size(8, 8)
fn cs_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= params.width || gid.y >= params.height) {
        return;
    }
    let pixel = gid.y * params.width + gid.x;
    let ray = rays[pixel];
    if (ray.w <= 0.0) {
        write_pixel(pixel, no_hit());
        write_color(pixel, vec3(0.0));
        return;
    }
    let d = ray.xyz;
    let w = one_id(d);
    let hit = intersect(w.id, d);
    if (!w.one || (w.id.x != 0u && hit.instance == 0u)) {
        hand_off(GENERAL, pixel);
        return;
    }
    write_pixel(pixel, hit);
    write_filtered(gid.xy, d, hit);
}

fn pixel_xy(pixel: u32) -> vec2<u32> {
    return vec2(pixel % params.width, pixel / params.width);
}

// The general resolve for the pixels `cs_main` hands off: the exact hit among the candidates
// for the pixel-centre ray, and one filtered colour sample where the pixel shows one surface. A
// pixel whose ray misses every fill candidate goes to `cs_slow`, which walks the mesh.
@compute @workgroup_size(256)
fn cs_general(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= list_length(GENERAL)) {
        return;
    }
    let pixel = listed(GENERAL, gid.x);
    let d = rays[pixel].xyz;
    let c = gather(d);
    let first = intersections(c, d);
    if (needs_walk(c, first.missed)) {
        hand_off(SLOW, pixel);
        return;
    }
    finish(pixel_xy(pixel), c, d, first, first.hit);
}

// The general pass's pixels that need the mesh walk (rays between the fill's triangles).
@compute @workgroup_size(256)
fn cs_slow(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= list_length(SLOW)) {
        return;
    }
    let pixel = listed(SLOW, gid.x);
    let d = rays[pixel].xyz;
    let c = gather(d);
    let first = intersections(c, d);
    finish(pixel_xy(pixel), c, d, first, nearest_after(c, d, first, false));
}

// The further search (`nearest`) for the listed pixels. It replaces their distance and label;
// their colour is the other passes'.
@compute @workgroup_size(256)
fn cs_further(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= list_length(FURTHER)) {
        return;
    }
    let pixel = listed(FURTHER, gid.x);
    let d = rays[pixel].xyz;
    let hit = nearest(gather(d), d, true);
    if (hit.instance != 0u) {
        write_pixel(pixel, hit);
    }
}

// Jittered colour rays for the listed pixels, which show more than one surface. The rays stay
// within the pixel, so they share the centre's candidates.
@compute @workgroup_size(256)
fn cs_color(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= list_length(COLOR)) {
        return;
    }
    let pixel = listed(COLOR, gid.x);
    let xy = pixel_xy(pixel);
    let d = rays[pixel].xyz;
    let candidates = gather(d);
    let ddx = pixel_step(xy.x, xy.y, 1u, 0u, d);
    let ddy = pixel_step(xy.x, xy.y, 0u, 1u, d);
    let scale = inverseSqrt(f32(params.samples));
    // Each ray among the centre's candidates first. A ray that meets none of them searches its
    // own window's after the loop, in a loop over just those rays: inside the first loop, that
    // second search ran, masked, for every ray of every lane (a third of the instructions of a
    // whole 640×483 render, counted with cachegrind).
    var colors: array<vec3<f32>, MAX_SAMPLES>;
    var missed = 0u;
    for (var k = 0u; k < params.samples; k++) {
        let dj = jittered_ray(xy.x, xy.y, params.jitter[k].xy, d);
        let hj = nearest(candidates, dj, false);
        if (hj.instance == 0u && candidates.count > 0u) {
            missed |= 1u << k;
        }
        colors[k] = shade(dj, hj, ddx, ddy, scale);
    }
    var left = missed;
    while (left != 0u) {
        let k = firstTrailingBit(left);
        left &= left - 1u;
        let dj = jittered_ray(xy.x, xy.y, params.jitter[k].xy, d);
        colors[k] = shade(dj, nearest(gather(dj), dj, false), ddx, ddy, scale);
    }
    // Summed in the rays' order.
    var color = vec3(0.0);
    for (var k = 0u; k < params.samples; k++) {
        color += colors[k];
    }
    write_color(pixel, color / f32(params.samples));
}
