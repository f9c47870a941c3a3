//! The PNG map image: the grid in a diverging colour scale (north up), target crosses, metre
//! ticks along both axes, a north arrow, a colour bar and a scale bar as long as it says.
//!
//! Text is drawn with a 3×5 pixel font of the few characters the labels need; the image is
//! encoded by [`super::export::encode_png`].
//!
//! North: a [`crate::survey::plan::Plan`] has no azimuth, so the survey frame's +y (the strips'
//! direction) is up and the arrow says "GRID N": the frame's own north, not a compass bearing.

use super::export::{Rgb, encode_png, num};
use crate::survey::grid::Grid;
use crate::survey::legend::{robust_clip_nt, scale_bar_m, tick_label, tick_step_m, ticks_in};
use crate::survey::targets::Target;

const BLACK: [u8; 3] = [0, 0, 0];
/// Pixels per font pixel of every label.
const TEXT_SCALE: usize = 2;
/// Width of one character cell of a label, px (3 font pixels and a gap).
const CHAR_W: usize = 4 * TEXT_SCALE;
/// Height of a label, px.
const TEXT_H: usize = 5 * TEXT_SCALE;
/// Left of the map, px: room for the y tick labels ("-12.5").
const MAP_LEFT: usize = 6 * CHAR_W + 10;
/// Top of the map, px: room for the y axis's unit.
const MAP_TOP: usize = TEXT_H + 8;
/// Length of a tick mark outside the map, px.
const TICK_LEN: usize = 5;

/// Diverging colour for `u` in [−1, 1]: blue – white – red.
pub fn diverging(u: f64) -> [u8; 3] {
    let u = if u.is_finite() {
        u.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    // Ends: (33, 102, 172) and (178, 24, 43), as in ColorBrewer RdBu.
    let (end, t) = if u < 0.0 {
        ([33.0, 102.0, 172.0], -u)
    } else {
        ([178.0, 24.0, 43.0], u)
    };
    let w = [247.0, 247.0, 247.0];
    let mix = |k: usize| (w[k] + (end[k] - w[k]) * t).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// Width of `text` as drawn on the map, px.
fn text_width(text: &str) -> usize {
    super::font::text_width(text, TEXT_SCALE)
}

/// Draws a label of the map in the charts' font ("m" and "nT" kept in lower case).
fn draw_text(img: &mut Rgb, x: usize, y: usize, text: &str, c: [u8; 3]) {
    super::font::draw_text(img, x, y, text, TEXT_SCALE, c);
}

/// Options of the PNG image.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PngOptions {
    /// Colour range ±clip, nT (`None`: robust, see [`robust_clip_nt`]).
    pub clip_nt: Option<f64>,
    /// Pixels per grid cell (`None`: enough for about 600 px across).
    pub pixels_per_cell: Option<usize>,
}

/// Where the map is drawn: the pixel of a survey position.
#[derive(Clone, Copy, Debug)]
struct Frame {
    grid_x0_m: f64,
    grid_y0_m: f64,
    cell_m: f64,
    ppc: usize,
    /// Map height, px.
    mh: usize,
}

impl Frame {
    /// Pixels per metre.
    fn px_per_m(&self) -> f64 {
        self.ppc as f64 / self.cell_m
    }
    /// Pixel column of easting `x_m` (cells are centred on their nodes).
    fn col_of(&self, x_m: f64) -> f64 {
        MAP_LEFT as f64 + ((x_m - self.grid_x0_m) / self.cell_m + 0.5) * self.ppc as f64
    }
    /// Pixel row of northing `y_m` (north up).
    fn row_of(&self, y_m: f64) -> f64 {
        (MAP_TOP + self.mh) as f64 - ((y_m - self.grid_y0_m) / self.cell_m + 0.5) * self.ppc as f64
    }
}

/// Ticks and labels along the bottom (x) and the left (y) edge; "m" at each axis's end.
fn draw_axes(img: &mut Rgb, f: &Frame, mw: usize, nx: usize, ny: usize) -> f64 {
    let widest = text_width("-00.0") as f64;
    let step = tick_step_m(f.px_per_m(), widest + 2.0 * CHAR_W as f64);
    let half = 0.5 * f.cell_m;
    let (x_lo, x_hi) = (
        f.grid_x0_m - half,
        f.grid_x0_m + (nx as f64 - 0.5) * f.cell_m,
    );
    let (y_lo, y_hi) = (
        f.grid_y0_m - half,
        f.grid_y0_m + (ny as f64 - 0.5) * f.cell_m,
    );
    let bottom = MAP_TOP + f.mh;
    for x in ticks_in(x_lo, x_hi, step) {
        let px = (f.col_of(x).round() as usize).min(MAP_LEFT + mw - 1);
        img.rect(px, bottom, 1, TICK_LEN, BLACK);
        let label = tick_label(x, step);
        let lx = px.saturating_sub(text_width(&label) / 2);
        draw_text(img, lx, bottom + TICK_LEN + 2, &label, BLACK);
    }
    draw_text(img, MAP_LEFT + mw + 6, bottom + TICK_LEN + 2, "m", BLACK);
    for y in ticks_in(y_lo, y_hi, step) {
        let py = (f.row_of(y).round() as usize).clamp(MAP_TOP, bottom - 1);
        img.rect(MAP_LEFT - TICK_LEN, py, TICK_LEN, 1, BLACK);
        let label = tick_label(y, step);
        let lx = (MAP_LEFT - TICK_LEN - 3).saturating_sub(text_width(&label));
        draw_text(img, lx, py.saturating_sub(TEXT_H / 2), &label, BLACK);
    }
    draw_text(
        img,
        MAP_LEFT - TICK_LEN - 3 - text_width("m"),
        2,
        "m",
        BLACK,
    );
    step
}

/// The north arrow with its "N" and "GRID N" (the frame's +y; see the module note), its tip at
/// (`cx`, `top`), `len` px long.
fn draw_north_arrow(img: &mut Rgb, cx: usize, top: usize, len: usize) {
    draw_text(img, cx - text_width("N") / 2, top, "N", BLACK);
    let tip = top + TEXT_H + 3;
    for d in 0..7 {
        img.rect(cx - d, tip + d, 2 * d + 1, 1, BLACK);
    }
    img.rect(cx - 1, tip, 3, len, BLACK);
    let label = "GRID N";
    draw_text(
        img,
        cx.saturating_sub(text_width(label) / 2),
        tip + len + 4,
        label,
        BLACK,
    );
}

/// The world file's six numbers for the PNG `map_png` draws with these options: x size of a
/// pixel, two rotations (0: north up), y size (negative), and the centre of the upper-left
/// pixel, in the grid's frame.
pub fn png_world_file(grid: &Grid, o: &PngOptions) -> [f64; 6] {
    let longest = grid.nx.max(grid.ny).max(1);
    let ppc = o
        .pixels_per_cell
        .unwrap_or_else(|| (600 / longest).clamp(1, 16));
    let px = grid.cell_m / ppc as f64;
    let half = 0.5 * grid.cell_m;
    // Pixel column MAP_LEFT starts at the left cell edge; row MAP_TOP at the top cell edge.
    let left = grid.x0_m - half - MAP_LEFT as f64 * px;
    let top = grid.y0_m - half + grid.ny as f64 * grid.cell_m + MAP_TOP as f64 * px;
    [px, 0.0, 0.0, -px, left + 0.5 * px, top - 0.5 * px]
}

/// The image and its tEXt entries (keyword, value).
pub fn map_image(
    grid: &Grid,
    targets: &[Target],
    o: &PngOptions,
) -> (Rgb, Vec<(&'static str, String)>) {
    let longest = grid.nx.max(grid.ny).max(1);
    let ppc = o
        .pixels_per_cell
        .unwrap_or_else(|| (600 / longest).clamp(1, 16));
    let clip = o.clip_nt.unwrap_or_else(|| robust_clip_nt(grid)).max(1e-9);
    let (mw, mh) = (grid.nx * ppc, grid.ny * ppc);
    let f = Frame {
        grid_x0_m: grid.x0_m,
        grid_y0_m: grid.y0_m,
        cell_m: grid.cell_m,
        ppc,
        mh,
    };
    let margin = 10;
    let bar_w = 20;
    let text_w = 4 * 4 * 9;
    let bh = mh.max(120);
    let below = TICK_LEN + 2 + TEXT_H + 12;
    let arrow_len = 24;
    let arrow_h = TEXT_H + 3 + arrow_len + 4 + TEXT_H;
    let width = MAP_LEFT + mw + margin + text_width("m") + margin + bar_w + 6 + text_w;
    let height = MAP_TOP + bh + (below + 30).max(arrow_h + 16);
    let mut img = Rgb::new(width, height, [255, 255, 255]);
    let blank = [200, 200, 200];
    for j in 0..grid.ny {
        let py = MAP_TOP + (grid.ny - 1 - j) * ppc;
        for i in 0..grid.nx {
            let v = grid.get(i, j);
            let c = if v.is_finite() {
                diverging(v / clip)
            } else {
                blank
            };
            img.rect(MAP_LEFT + i * ppc, py, ppc, ppc, c);
        }
    }
    for t in targets {
        let (px, py) = (f.col_of(t.x_m), f.row_of(t.y_m));
        if !(px >= 0.0 && py >= 0.0) {
            continue;
        }
        let (px, py) = (px as usize, py as usize);
        for d in 0..7usize {
            img.set(px + d, py, BLACK);
            img.set(px.saturating_sub(d), py, BLACK);
            img.set(px, py + d, BLACK);
            img.set(px, py.saturating_sub(d), BLACK);
        }
    }
    let step = draw_axes(&mut img, &f, mw, grid.nx, grid.ny);
    // Colour bar: +clip at the top, −clip at the bottom.
    let bx = MAP_LEFT + mw + margin + text_width("m") + margin;
    for y in 0..bh {
        let u = 1.0 - 2.0 * y as f64 / (bh - 1).max(1) as f64;
        img.rect(bx, MAP_TOP + y, bar_w, 1, diverging(u));
    }
    let lab = |v: f64| format!("{}{} nT", if v > 0.0 { "+" } else { "" }, num_short(v));
    let lx = bx + bar_w + 4;
    draw_text(&mut img, lx, MAP_TOP, &lab(clip), BLACK);
    draw_text(&mut img, lx, MAP_TOP + bh / 2 - 5, "0 nT", BLACK);
    draw_text(&mut img, lx, MAP_TOP + bh - 10, &lab(-clip), BLACK);
    draw_north_arrow(&mut img, bx + bar_w / 2 + 20, MAP_TOP + bh + 8, arrow_len);
    // Scale bar: exactly `sb` metres of the map long.
    let width_m = grid.nx as f64 * grid.cell_m;
    let sb = scale_bar_m(width_m);
    let sb_px = (sb * f.px_per_m()).round() as usize;
    let sy = MAP_TOP + bh + below + 8;
    img.rect(MAP_LEFT, sy, sb_px.max(1), 4, BLACK);
    img.rect(MAP_LEFT, sy - 4, 2, 12, BLACK);
    img.rect(MAP_LEFT + sb_px.saturating_sub(2), sy - 4, 2, 12, BLACK);
    let sb_label = format!("{} m", num_short(sb));
    draw_text(&mut img, MAP_LEFT + sb_px + 8, sy - 3, &sb_label, BLACK);
    let meta = vec![
        ("Software", format!("fluxmap {}", crate::VERSION)),
        ("Colour range nT", format!("-{} +{}", num(clip), num(clip))),
        ("Scale bar m", num(sb)),
        ("Tick step m", num(step)),
        ("Cell m", num(grid.cell_m)),
        (
            "North",
            "grid north: the survey frame's +y (the plan has no azimuth)".into(),
        ),
    ];
    (img, meta)
}

/// Renders the grid as a map image (north up), with target crosses, metre ticks, a north
/// arrow, a colour bar on the right and a scale bar below.
pub fn map_png(grid: &Grid, targets: &[Target], o: &PngOptions) -> Vec<u8> {
    let (img, meta) = map_image(grid, targets, o);
    encode_png(&img, &meta)
}

fn num_short(v: f64) -> String {
    if v.abs() >= 10.0 {
        format!("{v:.0}")
    } else {
        num(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The world file puts each position at the pixel the map draws it at.
    #[test]
    fn the_world_file_agrees_with_the_drawing() {
        let g = Grid::blank(500_000.0, 500_012.0, 4_000_000.0, 4_000_007.0, 0.25);
        let o = PngOptions::default();
        let w = png_world_file(&g, &o);
        let ppc = (600 / g.nx.max(g.ny)).clamp(1, 16);
        let f = Frame {
            grid_x0_m: g.x0_m,
            grid_y0_m: g.y0_m,
            cell_m: g.cell_m,
            ppc,
            mh: g.ny * ppc,
        };
        for (x, y) in [(500_003.3, 4_000_001.7), (500_011.9, 4_000_006.9)] {
            let (u, v) = (f.col_of(x), f.row_of(y));
            assert!((w[4] + (u - 0.5) * w[0] - x).abs() < 1e-6);
            assert!((w[5] + (v - 0.5) * w[3] - y).abs() < 1e-6);
        }
    }

    /// 10 × 5 m at 0.5 m (20 × 10 cells), 10 px a cell: 20 px a metre.
    fn known() -> (Grid, Rgb, Vec<(&'static str, String)>) {
        let mut g = Grid::blank(0.0, 9.5, 0.0, 4.5, 0.5);
        for (k, v) in g.values.iter_mut().enumerate() {
            *v = (k % 7) as f64 - 3.0;
        }
        let o = PngOptions {
            clip_nt: Some(3.0),
            pixels_per_cell: Some(10),
        };
        let (img, meta) = map_image(&g, &[], &o);
        (g, img, meta)
    }

    fn dark(img: &Rgb, x: usize, y: usize) -> bool {
        img.pixels[y * img.width + x] == BLACK
    }

    fn meta_of<'a>(meta: &'a [(&str, String)], key: &str) -> &'a str {
        &meta.iter().find(|(k, _)| *k == key).unwrap().1
    }

    #[test]
    fn tick_steps_are_round_and_leave_room() {
        assert_eq!(tick_step_m(20.0, 58.0), 5.0);
        assert_eq!(tick_step_m(20.0, 30.0), 2.0);
        assert_eq!(tick_step_m(100.0, 30.0), 0.5);
        assert_eq!(tick_step_m(1.0, 50.0), 50.0);
        assert_eq!(tick_label(2.5, 0.5), "2.5");
        assert_eq!(tick_label(-0.0, 1.0), "0");
    }

    /// Ticks on the x axis at the pixel columns of whole steps: x = 0 is the first cell's
    /// centre, MAP_LEFT + 5 px; every step is 20 px a metre further.
    #[test]
    fn x_and_y_ticks_are_at_their_metres() {
        let (_, img, meta) = known();
        let step: f64 = meta_of(&meta, "Tick step m").parse().unwrap();
        assert!([1.0, 2.0, 5.0].contains(&step), "{step}");
        let bottom = MAP_TOP + 100;
        let tick_row = bottom + TICK_LEN - 1;
        let tick_cols: Vec<usize> = (0..img.width)
            .filter(|x| dark(&img, *x, tick_row))
            .collect();
        let want: Vec<usize> = (0..)
            .map(|k| MAP_LEFT + 5 + (k as f64 * step * 20.0) as usize)
            .take_while(|x| *x < MAP_LEFT + 200)
            .collect();
        assert_eq!(tick_cols, want, "step {step} m");
        // The y ticks: y = 0 is the lowest cell's centre, 5 px above the map's bottom.
        let tick_col = MAP_LEFT - TICK_LEN;
        let rows: Vec<usize> = (MAP_TOP..bottom)
            .filter(|y| dark(&img, tick_col, *y))
            .collect();
        let want: Vec<usize> = (0..)
            .map(|k| bottom - 5 - (k as f64 * step * 20.0) as usize)
            .take_while(|y| *y >= MAP_TOP)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        assert_eq!(rows, want);
    }

    /// The scale bar is as many pixels as its label says metres.
    #[test]
    fn the_scale_bar_is_as_long_as_its_label() {
        let (g, img, meta) = known();
        let sb: f64 = meta_of(&meta, "Scale bar m").parse().unwrap();
        assert_eq!(sb, scale_bar_m(g.nx as f64 * g.cell_m));
        let sy = (0..img.height)
            .rev()
            .find(|y| dark(&img, MAP_LEFT + 3, *y) && dark(&img, MAP_LEFT + 4, *y))
            .unwrap();
        let run = (MAP_LEFT..img.width)
            .take_while(|x| dark(&img, *x, sy))
            .count();
        let want = sb * 20.0;
        assert!(
            (run as f64 - want).abs() <= 1.0,
            "bar {run} px, {sb} m = {want} px"
        );
    }

    /// A north arrow (shaft and head) below the colour bar, said to be grid north.
    #[test]
    fn the_north_arrow_is_drawn_and_named() {
        let (_, img, meta) = known();
        assert!(meta_of(&meta, "North").starts_with("grid north"));
        let bx = MAP_LEFT + 200 + 10 + text_width("m") + 10;
        let cx = bx + 10 + 20;
        let top = MAP_TOP + 120 + 8;
        let tip = top + TEXT_H + 3;
        let shaft = (tip..tip + 24).filter(|y| dark(&img, cx, *y)).count();
        assert_eq!(shaft, 24);
        // The head widens downwards: 13 px across its last row.
        let head = (cx - 6..=cx + 6)
            .filter(|x| dark(&img, *x, tip + 6))
            .count();
        assert_eq!(head, 13);
        // The "N" above it.
        assert!((top..top + TEXT_H).any(|y| dark(&img, cx, y)));
    }
}
