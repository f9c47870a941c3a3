//! Gridding scattered points to a regular grid: linear interpolation on a Delaunay
//! triangulation, inside a gap mask.
//!
//! Instead of one point-location query per cell, every triangle is rasterised: the cells whose
//! centres fall inside it get the barycentric blend of its three values. Triangles with an edge
//! longer than `max_edge_m` span a gap in the survey and are left blank — that is the mask: no
//! value is made up far from the samples.

use crate::echo::Num;
use serde::{Deserialize, Serialize};
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

/// A regular grid. Cell (i, j) has its centre at (x0 + i·cell, y0 + j·cell); rows run south to
/// north (`values[j * nx + i]`). Blank cells are NaN.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub x0_m: f64,
    pub y0_m: f64,
    pub cell_m: f64,
    pub nx: usize,
    pub ny: usize,
    pub values: Vec<f64>,
}

impl Grid {
    /// A blank grid covering [xmin, xmax] × [ymin, ymax].
    pub fn blank(xmin: f64, xmax: f64, ymin: f64, ymax: f64, cell_m: f64) -> Grid {
        let nx = (((xmax - xmin) / cell_m).floor() as usize)
            .saturating_add(1)
            .max(1);
        let ny = (((ymax - ymin) / cell_m).floor() as usize)
            .saturating_add(1)
            .max(1);
        Grid {
            x0_m: xmin,
            y0_m: ymin,
            cell_m,
            nx,
            ny,
            values: vec![f64::NAN; nx * ny],
        }
    }

    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i < self.nx && j < self.ny {
            self.values[j * self.nx + i]
        } else {
            f64::NAN
        }
    }

    pub fn x_of(&self, i: usize) -> f64 {
        self.x0_m + i as f64 * self.cell_m
    }

    pub fn y_of(&self, j: usize) -> f64 {
        self.y0_m + j as f64 * self.cell_m
    }

    /// Value at (x, y) by bilinear interpolation of the cells around it (NaN if any is blank).
    pub fn sample(&self, x: f64, y: f64) -> f64 {
        let fx = (x - self.x0_m) / self.cell_m;
        let fy = (y - self.y0_m) / self.cell_m;
        if !(fx >= 0.0 && fy >= 0.0) {
            return f64::NAN;
        }
        let (i, j) = (fx.floor() as usize, fy.floor() as usize);
        let (u, v) = (fx - i as f64, fy - j as f64);
        if i + 1 >= self.nx || j + 1 >= self.ny {
            if i < self.nx && j < self.ny && u < 1e-9 && v < 1e-9 {
                return self.get(i, j);
            }
            return f64::NAN;
        }
        let a = self.get(i, j);
        let b = self.get(i + 1, j);
        let c = self.get(i, j + 1);
        let d = self.get(i + 1, j + 1);
        (1.0 - v) * ((1.0 - u) * a + u * b) + v * ((1.0 - u) * c + u * d)
    }

    /// Number of cells with a value.
    pub fn filled(&self) -> usize {
        self.values.iter().filter(|v| v.is_finite()).count()
    }

    /// Blanks the cells whose centre lies within `half_width_m` of the segment from `a` to `b`
    /// and beyond half a cell from either end (a hole along a line: its ends are samples);
    /// the cells blanked that had a value.
    pub fn blank_along(&mut self, a: [f64; 2], b: [f64; 2], half_width_m: f64) -> usize {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        if len.is_nan() || len <= self.cell_m {
            return 0;
        }
        let (ux, uy) = (dx / len, dy / len);
        let reach = half_width_m + len;
        let cell = |v: f64, v0: f64| ((v - v0) / self.cell_m).floor();
        let (lo_x, hi_x) = (a[0].min(b[0]) - reach, a[0].max(b[0]) + reach);
        let (lo_y, hi_y) = (a[1].min(b[1]) - reach, a[1].max(b[1]) + reach);
        let i0 = cell(lo_x, self.x0_m).max(0.0) as usize;
        let j0 = cell(lo_y, self.y0_m).max(0.0) as usize;
        let i1 = (cell(hi_x, self.x0_m) + 1.0).clamp(0.0, self.nx as f64) as usize;
        let j1 = (cell(hi_y, self.y0_m) + 1.0).clamp(0.0, self.ny as f64) as usize;
        let mut blanked = 0;
        for j in j0..j1 {
            for i in i0..i1 {
                let (px, py) = (self.x_of(i) - a[0], self.y_of(j) - a[1]);
                let along = px * ux + py * uy;
                let across = (px * uy - py * ux).abs();
                let inside = along > 0.5 * self.cell_m && along < len - 0.5 * self.cell_m;
                let v = &mut self.values[j * self.nx + i];
                if inside && across <= half_width_m && v.is_finite() {
                    *v = f64::NAN;
                    blanked += 1;
                }
            }
        }
        blanked
    }

    /// Smallest and largest value (None when blank).
    pub fn range(&self) -> Option<(f64, f64)> {
        let mut it = self.values.iter().copied().filter(|v| v.is_finite());
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))))
    }
}

/// How to grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridOptions {
    pub cell_m: f64,
    /// Triangles with a longer edge are gaps; `None`: 3 × the median edge length.
    pub max_edge_m: Option<f64>,
}

impl Default for GridOptions {
    fn default() -> Self {
        GridOptions {
            cell_m: 0.25,
            max_edge_m: None,
        }
    }
}

/// Why points could not be gridded.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error("no points with finite x, y and value to grid")]
    NoPoints,
    #[error("grid cell must be a positive number of metres, got {}", Num(*.0))]
    BadCell(f64),
    #[error("a {nx} × {ny} grid is too large (cell {} m); choose a larger cell", Num(*cell_m))]
    TooLarge { nx: usize, ny: usize, cell_m: f64 },
    #[error("triangulation failed: {0}")]
    Triangulation(String),
}

/// How far, in cells, a grid reaches past its outermost points to take in a cell centre there
/// (see [`grid_points`]).
pub const EDGE_CELLS: f64 = 0.1;

/// Most cells a grid may have (a 10 km² area at 0.125 m would be 640 M cells).
pub const MAX_CELLS: usize = 50_000_000;

/// Where a grid of points lies: its first cell centre and its cells along each axis (as
/// floats: a wild extent's count must not wrap before it is refused).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extent {
    pub x0: f64,
    pub y0: f64,
    pub nx: f64,
    pub ny: f64,
}

/// The grid's one rule for its extent over points spanning `[xmin, xmax] × [ymin, ymax]` at
/// `cell_m`, used by [`grid_points`] and by [`coverage`] (so a small map's warning counts the
/// cells of the grid made: it counted by a rule of its own, and said "4 × 4" of a 5 × 5 grid).
///
/// The origin snaps to a multiple of the cell so grids of one site line up: the first cell
/// centre at or below a tenth of a cell ([`EDGE_CELLS`]) under the lowest point, the last at or
/// past a tenth of a cell short of the highest. Without that tenth, a walk's edge a millimetre
/// either side of a cell centre (a strip's last bin) gave two maps of one walk grids a row apart.
pub fn extent(xmin: f64, xmax: f64, ymin: f64, ymax: f64, cell_m: f64) -> Extent {
    let snap = EDGE_CELLS;
    let x0 = ((xmin / cell_m) - snap).ceil() * cell_m;
    let y0 = ((ymin / cell_m) - snap).ceil() * cell_m;
    let nx = ((xmax - x0) / cell_m + snap).floor().max(0.0) + 1.0;
    let ny = ((ymax - y0) / cell_m + snap).floor().max(0.0) + 1.0;
    Extent { x0, y0, nx, ny }
}

#[derive(Clone, Copy, Debug)]
struct Vertex {
    pos: Point2<f64>,
    value: f64,
}

impl HasPosition for Vertex {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.pos
    }
}

/// Grids points `(x, y, value)`. Points with a non-finite coordinate or value are skipped.
pub fn grid_points(
    xs: &[f64],
    ys: &[f64],
    values: &[f64],
    options: &GridOptions,
) -> Result<Grid, GridError> {
    if !(options.cell_m.is_finite() && options.cell_m > 0.0) {
        return Err(GridError::BadCell(options.cell_m));
    }
    let verts: Vec<Vertex> = xs
        .iter()
        .zip(ys)
        .zip(values)
        .filter(|((x, y), v)| x.is_finite() && y.is_finite() && v.is_finite())
        .map(|((x, y), v)| Vertex {
            pos: Point2::new(*x, *y),
            value: *v,
        })
        .collect();
    if verts.is_empty() {
        return Err(GridError::NoPoints);
    }
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for v in &verts {
        xmin = xmin.min(v.pos.x);
        xmax = xmax.max(v.pos.x);
        ymin = ymin.min(v.pos.y);
        ymax = ymax.max(v.pos.y);
    }
    let cell = options.cell_m;
    let Extent { x0, y0, nx, ny } = extent(xmin, xmax, ymin, ymax, cell);
    if nx * ny > MAX_CELLS as f64 {
        return Err(GridError::TooLarge {
            nx: nx as usize,
            ny: ny as usize,
            cell_m: cell,
        });
    }
    let mut grid = Grid::blank(x0, x0 + (nx - 1.0) * cell, y0, y0 + (ny - 1.0) * cell, cell);
    // `blank` floors the span: the counts above are meant, not a float's rounding of them.
    (grid.nx, grid.ny) = (nx as usize, ny as usize);
    grid.values = vec![f64::NAN; grid.nx * grid.ny];
    let tri: DelaunayTriangulation<Vertex> = DelaunayTriangulation::bulk_load(verts.clone())
        .map_err(|e| GridError::Triangulation(format!("{e:?}")))?;
    let max_edge = options
        .max_edge_m
        .unwrap_or_else(|| 3.0 * median_edge(&tri));
    let mut painted = 0usize;
    for face in tri.inner_faces() {
        let [a, b, c] = face.vertices();
        let (a, b, c) = (*a.data(), *b.data(), *c.data());
        if longest_edge2(&a, &b, &c) > max_edge * max_edge {
            continue;
        }
        painted += rasterise(&mut grid, &a, &b, &c);
    }
    if painted == 0 {
        // All points on one line (a single strip): paint each point's own cell so there is a
        // map of what is there.
        splat(&mut grid, &verts);
    }
    Ok(grid)
}

/// What a walk's extent lets a grid of a given cell show ([`coverage`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Coverage {
    /// Enough for a map.
    Mappable,
    /// A map, but a small one: said beside it.
    Small(String),
    /// Less than the grid can show: no map is made.
    TooSmall(String),
}

/// Fewer cells than this along the walk's longer side: no map (at most 2 × 2 cells of what
/// is, in effect, one place).
pub const MAP_MIN_CELLS: f64 = 2.0;
/// Fewer cells than this across (the shorter side), or than [`MAP_SMALL_LONG_CELLS`] along:
/// a map, said to be small.
pub const MAP_SMALL_CELLS: f64 = 4.0;
/// See [`MAP_SMALL_CELLS`].
pub const MAP_SMALL_LONG_CELLS: f64 = 10.0;

/// Whether the points `(xs, ys)` cover enough ground for a map of `cell_m` cells: a walker who
/// stood still (or walked less than a strip) gives a grid of one or two cells that looks like
/// a map. The extent is that of the finite points; `TooSmall` when its longer side is under
/// [`MAP_MIN_CELLS`] cells, `Small` when its shorter side is under [`MAP_SMALL_CELLS`] or its
/// longer under [`MAP_SMALL_LONG_CELLS`]. The cells said are those [`grid_points`] makes of
/// the same points ([`extent`]): pass the points the grid is made from.
pub fn coverage(xs: &[f64], ys: &[f64], cell_m: f64) -> Coverage {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (&x, &y) in xs.iter().zip(ys) {
        if x.is_finite() && y.is_finite() {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
    }
    if !(x1 >= x0 && y1 >= y0 && cell_m > 0.0) {
        return Coverage::Mappable;
    }
    let (w, h) = (x1 - x0, y1 - y0);
    let covers = format!("the walk covers only {:.1} m × {:.1} m", Num(w), Num(h));
    if w.max(h) < MAP_MIN_CELLS * cell_m {
        Coverage::TooSmall(format!(
            "{covers}: no map can be made from it (cells of {} m need at least {:.2} m of walk)",
            Num(cell_m),
            Num(MAP_MIN_CELLS * cell_m)
        ))
    } else if w.min(h) < MAP_SMALL_CELLS * cell_m || w.max(h) < MAP_SMALL_LONG_CELLS * cell_m {
        let Extent { nx, ny, .. } = extent(x0, x1, y0, y1, cell_m);
        Coverage::Small(format!(
            "{covers} ({nx} × {ny} cells of {} m): a small map, too small to show an anomaly's shape",
            Num(cell_m)
        ))
    } else {
        Coverage::Mappable
    }
}

fn longest_edge2(a: &Vertex, b: &Vertex, c: &Vertex) -> f64 {
    let d = |p: &Vertex, q: &Vertex| {
        let (dx, dy) = (p.pos.x - q.pos.x, p.pos.y - q.pos.y);
        dx * dx + dy * dy
    };
    d(a, b).max(d(b, c)).max(d(c, a))
}

/// Median length of the triangulation's edges (a sample of at most 100,000).
fn median_edge(tri: &DelaunayTriangulation<Vertex>) -> f64 {
    let n = tri.num_undirected_edges();
    let stride = (n / 100_000).max(1);
    let mut lens: Vec<f64> = tri
        .undirected_edges()
        .step_by(stride)
        .map(|e| {
            let [p, q] = e.vertices();
            let (p, q) = (p.position(), q.position());
            ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt()
        })
        .collect();
    let m = crate::numeric::median_in_place(&mut lens);
    if m.is_finite() && m > 0.0 {
        m
    } else {
        f64::INFINITY
    }
}

/// Fills the cells whose centres are inside triangle abc with the linear blend of its values.
fn rasterise(grid: &mut Grid, a: &Vertex, b: &Vertex, c: &Vertex) -> usize {
    let (ax, ay, bx, by, cx, cy) = (a.pos.x, a.pos.y, b.pos.x, b.pos.y, c.pos.x, c.pos.y);
    let det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy);
    if det.abs() < 1e-18 {
        return 0;
    }
    let inv = 1.0 / det;
    let cell = grid.cell_m;
    let to_i = |x: f64| (x - grid.x0_m) / cell;
    let to_j = |y: f64| (y - grid.y0_m) / cell;
    let i0 = to_i(ax.min(bx).min(cx)).ceil().max(0.0) as usize;
    let i1 = to_i(ax.max(bx).max(cx)).floor();
    let j0 = to_j(ay.min(by).min(cy)).ceil().max(0.0) as usize;
    let j1 = to_j(ay.max(by).max(cy)).floor();
    if i1 < 0.0 || j1 < 0.0 {
        return 0;
    }
    let i1 = (i1 as usize).min(grid.nx - 1);
    let j1 = (j1 as usize).min(grid.ny - 1);
    let eps = -1e-9;
    let mut n = 0;
    for j in j0..=j1 {
        let y = grid.y0_m + j as f64 * cell;
        let row = j * grid.nx;
        for i in i0..=i1 {
            let x = grid.x0_m + i as f64 * cell;
            let l1 = ((by - cy) * (x - cx) + (cx - bx) * (y - cy)) * inv;
            let l2 = ((cy - ay) * (x - cx) + (ax - cx) * (y - cy)) * inv;
            let l3 = 1.0 - l1 - l2;
            if l1 >= eps && l2 >= eps && l3 >= eps {
                grid.values[row + i] = l1 * a.value + l2 * b.value + l3 * c.value;
                n += 1;
            }
        }
    }
    n
}

fn splat(grid: &mut Grid, verts: &[Vertex]) {
    for v in verts {
        let i = ((v.pos.x - grid.x0_m) / grid.cell_m).round();
        let j = ((v.pos.y - grid.y0_m) / grid.cell_m).round();
        if i >= 0.0 && j >= 0.0 && (i as usize) < grid.nx && (j as usize) < grid.ny {
            let k = j as usize * grid.nx + i as usize;
            grid.values[k] = v.value;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The grid of the points at `cell_m`, gaps beyond `max_edge_m`; for tests that know their
    /// points are fine.
    pub(crate) fn grid_of(
        xs: &[f64],
        ys: &[f64],
        vs: &[f64],
        cell_m: f64,
        max_edge_m: Option<f64>,
    ) -> Grid {
        grid_points(xs, ys, vs, &GridOptions { cell_m, max_edge_m }).unwrap()
    }

    #[test]
    fn a_plane_is_reproduced() {
        let (mut xs, mut ys, mut vs) = (vec![], vec![], vec![]);
        for s in 0..5 {
            for k in 0..50 {
                let (x, y) = (s as f64 * 0.5, k as f64 * 0.1);
                xs.push(x);
                ys.push(y);
                vs.push(3.0 * x - 2.0 * y + 1.0);
            }
        }
        let g = grid_of(&xs, &ys, &vs, 0.1, None);
        assert!(g.filled() > g.nx * g.ny * 9 / 10);
        for j in 0..g.ny {
            for i in 0..g.nx {
                let v = g.get(i, j);
                if v.is_finite() {
                    let want = 3.0 * g.x_of(i) - 2.0 * g.y_of(j) + 1.0;
                    assert!((v - want).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn a_gap_is_masked() {
        let (mut xs, mut ys, mut vs) = (vec![], vec![], vec![]);
        for s in [0.0, 0.5, 1.0, 4.0, 4.5] {
            for k in 0..40 {
                xs.push(s);
                ys.push(k as f64 * 0.1);
                vs.push(1.0);
            }
        }
        let g = grid_of(&xs, &ys, &vs, 0.1, Some(1.0));
        assert!(g.sample(2.5, 2.0).is_nan());
        assert_eq!(g.sample(0.7, 2.0), 1.0);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        assert_eq!(
            grid_points(&[], &[], &[], &GridOptions::default()),
            Err(GridError::NoPoints)
        );
        let nan = [f64::NAN];
        assert_eq!(
            grid_points(&nan, &nan, &nan, &GridOptions::default()),
            Err(GridError::NoPoints)
        );
        let g = grid_points(
            &[0.0, 0.0],
            &[0.0, 1.0],
            &[1.0, 2.0],
            &GridOptions::default(),
        )
        .unwrap();
        assert_eq!(g.filled(), 2);
        assert!(matches!(
            grid_points(
                &[0.0],
                &[0.0],
                &[0.0],
                &GridOptions {
                    cell_m: 0.0,
                    max_edge_m: None
                }
            ),
            Err(GridError::BadCell(_))
        ));
    }
}
