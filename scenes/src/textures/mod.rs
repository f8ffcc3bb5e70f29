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

use crate::material::Texture;
use crate::mesh::UvRect;

mod atlas;
mod canvas;
pub mod font;
mod ground;
mod noise;

use atlas::{cycle_atlas, person_atlas, sign_atlas, tree_atlas, vehicle_atlas};
use canvas::{Canvas, lin};
use ground::{asphalt, facade, generic, grass, hedge, kerb, lane_paint, metal, paving, roof};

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
