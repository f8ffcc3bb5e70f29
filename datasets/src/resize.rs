//! Resizing images to a network's size with the same pixel-centre convention as
//! `Camera::resized`: target pixel u' covers source positions [u'·W/W', (u'+1)·W/W') in
//! pixel-edge coordinates, its centre maps to u = (u' + 0.5)·W/W' − 0.5.
//!
//! - RGB: area averaging (each source pixel weighted by how much of it the target pixel covers)
//!   where a dimension shrinks, bilinear between the pixel centres where it grows; averaged in
//!   sRGB byte values, rounded to nearest.
//! - Labels (classes, instances): nearest — the source pixel that contains the target pixel's
//!   centre.
//! - Distance: nearest, by the same rule, with the validity of that same source pixel. A
//!   resized distance is therefore the exact distance along the ray of a source pixel centre
//!   within half a target pixel of the target pixel's centre, never a blend across an edge.

/// Separable weights: for each target index, (first source index, weights).
fn weights(src: usize, dst: usize) -> Vec<(usize, Vec<f32>)> {
    let s = src as f64 / dst as f64;
    (0..dst)
        .map(|i| {
            if s > 1.0 {
                let (a, b) = (i as f64 * s, (i + 1) as f64 * s);
                let first = a.floor() as usize;
                let last = (b.ceil() as usize).min(src);
                let w: Vec<f32> = (first..last)
                    .map(|j| ((b.min(j as f64 + 1.0) - a.max(j as f64)) / s) as f32)
                    .collect();
                (first, w)
            } else {
                let x = ((i as f64 + 0.5) * s - 0.5).clamp(0.0, (src - 1) as f64);
                let j = (x.floor() as usize).min(src.saturating_sub(2));
                let t = (x - j as f64) as f32;
                if src == 1 {
                    (0, vec![1.0])
                } else {
                    (j, vec![1.0 - t, t])
                }
            }
        })
        .collect()
}

/// Resizes an interleaved 8-bit image of `channels` channels.
pub fn resize_u8(data: &[u8], width: u32, height: u32, channels: usize, to_w: u32, to_h: u32) -> Vec<u8> {
    let (w, h, tw, th) = (width as usize, height as usize, to_w as usize, to_h as usize);
    if (w, h) == (tw, th) {
        return data.to_vec();
    }
    let wx = weights(w, tw);
    let wy = weights(h, th);
    // Horizontal pass into f32, then vertical.
    let mut tmp = vec![0f32; tw * h * channels];
    for y in 0..h {
        for (x, (first, ws)) in wx.iter().enumerate() {
            for c in 0..channels {
                let mut acc = 0.0;
                for (k, wgt) in ws.iter().enumerate() {
                    acc += wgt * data[(y * w + first + k) * channels + c] as f32;
                }
                tmp[(y * tw + x) * channels + c] = acc;
            }
        }
    }
    let mut out = vec![0u8; tw * th * channels];
    for (y, (first, ws)) in wy.iter().enumerate() {
        for x in 0..tw {
            for c in 0..channels {
                let mut acc = 0.0;
                for (k, wgt) in ws.iter().enumerate() {
                    acc += wgt * tmp[((first + k) * tw + x) * channels + c];
                }
                out[(y * tw + x) * channels + c] = acc.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    out
}

/// For each target index, the source index that contains its centre.
pub fn nearest_indices(src: u32, dst: u32) -> Vec<usize> {
    let s = src as f64 / dst as f64;
    (0..dst)
        .map(|i| (((i as f64 + 0.5) * s).floor() as usize).min(src as usize - 1))
        .collect()
}

/// Nearest-neighbour resize of a one-value-a-pixel map.
pub fn resize_nearest<T: Copy>(data: &[T], width: u32, height: u32, to_w: u32, to_h: u32) -> Vec<T> {
    if (width, height) == (to_w, to_h) {
        return data.to_vec();
    }
    let xs = nearest_indices(width, to_w);
    let ys = nearest_indices(height, to_h);
    let mut out = Vec::with_capacity((to_w * to_h) as usize);
    for &y in &ys {
        for &x in &xs {
            out.push(data[y * width as usize + x]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_average_and_nearest() {
        // 4×2 → 2×1: each target pixel is the mean of a 2×2 block.
        let img = [0u8, 10, 20, 30, 40, 50, 60, 70];
        assert_eq!(resize_u8(&img, 4, 2, 1, 2, 1), vec![25, 45]);
        // Growing: bilinear between centres, clamped at the edges.
        assert_eq!(resize_u8(&[0, 100], 2, 1, 1, 4, 1), vec![0, 25, 75, 100]);
        assert_eq!(
            resize_nearest(&[1, 2, 3, 4, 5, 6], 3, 2, 6, 4),
            vec![1, 1, 2, 2, 3, 3, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 4, 4, 5, 5, 6, 6]
        );
        assert_eq!(nearest_indices(1280, 640)[..3], [1, 3, 5]);
        // A constant image stays constant at any size.
        let c = vec![77u8; 7 * 5 * 3];
        assert!(resize_u8(&c, 7, 5, 3, 3, 2).iter().all(|&v| v == 77));
    }
}
