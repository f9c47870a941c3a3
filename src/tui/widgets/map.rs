//! The anomaly map widget: a grid drawn with half-block cells (▀ with foreground = upper pixel
//! and background = lower pixel, so two map rows per character), a diverging scale from the 16
//! ANSI colours, and — without colour (NO_COLOR) — character shading by |value| with separate
//! ramps for the two signs. Optional target markers and a cursor. The same widget draws the
//! walk screen's partial map and `fluxmap map --ascii`.

use crate::survey::grid::Grid;
use crate::survey::legend::{robust_clip_nt, scale_bar_m, tick_label, tick_step_m, ticks_in};
use crate::tui::ports::LiveMap;
use crate::tui::theme::Theme;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::widgets::Widget;

/// Positive values by rising |value|.
pub const POS_RAMP: &[u8] = b" .:-=+*#%@";
/// Negative values by rising |value|.
pub const NEG_RAMP: &[u8] = b" .,;~ouvwW";

/// Diverging scale: strong negative … neutral … strong positive (16-colour ANSI).
pub const SCALE: [Color; 7] = [
    Color::Blue,
    Color::LightBlue,
    Color::Cyan,
    Color::DarkGray,
    Color::Yellow,
    Color::LightRed,
    Color::Red,
];

/// The same scale from the 8 basic colours of the Linux console (`TERM=linux`): no bright ones,
/// no dark grey; the neutral is black. Five distinct steps, in the same order.
pub const BASIC_SCALE: [Color; 7] = [
    Color::Blue,
    Color::Blue,
    Color::Cyan,
    Color::Black,
    Color::Yellow,
    Color::Red,
    Color::Red,
];

/// The colour scale a terminal with only the 8 basic colours (`basic`) or with 16 can show.
pub fn scale_for(basic: bool) -> &'static [Color; 7] {
    if basic { &BASIC_SCALE } else { &SCALE }
}

/// True unless `NO_COLOR` is set to something non-empty (no-color.org).
pub fn colour_from_env() -> bool {
    std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}

/// A map of a grid.
#[derive(Clone, Debug)]
pub struct MapWidget<'a> {
    grid: &'a Grid,
    targets: Vec<(f64, f64)>,
    cursor: Option<(f64, f64)>,
    colour: bool,
    scale: &'static [Color; 7],
    clip_nt: Option<f64>,
    /// An area (left, right, bottom, top), m, the view covers besides the grid.
    view: Option<Extent>,
    /// The operator's position and its trail, with their styles.
    you: Option<((f64, f64), Style)>,
    trail: (Vec<(f64, f64)>, Style),
}

/// A rectangle of the survey frame: left, right, bottom, top, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extent {
    pub left: f64,
    pub right: f64,
    pub bottom: f64,
    pub top: f64,
}

impl Extent {
    /// The rectangle the cells of `g` cover.
    fn of(g: &Grid) -> Extent {
        let left = g.x0_m - 0.5 * g.cell_m;
        let bottom = g.y0_m - 0.5 * g.cell_m;
        Extent {
            left,
            right: left + g.nx as f64 * g.cell_m,
            bottom,
            top: bottom + g.ny as f64 * g.cell_m,
        }
    }

    /// The rectangle of one point.
    pub fn point((x, y): (f64, f64)) -> Extent {
        Extent {
            left: x,
            right: x,
            bottom: y,
            top: y,
        }
    }

    /// The smallest rectangle holding both (a non-finite one is ignored).
    pub fn union(self, o: Extent) -> Extent {
        if ![o.left, o.right, o.bottom, o.top]
            .iter()
            .all(|v| v.is_finite())
        {
            return self;
        }
        Extent {
            left: self.left.min(o.left),
            right: self.right.max(o.right),
            bottom: self.bottom.min(o.bottom),
            top: self.top.max(o.top),
        }
    }
}

impl<'a> MapWidget<'a> {
    pub fn new(grid: &'a Grid) -> Self {
        MapWidget {
            grid,
            targets: Vec::new(),
            cursor: None,
            colour: true,
            scale: &SCALE,
            clip_nt: None,
            view: None,
            you: None,
            trail: (Vec::new(), Style::new()),
        }
    }
    /// The view covers `e` as well as the grid (the plan's area, where the operator is).
    pub fn view(mut self, e: Option<Extent>) -> Self {
        self.view = e;
        self
    }
    /// The operator's position (x, y), m, marked `●` in `style`.
    pub fn you(mut self, at: Option<(f64, f64)>, style: Style) -> Self {
        self.you = at.map(|p| (p, style));
        self
    }
    /// The operator's recent positions, marked `·` in `style`.
    pub fn trail(mut self, t: impl IntoIterator<Item = (f64, f64)>, style: Style) -> Self {
        self.trail = (t.into_iter().collect(), style);
        self
    }
    /// Target positions (x, y) in metres.
    pub fn targets(mut self, t: impl IntoIterator<Item = (f64, f64)>) -> Self {
        self.targets = t.into_iter().collect();
        self
    }
    pub fn cursor(mut self, c: Option<(f64, f64)>) -> Self {
        self.cursor = c;
        self
    }
    pub fn colour(mut self, on: bool) -> Self {
        self.colour = on;
        self
    }
    /// Only the 8 basic colours (the Linux console).
    pub fn basic_colours(mut self, basic: bool) -> Self {
        self.scale = scale_for(basic);
        self
    }
    /// Full-scale |value|, nT (default: the 99th percentile of |value|).
    pub fn clip_nt(mut self, clip: f64) -> Self {
        self.clip_nt = Some(clip);
        self
    }

    /// The full-scale value the widget will use, nT.
    pub fn scale_nt(&self) -> f64 {
        self.clip_nt.unwrap_or_else(|| robust_clip_nt(self.grid))
    }

    /// Metres per character column for an area `w` × `h` characters (a character is twice as
    /// tall as it is wide; the map keeps its proportions).
    pub fn metres_per_column(&self, w: u16, h: u16) -> f64 {
        let e = self.extent();
        let width_m = e.right - e.left;
        let height_m = e.top - e.bottom;
        (width_m / w.max(1) as f64).max(height_m / (2.0 * h.max(1) as f64))
    }

    /// The rectangle shown: the grid's, with the view's when one is set.
    pub fn extent(&self) -> Extent {
        let g = Extent::of(self.grid);
        self.view.map_or(g, |v| g.union(v))
    }

    /// The value shown for a block [x0, x0+s) × [y0, y0+s): the one of largest |value| (a small
    /// target must not be averaged away), NaN when all blank.
    fn block(&self, x0: f64, y0: f64, sx: f64, sy: f64) -> f64 {
        let g = self.grid;
        let e = Extent::of(g);
        if x0 + sx <= e.left || y0 + sy <= e.bottom || x0 >= e.right || y0 >= e.top {
            // Wholly outside the grid (a view wider than it): blank, not its edge repeated.
            return f64::NAN;
        }
        let i0 = ((x0 - g.x0_m) / g.cell_m + 0.5).floor().max(0.0) as usize;
        let i1 = (((x0 + sx - g.x0_m) / g.cell_m + 0.5).ceil().max(0.0) as usize).min(g.nx);
        let j0 = ((y0 - g.y0_m) / g.cell_m + 0.5).floor().max(0.0) as usize;
        let j1 = (((y0 + sy - g.y0_m) / g.cell_m + 0.5).ceil().max(0.0) as usize).min(g.ny);
        let mut best = f64::NAN;
        for j in j0..j1.max(j0 + 1).min(g.ny) {
            for i in i0..i1.max(i0 + 1).min(g.nx) {
                let v = g.get(i, j);
                if v.is_finite() && (best.is_nan() || v.abs() > best.abs()) {
                    best = v;
                }
            }
        }
        best
    }

    fn colour_of(&self, v: f64, clip: f64) -> Option<Color> {
        if !v.is_finite() {
            return None;
        }
        let u = (v / clip).clamp(-1.0, 1.0);
        // 7 levels: |u| < 1/7 neutral, then three steps each side.
        let k = ((u + 1.0) / 2.0 * 7.0).floor().clamp(0.0, 6.0) as usize;
        Some(self.scale[k])
    }

    fn shade(v: f64, clip: f64) -> char {
        if !v.is_finite() {
            return ' ';
        }
        let u = (v.abs() / clip).min(1.0);
        let ramp = if v >= 0.0 { POS_RAMP } else { NEG_RAMP };
        let k = ((u * (ramp.len() - 1) as f64).round() as usize).min(ramp.len() - 1);
        ramp[k] as char
    }

    /// Terminal cell (column, row) of a map position in `area`, if inside.
    fn cell_of(&self, area: Rect, x: f64, y: f64) -> Option<(u16, u16)> {
        let s = self.metres_per_column(area.width, area.height);
        let Extent { left, top, .. } = self.extent();
        let c = ((x - left) / s).floor();
        let r = ((top - y) / (2.0 * s)).floor();
        (c >= 0.0 && r >= 0.0 && c < area.width as f64 && r < area.height as f64)
            .then(|| (area.x + c as u16, area.y + r as u16))
    }
}

impl Widget for MapWidget<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width == 0 || area.height == 0 || self.grid.nx == 0 || self.grid.ny == 0 {
            return;
        }
        let clip = self.scale_nt().max(1e-9);
        let s = self.metres_per_column(area.width, area.height);
        let Extent { left, top, .. } = self.extent();
        for r in 0..area.height {
            for c in 0..area.width {
                let x0 = left + c as f64 * s;
                let Some(cell) = buf.cell_mut((area.x + c, area.y + r)) else {
                    continue;
                };
                if self.colour {
                    // Upper and lower half of the character, each s × s metres.
                    let y_up = top - (2 * r as usize) as f64 * s - s;
                    let y_lo = y_up - s;
                    let up = self.colour_of(self.block(x0, y_up, s, s), clip);
                    let lo = self.colour_of(self.block(x0, y_lo, s, s), clip);
                    match (up, lo) {
                        (None, None) => {
                            cell.set_symbol(" ")
                                .set_fg(Color::Reset)
                                .set_bg(Color::Reset);
                        }
                        (u, l) => {
                            cell.set_symbol("▀")
                                .set_fg(u.unwrap_or(Color::Reset))
                                .set_bg(l.unwrap_or(Color::Reset));
                        }
                    }
                } else {
                    let y0 = top - (r as f64 + 1.0) * 2.0 * s;
                    let v = self.block(x0, y0, s, 2.0 * s);
                    cell.set_char(Self::shade(v, clip));
                }
            }
        }
        for &(x, y) in &self.targets {
            if let Some(p) = self.cell_of(area, x, y)
                && let Some(cell) = buf.cell_mut(p)
            {
                cell.set_char('X');
                if self.colour {
                    cell.set_fg(Color::White).set_bg(Color::Black);
                    cell.modifier.insert(Modifier::BOLD);
                }
            }
        }
        let (trail, trail_style) = &self.trail;
        for &(x, y) in trail {
            if let Some(p) = self.cell_of(area, x, y)
                && let Some(cell) = buf.cell_mut(p)
            {
                cell.set_char('·').set_style(*trail_style);
            }
        }
        if let Some(((x, y), style)) = self.you
            && let Some(p) = self.cell_of(area, x, y)
            && let Some(cell) = buf.cell_mut(p)
        {
            cell.set_char('●').set_style(style);
        }
        if let Some((x, y)) = self.cursor
            && let Some(p) = self.cell_of(area, x, y)
            && let Some(cell) = buf.cell_mut(p)
        {
            cell.set_char('O');
            cell.modifier.insert(Modifier::REVERSED);
        }
    }
}

/// The live survey's map with its legend line (scale, ramp, target mark, scale bar) below it,
/// as the walk and map screens show it; before there is a grid, a line saying when there will be.
pub struct LiveMapView<'a> {
    pub map: LiveMap<'a>,
    /// Grid cell (column, row) under the cursor, highlighted.
    pub cursor: Option<(usize, usize)>,
    pub theme: Theme,
    /// The operator's position on the map (the walk with GNSS).
    pub position: Option<MapPosition>,
    /// The map may be laid on its side (north to the right) when that shows it clearly
    /// larger ([`turn`]): the walk screen's, not the map screen's, whose cursor keys move
    /// north up.
    pub may_turn: bool,
}

/// Where the operator is, in the survey frame, m, and the area the view must cover for it.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPosition {
    pub you: (f64, f64),
    /// Recent positions, oldest first.
    pub trail: Vec<(f64, f64)>,
    /// The plan's area: the strip being walked may lie beyond the grid of those walked.
    pub plan: Extent,
}

/// The shading ramp the legend shows between − and +: blanks where the colour ramp is drawn,
/// else the two character ramps from strong negative to strong positive.
fn legend_ramp(colour: bool) -> String {
    if colour {
        return " ".repeat(SCALE.len());
    }
    let shades = |ramp: &[u8]| -> Vec<char> {
        ramp.iter()
            .filter(|c| **c != b' ')
            .map(|c| *c as char)
            .collect()
    };
    let neg: String = shades(NEG_RAMP).into_iter().rev().collect();
    let pos: String = shades(POS_RAMP).into_iter().collect();
    format!("{neg} {pos}")
}

/// The scale bar for a map `width_m` wide at `m_per_col`: its length, m, and its columns. The bar
/// is whole columns long and says how long it is drawn: never "0.1 m" for a column of 1 m.
pub fn scale_bar(width_m: f64, m_per_col: f64) -> (f64, usize) {
    let m_per_col = if m_per_col.is_finite() && m_per_col > 0.0 {
        m_per_col
    } else {
        return (scale_bar_m(width_m), 1);
    };
    let nice = scale_bar_m(width_m).max(m_per_col);
    let cols = (nice / m_per_col).round().max(1.0) as usize;
    let drawn_m = cols as f64 * m_per_col;
    // Two significant digits of what is drawn.
    let p = 10f64.powf(drawn_m.log10().floor() - 1.0);
    ((drawn_m / p).round() * p, cols)
}

/// `N` over `↑` just right of the drawn grid (`cols` columns of `map_area`): north is the
/// survey frame's +y, up (the plan has no azimuth: grid north); `N` over `→` on a map
/// `turned` on its side.
fn north_arrow(map_area: Rect, cols: u16, turned: bool, buf: &mut Buffer, theme: Theme) {
    let x = map_area.x + cols.min(map_area.width) + 1;
    if map_area.height >= 2 && x < buf.area.right() {
        buf.set_string(x, map_area.y, "N", theme.title());
        let arrow = if turned { "→" } else { "↑" };
        buf.set_string(x, map_area.y + 1, arrow, theme.title());
    }
}

/// Columns of the y axis's labels and tick ("12.5m┤").
const Y_AXIS_COLS: u16 = 6;
/// Columns kept right of the grid for the north arrow.
const ARROW_COLS: u16 = 2;

/// Metre ticks under and left of the grid drawn in `map_area` at `s` m a column: `┬` with its
/// label below ("0m", "2m" …), `┤` with its label left; the step is round (1, 2, 5 × 10ⁿ m).
/// On a map turned on its side the rows run east, down: their labels are the survey's x
/// (−y of the turned frame).
fn axes(
    e: Extent,
    map_area: Rect,
    s: f64,
    (cols, rows): (u16, u16),
    turned: bool,
    buf: &mut Buffer,
    theme: Theme,
) {
    let Extent {
        left,
        right,
        bottom,
        top,
    } = e;
    let mut step = tick_step_m(1.0 / s, 8.0);
    if ticks_in(left, right, step).len() < 2 {
        // A narrow map (the map screen's 9 m at 80×24) got a lone "0m": ticks as close as their
        // labels read apart ("10m" and three blanks) rather than none past the first.
        let widest = [left, right]
            .iter()
            .map(|v| tick_label(*v, 1.0).len() + 1)
            .max()
            .unwrap_or(2);
        let finer = tick_step_m(1.0 / s, (widest + 3) as f64);
        if ticks_in(left, right, finer).len() >= 2 {
            step = finer;
        }
    }
    let tick_y = map_area.y + rows;
    let mut free_from = 0u16;
    for x in ticks_in(left, right, step) {
        let c = (((x - left) / s).floor() as u16).min(cols.saturating_sub(1));
        let col = map_area.x + c;
        buf.set_string(col, tick_y, "┬", theme.dim());
        let label = format!("{}m", tick_label(x, step));
        let lx = col.saturating_sub(label.len() as u16 / 2).max(free_from);
        if lx + label.len() as u16 <= buf.area.right() {
            buf.set_string(lx, tick_y + 1, &label, theme.dim());
            free_from = lx + label.len() as u16 + 1;
        }
    }
    for y in ticks_in(bottom, top, step) {
        let r = (((top - y) / (2.0 * s)).floor() as u16).min(rows.saturating_sub(1));
        let shown = if turned { 0.0 - y } else { y };
        let label = format!(
            "{:>w$}m┤",
            tick_label(shown, step),
            w = Y_AXIS_COLS as usize - 2
        );
        buf.set_string(
            map_area.x - Y_AXIS_COLS,
            map_area.y + r,
            &label,
            theme.dim(),
        );
    }
}

/// A length of two significant digits as text, without binary noise ("1.9", not
/// "1.9000000000000001").
fn metres_label(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let decimals = (1.0 - v.log10().floor()).max(0.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The legend line and the width of its head (where the colour ramp starts).
fn legend_line(
    clip_nt: f64,
    colour: bool,
    you: bool,
    bar_m: f64,
    bar_cols: usize,
) -> (String, usize) {
    legend_line_spaced(clip_nt, colour, you, (bar_m, bar_cols), false)
}

/// [`legend_line`], `compact` without the word "scale" and with single gaps (for a map too
/// narrow for the whole line).
fn legend_line_spaced(
    clip_nt: f64,
    colour: bool,
    you: bool,
    (bar_m, bar_cols): (f64, usize),
    compact: bool,
) -> (String, usize) {
    let (head, gap) = if compact {
        (format!(" ±{clip_nt:.0} nT −"), " ")
    } else {
        (format!(" scale ±{clip_nt:.0} nT  −"), "   ")
    };
    let legend = format!(
        "{head}{}+{gap}X target{gap}{}{} {} m",
        legend_ramp(colour),
        if you {
            format!("● you{gap}")
        } else {
            String::new()
        },
        "─".repeat(bar_cols.min(40)),
        metres_label(bar_m),
    );
    (legend, head.chars().count())
}

/// [`legend_line`] with the longest nice scale bar whose line fits `width` columns: a map
/// beside the targets' table (80 columns) cut the whole bar off, its length with it. The bar
/// is for a view `shown_m` wide at `m_per_col` (the `view` pair).
fn fitted_legend(
    clip_nt: f64,
    colour: bool,
    you: bool,
    (shown_m, m_per_col): (f64, f64),
    width: usize,
) -> (String, usize) {
    let mut bar = scale_bar(shown_m, m_per_col);
    let mut line = legend_line(clip_nt, colour, you, bar.0, bar.1);
    let compact = line.0.chars().count() > width;
    // A shorter bar can have a longer label ("0.5 m" for "2 m"): tried again, a few times.
    for _ in 0..4 {
        line = legend_line_spaced(clip_nt, colour, you, bar, compact);
        let len = line.0.chars().count();
        if len <= width || bar.1 <= 1 {
            break;
        }
        let room_cols = bar.1.saturating_sub(len - width).max(1);
        // `scale_bar` takes a quarter of the width it is given, rounded down to 1, 2 or 5.
        bar = scale_bar(4.0 * room_cols as f64 * m_per_col, m_per_col);
    }
    line
}

impl Widget for LiveMapView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let blank;
        let (grid, targets, clip_nt, waiting) = match (self.map, &self.position) {
            (
                LiveMap::Ready {
                    grid,
                    targets,
                    clip_nt,
                },
                _,
            ) => (grid, targets, clip_nt, None),
            (LiveMap::NotYet { strips_finished }, position) => {
                let msg = if strips_finished == 0 {
                    " The map fills in here strip by strip."
                } else {
                    " The map appears once two strips are walked."
                };
                let Some(p) = position else {
                    ratatui::text::Line::styled(msg, theme.dim()).render(area, buf);
                    return;
                };
                // No grid yet, but a position: the plan's area, blank, to show it on.
                blank = blank_over(p.plan);
                (&blank, &[][..], None, Some(msg))
            }
        };
        if area.height < 3 {
            return;
        }
        // Room for the axes (y labels left, ticks and x labels below) when the area allows.
        let with_axes = area.width >= Y_AXIS_COLS + ARROW_COLS + 12 && area.height >= 6;
        let map_area = if with_axes {
            Rect::new(
                area.x + Y_AXIS_COLS,
                area.y,
                area.width - Y_AXIS_COLS - ARROW_COLS,
                area.height - 3,
            )
        } else {
            Rect::new(
                area.x + 1,
                area.y,
                area.width.saturating_sub(1),
                area.height - 1,
            )
        };
        // Laid on its side when that shows it clearly larger (cells stay square).
        let upright = {
            let e = Extent::of(grid);
            self.position
                .as_ref()
                .map_or(e, |p| e.union(p.plan).union(Extent::point(p.you)))
        };
        let turned = self.may_turn && turn::shows_larger(upright, map_area.width, map_area.height);
        let turned_grid;
        let g = if turned {
            turned_grid = turn::grid(grid);
            &turned_grid
        } else {
            grid
        };
        let at = |p: (f64, f64)| if turned { turn::point(p) } else { p };
        let widget = MapWidget::new(g)
            .targets(targets.iter().map(|t| at((t.x_m, t.y_m))))
            .cursor(self.cursor.map(|(c, r)| at((grid.x_of(c), grid.y_of(r)))))
            // ASCII-only: the shading ramp (half blocks are not ASCII).
            .colour(theme.color && !theme.ascii)
            .basic_colours(theme.basic);
        let widget = match &self.position {
            Some(p) => {
                let view = p.plan.union(Extent::point(p.you));
                widget
                    .view(Some(if turned { turn::extent(view) } else { view }))
                    .trail(p.trail.iter().map(|&q| at(q)), theme.trail())
                    .you(Some(at(p.you)), theme.you())
            }
            None => widget,
        };
        // Found once for the legend and the cells (it reads every cell of the grid).
        let clip = clip_nt.unwrap_or_else(|| widget.scale_nt());
        let widget = widget.clip_nt(clip);
        let m_per_col = widget.metres_per_column(map_area.width, map_area.height);
        let e = widget.extent();
        widget.render(map_area, buf);
        // The columns and rows the view takes (the rest of the area stays blank).
        let (width_m, height_m) = (e.right - e.left, e.top - e.bottom);
        let cols = ((width_m / m_per_col).ceil() as u16).min(map_area.width);
        let rows = ((height_m / (2.0 * m_per_col)).ceil() as u16).min(map_area.height);
        let shown_m = m_per_col * map_area.width as f64;
        let colour = theme.color && !theme.ascii;
        let you = self.position.is_some();
        let (legend, head_w) = fitted_legend(
            clip,
            colour,
            you,
            (shown_m.min(width_m * 2.0), m_per_col),
            area.width as usize,
        );
        north_arrow(map_area, cols, turned, buf, theme);
        if with_axes {
            axes(e, map_area, m_per_col, (cols, rows), turned, buf, theme);
        }
        let y = area.bottom() - 1;
        if let Some(msg) = waiting {
            buf.set_stringn(area.x, y, msg, area.width as usize, theme.dim());
            return;
        }
        buf.set_stringn(area.x, y, &legend, area.width as usize, theme.dim());
        if let Some(at) = legend.chars().position(|c| c == '●').filter(|_| you) {
            // The legend's marker in the marker's own style.
            if let Some(cell) = buf.cell_mut((area.x + at as u16, y)) {
                cell.set_style(theme.you());
            }
        }
        if colour {
            // The colour ramp itself, from strong negative to strong positive.
            let x0 = area.x + head_w as u16;
            for (i, c) in scale_for(theme.basic).iter().enumerate() {
                if let Some(cell) = buf.cell_mut((x0 + i as u16, y)) {
                    cell.set_char('█').set_fg(theme.color_of(*c));
                }
            }
        }
    }
}

/// A blank grid over `e`, coarse enough to stay small whatever the plan's size.
fn blank_over(e: Extent) -> Grid {
    let span = (e.right - e.left).max(e.top - e.bottom);
    let cell = if span.is_finite() && span > 0.0 {
        (span / 100.0).max(0.05)
    } else {
        1.0
    };
    Grid::blank(
        e.left + 0.5 * cell,
        e.right - 0.5 * cell,
        e.bottom + 0.5 * cell,
        e.top - 0.5 * cell,
        cell,
    )
}

/// Renders the widget into a `width` × `height` buffer and returns its characters, one line per
/// row (trailing spaces trimmed).
pub fn render_to_string(widget: MapWidget<'_>, width: u16, height: u16) -> String {
    let area = Rect::new(0, 0, width, height);
    let mut buf = Buffer::empty(area);
    widget.render(area, &mut buf);
    let mut out = String::new();
    for r in 0..height {
        let mut line = String::new();
        for c in 0..width {
            line.push_str(buf[(c, r)].symbol());
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests;
mod turn;
