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
        "σ" => "s",
        _ => "?",
    }
}

/// Rewrites every non-ASCII cell of `area` in `buf` into its plain stand-in; a degree sign
/// becomes the word "deg" ("57 deg/s", "turn 12 deg left"), `±` "+-" and `→` "->" where the
/// row has room for it.
pub fn asciify(area: Rect, buf: &mut Buffer) {
    for y in area.top()..area.bottom() {
        spell_words(area, y, buf);
    }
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

/// Symbols whose one-cell stand-in would read as other mathematics, spelled out where the row
/// has room: (symbol, word, word after a space). `±` alone as `+` read "scale +73 nT" as a
/// positive bound; `→` as `>` read "samples 205546 > 492055" as a comparison.
const SPELLED: [(&str, &str, &str); 3] =
    [("°", " deg", "deg"), ("±", "+-", "+-"), ("→", "->", "->")];

/// Each spelled symbol ([`SPELLED`]) of row `y` becomes its word (`°` " deg", or "deg" after a
/// space): the rest of the text is moved right into the blank run that follows it (two spaces
/// or more, or the row's end), so a column layout beyond that run stays where it was. Without
/// such room, the one-cell stand-in stays.
fn spell_words(area: Rect, y: u16, buf: &mut Buffer) {
    let mut x = area.left();
    while x < area.right() {
        let Some(&(_, word, after_space_word)) = SPELLED
            .iter()
            .find(|(sym, _, _)| buf[(x, y)].symbol() == *sym)
        else {
            x += 1;
            continue;
        };
        let after_space = x > area.left() && buf[(x - 1, y)].symbol() == " ";
        let word = if after_space { after_space_word } else { word };
        let extra = word.len() as u16 - 1;
        let Some(room) = blank_run_after(area, y, x, extra, buf) else {
            x += 1;
            continue;
        };
        // Move [x+1, room) right by `extra` cells, last first.
        for from in (x + 1..room).rev() {
            let cell = buf[(from, y)].clone();
            buf[(from + extra, y)] = cell;
        }
        for (k, ch) in word.chars().enumerate() {
            buf[(x + k as u16, y)].set_char(ch);
        }
        x += word.len() as u16;
    }
}

/// The start of the first blank run after `x` on row `y` that is at least `need + 1` cells long
/// (one blank stays as a separator), or `need` long at the row's end.
fn blank_run_after(area: Rect, y: u16, x: u16, need: u16, buf: &Buffer) -> Option<u16> {
    let mut p = x + 1;
    while p < area.right() {
        let run = (p..area.right())
            .take_while(|q| buf[(*q, y)].symbol() == " ")
            .count() as u16;
        if run > need || (p + run == area.right() && run >= need) {
            return Some(p);
        }
        p += run.max(1);
    }
    None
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

    fn row(buf: &Buffer, y: u16) -> String {
        (0..buf.area.width)
            .map(|x| buf[(x, y)].symbol().to_string())
            .collect()
    }

    #[test]
    fn a_degree_is_spelled_deg_where_it_is_a_unit() {
        let mut buf = Buffer::empty(Rect::new(0, 0, 34, 3));
        let st = ratatui::style::Style::new();
        buf.set_string(0, 0, "Turn rate 57 °/s  (limit 180)", st);
        buf.set_string(0, 1, "turn 12° left     |", st);
        buf.set_string(0, 2, "12°|no room at all for it, none...", st);
        asciify(buf.area, &mut buf);
        assert_eq!(row(&buf, 0), "Turn rate 57 deg/s  (limit 180)   ");
        assert_eq!(row(&buf, 1), "turn 12 deg left  |               ");
        assert_eq!(row(&buf, 2), "12d|no room at all for it, none...");
    }

    /// Seen (a new user, `--ascii`): the map's scale read "scale +73 nT" and the resume offer
    /// "samples 205546 > 492055 (samples.csv)".
    #[test]
    fn a_plus_minus_and_an_arrow_are_spelled_where_there_is_room() {
        let mut buf = Buffer::empty(Rect::new(0, 0, 30, 2));
        let st = ratatui::style::Style::new();
        buf.set_string(0, 0, "scale ±73 nT", st);
        buf.set_string(0, 1, "samples 205546 → 492055", st);
        asciify(buf.area, &mut buf);
        assert_eq!(row(&buf, 0), "scale +-73 nT                 ");
        assert_eq!(row(&buf, 1), "samples 205546 -> 492055      ");
    }
}
