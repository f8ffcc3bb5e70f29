//! Seeded hashing and periodic value noise, so that tiling patterns join without seams.

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

pub(super) fn hash01(seed: u64, x: i64, y: i64) -> f32 {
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
pub(super) struct Fbm {
    layers: Vec<(Lattice, f32)>,
    norm: f32,
}

impl Fbm {
    pub(super) fn new(seed: u64, base_period: u32, octaves: u32) -> Fbm {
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
    pub(super) fn at(&self, u: f32, v: f32) -> f32 {
        self.layers.iter().map(|(l, w)| l.at(u, v) * w).sum::<f32>() / self.norm
    }
}
