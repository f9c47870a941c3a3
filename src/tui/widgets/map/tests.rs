//! The map widget's tests (a file of their own: the widget's file stays under the size rule).

use super::*;

/// A 4 × 2 m grid at 0.25 m with a positive bump on the left and a negative one on the right.
fn grid() -> Grid {
    let mut g = Grid::blank(0.0, 3.75, 0.0, 1.75, 0.25);
    for j in 0..g.ny {
        for i in 0..g.nx {
            let (x, y) = (g.x_of(i), g.y_of(j));
            let b = |cx: f64, cy: f64| (-((x - cx).powi(2) + (y - cy).powi(2)) / 0.3).exp();
            g.values[j * g.nx + i] = 100.0 * b(1.0, 1.0) - 60.0 * b(3.0, 0.8);
        }
    }
    // a blank corner
    g.values[0] = f64::NAN;
    g
}

#[test]
fn mono_render_snapshot() {
    let g = grid();
    let w = MapWidget::new(&g)
        .colour(false)
        .clip_nt(100.0)
        .targets([(1.0, 1.0)]);
    insta::assert_snapshot!(render_to_string(w, 16, 4));
}

/// The field report: a column of 1 m under a bar labelled 0.1 m.
#[test]
fn the_scale_bar_is_as_long_as_it_says() {
    for (width_m, m_per_col) in [(0.5, 1.0), (20.0, 1.0), (12.0, 0.37), (100.0, 2.5)] {
        let (bar_m, cols) = scale_bar(width_m, m_per_col);
        let drawn = cols as f64 * m_per_col;
        assert!(
            (bar_m - drawn).abs() <= 0.05 * drawn,
            "{width_m} m at {m_per_col} m/col: bar says {bar_m} m, drawn {drawn} m"
        );
        assert!(bar_m >= m_per_col * 0.95);
    }
}

#[test]
fn colour_render_snapshot() {
    let g = grid();
    let w = MapWidget::new(&g).clip_nt(100.0).cursor(Some((3.0, 0.8)));
    let area = Rect::new(0, 0, 8, 2);
    let mut buf = Buffer::empty(area);
    w.render(area, &mut buf);
    insta::assert_debug_snapshot!(buf);
}

#[test]
fn tiny_and_blank_areas_do_not_panic() {
    let g = grid();
    for (w, h) in [(0, 0), (1, 1), (1, 50), (200, 1)] {
        let _ = render_to_string(MapWidget::new(&g), w, h);
    }
    let blank = Grid::blank(0.0, 1.0, 0.0, 1.0, 0.5);
    let s = render_to_string(MapWidget::new(&blank).colour(false), 4, 2);
    assert_eq!(s, "\n\n");
}

#[test]
fn a_bar_length_reads_without_binary_noise() {
    assert_eq!(metres_label(1.9000000000000001), "1.9");
    assert_eq!(metres_label(0.55), "0.55");
    assert_eq!(metres_label(22.0), "22");
    assert_eq!(metres_label(5.0), "5");
}

#[test]
fn legend_names_the_scale_the_ramp_and_the_bar() {
    let (mono, head) = legend_line(42.4, false, false, 5.0, 3);
    assert_eq!(
        mono,
        " scale ±42 nT  −Wwvuo~;,. .:-=+*#%@+   X target   ─── 5 m"
    );
    assert_eq!(head, 16);
    let (colour, _) = legend_line(42.4, true, false, 0.5, 99);
    assert_eq!(
        colour,
        format!(
            " scale ±42 nT  −{}+   X target   {} 0.5 m",
            " ".repeat(7),
            "─".repeat(40)
        )
    );
}

/// `TERM=linux`: the map and its legend use the 8 basic colours only (or the default).
/// The map of `g` without targets or cursor, drawn into `area`.
fn rendered(g: &Grid, area: Rect, theme: Theme) -> Buffer {
    let mut buf = Buffer::empty(area);
    LiveMapView {
        map: LiveMap::Ready {
            grid: g,
            targets: &[],
            clip_nt: None,
        },
        cursor: None,
        theme,
        may_turn: false,
        position: None,
    }
    .render(area, &mut buf);
    buf
}

/// The walk with GNSS: the operator's marker beyond the grid of the strips walked, the view
/// widened to the plan's area to hold it; without a position the view is the grid's.
#[test]
fn the_position_is_marked_beyond_the_grid_in_its_own_style() {
    let g = grid();
    let area = Rect::new(0, 0, 60, 16);
    for theme in [Theme::COLOR, Theme::MONO] {
        let mut buf = Buffer::empty(area);
        LiveMapView {
            map: LiveMap::Ready {
                grid: &g,
                targets: &[],
                clip_nt: None,
            },
            cursor: None,
            theme,
            may_turn: false,
            position: Some(MapPosition {
                you: (7.0, 1.0),
                trail: vec![(7.0, 0.0), (7.0, 0.5)],
                plan: Extent {
                    left: -0.5,
                    right: 9.5,
                    bottom: 0.0,
                    top: 2.0,
                },
            }),
        }
        .render(area, &mut buf);
        let marks: Vec<(u16, u16)> = (0..area.height)
            .flat_map(|y| (0..area.width).map(move |x| (x, y)))
            .filter(|&(x, y)| buf[(x, y)].symbol() == "●")
            .collect();
        // One on the map, one in the legend (the last row).
        assert_eq!(marks.len(), 2, "{theme:?}");
        let (x, y) = marks[0];
        assert!(y < area.height - 1 && x > 30, "{marks:?}");
        let (cell, you) = (&buf[(x, y)], theme.you());
        assert_eq!(cell.fg, you.fg.unwrap_or(Color::Reset));
        assert_eq!(cell.bg, you.bg.unwrap_or(Color::Reset));
        assert!(cell.modifier.contains(Modifier::BOLD));
        let trail = (0..area.height)
            .flat_map(|y| (0..area.width).map(move |x| (x, y)))
            .filter(|&(x, y)| buf[(x, y)].symbol() == "·")
            .count();
        assert!(trail >= 1);
    }
    let without = rendered(&g, area, Theme::MONO);
    assert!(!(0..area.height).any(|y| (0..area.width).any(|x| without[(x, y)].symbol() == "●")));
}

#[test]
fn the_linux_console_gets_only_the_8_basic_colours() {
    let g = grid();
    let linux = Theme {
        color: true,
        basic: true,
        ascii: false,
    };
    let area = Rect::new(0, 0, 40, 12);
    let buf = rendered(&g, area, linux);
    let basic = [
        Color::Reset,
        Color::Black,
        Color::Red,
        Color::Green,
        Color::Yellow,
        Color::Blue,
        Color::Magenta,
        Color::Cyan,
        Color::White,
    ];
    let mut colours = std::collections::BTreeSet::new();
    for y in 0..area.height {
        for x in 0..area.width {
            let c = &buf[(x, y)];
            for col in [c.fg, c.bg] {
                assert!(basic.contains(&col), "{col:?} at ({x}, {y})");
                colours.insert(format!("{col:?}"));
            }
        }
    }
    // Both signs are still told apart.
    assert!(
        colours.contains("Blue") && colours.contains("Red"),
        "{colours:?}"
    );
}

/// Ticks at their metres: a 4 × 2 m grid in 26 × 8 cells (20 map columns: 0.2 m a column)
/// has ┬ at the columns of 0, 1, 2, 3 m, labels in m, and N ↑ right of the grid.
#[test]
fn ticks_sit_at_their_metres_and_north_is_beside_the_grid() {
    let g = grid();
    let area = Rect::new(0, 0, 28, 10);
    let buf = rendered(&g, area, Theme::MONO);
    let w = MapWidget::new(&g);
    let s = w.metres_per_column(28 - Y_AXIS_COLS - ARROW_COLS, 7);
    let rows = (g.ny as f64 * g.cell_m / (2.0 * s)).ceil() as u16;
    let left = g.x0_m - 0.5 * g.cell_m;
    let ticks: Vec<u16> = (0..28)
        .filter(|x| buf[(*x, rows)].symbol() == "┬")
        .collect();
    let step = tick_step_m(1.0 / s, 8.0);
    let want: Vec<u16> = ticks_in(left, left + g.nx as f64 * g.cell_m, step)
        .iter()
        .map(|x| Y_AXIS_COLS + ((x - left) / s).floor() as u16)
        .collect();
    assert_eq!(ticks, want, "step {step} m at {s} m a column");
    assert!(want.len() >= 2);
    let label_row: String = (0..28).map(|x| buf[(x, rows + 1)].symbol()).collect();
    assert!(label_row.contains("0m"), "{label_row}");
    let cols = (g.nx as f64 * g.cell_m / s).ceil() as u16;
    assert_eq!(buf[(Y_AXIS_COLS + cols + 1, 0)].symbol(), "N");
    assert_eq!(buf[(Y_AXIS_COLS + cols + 1, 1)].symbol(), "↑");
    let y_axis: String = (0..rows)
        .map(|r| buf[(Y_AXIS_COLS - 1, r)].symbol())
        .collect();
    assert!(y_axis.contains('┤'), "{y_axis}");
}

/// Seen at 80×24: the map beside the targets' table showed `scale ±109 nT  −…+   X target   ──`,
/// the bar and its length cut off. The bar is shortened to a nice length that fits, with its
/// label, and still says what it draws.
#[test]
fn the_legend_fits_a_narrow_map_with_its_bar_and_length() {
    let m_per_col = 0.37;
    let (wide, _) = fitted_legend(109.0, false, true, (40.0, m_per_col), 200);
    for width in [200, 66, 62, 58] {
        let (line, _) = fitted_legend(109.0, false, true, (40.0, m_per_col), width);
        assert!(line.chars().count() <= width, "{width}: {line:?}");
        assert!(line.ends_with(" m"), "{width}: {line:?}");
        let cols = line.chars().filter(|&c| c == '─').count();
        let (label, _) = line
            .rsplit_once(' ')
            .and_then(|(rest, _)| rest.rsplit_once(' '))
            .map(|(_, l)| (l.parse::<f64>().unwrap(), ()))
            .unwrap();
        let drawn = cols as f64 * m_per_col;
        assert!(
            (label - drawn).abs() <= 0.05 * drawn + 0.05,
            "{width}: {line:?}"
        );
        if width == 200 {
            assert_eq!(line, wide);
        }
    }
}
