//! Mip chains for the resolve's texture filtering (resolve.wgsl, `sample_footprint`).
//!
//! A pixel's ray footprint on a surface can cover many texels; sampling the full-resolution
//! texture at one point then aliases texture detail at the pixel scale, which no lens and sensor
//! does. Each level halves the previous one by a 2×2 box filter in linear light, so that the
//! resolve can pick the level whose texels match the footprint. Levels are stored one after the
//! other in the scene's texel buffer, level 0 first, and the shader finds level k's offset and
//! size by the same halving ([`level_size`]).

/// The size of level `k` of a `width`×`height` texture: each side halved k times, at least 1.
pub fn level_size(width: u32, height: u32, k: u32) -> (u32, u32) {
    ((width >> k).max(1), (height >> k).max(1))
}

/// How many levels a `width`×`height` texture has: down to 1×1.
pub fn level_count(width: u32, height: u32) -> u32 {
    32 - width.max(height).max(1).leading_zeros()
}

/// An 8-bit sRGB value in linear light.
fn to_linear(c: u8) -> f32 {
    let x = c as f32 / 255.0;
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

fn to_srgb8(x: f32) -> u8 {
    let x = x.clamp(0.0, 1.0);
    let s = if x <= 0.003_130_8 {
        x * 12.92
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// Every level of an RGBA8 texture (sRGB colour, linear alpha), level 0 being `rgba8` itself,
/// concatenated. Level k + 1's texel (x, y) is the linear-light mean of level k's texels
/// (2x + i, 2y + j), i, j ∈ {0, 1}, wrapped as the texture repeats; a side already 1 texel long
/// is averaged with itself.
pub fn chain(width: u32, height: u32, rgba8: &[u8]) -> Vec<u8> {
    let mut out = rgba8.to_vec();
    let linear: [f32; 256] = std::array::from_fn(|c| to_linear(c as u8));
    let (mut w, mut h) = (width as usize, height as usize);
    let mut level: Vec<[f32; 4]> = rgba8
        .chunks_exact(4)
        .map(|p| {
            [
                linear[p[0] as usize],
                linear[p[1] as usize],
                linear[p[2] as usize],
                p[3] as f32 / 255.0,
            ]
        })
        .collect();
    for k in 1..level_count(width, height) {
        let (nw, nh) = level_size(width, height, k);
        let (nw, nh) = (nw as usize, nh as usize);
        let mut next = vec![[0.0f32; 4]; nw * nh];
        for y in 0..nh {
            for x in 0..nw {
                let mut sum = [0.0f32; 4];
                for (sx, sy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let p = level[((2 * y + sy) % h) * w + (2 * x + sx) % w];
                    for c in 0..4 {
                        sum[c] += p[c];
                    }
                }
                next[y * nw + x] = sum.map(|s| s / 4.0);
            }
        }
        for p in &next {
            out.extend_from_slice(&[
                to_srgb8(p[0]),
                to_srgb8(p[1]),
                to_srgb8(p[2]),
                (p[3] * 255.0).round() as u8,
            ]);
        }
        (level, w, h) = (next, nw, nh);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_halve_down_to_one_texel() {
        assert_eq!(level_count(1, 1), 1);
        assert_eq!(level_count(512, 256), 10);
        assert_eq!(level_count(300, 7), 9);
        assert_eq!(level_size(300, 7, 3), (37, 1));
        assert_eq!(level_size(300, 7, 8), (1, 1));
        let texels: usize = (0..level_count(300, 7))
            .map(|k| {
                let (w, h) = level_size(300, 7, k);
                (w * h) as usize
            })
            .sum();
        assert_eq!(chain(300, 7, &vec![9u8; 300 * 7 * 4]).len(), 4 * texels);
    }

    /// A black-and-white checkerboard of single texels averages to mid-grey in linear light at
    /// level 1 (sRGB 188, not 128), and a constant texture stays constant at every level.
    #[test]
    fn levels_average_in_linear_light() {
        let (w, h) = (8u32, 4u32);
        let board: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                let v = if (i % w + i / w) % 2 == 0 { 255 } else { 0 };
                [v, v, v, 255]
            })
            .collect();
        let c = chain(w, h, &board);
        let level1 = &c[(4 * w * h) as usize..(4 * w * h + 4 * 4 * 2) as usize];
        for p in level1.chunks_exact(4) {
            assert_eq!(p, [188, 188, 188, 255]);
        }
        let flat = chain(w, h, &[70u8, 140, 210, 128].repeat((w * h) as usize));
        for p in flat.chunks_exact(4) {
            assert_eq!(p, [70, 140, 210, 128]);
        }
    }
}
