//! `svdist inspect --preview`: a contact sheet of one frame. One row per camera (FV, MVL, MVR,
//! RV, named at the left), four columns: RGB, distance colour-mapped (near red, far blue; black
//! where not valid), the semantics in WoodScape's colours, and the motion labels (moving
//! instances in their motion colours) with the 2D boxes outlined in white (left empty where the
//! dataset has no such files). A colour bar with six ticks
//! labelled in metres (a square-root scale) stands at the right; its top is the frame's
//! 99th-percentile distance rounded up to 1, 2 or 5 × 10^k. Text uses the 3×5 pixel font
//! of `svdist_scenes::textures::font`, so no system fonts are needed.

use std::path::Path;

use svdist_camera::CameraName;
use svdist_scenes::textures::font::glyph;

use crate::codec::{self, encode_rgb_png, rgb_labels};
use crate::error::{DatasetError, Result};
use crate::reader::{Dataset, LoadOptions};
use crate::resize::{resize_nearest, resize_u8};

/// Widest cell of the sheet, pixels.
const CELL_WIDTH: u32 = 320;
const GAP: u32 = 6;
const LABEL_WIDTH: u32 = 34;
const BAR_WIDTH: u32 = 18;
const BAR_AREA: u32 = 70;
const BACKGROUND: [u8; 3] = [24, 24, 24];
const INK: [u8; 3] = [230, 230, 230];

/// Google's Turbo colour map (polynomial approximation), x in [0, 1].
pub fn turbo(x: f32) -> [u8; 3] {
    let x = x.clamp(0.0, 1.0);
    let r = 0.135_721_3 + x * (4.615_392_6 + x * (-42.660_324 + x * (132.131_08 + x * (-152.942_4 + x * 59.286_38))));
    let g =
        0.091_402_61 + x * (2.194_188_4 + x * (4.842_966_6 + x * (-14.185_034 + x * (4.277_298_6 + x * 2.829_566))));
    let b = 0.106_673_3 + x * (12.641_946 + x * (-60.582_05 + x * (110.362_77 + x * (-89.903_11 + x * 27.348_25))));
    [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// A round number ≥ `x` for the colour bar's top: 1, 2 or 5 × 10^k.
pub fn nice_ceiling(x: f32) -> f32 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let e = 10f32.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * e)
        .find(|&v| v >= x * 0.999)
        .unwrap_or(10.0 * e)
}

/// Where a distance sits on the colour bar, 0 to 1: a square-root scale, which spends more of
/// the colours on the near range where most pixels of a fisheye image are.
pub fn bar_position(d: f32, max: f32) -> f32 {
    (d / max).clamp(0.0, 1.0).sqrt()
}

/// The colour of a distance: near red, far blue.
pub fn distance_colour(d: f32, max: f32) -> [u8; 3] {
    turbo(1.0 - bar_position(d, max))
}

struct Canvas {
    w: u32,
    h: u32,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: u32, h: u32) -> Canvas {
        let px = BACKGROUND.iter().copied().cycle().take((w * h * 3) as usize).collect();
        Canvas { w, h, px }
    }

    fn set(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.w && y < self.h {
            let i = ((y * self.w + x) * 3) as usize;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    fn blit(&mut self, x0: u32, y0: u32, w: u32, h: u32, rgb: &[u8]) {
        for y in 0..h {
            for x in 0..w {
                let i = ((y * w + x) * 3) as usize;
                self.set(x0 + x, y0 + y, [rgb[i], rgb[i + 1], rgb[i + 2]]);
            }
        }
    }

    /// Text in the 3×5 font, each font pixel `scale`×`scale`.
    fn text(&mut self, x0: u32, y0: u32, s: &str, scale: u32, c: [u8; 3]) {
        for (k, ch) in s.chars().enumerate() {
            let rows = glyph(ch);
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..3 {
                    if bits & (0b100 >> col) != 0 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                self.set(x0 + (k as u32 * 4 + col) * scale + dx, y0 + r as u32 * scale + dy, c);
                            }
                        }
                    }
                }
            }
        }
    }
}

fn label(v: f32) -> String {
    if (v - v.round()).abs() < 1e-3 {
        format!("{}", v.round() as i64)
    } else {
        format!("{v:.1}")
    }
}

/// Renders the contact sheet of `frame` of the dataset at `root` into PNG bytes.
pub fn contact_sheet(root: &Path, frame: u64) -> Result<Vec<u8>> {
    let dataset = Dataset::open(root)?;
    let cams: Vec<CameraName> = CameraName::ALL
        .into_iter()
        .filter(|&c| dataset.entries().iter().any(|e| e.frame == frame && e.camera == c))
        .collect();
    if cams.is_empty() {
        return Err(DatasetError::Invalid(format!(
            "{}: has no frame {frame}",
            root.display()
        )));
    }
    let options = LoadOptions {
        neighbours: false,
        ..Default::default()
    };
    let samples = cams
        .iter()
        .map(|&c| {
            let e = dataset
                .entries()
                .iter()
                .find(|e| e.frame == frame && e.camera == c)
                .expect("filtered above");
            dataset.load(e, &options)
        })
        .collect::<Result<Vec<_>>>()?;
    let (w, h) = (samples[0].image.width, samples[0].image.height);
    let scale = w.div_ceil(CELL_WIDTH).max(1);
    let (cw, ch) = (w.div_ceil(scale), h.div_ceil(scale));

    // The bar's top: the 99th percentile of valid distances, rounded up to a round number.
    let mut valid: Vec<f32> = samples
        .iter()
        .filter_map(|s| s.distance.as_ref())
        .flat_map(|d| d.distance.iter().zip(&d.valid).filter(|(_, v)| **v).map(|(x, _)| *x))
        .collect();
    valid.sort_by(f32::total_cmp);
    let p99 = valid.get(valid.len() * 99 / 100).copied().unwrap_or(1.0);
    let max = nice_ceiling(p99);

    let columns = 4;
    let sheet_w = LABEL_WIDTH + columns * (cw + GAP) + BAR_AREA;
    let sheet_h = GAP + cams.len() as u32 * (ch + GAP);
    let mut canvas = Canvas::new(sheet_w, sheet_h);
    for (row, s) in samples.iter().enumerate() {
        let y0 = GAP + row as u32 * (ch + GAP);
        canvas.text(4, y0 + ch / 2 - 5, s.entry.camera.as_str(), 2, INK);
        let rgb = resize_u8(&s.image.data, w, h, 3, cw, ch);
        canvas.blit(LABEL_WIDTH, y0, cw, ch, &rgb);
        if let Some(d) = &s.distance {
            let dist = resize_nearest(&d.distance, w, h, cw, ch);
            let ok = resize_nearest(&d.valid, w, h, cw, ch);
            let coloured: Vec<u8> = dist
                .iter()
                .zip(&ok)
                .flat_map(|(&x, &v)| if v { distance_colour(x, max) } else { [0, 0, 0] })
                .collect();
            canvas.blit(LABEL_WIDTH + cw + GAP, y0, cw, ch, &coloured);
        }
        if let Some(sem) = &s.semantics {
            let classes = resize_nearest(&sem.data, w, h, cw, ch);
            canvas.blit(LABEL_WIDTH + 2 * (cw + GAP), y0, cw, ch, &rgb_labels(&classes));
        }
        let x0 = LABEL_WIDTH + 3 * (cw + GAP);
        if let (Ok(motion), Some(sem)) = (dataset.load_motion(&s.entry), &s.semantics)
            && (motion.width, motion.height) == (w, h)
        {
            let m = resize_nearest(&motion.data, w, h, cw, ch);
            let classes = resize_nearest(&sem.data, w, h, cw, ch);
            canvas.blit(x0, y0, cw, ch, &crate::annotations::motion_rgb_labels(&m, &classes));
        }
        for b in dataset.load_boxes(&s.entry).unwrap_or_default() {
            let (bx0, by0) = (x0 + b.x_min / scale, y0 + b.y_min / scale);
            let (bx1, by1) = (x0 + (b.x_max / scale).min(cw - 1), y0 + (b.y_max / scale).min(ch - 1));
            for x in bx0..=bx1 {
                canvas.set(x, by0, INK);
                canvas.set(x, by1, INK);
            }
            for y in by0..=by1 {
                canvas.set(bx0, y, INK);
                canvas.set(bx1, y, INK);
            }
        }
    }

    // Colour bar: 0 m at the bottom, `max` at the top, six labelled ticks (fifths of a 1, 2 or
    // 5 × 10^k top are round numbers).
    let bx = LABEL_WIDTH + columns * (cw + GAP) + 4;
    let (top, bottom) = (GAP + 14, sheet_h - GAP - 4);
    let span = (bottom - top) as f32;
    for y in top..=bottom {
        let pos = (bottom - y) as f32 / span;
        for x in bx..bx + BAR_WIDTH {
            canvas.set(x, y, turbo(1.0 - pos));
        }
    }
    canvas.text(bx, GAP, "m", 2, INK);
    for k in 0..=5 {
        let y = bottom - (span * bar_position(max * k as f32 / 5.0, max)).round() as u32;
        for x in bx + BAR_WIDTH..bx + BAR_WIDTH + 5 {
            canvas.set(x, y, INK);
        }
        canvas.text(
            bx + BAR_WIDTH + 7,
            y.saturating_sub(5),
            &label(max * k as f32 / 5.0),
            2,
            INK,
        );
    }
    Ok(encode_rgb_png(canvas.w, canvas.h, &canvas.px))
}

/// Writes the contact sheet to `out` (atomically).
pub fn write_contact_sheet(root: &Path, frame: u64, out: &Path) -> Result<()> {
    let png = contact_sheet(root, frame)?;
    crate::fs::write_atomic(out, &png)
}

/// Decodes a PNG written by [`contact_sheet`] (for tests).
pub fn sheet_size(png: &[u8]) -> Result<(u32, u32)> {
    let img = codec::decode_png(png, Path::new("<contact sheet>"))?;
    Ok((img.width(), img.height()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_bar_numbers() {
        assert_eq!(nice_ceiling(37.0), 50.0);
        assert_eq!(nice_ceiling(8.0), 10.0);
        assert_eq!(nice_ceiling(100.0), 100.0);
        assert_eq!(label(10.0), "10");
        assert_eq!(label(0.4), "0.4");
        assert_ne!(distance_colour(0.0, 10.0), distance_colour(10.0, 10.0));
    }
}
