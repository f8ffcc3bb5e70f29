//! Atlases of the built-in assets: one cell per surface of a vehicle, a person, a cycle, the
//! signs and street furniture, a tree.

use super::canvas::{Canvas, Px, Rgb, grey, mix, scale, smoothstep};
use super::font::text_mask;
use super::ground::foliage;
use super::noise::{Fbm, hash01};
use super::{TREE_VARIANTS, cycle_cell, person_cell, sign_cell, tree_cell, vehicle_cell};

pub(super) fn wheel_face(lu: f32, lv: f32, spokes: f32, rubber: f32, metal_v: f32, grain: f32) -> Rgb {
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

pub(super) fn vehicle_atlas(c: &mut Canvas, paint: Rgb) {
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

pub(super) fn person_atlas(c: &mut Canvas, skin: Rgb, top: Rgb, bottom: Rgb, hair: Rgb, stripes: bool) {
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

pub(super) fn cycle_atlas(c: &mut Canvas, frame: Rgb) {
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

pub(super) fn sign_atlas(c: &mut Canvas) {
    use sign_cell::*;
    let seed = 0x51_0000;
    let grain = |p: Px| hash01(seed + 1, p.x, p.y);
    let red: Rgb = [0.55, 0.01, 0.015];
    let white: Rgb = grey(0.78);
    let blue: Rgb = [0.0, 0.07, 0.4];
    let back = |p: Px| grey(0.3 * (0.9 + 0.2 * grain(p)));
    let r_of = |p: Px| ((p.lu - 0.5).powi(2) + (p.lv - 0.5).powi(2)).sqrt() * 2.0;
    // The layout of the speed-limit and warning signs: the back outside, then a red rim around a
    // white face with a dark legend in the cell rectangle `[x0, y0, cw, ch]`.
    let rimmed = |p: Px, outside: bool, rim: bool, legend: &str, [x0, y0, cw, ch]: [f32; 4]| {
        if outside {
            back(p)
        } else if rim {
            red
        } else if text_mask(legend, x0, y0, cw, ch, p.lu, p.lv) {
            grey(0.01)
        } else {
            white
        }
    };
    c.fill_cell(SPEED_LIMIT, |p| {
        let r = r_of(p);
        rimmed(p, r > 1.0, r > 0.78, "30", [0.26, 0.3, 0.2, 0.4])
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
        let outside = !(0.0..=1.0).contains(&h) || d < 0.0;
        rimmed(p, outside, d < 0.1 || h > 0.88, "!", [0.44, 0.42, 0.12, 0.4])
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

pub(super) fn tree_atlas(c: &mut Canvas, variant: u32) {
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
