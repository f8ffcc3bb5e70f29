//! Tiling patterns: ground (asphalt, lane paint, kerb, paving, grass) and surfaces (facades,
//! roofs, hedges, metal, the generic grain of imported surfaces).

use super::FACADE_VARIANTS;
use super::canvas::{Canvas, Px, Rgb, grey, mix, scale, smoothstep};
use super::noise::{Fbm, hash01};

pub(super) fn asphalt(c: &mut Canvas, variant: u32) {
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

pub(super) fn lane_paint(c: &mut Canvas, yellow: bool) {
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

pub(super) fn kerb(c: &mut Canvas) {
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

pub(super) fn paving(c: &mut Canvas, variant: u32) {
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

pub(super) fn grass(c: &mut Canvas) {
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

pub(super) fn facade(c: &mut Canvas, variant: u32) {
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

pub(super) fn roof(c: &mut Canvas) {
    let seed = 0x800F;
    let low = Fbm::new(seed, 4, 4);
    c.fill(|p| {
        let g = hash01(seed + 1, p.x, p.y);
        grey(0.07 * (0.7 + 0.6 * low.at(p.u, p.v)) * (0.6 + 0.8 * g))
    });
}

pub(super) fn foliage(p: Px, seed: u64, leaves: &Fbm, low: &Fbm, dark: Rgb, light: Rgb) -> Rgb {
    let n = leaves.at(p.u, p.v);
    let l = low.at(p.u, p.v);
    let g = hash01(seed + 1, p.x, p.y);
    if n < 0.35 {
        scale(dark, 0.35 + 0.3 * g)
    } else {
        scale(mix(dark, light, l * 1.2 - 0.1 + 0.3 * (n - 0.35)), 0.8 + 0.4 * g)
    }
}

pub(super) fn hedge(c: &mut Canvas) {
    let seed = 0x4ED6;
    let leaves = Fbm::new(seed, 32, 3);
    let low = Fbm::new(seed + 3, 4, 3);
    c.fill(|p| foliage(p, seed, &leaves, &low, [0.012, 0.035, 0.01], [0.05, 0.12, 0.025]));
}

pub(super) fn metal(c: &mut Canvas) {
    let seed = 0x3E7A;
    let low = Fbm::new(seed, 4, 3);
    c.fill(|p| {
        let streak = hash01(seed + 2, p.x, 0);
        let g = hash01(seed + 1, p.x, p.y);
        grey(0.25 * (0.85 + 0.3 * low.at(p.u, p.v)) * (0.92 + 0.16 * streak) * (0.93 + 0.14 * g))
    });
}

pub(super) fn generic(c: &mut Canvas) {
    let seed = 0x6E6E;
    let low = Fbm::new(seed, 8, 4);
    c.fill(|p| {
        let g = hash01(seed + 1, p.x, p.y);
        grey(0.8 * (0.85 + 0.3 * low.at(p.u, p.v)) * (0.9 + 0.2 * g))
    });
}
