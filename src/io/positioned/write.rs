//! Writers of positioned surveys in the layouts loggers and processing tools export, for the
//! simulator's fixtures: Geometrics-style (a BOM, upper-case tab-separated columns
//! `X Y TOP_RDG BOT_RDG VRT_GRAD LINE TIME`) and Geosoft-style XYZ (`/` comment headers,
//! `Line n` before each line's rows).

use crate::sim::positioned::PositionedRow;
use std::fmt::Write as _;

/// The layouts `simulate survey --positioned` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PositionedLayout {
    /// Geometrics-style: BOM, `X Y TOP_RDG BOT_RDG VRT_GRAD LINE TIME`, tab-separated.
    Geometrics,
    /// Geosoft-style XYZ: `/ X Y TF` and `Line n` headers.
    Geosoft,
}

/// `hh:mm:ss.ss` of seconds since midnight.
fn clock(t_s: f64) -> String {
    let t = t_s.max(0.0);
    let h = (t / 3600.0).floor();
    let m = ((t - 3600.0 * h) / 60.0).floor();
    let s = t - 3600.0 * h - 60.0 * m;
    format!("{:02}:{:02}:{:05.2}", h as u64, m as u64, s)
}

/// The survey's text in `layout`; `separation_m` makes the gradient column.
pub fn positioned_text(
    rows: &[PositionedRow],
    layout: PositionedLayout,
    separation_m: f64,
) -> String {
    let mut s = String::with_capacity(rows.len() * 64 + 100);
    match layout {
        PositionedLayout::Geometrics => {
            s.push('\u{feff}');
            s.push_str("X\tY\tTOP_RDG\tBOT_RDG\tVRT_GRAD\tLINE\tTIME\n");
            for r in rows {
                let _ = writeln!(
                    s,
                    "{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{}\t{}",
                    r.x_m,
                    r.y_m,
                    r.top_nt,
                    r.bottom_nt,
                    r.gradient_nt_m(separation_m),
                    r.line,
                    clock(r.t_s)
                );
            }
        }
        PositionedLayout::Geosoft => {
            s.push_str("/ fluxmap simulated survey\n/ X Y TF\n");
            let mut line = None;
            for r in rows {
                if line != Some(r.line) {
                    let _ = writeln!(s, "Line {}", r.line * 10);
                    line = Some(r.line);
                }
                let _ = writeln!(s, "{:.3} {:.3} {:.3}", r.x_m, r.y_m, r.top_nt);
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::positioned::{ColumnArgs, LinesFrom, parse_positioned};

    fn rows() -> Vec<PositionedRow> {
        (0..4)
            .map(|i| PositionedRow {
                t_s: 3600.0 + i as f64,
                line: 1 + i / 2,
                x_m: (i / 2) as f64,
                y_m: (i % 2) as f64,
                top_nt: 45_460.0 + i as f64,
                bottom_nt: 45_461.0,
            })
            .collect()
    }

    #[test]
    fn both_layouts_read_back() {
        for layout in [PositionedLayout::Geometrics, PositionedLayout::Geosoft] {
            let text = positioned_text(&rows(), layout, 0.5);
            let f = parse_positioned(text.as_bytes(), "sim", &ColumnArgs::default()).unwrap();
            assert_eq!(f.x_m.len(), 4, "{layout:?}");
            assert_eq!(f.value[3], 45_463.0);
            let from = if layout == PositionedLayout::Geometrics {
                LinesFrom::Column
            } else {
                LinesFrom::Headers
            };
            assert_eq!(f.columns.lines_from, from);
        }
        assert_eq!(clock(3723.5), "01:02:03.50");
    }
}
