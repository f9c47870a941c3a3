//! The map laid on its side: a quarter turn clockwise, north to the right and east down.
//!
//! A map's cells are square on the ground (a half block is one column wide and half a row
//! tall, about square on a terminal whose characters are twice as tall as wide), so a site
//! longer north–south than wide, in a terminal wider than tall, fills only a thin column: the
//! default 9 m × 20 m plan under the walk screen's prompts at 80×24 got 8 of its 72 columns
//! (nine rows, 18 half blocks, for 20 m). Stretching the cells would make a round anomaly an
//! oval and distances unreadable; turned, the same square cells show it 40 columns wide.

use super::Extent;
use crate::survey::grid::Grid;

/// A turned view is taken when its cells are at most this fraction of the upright one's
/// (the map clearly larger; a near tie stays north up).
const TURN_WHEN_SMALLER: f64 = 0.7;

/// Where a point of the survey frame lies in the turned frame: (x, y) → (y, −x).
pub fn point((x, y): (f64, f64)) -> (f64, f64) {
    (y, 0.0 - x)
}

/// The turned frame's rectangle of `e`.
pub fn extent(e: Extent) -> Extent {
    Extent {
        left: e.bottom,
        right: e.top,
        bottom: 0.0 - e.right,
        top: 0.0 - e.left,
    }
}

/// `g` turned: its rows become columns (north to the right), its columns rows (east down).
pub fn grid(g: &Grid) -> Grid {
    let (nx, ny) = (g.ny, g.nx);
    let mut values = vec![f64::NAN; nx * ny];
    for j in 0..g.ny {
        for i in 0..g.nx {
            // x' = y: column j; y' = −x: the last row for the first column.
            let (ti, tj) = (j, g.nx - 1 - i);
            values[tj * nx + ti] = g.get(i, j);
        }
    }
    Grid {
        x0_m: g.y0_m,
        y0_m: 0.0 - g.x_of(g.nx.saturating_sub(1)),
        cell_m: g.cell_m,
        nx,
        ny,
        values,
    }
}

/// Metres a column takes for a view `e` in `cols` × `rows` characters (two square cells a
/// character, one above the other).
fn metres_per_column(e: Extent, cols: u16, rows: u16) -> f64 {
    ((e.right - e.left) / cols.max(1) as f64).max((e.top - e.bottom) / (2.0 * rows.max(1) as f64))
}

/// True when `e` turned shows clearly larger than upright in `cols` × `rows` characters.
pub fn shows_larger(e: Extent, cols: u16, rows: u16) -> bool {
    let upright = metres_per_column(e, cols, rows);
    let turned = metres_per_column(extent(e), cols, rows);
    upright.is_finite() && turned.is_finite() && turned < TURN_WHEN_SMALLER * upright
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turn_puts_north_right_and_east_down() {
        let mut g = Grid::blank(0.0, 1.0, 0.0, 2.0, 1.0);
        // Values by place: 10·x + y.
        for j in 0..g.ny {
            for i in 0..g.nx {
                g.values[j * g.nx + i] = 10.0 * g.x_of(i) + g.y_of(j);
            }
        }
        let t = grid(&g);
        assert_eq!((t.nx, t.ny), (3, 2));
        for j in 0..t.ny {
            for i in 0..t.nx {
                let (x, y) = (0.0 - t.y_of(j), t.x_of(i));
                assert_eq!(point((x, y)), (t.x_of(i), t.y_of(j)));
                assert_eq!(t.get(i, j), 10.0 * x + y, "at ({i}, {j})");
            }
        }
        let e = extent(Extent {
            left: 0.0,
            right: 9.0,
            bottom: 0.0,
            top: 20.0,
        });
        assert_eq!((e.left, e.right, e.bottom, e.top), (0.0, 20.0, -9.0, 0.0));
        assert!(shows_larger(extent(e), 72, 9), "9 m × 20 m at 72 × 9");
        assert!(!shows_larger(e, 72, 9), "already wide");
    }
}
