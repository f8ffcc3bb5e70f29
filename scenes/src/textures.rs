//! Procedural texture patterns, baked deterministically into RGBA8 images.
//!
//! Tiling patterns (asphalt, paint, kerb, paving, grass, facades, hedges) use periodic noise so
//! that REPEAT sampling shows no seams. Small assets share 4 × 4 atlases (one cell per look:
//! paint, glass, tyre, skin…), so that one instance keeps one material and one instance id while
//! showing several surfaces.
//!
//! Baked images are a pure function of (pattern, size) and are cached for the process: scenes
//! draw their variety from which variants and colours they use, and tests that generate many
//! scenes do not pay for baking again.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use crate::material::{Texture, linear_to_srgb, srgb_to_linear};
use crate::mesh::UvRect;

/// What to bake. Colours are sRGB bytes so that the key hashes exactly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Pattern {
    Asphalt {
        variant: u32,
    },
    LanePaint {
        yellow: bool,
    },
    /// One kerb stone per repeat (1 m along, 0.5 m across).
    Kerb,
    /// Sidewalk slabs, 4 × 4 per repeat (2 m).
    Paving {
        variant: u32,
    },
    Grass,
    /// One window bay by one storey per repeat.
    Facade {
        variant: u32,
    },
    Roof,
    Hedge,
    Metal,
    /// Neutral grain for imported surfaces that come without a texture.
    Generic,
    VehicleAtlas {
        paint: [u8; 3],
    },
    PersonAtlas {
        skin: [u8; 3],
        top: [u8; 3],
        bottom: [u8; 3],
        hair: [u8; 3],
        stripes: bool,
    },
    CycleAtlas {
        frame: [u8; 3],
    },
    SignAtlas,
    TreeAtlas {
        variant: u32,
    },
}

pub const FACADE_VARIANTS: u32 = 4;
pub const ASPHALT_VARIANTS: u32 = 3;
pub const PAVING_VARIANTS: u32 = 2;
pub const TREE_VARIANTS: u32 = 3;

/// Cells of [`Pattern::VehicleAtlas`].
pub mod vehicle_cell {
    pub const PAINT: usize = 0;
    pub const PAINT_SIDE: usize = 1;
    pub const TRIM: usize = 2;
    pub const GLASS: usize = 3;
    pub const TREAD: usize = 5;
    pub const WHEEL: usize = 6;
    pub const HEADLIGHT: usize = 7;
    pub const TAILLIGHT: usize = 8;
    pub const PLATE: usize = 9;
    pub const GRILLE: usize = 10;
    pub const UNDERBODY: usize = 11;
}

/// Cells of [`Pattern::PersonAtlas`].
pub mod person_cell {
    pub const SKIN: usize = 0;
    pub const TOP: usize = 1;
    pub const BOTTOM: usize = 2;
    pub const SHOES: usize = 3;
    pub const HAIR: usize = 4;
    pub const HELMET: usize = 5;
}

/// Cells of [`Pattern::CycleAtlas`] (bicycles and motorcycles).
pub mod cycle_cell {
    pub const FRAME: usize = 0;
    pub const METAL: usize = 1;
    pub const RUBBER: usize = 2;
    pub const SEAT: usize = 3;
    pub const ENGINE: usize = 4;
    pub const HEADLIGHT: usize = 5;
    pub const TAILLIGHT: usize = 6;
    pub const WHEEL: usize = 7;
    pub const PLASTIC: usize = 8;
}

/// Cells of [`Pattern::SignAtlas`] (sign faces and street furniture).
pub mod sign_cell {
    pub const SPEED_LIMIT: usize = 0;
    pub const NO_ENTRY: usize = 1;
    pub const WARNING: usize = 2;
    pub const PARKING: usize = 3;
    pub const STOP: usize = 4;
    pub const CROSSING: usize = 5;
    pub const BACK: usize = 6;
    pub const POLE: usize = 7;
    pub const LAMP: usize = 8;
    pub const CONCRETE: usize = 9;
}

/// Cells of [`Pattern::TreeAtlas`].
pub mod tree_cell {
    pub const BARK: usize = 0;
    pub const FOLIAGE: usize = 1;
    pub const FOLIAGE_LIGHT: usize = 2;
}

const GRID: usize = 4;

/// UV rectangle of atlas cell `i`, inset so that bilinear filtering never reaches a neighbour.
pub fn atlas_cell(i: usize) -> UvRect {
    let (col, row) = ((i % GRID) as f32, (i / GRID) as f32);
    let s = 1.0 / GRID as f32;
    let inset = 1.0 / 128.0;
    UvRect {
        min: [col * s + inset, row * s + inset],
        max: [(col + 1.0) * s - inset, (row + 1.0) * s - inset],
    }
}

/// Bakes (or fetches from the process cache) a pattern at `size` × `size`.
pub fn bake(pattern: Pattern, size: u32) -> Arc<Texture> {
    type Cache = Mutex<HashMap<(Pattern, u32), Arc<Texture>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let size = size.clamp(16, 4096);
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(t) = cache.lock().ok().and_then(|c| c.get(&(pattern, size)).cloned()) {
        return t;
    }
    let t = Arc::new(bake_uncached(pattern, size));
    if let Ok(mut c) = cache.lock() {
        // Bounded: configs with continuously varying colours must not grow memory forever.
        if c.len() > 512 {
            c.clear();
        }
        c.insert((pattern, size), t.clone());
    }
    t
}

pub fn bake_uncached(pattern: Pattern, size: u32) -> Texture {
    let mut c = Canvas::new(size);
    match pattern {
        Pattern::Asphalt { variant } => asphalt(&mut c, variant),
        Pattern::LanePaint { yellow } => lane_paint(&mut c, yellow),
        Pattern::Kerb => kerb(&mut c),
        Pattern::Paving { variant } => paving(&mut c, variant),
        Pattern::Grass => grass(&mut c),
        Pattern::Facade { variant } => facade(&mut c, variant),
        Pattern::Roof => roof(&mut c),
        Pattern::Hedge => hedge(&mut c),
        Pattern::Metal => metal(&mut c),
        Pattern::Generic => generic(&mut c),
        Pattern::VehicleAtlas { paint } => vehicle_atlas(&mut c, lin(paint)),
        Pattern::PersonAtlas {
            skin,
            top,
            bottom,
            hair,
            stripes,
        } => person_atlas(&mut c, lin(skin), lin(top), lin(bottom), lin(hair), stripes),
        Pattern::CycleAtlas { frame } => cycle_atlas(&mut c, lin(frame)),
        Pattern::SignAtlas => sign_atlas(&mut c),
        Pattern::TreeAtlas { variant } => tree_atlas(&mut c, variant),
    }
    c.into_texture()
}

// ------------------------------------------------------------------ noise and canvas

type Rgb = [f32; 3];

fn lin(c: [u8; 3]) -> Rgb {
    c.map(|v| srgb_to_linear(v as f32 / 255.0))
}

fn scale(c: Rgb, k: f32) -> Rgb {
    [c[0] * k, c[1] * k, c[2] * k]
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    let t = t.clamp(0.0, 1.0);
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn grey(v: f32) -> Rgb {
    [v, v, v]
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn hash01(seed: u64, x: i64, y: i64) -> f32 {
    let h = splitmix(
        seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    );
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Value noise on an n × n lattice that wraps around the texture, so that tiles join.
struct Lattice {
    n: i64,
    vals: Vec<f32>,
}

impl Lattice {
    fn new(seed: u64, n: u32) -> Lattice {
        let n = n.max(1) as i64;
        let vals = (0..n * n).map(|i| hash01(seed, i % n, i / n)).collect();
        Lattice { n, vals }
    }
    fn at(&self, u: f32, v: f32) -> f32 {
        let x = u * self.n as f32;
        let y = v * self.n as f32;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
        let (xi, yi) = (x0 as i64, y0 as i64);
        let g = |i: i64, j: i64| self.vals[(j.rem_euclid(self.n) * self.n + i.rem_euclid(self.n)) as usize];
        let a = g(xi, yi) + (g(xi + 1, yi) - g(xi, yi)) * sx;
        let b = g(xi, yi + 1) + (g(xi + 1, yi + 1) - g(xi, yi + 1)) * sx;
        a + (b - a) * sy
    }
}

/// Octaves of periodic value noise, normalised to about [0, 1].
struct Fbm {
    layers: Vec<(Lattice, f32)>,
    norm: f32,
}

impl Fbm {
    fn new(seed: u64, base_period: u32, octaves: u32) -> Fbm {
        let mut layers = Vec::new();
        let mut w = 1.0;
        let mut norm = 0.0;
        for o in 0..octaves {
            layers.push((Lattice::new(splitmix(seed + o as u64), base_period << o), w));
            norm += w;
            w *= 0.5;
        }
        Fbm { layers, norm }
    }
    fn at(&self, u: f32, v: f32) -> f32 {
        self.layers.iter().map(|(l, w)| l.at(u, v) * w).sum::<f32>() / self.norm
    }
}

struct Canvas {
    size: u32,
    px: Vec<Rgb>,
}

/// Where a pixel lies: integer position, position in the texture (u, v ∈ [0, 1)), and for
/// atlas cells the position inside the cell (lu, lv ∈ [0, 1)).
#[derive(Clone, Copy)]
struct Px {
    x: i64,
    y: i64,
    u: f32,
    v: f32,
    lu: f32,
    lv: f32,
}

impl Canvas {
    fn new(size: u32) -> Canvas {
        Canvas {
            size,
            px: vec![[0.0; 3]; (size * size) as usize],
        }
    }

    fn fill(&mut self, mut f: impl FnMut(Px) -> Rgb) {
        let s = self.size;
        for y in 0..s {
            for x in 0..s {
                let u = (x as f32 + 0.5) / s as f32;
                let v = (y as f32 + 0.5) / s as f32;
                self.px[(y * s + x) as usize] = f(Px {
                    x: x as i64,
                    y: y as i64,
                    u,
                    v,
                    lu: u,
                    lv: v,
                });
            }
        }
    }

    fn fill_cell(&mut self, cell: usize, mut f: impl FnMut(Px) -> Rgb) {
        let s = self.size;
        let cs = s / GRID as u32;
        let (cx, cy) = ((cell % GRID) as u32 * cs, (cell / GRID) as u32 * cs);
        for y in cy..cy + cs {
            for x in cx..cx + cs {
                let px = Px {
                    x: x as i64,
                    y: y as i64,
                    u: (x as f32 + 0.5) / s as f32,
                    v: (y as f32 + 0.5) / s as f32,
                    lu: (x - cx) as f32 / cs as f32 + 0.5 / cs as f32,
                    lv: (y - cy) as f32 / cs as f32 + 0.5 / cs as f32,
                };
                self.px[(y * s + x) as usize] = f(px);
            }
        }
    }

    fn into_texture(self) -> Texture {
        let mut rgba8 = Vec::with_capacity(self.px.len() * 4);
        for p in &self.px {
            for c in p {
                rgba8.push((linear_to_srgb(*c) * 255.0 + 0.5) as u8);
            }
            rgba8.push(255);
        }
        Texture {
            width: self.size,
            height: self.size,
            rgba8,
        }
    }
}

// ------------------------------------------------------------------ tiling patterns

fn asphalt(c: &mut Canvas, variant: u32) {
    let seed = 0xA5_0000 + variant as u64;
    let low = Fbm::new(seed, 4, 4);
    let patches = Fbm::new(seed + 7, 2, 3);
    let base = [0.062, 0.060, 0.058][variant as usize % 3];
    let tint = [[1.02, 1.0, 0.97], [1.0, 1.0, 1.0], [0.98, 1.0, 1.03]][variant as usize % 3];
    c.fill(|p| {
        let grain = hash01(seed + 1, p.x, p.y);
        let speck = hash01(seed + 2, p.x, p.y);
        let mut v = base * (0.75 + 0.5 * low.at(p.u, p.v)) * (0.8 + 0.4 * grain);
        v *= 0.85 + 0.3 * patches.at(p.u, p.v);
        if speck > 0.975 {
            v *= 1.9;
        } else if speck < 0.02 {
            v *= 0.5;
        }
        [v * tint[0], v * tint[1], v * tint[2]]
    });
}

fn lane_paint(c: &mut Canvas, yellow: bool) {
    let seed = 0x1A_0000 + yellow as u64;
    let wear = Fbm::new(seed, 8, 4);
    let paint: Rgb = if yellow { [0.75, 0.50, 0.04] } else { [0.72, 0.72, 0.70] };
    c.fill(|p| {
        let grain = hash01(seed + 1, p.x, p.y);
        let w = wear.at(p.u, p.v);
        let worn = smoothstep(0.6, 0.75, w);
        let under = grey(0.07 * (0.8 + 0.4 * grain));
        scale(mix(paint, under, worn * 0.85), 0.9 + 0.2 * grain)
    });
}

fn kerb(c: &mut Canvas) {
    let seed = 0xCB_0000;
    let low = Fbm::new(seed, 4, 4);
    c.fill(|p| {
        let grain = hash01(seed + 1, p.x, p.y);
        let mut v = 0.28 * (0.8 + 0.4 * low.at(p.u, p.v)) * (0.85 + 0.3 * grain);
        // Joint between stones at the tile edge, and a worn arris along one edge.
        if p.u < 0.012 || p.u > 0.992 {
            v = 0.05;
        } else if p.v < 0.04 {
            v *= 1.25;
        }
        [v, v * 0.99, v * 0.96]
    });
}

fn paving(c: &mut Canvas, variant: u32) {
    let seed = 0x9A_0000 + variant as u64;
    let low = Fbm::new(seed, 8, 3);
    let base: Rgb = if variant.is_multiple_of(2) {
        [0.24, 0.23, 0.22]
    } else {
        [0.28, 0.17, 0.13]
    };
    c.fill(|p| {
        let (fu, fv) = (p.u * 4.0, p.v * 4.0);
        let (su, sv) = (fu.floor() as i64, fv.floor() as i64);
        let (ju, jv) = (fu - fu.floor(), fv - fv.floor());
        let slab = 0.85 + 0.3 * hash01(seed + 3, su, sv);
        let grain = hash01(seed + 1, p.x, p.y);
        let joint = !(0.025..=0.975).contains(&ju) || !(0.025..=0.975).contains(&jv);
        if joint {
            grey(0.05 * (0.8 + 0.4 * grain))
        } else {
            scale(base, slab * (0.8 + 0.4 * low.at(p.u, p.v)) * (0.85 + 0.3 * grain))
        }
    });
}

fn grass(c: &mut Canvas) {
    let seed = 0x6A_0000;
    let low = Fbm::new(seed, 4, 5);
    let dirt = Fbm::new(seed + 9, 2, 3);
    c.fill(|p| {
        let blade = hash01(seed + 1, p.x, p.y / 3);
        let g: Rgb = [0.05, 0.11, 0.025];
        let d: Rgb = [0.09, 0.065, 0.04];
        let col = mix(g, d, smoothstep(0.62, 0.75, dirt.at(p.u, p.v)));
        scale(col, (0.6 + 0.8 * low.at(p.u, p.v)) * (0.7 + 0.6 * blade))
    });
}

fn facade(c: &mut Canvas, variant: u32) {
    let variant = variant % FACADE_VARIANTS;
    let seed = 0xFA_0000 + variant as u64;
    let low = Fbm::new(seed, 4, 4);
    // 13 bricks across and 40 courses up the tile, so that the bond repeats seamlessly.
    let (bricks_u, courses) = (13.0, 40.0);
    let brick: Rgb = match variant {
        0 => [0.30, 0.09, 0.05],
        1 => [0.45, 0.33, 0.17],
        2 => [0.55, 0.47, 0.36],
        _ => [0.30, 0.30, 0.29],
    };
    let frame = if variant == 3 { grey(0.05) } else { grey(0.6) };
    c.fill(|p| {
        let grain = hash01(seed + 1, p.x, p.y);
        let (u, v) = (p.u, p.v);
        // Window: glass with mullions, a frame and a sill.
        let (wx0, wx1, wy0, wy1) = (0.27, 0.73, 0.18, 0.66);
        let fw = 0.025;
        if u > wx0 - fw && u < wx1 + fw && v > wy0 - fw && v < wy1 + fw {
            let inside = u > wx0 && u < wx1 && v > wy0 && v < wy1;
            let mullion = (u - 0.5).abs() < 0.01 || (v - (wy0 + 0.3 * (wy1 - wy0))).abs() < 0.01;
            if !inside || mullion {
                return scale(frame, 0.9 + 0.2 * grain);
            }
            let ly = (v - wy0) / (wy1 - wy0);
            let lx = (u - wx0) / (wx1 - wx0);
            let refl = 0.05 * smoothstep(0.15, 0.0, (lx - ly * 0.7 - 0.1).abs());
            let sky = 0.04 * (1.0 - ly);
            return [0.02 + sky * 0.8 + refl, 0.025 + sky * 0.9 + refl, 0.035 + sky + refl];
        }
        if u > 0.25 && u < 0.75 && v >= wy1 + fw && v < wy1 + fw + 0.03 {
            return grey(0.35 * (0.9 + 0.2 * grain));
        }
        let stain = 0.85 + 0.3 * low.at(u, v);
        match variant {
            0 | 1 => {
                let row = (v * courses).floor();
                let fv = v * courses - row;
                let off = if row as i64 % 2 == 0 { 0.0 } else { 0.5 };
                let bu = u * bricks_u + off;
                let col = bu.floor();
                let fu = bu - col;
                if fv < 0.14 || fu < 0.05 {
                    grey(0.25 * stain * (0.8 + 0.4 * grain))
                } else {
                    let k = 0.8 + 0.4 * hash01(seed + 5, (col as i64).rem_euclid(13), row as i64);
                    scale(brick, k * stain * (0.9 + 0.2 * grain))
                }
            }
            2 => {
                // Plaster, with a string course at each floor.
                if v > 0.94 {
                    scale(brick, 0.75 * (0.9 + 0.2 * grain))
                } else {
                    scale(brick, stain * (0.93 + 0.14 * grain))
                }
            }
            _ => {
                // Concrete panels with joints.
                if u < 0.008 || v > 0.99 {
                    grey(0.08)
                } else {
                    scale(brick, stain * (0.88 + 0.24 * grain))
                }
            }
        }
    });
}

fn roof(c: &mut Canvas) {
    let seed = 0x800F;
    let low = Fbm::new(seed, 4, 4);
    c.fill(|p| {
        let g = hash01(seed + 1, p.x, p.y);
        grey(0.07 * (0.7 + 0.6 * low.at(p.u, p.v)) * (0.6 + 0.8 * g))
    });
}

fn foliage(p: Px, seed: u64, leaves: &Fbm, low: &Fbm, dark: Rgb, light: Rgb) -> Rgb {
    let n = leaves.at(p.u, p.v);
    let l = low.at(p.u, p.v);
    let g = hash01(seed + 1, p.x, p.y);
    if n < 0.35 {
        scale(dark, 0.35 + 0.3 * g)
    } else {
        scale(mix(dark, light, l * 1.2 - 0.1 + 0.3 * (n - 0.35)), 0.8 + 0.4 * g)
    }
}

fn hedge(c: &mut Canvas) {
    let seed = 0x4ED6;
    let leaves = Fbm::new(seed, 32, 3);
    let low = Fbm::new(seed + 3, 4, 3);
    c.fill(|p| foliage(p, seed, &leaves, &low, [0.012, 0.035, 0.01], [0.05, 0.12, 0.025]));
}

fn metal(c: &mut Canvas) {
    let seed = 0x3E7A;
    let low = Fbm::new(seed, 4, 3);
    c.fill(|p| {
        let streak = hash01(seed + 2, p.x, 0);
        let g = hash01(seed + 1, p.x, p.y);
        grey(0.25 * (0.85 + 0.3 * low.at(p.u, p.v)) * (0.92 + 0.16 * streak) * (0.93 + 0.14 * g))
    });
}

fn generic(c: &mut Canvas) {
    let seed = 0x6E6E;
    let low = Fbm::new(seed, 8, 4);
    c.fill(|p| {
        let g = hash01(seed + 1, p.x, p.y);
        grey(0.8 * (0.85 + 0.3 * low.at(p.u, p.v)) * (0.9 + 0.2 * g))
    });
}

// ------------------------------------------------------------------ text for signs and plates

/// 3 × 5 bitmaps, rows top to bottom, bit 2 = left column.
fn glyph(ch: char) -> [u8; 5] {
    match ch {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'P' => [6, 5, 6, 4, 4],
        'S' => [7, 4, 7, 1, 7],
        'T' => [7, 2, 2, 2, 2],
        'O' => [7, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'D' => [6, 5, 5, 5, 6],
        '!' => [2, 2, 2, 0, 2],
        _ => [0; 5],
    }
}

/// Whether (lu, lv) falls on a stroke of `text` drawn in the box starting at (x0, y0) with
/// character cells of width `cw` and height `ch` (a one-cell gap between characters).
fn text_mask(text: &str, x0: f32, y0: f32, cw: f32, ch: f32, lu: f32, lv: f32) -> bool {
    if lv < y0 || lv >= y0 + ch || lu < x0 {
        return false;
    }
    let pitch = cw * 4.0 / 3.0;
    let k = ((lu - x0) / pitch) as usize;
    let Some(c) = text.chars().nth(k) else {
        return false;
    };
    let fx = (lu - x0 - k as f32 * pitch) / cw;
    if fx >= 1.0 {
        return false;
    }
    let col = (fx * 3.0) as usize;
    let row = (((lv - y0) / ch) * 5.0) as usize;
    glyph(c)[row.min(4)] & (4 >> col) != 0
}

// ------------------------------------------------------------------ atlases

fn wheel_face(lu: f32, lv: f32, spokes: f32, rubber: f32, metal_v: f32, grain: f32) -> Rgb {
    let (dx, dy) = (lu - 0.5, lv - 0.5);
    let r = (dx * dx + dy * dy).sqrt() * 2.0;
    let a = dy.atan2(dx);
    if r > 0.68 {
        grey(rubber * (0.8 + 0.4 * grain) * (1.0 + 0.5 * (1.0 - (r - 0.84).abs() * 6.0).max(0.0)))
    } else if r > 0.62 {
        grey(metal_v * 1.3)
    } else if r < 0.18 || (spokes * a).cos() > 0.55 {
        grey(metal_v * (0.85 + 0.3 * grain) * (1.0 - 0.3 * r))
    } else {
        grey(0.015)
    }
}

fn vehicle_atlas(c: &mut Canvas, paint: Rgb) {
    use vehicle_cell::*;
    let seed = 0xCA_0000;
    let low = Fbm::new(seed, 8, 3);
    let grain = |p: Px| hash01(seed + 1, p.x, p.y);
    let paint_px = |p: Px| {
        let g = grain(p);
        let flake = if hash01(seed + 2, p.x, p.y) > 0.993 { 1.25 } else { 1.0 };
        scale(paint, (0.92 + 0.12 * low.at(p.u, p.v)) * (0.96 + 0.08 * g) * flake)
    };
    c.fill_cell(PAINT, paint_px);
    c.fill_cell(PAINT_SIDE, |p| {
        let seam = [0.30, 0.62].iter().any(|s| (p.lu - s).abs() < 0.007);
        let handle = [0.22, 0.54]
            .iter()
            .any(|s| p.lu > *s && p.lu < s + 0.06 && p.lv > 0.22 && p.lv < 0.28);
        let crease = (p.lv - 0.5).abs() < 0.02;
        let col = paint_px(p);
        if seam {
            scale(col, 0.25)
        } else if handle {
            scale(col, 0.6)
        } else if crease {
            scale(col, 0.8)
        } else {
            col
        }
    });
    c.fill_cell(TRIM, |p| grey(0.02 * (0.7 + 0.6 * grain(p))));
    c.fill_cell(GLASS, |p| {
        let band = 0.05 * smoothstep(0.12, 0.0, (p.lu - p.lv * 0.6 - 0.3).abs());
        let sky = 0.03 * (1.0 - p.lv);
        [0.012 + sky * 0.8 + band, 0.016 + sky * 0.9 + band, 0.024 + sky + band]
    });
    c.fill_cell(4, |p| grey(0.02 * (0.8 + 0.4 * grain(p))));
    c.fill_cell(TREAD, |p| {
        let groove = (p.lu * 48.0).fract() < 0.25 || (p.lv - 0.33).abs() < 0.03 || (p.lv - 0.66).abs() < 0.03;
        grey(if groove { 0.006 } else { 0.025 } * (0.8 + 0.4 * grain(p)))
    });
    c.fill_cell(WHEEL, |p| wheel_face(p.lu, p.lv, 5.0, 0.025, 0.35, grain(p)));
    c.fill_cell(HEADLIGHT, |p| {
        let (dx, dy) = ((p.lu - 0.3).abs(), p.lv - 0.5);
        let lamp = (dx * dx + dy * dy).sqrt() < 0.2 || {
            let (dx2, dy2) = (p.lu - 0.72, p.lv - 0.5);
            (dx2 * dx2 + dy2 * dy2).sqrt() < 0.14
        };
        if lamp {
            [0.85, 0.85, 0.8]
        } else {
            grey(0.3 * (0.8 + 0.4 * grain(p)))
        }
    });
    c.fill_cell(TAILLIGHT, |p| {
        if p.lu > 0.8 {
            [0.6, 0.25, 0.01]
        } else if (p.lv * 5.0).fract() < 0.12 {
            [0.12, 0.0, 0.0]
        } else {
            [0.5, 0.015, 0.01]
        }
    });
    c.fill_cell(PLATE, |p| {
        if p.lu < 0.1 {
            [0.01, 0.03, 0.35]
        } else if p.lu < 0.03 || p.lu > 0.97 || p.lv < 0.06 || p.lv > 0.94 {
            grey(0.02)
        } else if text_mask("SV 2021", 0.16, 0.25, 0.085, 0.5, p.lu, p.lv) {
            grey(0.01)
        } else {
            grey(0.75 * (0.95 + 0.1 * grain(p)))
        }
    });
    c.fill_cell(GRILLE, |p| grey(if (p.lv * 8.0).fract() < 0.35 { 0.06 } else { 0.008 }));
    c.fill_cell(UNDERBODY, |p| grey(0.01 * (0.7 + 0.6 * grain(p))));
}

fn person_atlas(c: &mut Canvas, skin: Rgb, top: Rgb, bottom: Rgb, hair: Rgb, stripes: bool) {
    use person_cell::*;
    let seed = 0x9E_0000;
    let low = Fbm::new(seed, 8, 3);
    let grain = |p: Px| hash01(seed + 1, p.x, p.y);
    c.fill_cell(SKIN, |p| {
        scale(skin, (0.92 + 0.12 * low.at(p.u, p.v)) * (0.96 + 0.08 * grain(p)))
    });
    c.fill_cell(TOP, |p| {
        let weave = if (p.x + p.y) % 2 == 0 { 1.04 } else { 0.96 };
        let stripe = if stripes && (p.lv * 8.0).fract() < 0.4 {
            1.6
        } else {
            1.0
        };
        scale(
            top,
            weave * stripe * (0.85 + 0.3 * low.at(p.u, p.v)) * (0.9 + 0.2 * grain(p)),
        )
    });
    c.fill_cell(BOTTOM, |p| {
        let twill = if (p.x + p.y).rem_euclid(4) < 2 { 1.08 } else { 0.92 };
        let seam = (p.lu - 0.5).abs() < 0.01;
        scale(bottom, twill * if seam { 0.6 } else { 1.0 } * (0.9 + 0.2 * grain(p)))
    });
    c.fill_cell(SHOES, |p| {
        if p.lv > 0.8 {
            grey(0.3 * (0.9 + 0.2 * grain(p)))
        } else {
            grey(0.025 * (0.8 + 0.4 * grain(p)))
        }
    });
    c.fill_cell(HAIR, |p| {
        let strand = hash01(seed + 4, p.x, p.y / 6);
        scale(hair, 0.6 + 0.8 * strand)
    });
    c.fill_cell(HELMET, |p| {
        let hl = 0.4 * smoothstep(0.25, 0.0, ((p.lu - 0.3).powi(2) + (p.lv - 0.3).powi(2)).sqrt());
        let base = scale(top, 0.9 + 0.1 * grain(p));
        mix(base, grey(0.9), hl)
    });
}

fn cycle_atlas(c: &mut Canvas, frame: Rgb) {
    use cycle_cell::*;
    let seed = 0xC7_0000;
    let grain = |p: Px| hash01(seed + 1, p.x, p.y);
    c.fill_cell(FRAME, |p| {
        let hl = 1.0 + 0.4 * smoothstep(0.1, 0.0, (p.lu - 0.3).abs());
        scale(frame, hl * (0.92 + 0.16 * grain(p)))
    });
    c.fill_cell(METAL, |p| {
        let streak = hash01(seed + 2, p.x, 0);
        grey(0.4 * (0.85 + 0.3 * streak) * (0.95 + 0.1 * grain(p)))
    });
    c.fill_cell(RUBBER, |p| {
        let groove = (p.lu * 40.0).fract() < 0.2;
        grey(if groove { 0.008 } else { 0.025 } * (0.8 + 0.4 * grain(p)))
    });
    c.fill_cell(SEAT, |p| {
        let stitch = (p.lv - 0.15).abs() < 0.01 || (p.lv - 0.85).abs() < 0.01;
        grey(if stitch { 0.1 } else { 0.02 } * (0.8 + 0.4 * grain(p)))
    });
    c.fill_cell(ENGINE, |p| {
        let fin = (p.lv * 10.0).fract() < 0.3;
        grey(if fin { 0.2 } else { 0.06 } * (0.85 + 0.3 * grain(p)))
    });
    c.fill_cell(HEADLIGHT, |p| {
        let r = ((p.lu - 0.5).powi(2) + (p.lv - 0.5).powi(2)).sqrt();
        if r < 0.35 { [0.85, 0.85, 0.8] } else { grey(0.35) }
    });
    c.fill_cell(TAILLIGHT, |_| [0.5, 0.015, 0.01]);
    c.fill_cell(WHEEL, |p| wheel_face(p.lu, p.lv, 12.0, 0.025, 0.4, grain(p)));
    c.fill_cell(PLASTIC, |p| grey(0.03 * (0.8 + 0.4 * grain(p))));
}

fn sign_atlas(c: &mut Canvas) {
    use sign_cell::*;
    let seed = 0x51_0000;
    let grain = |p: Px| hash01(seed + 1, p.x, p.y);
    let red: Rgb = [0.55, 0.01, 0.015];
    let white: Rgb = grey(0.78);
    let blue: Rgb = [0.0, 0.07, 0.4];
    let back = |p: Px| grey(0.3 * (0.9 + 0.2 * grain(p)));
    let r_of = |p: Px| ((p.lu - 0.5).powi(2) + (p.lv - 0.5).powi(2)).sqrt() * 2.0;
    c.fill_cell(SPEED_LIMIT, |p| {
        let r = r_of(p);
        if r > 1.0 {
            back(p)
        } else if r > 0.78 {
            red
        } else if text_mask("30", 0.26, 0.3, 0.2, 0.4, p.lu, p.lv) {
            grey(0.01)
        } else {
            white
        }
    });
    c.fill_cell(NO_ENTRY, |p| {
        let r = r_of(p);
        if r > 1.0 {
            back(p)
        } else if (p.lv - 0.5).abs() < 0.1 && (p.lu - 0.5).abs() < 0.32 {
            white
        } else {
            red
        }
    });
    c.fill_cell(WARNING, |p| {
        // Point-up triangle with apex (0.5, 0.05) and base at v = 0.92.
        let h = (p.lv - 0.05) / 0.87;
        let half = 0.47 * h;
        let d = half - (p.lu - 0.5).abs();
        if !(0.0..=1.0).contains(&h) || d < 0.0 {
            back(p)
        } else if d < 0.1 || h > 0.88 {
            red
        } else if text_mask("!", 0.44, 0.42, 0.12, 0.4, p.lu, p.lv) {
            grey(0.01)
        } else {
            white
        }
    });
    c.fill_cell(PARKING, |p| {
        let edge = p.lu < 0.06 || p.lu > 0.94 || p.lv < 0.06 || p.lv > 0.94;
        if edge || text_mask("P", 0.28, 0.18, 0.36, 0.64, p.lu, p.lv) {
            white
        } else {
            blue
        }
    });
    c.fill_cell(STOP, |p| {
        if r_of(p) > 1.0 {
            back(p)
        } else if text_mask("STOP", 0.14, 0.38, 0.15, 0.24, p.lu, p.lv) {
            white
        } else {
            red
        }
    });
    c.fill_cell(CROSSING, |p| {
        let edge = p.lu < 0.06 || p.lu > 0.94 || p.lv < 0.06 || p.lv > 0.94;
        let h = (p.lv - 0.15) / 0.7;
        let tri = (0.0..=1.0).contains(&h) && (p.lu - 0.5).abs() < 0.4 * h;
        let walker = ((p.lu - 0.5).powi(2) + (p.lv - 0.45).powi(2)).sqrt() < 0.05
            || ((p.lu - 0.5).abs() < 0.03 && p.lv > 0.5 && p.lv < 0.75);
        if edge {
            white
        } else if tri && walker {
            grey(0.01)
        } else if tri {
            white
        } else {
            blue
        }
    });
    c.fill_cell(BACK, back);
    c.fill_cell(POLE, |p| {
        let streak = hash01(seed + 2, p.x, 0);
        grey(0.28 * (0.85 + 0.3 * streak) * (0.93 + 0.14 * grain(p)))
    });
    c.fill_cell(LAMP, |_| [0.9, 0.85, 0.65]);
    c.fill_cell(CONCRETE, |p| grey(0.35 * (0.85 + 0.3 * grain(p))));
}

fn tree_atlas(c: &mut Canvas, variant: u32) {
    use tree_cell::*;
    let seed = 0x7E_0000 + variant as u64;
    let leaves = Fbm::new(seed, 32, 3);
    let low = Fbm::new(seed + 3, 8, 3);
    let (dark, light): (Rgb, Rgb) = match variant % TREE_VARIANTS {
        0 => ([0.01, 0.03, 0.008], [0.06, 0.14, 0.03]),
        1 => ([0.015, 0.035, 0.01], [0.10, 0.16, 0.03]),
        _ => ([0.008, 0.025, 0.012], [0.04, 0.10, 0.04]),
    };
    c.fill_cell(BARK, |p| {
        let streak = hash01(seed + 2, p.x / 2, p.y / 9);
        scale([0.07, 0.05, 0.032], 0.6 + 0.8 * streak)
    });
    c.fill_cell(FOLIAGE, |p| foliage(p, seed, &leaves, &low, dark, light));
    c.fill_cell(FOLIAGE_LIGHT, |p| {
        foliage(p, seed, &leaves, &low, dark, scale(light, 1.3))
    });
}
