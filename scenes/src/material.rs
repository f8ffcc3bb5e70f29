//! Textures and materials. Every material samples a texture (a flat-coloured world teaches a
//! photometric loss nothing), so procedural looks are baked into RGBA8 images and the renderer has
//! a single shading path.

/// sRGB-encoded RGBA8, row-major from the top row, sampled with REPEAT wrap.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<u8>,
}

impl Texture {
    /// A single-colour texture (sRGB bytes), for analytic test scenes.
    pub fn solid(rgba: [u8; 4]) -> Texture {
        Texture {
            width: 1,
            height: 1,
            rgba8: rgba.to_vec(),
        }
    }

    /// A checkerboard of `cells` × `cells` squares over `size` × `size` pixels.
    pub fn checker(size: u32, cells: u32, a: [u8; 4], b: [u8; 4]) -> Texture {
        let size = size.max(1);
        let cells = cells.clamp(1, size);
        let mut rgba8 = Vec::with_capacity((size * size * 4) as usize);
        for y in 0..size {
            for x in 0..size {
                let odd = ((x * cells / size) + (y * cells / size)) % 2 == 1;
                rgba8.extend_from_slice(if odd { &b } else { &a });
            }
        }
        Texture {
            width: size,
            height: size,
            rgba8,
        }
    }

    pub fn byte_len(&self) -> usize {
        self.rgba8.len()
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 {
            return Err("texture has zero size".into());
        }
        let want = self.width as usize * self.height as usize * 4;
        if self.rgba8.len() != want {
            return Err(format!(
                "{}×{} texture has {} bytes, expected {}",
                self.width,
                self.height,
                self.rgba8.len(),
                want
            ));
        }
        Ok(())
    }

    /// The texel at (x, y) with REPEAT wrap, as sRGB bytes.
    pub fn texel(&self, x: i64, y: i64) -> [u8; 4] {
        let xi = x.rem_euclid(self.width as i64) as usize;
        let yi = y.rem_euclid(self.height as i64) as usize;
        let o = (yi * self.width as usize + xi) * 4;
        [self.rgba8[o], self.rgba8[o + 1], self.rgba8[o + 2], self.rgba8[o + 3]]
    }

    /// Nearest-texel lookup at a UV with REPEAT wrap (texel centres at (i + 0.5) / width).
    pub fn sample_nearest(&self, uv: [f32; 2]) -> [u8; 4] {
        let x = (uv[0] as f64 * self.width as f64).floor() as i64;
        let y = (uv[1] as f64 * self.height as f64).floor() as i64;
        self.texel(x, y)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Linear RGBA factor multiplied with the (decoded, linear) texture colour.
    pub base_color: [f32; 4],
    /// Index into `Scene::textures`.
    pub texture: usize,
}

pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}
