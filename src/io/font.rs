//! A 3×5 pixel font for the labels of the PNG charts: digits, capitals, and the punctuation the
//! labels need, for the charts and the map. Lower case is drawn in capitals, except in the
//! units nT, Hz, mm and m, whose `n`, `z` and `m` have glyphs of their own (so that "nT" does
//! not read "NT").

use super::export::Rgb;

/// Font pixels across one glyph, and down.
const GLYPH_W: usize = 3;
const GLYPH_H: usize = 5;

/// The glyph of `c`, one row of three bits per line, top first (blank when unknown).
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
        'n' => [0, 0, 0b110, 0b101, 0b101],
        'm' => [0, 0, 0b111, 0b111, 0b101],
        'z' => [0, 0b111, 0b001, 0b010, 0b111],
        c if c.is_ascii_lowercase() => glyph(c.to_ascii_uppercase()),
        '|' => [0b010, 0b010, 0b010, 0b010, 0b010],
        'A' => [0b010, 0b101, 0b111, 0b101, 0b101],
        'B' => [0b110, 0b101, 0b110, 0b101, 0b110],
        'C' => [0b111, 0b100, 0b100, 0b100, 0b111],
        'D' => [0b110, 0b101, 0b101, 0b101, 0b110],
        'E' => [0b111, 0b100, 0b110, 0b100, 0b111],
        'F' => [0b111, 0b100, 0b110, 0b100, 0b100],
        'G' => [0b111, 0b100, 0b101, 0b101, 0b111],
        'H' => [0b101, 0b101, 0b111, 0b101, 0b101],
        'I' => [0b111, 0b010, 0b010, 0b010, 0b111],
        'J' => [0b001, 0b001, 0b001, 0b101, 0b111],
        'K' => [0b101, 0b101, 0b110, 0b101, 0b101],
        'L' => [0b100, 0b100, 0b100, 0b100, 0b111],
        'M' => [0b101, 0b111, 0b111, 0b101, 0b101],
        'N' => [0b101, 0b111, 0b111, 0b111, 0b101],
        'O' => [0b111, 0b101, 0b101, 0b101, 0b111],
        'P' => [0b111, 0b101, 0b111, 0b100, 0b100],
        'Q' => [0b111, 0b101, 0b101, 0b111, 0b001],
        'R' => [0b110, 0b101, 0b110, 0b101, 0b101],
        'S' => [0b111, 0b100, 0b111, 0b001, 0b111],
        'T' => [0b111, 0b010, 0b010, 0b010, 0b010],
        'U' => [0b101, 0b101, 0b101, 0b101, 0b111],
        'V' => [0b101, 0b101, 0b101, 0b101, 0b010],
        'W' => [0b101, 0b101, 0b111, 0b111, 0b101],
        'X' => [0b101, 0b101, 0b010, 0b101, 0b101],
        'Y' => [0b101, 0b101, 0b010, 0b010, 0b010],
        'Z' => [0b111, 0b001, 0b010, 0b100, 0b111],
        '.' => [0, 0, 0, 0, 0b010],
        ',' => [0, 0, 0, 0b010, 0b100],
        ':' => [0, 0b010, 0, 0b010, 0],
        '-' => [0, 0, 0b111, 0, 0],
        '%' => [0b101, 0b001, 0b010, 0b100, 0b101],
        '+' => [0, 0b010, 0b111, 0b010, 0],
        '=' => [0, 0b111, 0, 0b111, 0],
        '/' => [0b001, 0b001, 0b010, 0b100, 0b100],
        '(' => [0b010, 0b100, 0b100, 0b100, 0b010],
        ')' => [0b010, 0b001, 0b001, 0b001, 0b010],
        '\'' => [0b010, 0b010, 0, 0, 0],
        '°' => [0b010, 0b101, 0b010, 0, 0],
        '×' => [0, 0b101, 0b010, 0b101, 0],
        _ => [0; 5],
    }
}

/// Width of `text` drawn at `scale` pixels per font pixel, px (a one-font-pixel gap between
/// glyphs, none after the last).
pub fn text_width(text: &str, scale: usize) -> usize {
    (text.chars().count() * (GLYPH_W + 1) * scale).saturating_sub(scale)
}

/// Height of a line of text at `scale`, px.
pub fn text_height(scale: usize) -> usize {
    GLYPH_H * scale
}

/// The units whose lower case is kept (a map's axes are in "m", not mega-anything).
const UNITS: [&str; 4] = ["nT", "Hz", "mm", "m"];

/// `text` as drawn: in capitals, but for the units.
pub fn shown(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for (i, word) in text.split(' ').enumerate() {
        if i > 0 {
            out.push(' ');
        }
        let bare = word.trim_matches(|c: char| !c.is_alphanumeric());
        if UNITS.contains(&bare) {
            out.push_str(word);
        } else {
            out.push_str(&word.to_uppercase());
        }
    }
    out
}

/// Draws `text` with its top-left corner at (`x`, `y`).
pub fn draw_text(img: &mut Rgb, x: usize, y: usize, text: &str, scale: usize, c: [u8; 3]) {
    for (k, ch) in shown(text).chars().enumerate() {
        for (row, bits) in glyph(ch).iter().enumerate() {
            for col in 0..GLYPH_W {
                if bits & (0b100 >> col) != 0 {
                    img.rect(
                        x + (k * (GLYPH_W + 1) + col) * scale,
                        y + row * scale,
                        scale,
                        scale,
                        c,
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_label_character_has_a_glyph_and_widths_add_up() {
        for c in "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZnmz.,:-+=/()'°×|".chars() {
            assert!(glyph(c).iter().any(|r| *r != 0), "{c:?}");
        }
        assert_eq!(glyph(' '), [0; 5]);
        assert_eq!(
            shown("p-p of |B|, nT (sensor Hz)"),
            "P-P OF |B|, nT (SENSOR Hz)"
        );
        assert_eq!(shown("x m"), "X m");
        assert_eq!(glyph('a'), glyph('A'));
        assert_eq!(text_width("10", 2), 14);
        let mut img = Rgb::new(20, 12, [255; 3]);
        draw_text(&mut img, 0, 0, "1", 2, [0; 3]);
        // The '1' has its top-middle pixel set: font pixel (1, 0) at scale 2 is (2..4, 0..2).
        assert_eq!(img.pixels[2], [0; 3]);
        assert_eq!(img.pixels[0], [255; 3]);
    }
}
