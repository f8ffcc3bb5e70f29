//! The canvas that patterns paint on, in linear RGB, and its colour helpers.

use crate::material::{Texture, linear_to_srgb, srgb_to_linear};

use super::GRID;

pub(super) type Rgb = [f32; 3];

pub(super) fn lin(c: [u8; 3]) -> Rgb {
    c.map(|v| srgb_to_linear(v as f32 / 255.0))
}

pub(super) fn scale(c: Rgb, k: f32) -> Rgb {
    [c[0] * k, c[1] * k, c[2] * k]
}

pub(super) fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    let t = t.clamp(0.0, 1.0);
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

pub(super) fn grey(v: f32) -> Rgb {
    [v, v, v]
}

pub(super) fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

pub(super) struct Canvas {
    size: u32,
    px: Vec<Rgb>,
}

/// Where a pixel lies: integer position, position in the texture (u, v ∈ [0, 1)), and for
/// atlas cells the position inside the cell (lu, lv ∈ [0, 1)).
#[derive(Clone, Copy)]
pub(super) struct Px {
    pub(super) x: i64,
    pub(super) y: i64,
    pub(super) u: f32,
    pub(super) v: f32,
    pub(super) lu: f32,
    pub(super) lv: f32,
}

impl Canvas {
    pub(super) fn new(size: u32) -> Canvas {
        Canvas {
            size,
            px: vec![[0.0; 3]; (size * size) as usize],
        }
    }

    pub(super) fn fill(&mut self, mut f: impl FnMut(Px) -> Rgb) {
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

    pub(super) fn fill_cell(&mut self, cell: usize, mut f: impl FnMut(Px) -> Rgb) {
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

    pub(super) fn into_texture(self) -> Texture {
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
