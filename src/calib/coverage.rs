//! Coverage of the sphere of orientations, in equal-area cells.
//!
//! The sphere is cut into bands of latitude; each band holds a number of cells proportional to
//! its circumference, and the band edges are placed (Archimedes: area ∝ Δz) so that every cell
//! has exactly the same area, 4π/N. Both hemispheres are covered symmetrically.

use std::f64::consts::PI;

/// One band of latitude: cells `first..first + cells` lie between `z_top` and `z_bottom`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    pub z_top: f64,
    pub z_bottom: f64,
    pub cells: usize,
    pub first: usize,
}

/// Counts of samples per equal-area cell of direction.
#[derive(Clone, Debug, PartialEq)]
pub struct SphereCoverage {
    bands: Vec<Band>,
    counts: Vec<u32>,
    /// A cell counts as covered from this many samples on (one stray sample is not a visit).
    min_samples: u32,
}

impl Default for SphereCoverage {
    /// 8 bands: 82 cells of about 22°, which a steady 90 s hand spin fills to 90 %.
    fn default() -> Self {
        Self::new(8)
    }
}

impl SphereCoverage {
    /// `bands` bands of latitude from pole to pole (12 gives 184 cells of about 15°).
    pub fn new(bands: usize) -> Self {
        let nb = bands.max(2);
        let dtheta = PI / nb as f64;
        let cells_per_band: Vec<usize> = (0..nb)
            .map(|k| {
                let theta_mid = (k as f64 + 0.5) * dtheta;
                ((2.0 * PI * theta_mid.sin() / dtheta).round() as usize).max(1)
            })
            .collect();
        let total: usize = cells_per_band.iter().sum();
        let cell_area = 4.0 * PI / total as f64;
        let mut bands_out = Vec::with_capacity(nb);
        let mut z = 1.0;
        let mut first = 0;
        for (k, &n) in cells_per_band.iter().enumerate() {
            let z_bottom = if k + 1 == nb {
                -1.0
            } else {
                z - n as f64 * cell_area / (2.0 * PI)
            };
            bands_out.push(Band {
                z_top: z,
                z_bottom,
                cells: n,
                first,
            });
            z = z_bottom;
            first += n;
        }
        SphereCoverage {
            bands: bands_out,
            counts: vec![0; total],
            min_samples: 3,
        }
    }

    pub fn bands(&self) -> &[Band] {
        &self.bands
    }

    pub fn counts(&self) -> &[u32] {
        &self.counts
    }

    pub fn cell_count(&self) -> usize {
        self.counts.len()
    }

    /// Cell index of a direction (need not be normalised); `None` for a zero or non-finite one.
    pub fn cell_of(&self, v: [f64; 3]) -> Option<usize> {
        let r = crate::sample::norm3(v);
        if !(r.is_finite() && r > 0.0) {
            return None;
        }
        let z = (v[2] / r).clamp(-1.0, 1.0);
        let band = self
            .bands
            .iter()
            .position(|b| z >= b.z_bottom)
            .unwrap_or(self.bands.len() - 1);
        let b = self.bands[band];
        let phi = v[1].atan2(v[0]) + PI; // 0..2π
        let k = ((phi / (2.0 * PI)) * b.cells as f64).floor() as usize;
        Some(b.first + k.min(b.cells - 1))
    }

    /// Counts one direction.
    pub fn add(&mut self, v: [f64; 3]) {
        if let Some(i) = self.cell_of(v) {
            self.counts[i] = self.counts[i].saturating_add(1);
        }
    }

    pub fn clear(&mut self) {
        self.counts.iter_mut().for_each(|c| *c = 0);
    }

    /// True when cell `i` holds enough samples to count as visited.
    pub fn is_covered(&self, i: usize) -> bool {
        self.counts.get(i).is_some_and(|&c| c >= self.min_samples)
    }

    /// Share of cells visited, 0..1.
    pub fn fraction(&self) -> f64 {
        let covered = (0..self.counts.len())
            .filter(|&i| self.is_covered(i))
            .count();
        covered as f64 / self.counts.len() as f64
    }

    /// Share of cells visited in the upper (z ≥ 0) and lower hemisphere, 0..1 each.
    pub fn hemisphere_fractions(&self) -> (f64, f64) {
        let mut up = (0usize, 0usize);
        let mut down = (0usize, 0usize);
        for b in &self.bands {
            let upper = b.z_top + b.z_bottom >= 0.0;
            for i in b.first..b.first + b.cells {
                let h = if upper { &mut up } else { &mut down };
                h.1 += 1;
                if self.is_covered(i) {
                    h.0 += 1;
                }
            }
        }
        let f = |h: (usize, usize)| {
            if h.1 == 0 {
                0.0
            } else {
                h.0 as f64 / h.1 as f64
            }
        };
        (f(up), f(down))
    }

    /// Adds another coverage of the same layout (united spins).
    pub fn merge(&mut self, other: &SphereCoverage) {
        if other.counts.len() == self.counts.len() {
            for (a, b) in self.counts.iter_mut().zip(&other.counts) {
                *a = a.saturating_add(*b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_have_equal_area() {
        let c = SphereCoverage::new(12);
        let area = 4.0 * PI / c.cell_count() as f64;
        for b in c.bands() {
            let band_area = 2.0 * PI * (b.z_top - b.z_bottom);
            assert!((band_area / b.cells as f64 - area).abs() < 1e-9 * area.max(1.0) + 1e-12);
        }
        assert!(
            c.cell_count() > 150 && c.cell_count() < 220,
            "{}",
            c.cell_count()
        );
    }

    #[test]
    fn every_direction_lands_in_a_cell() {
        let c = SphereCoverage::new(12);
        for i in 0..2000 {
            let t = i as f64 * 0.7;
            let z = (i as f64 / 1000.0) - 1.0;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let cell = c.cell_of([r * t.cos(), r * t.sin(), z]).unwrap();
            assert!(cell < c.cell_count());
        }
        assert_eq!(c.cell_of([0.0, 0.0, 0.0]), None);
        assert_eq!(c.cell_of([f64::NAN, 0.0, 1.0]), None);
        assert!(c.cell_of([0.0, 0.0, 1.0]).is_some() && c.cell_of([0.0, 0.0, -1.0]).is_some());
    }

    #[test]
    fn one_hemisphere_is_half() {
        let mut c = SphereCoverage::new(12);
        // A dense spiral over the upper hemisphere only.
        for i in 0..200_000 {
            let z = i as f64 / 200_000.0;
            let phi = i as f64 * 0.01;
            let r = (1.0 - z * z).sqrt();
            c.add([r * phi.cos(), r * phi.sin(), z]);
        }
        let (up, down) = c.hemisphere_fractions();
        assert!(up > 0.95 && down < 0.05, "{up} {down}");
        assert!((c.fraction() - 0.5).abs() < 0.05, "{}", c.fraction());
    }
}
