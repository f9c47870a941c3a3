//! A positioned survey as a logger with its own positions writes it: a two-sensor gradiometer
//! walked in lines, each fiducial carrying its x, y, both sensors' total field and the line.
//!
//! What the real exports have that a fixture must reproduce: the raw total field (the Earth's
//! ≈ 45,000 nT plus the anomaly), a small heading offset per walking direction, a slow diurnal
//! drift, sensor noise, and a stagger (the logged position runs `stagger_m` ahead of where the
//! sensor was, along the walking direction). No file is written here: `io::positioned` formats
//! the rows.

use super::SimError;
use super::field::{Dipole, EarthField, FieldModel};
use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, Normal};

/// The survey to simulate: lines along +y at x = k·spacing, walked zig-zag (line 0 north).
#[derive(Clone, Debug, PartialEq)]
pub struct PositionedSpec {
    pub lines: usize,
    pub spacing_m: f64,
    pub length_m: f64,
    /// Distance between fiducials along a line, m.
    pub step_m: f64,
    pub speed_m_s: f64,
    /// Heights of the two sensors above the plane target depths are measured from, m.
    pub top_height_m: f64,
    pub bottom_height_m: f64,
    /// Logged position minus true position, along the walking direction, m.
    pub stagger_m: f64,
    /// White noise of each sensor, nT rms.
    pub noise_nt: f64,
    /// Field added on lines walked north (and subtracted on lines walked south), nT.
    pub heading_offset_nt: f64,
    pub drift_nt_per_h: f64,
    pub earth: EarthField,
    pub targets: Vec<Dipole>,
    pub seed: u64,
}

impl Default for PositionedSpec {
    fn default() -> Self {
        PositionedSpec {
            lines: 21,
            spacing_m: 1.0,
            length_m: 30.0,
            step_m: 0.1,
            speed_m_s: 1.0,
            top_height_m: 0.8,
            bottom_height_m: 0.3,
            stagger_m: 0.0,
            noise_nt: 0.05,
            heading_offset_nt: 0.8,
            drift_nt_per_h: 3.0,
            earth: EarthField::from_elements(45_460.0, 60.0, 0.0),
            targets: Vec::new(),
            seed: 1,
        }
    }
}

/// One fiducial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionedRow {
    pub t_s: f64,
    /// 1-based line number, as loggers count.
    pub line: u32,
    /// The logged position (stagger included), m.
    pub x_m: f64,
    pub y_m: f64,
    pub top_nt: f64,
    pub bottom_nt: f64,
}

impl PositionedRow {
    /// Vertical gradient, nT/m (bottom minus top over the separation).
    pub fn gradient_nt_m(&self, separation_m: f64) -> f64 {
        (self.bottom_nt - self.top_nt) / separation_m
    }
}

fn check(spec: &PositionedSpec) -> Result<(), SimError> {
    for (name, v) in [
        ("spacing_m", spec.spacing_m),
        ("length_m", spec.length_m),
        ("step_m", spec.step_m),
        ("speed_m_s", spec.speed_m_s),
    ] {
        super::error::check_positive(name, v)?;
    }
    if spec.lines == 0 || spec.lines > 10_000 {
        return Err(SimError::invalid("strips", "must be 1 … 10,000"));
    }
    if spec.length_m / spec.step_m > 1.0e6 {
        return Err(SimError::invalid(
            "length_m",
            "more than 10⁶ fiducials a line",
        ));
    }
    Ok(())
}

/// The fiducials of the whole survey, in walking order.
pub fn simulate_positioned(spec: &PositionedSpec) -> Result<Vec<PositionedRow>, SimError> {
    check(spec)?;
    let model = FieldModel::new(spec.earth, spec.drift_nt_per_h, spec.targets.clone());
    let mut rng = SmallRng::seed_from_u64(spec.seed);
    let noise = Normal::new(0.0, spec.noise_nt.max(0.0))
        .map_err(|e| SimError::invalid("noise", e.to_string()))?;
    let per_line = (spec.length_m / spec.step_m).round() as usize + 1;
    let line_time_s = spec.length_m / spec.speed_m_s;
    // A turn between lines takes as long as a few metres' walk.
    let turn_s = 4.0 / spec.speed_m_s;
    let mut rows = Vec::with_capacity(spec.lines * per_line);
    for line in 0..spec.lines {
        let north = line % 2 == 0;
        let dir = if north { 1.0 } else { -1.0 };
        let x = line as f64 * spec.spacing_m;
        let t0 = line as f64 * (line_time_s + turn_s);
        for k in 0..per_line {
            let along = k as f64 * spec.step_m;
            let y = if north { along } else { spec.length_m - along };
            let t = t0 + along / spec.speed_m_s;
            let reading = |h: f64, rng: &mut SmallRng| {
                let b = model.field_at([x, y, h], t);
                (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt()
                    + dir * spec.heading_offset_nt
                    + noise.sample(rng)
            };
            let top_nt = reading(spec.top_height_m, &mut rng);
            let bottom_nt = reading(spec.bottom_height_m, &mut rng);
            rows.push(PositionedRow {
                t_s: t,
                line: line as u32 + 1,
                x_m: x,
                y_m: y + dir * spec.stagger_m,
                top_nt,
                bottom_nt,
            });
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_carry_the_raw_field_and_the_stagger() {
        let spec = PositionedSpec {
            lines: 2,
            length_m: 2.0,
            stagger_m: 0.3,
            ..PositionedSpec::default()
        };
        let rows = simulate_positioned(&spec).unwrap();
        assert_eq!(rows.len(), 42);
        assert!((rows[0].top_nt - 45_460.8).abs() < 1.0, "{:?}", rows[0]);
        assert!((rows[0].y_m - 0.3).abs() < 1e-12);
        assert!((rows[21].y_m - 1.7).abs() < 1e-12);
        assert_eq!(rows[21].line, 2);
    }
}
