//! The ASCII-only rendering, for consoles without UTF-8 (a locale without it, or `--ascii`):
//! every cell a screen drew is rewritten into plain characters after the frame is drawn, so no
//! screen or widget needs a second glyph set and none can be forgotten.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;

/// The plain stand-in for one drawn symbol (`?` for anything not foreseen).
pub fn plain(symbol: &str) -> &'static str {
    match symbol {
        "█" | "▀" | "▄" | "▇" | "▆" => "#",
        "▅" | "▄▄" => "=",
        "▃" | "▂" => "-",
        "▁" => "_",
        "░" => ".",
        "▕" | "▏" | "│" | "┃" | "║" => "|",
        "─" | "━" | "═" | "−" | "—" | "–" => "-",
        "┌" | "┐" | "└" | "┘" | "├" | "┤" | "┬" | "┴" | "┼" | "╭" | "╮" | "╰" | "╯" => {
            "+"
        }
        "●" => "*",
        "○" => "o",
        "▲" | "↑" => "^",
        "↓" => "v",
        "→" | "›" => ">",
        "←" | "‹" => "<",
        "…" => ".",
        "°" => "d",
        "²" => "2",
        "±" => "+",
        "×" => "x",
        "≥" => ">",
        "≤" => "<",
        "µ" => "u",
        "·" => ".",
        _ => "?",
    }
}

/// Rewrites every non-ASCII cell of `area` in `buf` into its plain stand-in.
pub fn asciify(area: Rect, buf: &mut Buffer) {
    for y in area.top()..area.bottom() {
        for x in area.left()..area.right() {
            if let Some(cell) = buf.cell_mut((x, y)) {
                let sym = cell.symbol();
                if !sym.is_ascii() {
                    let p = plain(sym);
                    cell.set_symbol(p);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_becomes_ascii() {
        let mut buf = Buffer::empty(Rect::new(0, 0, 6, 1));
        buf.set_string(0, 0, "▕█░●°✓", ratatui::style::Style::new());
        asciify(buf.area, &mut buf);
        let row: String = (0..6).map(|x| buf[(x, 0)].symbol().to_string()).collect();
        assert_eq!(row, "|#.*d?");
    }
}
