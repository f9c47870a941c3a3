//! A bounded point set for the triangulation: one representative per sub-cell, the other points
//! that fall in it folded into its statistics. A survey walked once has about one along-track
//! bin per sub-cell and is left nearly as it is; an area walked twice (or a long stop) no
//! longer doubles the points: their number follows the map's area, not the walk's length.

use super::pipeline::SurveyPoint;
use std::collections::HashMap;

/// One sub-cell: the mean of the points in it, with their count and value spread.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubCell {
    /// The representative: the mean position and value, the first point's strip and time.
    pub point: SurveyPoint,
    pub count: usize,
    /// Sum of squared deviations of the values from their mean, nT² (Welford).
    pub m2_nt2: f64,
}

impl SubCell {
    fn new(p: SurveyPoint) -> Self {
        SubCell {
            point: p,
            count: 1,
            m2_nt2: 0.0,
        }
    }

    fn fold(&mut self, p: &SurveyPoint) {
        self.count += 1;
        let n = self.count as f64;
        let r = &mut self.point;
        r.x_m += (p.x_m - r.x_m) / n;
        r.y_m += (p.y_m - r.y_m) / n;
        let d = p.value_nt - r.value_nt;
        r.value_nt += d / n;
        self.m2_nt2 += d * (p.value_nt - r.value_nt);
    }

    /// Standard deviation of the folded values, nT (0 for one point).
    pub fn sigma_nt(&self) -> f64 {
        if self.count < 2 {
            0.0
        } else {
            (self.m2_nt2 / (self.count - 1) as f64).sqrt()
        }
    }
}

/// The sub-cells of a set of points, in the order their first point came.
#[derive(Clone, Debug, Default)]
pub struct SubCells {
    size_m: f64,
    index: HashMap<(i64, i64), usize>,
    cells: Vec<SubCell>,
}

impl SubCells {
    /// Sub-cells `size_m` on a side (a non-positive or non-finite size keeps every point).
    pub fn new(size_m: f64) -> Self {
        SubCells {
            size_m,
            ..SubCells::default()
        }
    }

    /// Adds a point (non-finite ones are left out).
    pub fn add(&mut self, p: SurveyPoint) {
        if !(p.x_m.is_finite() && p.y_m.is_finite() && p.value_nt.is_finite()) {
            return;
        }
        if !(self.size_m.is_finite() && self.size_m > 0.0) {
            self.cells.push(SubCell::new(p));
            return;
        }
        let key = (
            (p.x_m / self.size_m).floor() as i64,
            (p.y_m / self.size_m).floor() as i64,
        );
        match self.index.get(&key) {
            Some(&k) => self.cells[k].fold(&p),
            None => {
                self.index.insert(key, self.cells.len());
                self.cells.push(SubCell::new(p));
            }
        }
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    pub fn cells(&self) -> &[SubCell] {
        &self.cells
    }

    /// The representatives.
    pub fn points(&self) -> Vec<SurveyPoint> {
        self.cells.iter().map(|c| c.point).collect()
    }
}

/// The side of the sub-cells for a grid of `cell_m` and along-track bins of `bin_m`: half a
/// cell, and no coarser than a bin, so a single walk keeps about one point per bin.
pub fn sub_cell_m(cell_m: f64, bin_m: f64) -> f64 {
    (0.5 * cell_m).min(bin_m)
}

/// The representatives of `points` in sub-cells of `size_m`.
pub fn thin_points(points: &[SurveyPoint], size_m: f64) -> Vec<SurveyPoint> {
    let mut s = SubCells::new(size_m);
    for p in points {
        s.add(*p);
    }
    s.points()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f64, y: f64, v: f64) -> SurveyPoint {
        SurveyPoint {
            x_m: x,
            y_m: y,
            value_nt: v,
            strip: 0,
            t: 0.0,
        }
    }

    #[test]
    fn a_second_walk_over_the_same_ground_adds_no_points() {
        let walk: Vec<SurveyPoint> = (0..100)
            .map(|k| pt(0.0, 0.1 * k as f64 + 0.05, 1.0))
            .collect();
        let mut s = SubCells::new(0.1);
        walk.iter().for_each(|p| s.add(*p));
        let once = s.len();
        walk.iter()
            .for_each(|p| s.add(pt(p.x_m + 0.01, p.y_m, 3.0)));
        assert_eq!(s.len(), once);
        let c = s.cells()[0];
        assert_eq!(c.count, 2);
        assert!((c.point.value_nt - 2.0).abs() < 1e-12);
        assert!((c.point.x_m - 0.005).abs() < 1e-12);
        assert!((c.sigma_nt() - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn non_finite_points_are_left_out_and_no_size_keeps_all() {
        let mut s = SubCells::new(0.0);
        s.add(pt(0.0, 0.0, 1.0));
        s.add(pt(0.0, 0.0, 1.0));
        s.add(pt(f64::NAN, 0.0, 1.0));
        assert_eq!(s.len(), 2);
    }
}
