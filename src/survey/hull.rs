//! The surveyed area's convex hull: a target must lie on ground that was walked.

/// A convex polygon, counter-clockwise, without the closing point repeated.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Hull {
    pub points: Vec<(f64, f64)>,
}

fn cross(o: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
}

impl Hull {
    /// The convex hull of the finite points (Andrew's monotone chain).
    pub fn of(xs: &[f64], ys: &[f64]) -> Hull {
        let mut p: Vec<(f64, f64)> = xs
            .iter()
            .zip(ys)
            .map(|(&x, &y)| (x, y))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        p.dedup();
        if p.len() < 3 {
            return Hull { points: p };
        }
        let mut h: Vec<(f64, f64)> = Vec::with_capacity(2 * p.len());
        for pass in 0..2 {
            let start = h.len();
            let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
                Box::new(p.iter())
            } else {
                Box::new(p.iter().rev())
            };
            for &q in iter {
                while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                    h.pop();
                }
                h.push(q);
            }
            h.pop();
        }
        Hull { points: h }
    }

    /// True when the hull encloses an area (three or more corners).
    pub fn contains_anything(&self) -> bool {
        self.points.len() >= 3
    }

    /// True when (x, y) is inside the hull or within `tolerance_m` of its edge.
    pub fn contains(&self, x: f64, y: f64, tolerance_m: f64) -> bool {
        let n = self.points.len();
        if n < 3 {
            return false;
        }
        (0..n).all(|i| {
            let a = self.points[i];
            let b = self.points[(i + 1) % n];
            let len = (b.0 - a.0).hypot(b.1 - a.1);
            len == 0.0 || cross(a, b, (x, y)) / len >= -tolerance_m
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_hull_keeps_its_inside() {
        let xs = [0.0, 1.0, 1.0, 0.0, 0.5, 0.2];
        let ys = [0.0, 0.0, 1.0, 1.0, 0.5, 0.9];
        let h = Hull::of(&xs, &ys);
        assert_eq!(h.points.len(), 4);
        assert!(h.contains(0.5, 0.5, 0.0));
        assert!(h.contains(1.0, 0.5, 0.0));
        assert!(!h.contains(1.2, 0.5, 0.0));
        assert!(h.contains(1.2, 0.5, 0.25));
    }
}
