//! `map` refuses a recording that looks like a calibration spin ([`crate::calib::spin_look`]):
//! mapped as a walk, a spin makes a plausible map of nothing.

use crate::calib::Correction;
use crate::calib::spin_look::{SPIN_SPREAD_DEG, direction_spread_deg};
use crate::sample::Sample;
use anyhow::bail;
use std::path::Path;

/// Refuses `samples` of `file` (as corrected by `correction`, which `map` maps) when their
/// field direction spreads as a spin's does, unless `allowed` (`--allow-spin`).
pub(super) fn refuse_a_spin(
    file: &Path,
    samples: &[Sample],
    correction: &Correction,
    allowed: bool,
) -> anyhow::Result<()> {
    if allowed {
        return Ok(());
    }
    let Some(spread_deg) = direction_spread_deg(samples.iter().map(|s| correction.apply(s.raw)))
    else {
        return Ok(());
    };
    if spread_deg >= SPIN_SPREAD_DEG {
        bail!(
            "{}: looks like a calibration spin, not a survey: the field's direction in the sensor frame spreads by {spread_deg:.1}° about its steadiest axis, where a walk (the sensor turned about the vertical only) stays within {SPIN_SPREAD_DEG:.0}°; calibrate with it (fluxmap calibrate), or map it anyway with --allow-spin",
            file.display()
        );
    }
    Ok(())
}
