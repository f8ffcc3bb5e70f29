//! The 3 × 5 pixel font shared by the procedural textures (sign faces, number plates) and by
//! the dataset preview's labels, so that no system fonts are needed.

/// Bitmap of `c`: five rows top to bottom, three bits each, the most significant (bit 2) the
/// left column. Characters without a glyph (the space included) are blank.
pub fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        '!' => [0b010, 0b010, 0b010, 0b000, 0b010],
        'D' => [0b110, 0b101, 0b101, 0b101, 0b110],
        'F' => [0b111, 0b100, 0b110, 0b100, 0b100],
        'L' => [0b100, 0b100, 0b100, 0b100, 0b111],
        'M' => [0b101, 0b111, 0b111, 0b101, 0b101],
        'O' => [0b111, 0b101, 0b101, 0b101, 0b111],
        'P' => [0b110, 0b101, 0b110, 0b100, 0b100],
        'R' => [0b110, 0b101, 0b110, 0b101, 0b101],
        'S' => [0b111, 0b100, 0b111, 0b001, 0b111],
        'T' => [0b111, 0b010, 0b010, 0b010, 0b010],
        'V' => [0b101, 0b101, 0b101, 0b101, 0b010],
        'm' => [0b000, 0b000, 0b111, 0b111, 0b101],
        _ => [0; 5],
    }
}

/// Whether (lu, lv) falls on a stroke of `text` drawn in the box starting at (x0, y0) with
/// character cells of width `cw` and height `ch` (a one-cell gap between characters).
pub(super) fn text_mask(text: &str, x0: f32, y0: f32, cw: f32, ch: f32, lu: f32, lv: f32) -> bool {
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

#[cfg(test)]
mod tests {
    use super::glyph;

    #[test]
    fn blank_outside_the_set_and_three_columns_wide() {
        assert_eq!(glyph(' '), [0; 5]);
        assert_eq!(glyph('x'), [0; 5]);
        for c in "0123456789.!DFLMOPRSTVm".chars() {
            assert!(glyph(c).iter().all(|&row| row < 8), "{c}");
            assert_ne!(glyph(c), [0; 5], "{c}");
        }
    }
}
