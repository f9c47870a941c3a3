//! The magnetic field the sensor moves through: the Earth field (the one [`EarthField`] of
//! `calib::field`, from the World Magnetic Model or total + inclination + declination), its
//! diurnal drift, and buried iron as point dipoles.
//!
//! The world frame is x east, y north, z up, in metres; the survey grid's x and y are the same
//! axes. Depths are measured down from the sensor's plane at height 0 unless a walk plan gives
//! the sensor a height.

use super::error::{SimError, check_non_negative, check_positive};
pub use crate::calib::field::{DEFAULT_FIELD_NT, EarthField};
use crate::calib::field::{parse_date, wmm_field};

/// µ0 / 4π in nT·m³ / (A·m²): a 1 A·m² dipole gives 100 nT at 1 m on its equator.
const MU0_OVER_4PI_NT_M3_PER_AM2: f64 = 100.0;

/// The simulator's checked constructors of the shared field type: errors name the
/// configuration field at fault.
impl EarthField {
    /// Checked version of [`EarthField::from_elements`].
    pub fn try_from_elements(
        total_nt: f64,
        inclination_deg: f64,
        declination_deg: f64,
    ) -> Result<Self, SimError> {
        check_positive("field_nt", total_nt)?;
        if !(inclination_deg.is_finite() && (-90.0..=90.0).contains(&inclination_deg)) {
            return Err(SimError::invalid(
                "inclination_deg",
                format!(
                    "must be between -90 and 90, got {}",
                    crate::echo::Num(inclination_deg)
                ),
            ));
        }
        if !(declination_deg.is_finite() && (-180.0..=180.0).contains(&declination_deg)) {
            return Err(SimError::invalid(
                "declination_deg",
                format!(
                    "must be between -180 and 180, got {}",
                    crate::echo::Num(declination_deg)
                ),
            ));
        }
        Ok(Self::from_elements(
            total_nt,
            inclination_deg,
            declination_deg,
        ))
    }

    /// The World Magnetic Model's main field at a place (degrees) and date (`YYYY-MM-DD`), at
    /// the WGS 84 ellipsoid's surface (through the calibration's own WMM lookup).
    pub fn from_wmm(latitude_deg: f64, longitude_deg: f64, date: &str) -> Result<Self, SimError> {
        let date = parse_date(date).map_err(|reason| SimError::invalid("date", reason))?;
        wmm_field(latitude_deg, longitude_deg, date).map_err(SimError::Wmm)
    }
}

/// Buried iron as a point dipole, magnetised (induced) along the Earth field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dipole {
    pub x_m: f64,
    pub y_m: f64,
    /// Depth below the sensor's plane (z = 0), m.
    pub depth_m: f64,
    /// Magnetic moment, A·m².
    pub moment_am2: f64,
}

impl Dipole {
    pub fn new(x_m: f64, y_m: f64, depth_m: f64, moment_am2: f64) -> Result<Dipole, SimError> {
        for (name, v) in [("target x_m", x_m), ("target y_m", y_m)] {
            if !v.is_finite() {
                return Err(SimError::invalid(
                    "target",
                    format!("{name} must be finite, got {}", crate::echo::Num(v)),
                ));
            }
        }
        check_positive("target depth_m", depth_m)?;
        check_non_negative("target moment_am2", moment_am2)?;
        Ok(Dipole {
            x_m,
            y_m,
            depth_m,
            moment_am2,
        })
    }

    /// The dipole's field at `position_m` (x, y, z), nT, with its moment along `direction`.
    #[inline]
    pub fn field_nt(&self, position_m: [f64; 3], direction: [f64; 3]) -> [f64; 3] {
        dipole_field_nt(self.centre_m(), self.moment_vector(direction), position_m)
    }

    /// Where the dipole sits, (x, y, −depth), m.
    fn centre_m(&self) -> [f64; 3] {
        [self.x_m, self.y_m, -self.depth_m]
    }

    /// Its moment vector along `direction`, A·m².
    fn moment_vector(&self, direction: [f64; 3]) -> [f64; 3] {
        direction.map(|d| self.moment_am2 * d)
    }
}

/// B = (µ0/4π) (3 (m·r̂) r̂ − m) / r³ of a moment `m_am2` at `centre_m`, seen at `position_m`.
/// One division and one square root: this runs for every target at every analog tick.
#[inline]
fn dipole_field_nt(centre_m: [f64; 3], m_am2: [f64; 3], position_m: [f64; 3]) -> [f64; 3] {
    let r = [
        position_m[0] - centre_m[0],
        position_m[1] - centre_m[1],
        position_m[2] - centre_m[2],
    ];
    // A sensor cannot sit inside the iron; keep the field finite at 1 cm.
    let r2 = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).max(1.0e-4);
    let inv_r2 = 1.0 / r2;
    let inv_r3 = inv_r2 * inv_r2.sqrt();
    let m_dot_r_over_r2 = (m_am2[0] * r[0] + m_am2[1] * r[1] + m_am2[2] * r[2]) * inv_r2;
    let k = MU0_OVER_4PI_NT_M3_PER_AM2 * inv_r3;
    [
        k * (3.0 * m_dot_r_over_r2 * r[0] - m_am2[0]),
        k * (3.0 * m_dot_r_over_r2 * r[1] - m_am2[1]),
        k * (3.0 * m_dot_r_over_r2 * r[2] - m_am2[2]),
    ]
}

/// Everything that makes the field at a place and time. The drift may be changed after
/// construction; the main field and the targets are fixed (see [`FieldModel::new`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FieldModel {
    earth: EarthField,
    /// Linear change of the total field with time (a diurnal drift over a survey), nT/h.
    pub drift_nt_per_h: f64,
    dipoles: Vec<Dipole>,
    direction: [f64; 3],
    /// (centre, moment vector) of each dipole, worked out once.
    sources: Vec<([f64; 3], [f64; 3])>,
}

impl Default for FieldModel {
    fn default() -> Self {
        FieldModel::new(EarthField::default(), 0.0, Vec::new())
    }
}

impl FieldModel {
    pub fn new(earth: EarthField, drift_nt_per_h: f64, dipoles: Vec<Dipole>) -> FieldModel {
        let direction = earth.direction();
        let sources = dipoles
            .iter()
            .map(|d| (d.centre_m(), d.moment_vector(direction)))
            .collect();
        FieldModel {
            direction,
            earth,
            drift_nt_per_h,
            dipoles,
            sources,
        }
    }

    /// The main field (fixed at construction: its direction magnetises the targets).
    pub fn earth(&self) -> &EarthField {
        &self.earth
    }

    /// The buried targets (fixed at construction: the model keeps their moments worked out).
    pub fn dipoles(&self) -> &[Dipole] {
        &self.dipoles
    }

    /// |B_earth| at time `t_s`, drift included, nT.
    #[inline]
    pub fn earth_total_at(&self, t_s: f64) -> f64 {
        self.earth.total_nt() + self.drift_nt_per_h * t_s / 3600.0
    }

    /// The Earth's field at time `t_s`, drift included, nT.
    #[inline]
    pub fn earth_at(&self, t_s: f64) -> [f64; 3] {
        let total = self.earth_total_at(t_s);
        [
            self.direction[0] * total,
            self.direction[1] * total,
            self.direction[2] * total,
        ]
    }

    /// Sum of the dipoles' fields at `position_m`, nT.
    #[inline]
    pub fn anomaly_vector_nt(&self, position_m: [f64; 3]) -> [f64; 3] {
        let mut b = [0.0; 3];
        for (centre, moment) in &self.sources {
            let f = dipole_field_nt(*centre, *moment, position_m);
            b[0] += f[0];
            b[1] += f[1];
            b[2] += f[2];
        }
        b
    }

    /// The full field vector at a place and time, nT.
    #[inline]
    pub fn field_at(&self, position_m: [f64; 3], t_s: f64) -> [f64; 3] {
        let e = self.earth_at(t_s);
        if self.sources.is_empty() {
            return e;
        }
        let a = self.anomaly_vector_nt(position_m);
        [e[0] + a[0], e[1] + a[1], e[2] + a[2]]
    }

    /// The total-field anomaly a scalar magnetometer sees: |B_earth + B_dipoles| − |B_earth|.
    pub fn total_anomaly_nt(&self, position_m: [f64; 3], t_s: f64) -> f64 {
        let e = self.earth_at(t_s);
        let a = self.anomaly_vector_nt(position_m);
        crate::sample::norm3([e[0] + a[0], e[1] + a[1], e[2] + a[2]]) - crate::sample::norm3(e)
    }

    /// The textbook total-field anomaly: the dipoles' field projected on the Earth field's
    /// direction (first order in |B_dipole| / |B_earth|).
    pub fn analytic_anomaly_nt(&self, position_m: [f64; 3]) -> f64 {
        let a = self.anomaly_vector_nt(position_m);
        a[0] * self.direction[0] + a[1] * self.direction[1] + a[2] * self.direction[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wmm_gives_a_plausible_field() {
        // Natick, MA (the MathWorks example): about 51,000 nT, dip 66°, declination −14°.
        let e = EarthField::from_wmm(42.283, -71.35, "2028-07-04").unwrap();
        assert!((e.total_nt() - 50_940.0).abs() < 300.0, "{}", e.total_nt());
        assert!((e.inclination_deg() - 66.0).abs() < 1.0);
        assert!((e.declination_deg() + 13.7).abs() < 1.0);
        assert!(EarthField::from_wmm(42.0, -71.0, "2026-13-01").is_err());
        assert!(EarthField::from_wmm(95.0, 0.0, "2026-01-01").is_err());
    }

    #[test]
    fn dipole_on_axis_known_answer() {
        // Vertical moment (field straight down), sensor 1 m above: 2·100·m / r³ along −z.
        let d = Dipole::new(0.0, 0.0, 1.0, 1.0).unwrap();
        let b = d.field_nt([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]);
        assert!((b[2] + 200.0).abs() < 1e-9 && b[0].abs() < 1e-12);
        // On the equator at 2 m: −100·m / 8 along the moment.
        let b = d.field_nt([2.0, 0.0, -1.0], [0.0, 0.0, -1.0]);
        assert!((b[2] - 12.5).abs() < 1e-9);
    }

    #[test]
    fn projection_matches_the_exact_total_field_anomaly_within_2_percent() {
        let earth = EarthField::from_elements(45_000.0, 62.0, 3.0);
        let model = FieldModel::new(earth, 0.0, vec![Dipole::new(0.0, 0.0, 0.7, 2.0).unwrap()]);
        let mut peak_exact = 0.0f64;
        let mut peak_analytic = 0.0f64;
        for i in -40..=40 {
            let p = [0.0, i as f64 * 0.05, 0.0];
            peak_exact = peak_exact.max(model.total_anomaly_nt(p, 0.0));
            peak_analytic = peak_analytic.max(model.analytic_anomaly_nt(p));
        }
        assert!(peak_analytic > 100.0);
        assert!(((peak_exact - peak_analytic) / peak_analytic).abs() < 0.02);
    }
}
