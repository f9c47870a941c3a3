//! The setup screen's form: its fields and the keys that move between and change them.

use super::{Action, App, PlanForm, SegmentMethod, back_to_review_or_warmup, enter_walk};
use crate::survey::plan::Pattern;

/// The setup form's fields, in screen order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    Strips,
    Spacing,
    Length,
    Pace,
    Pattern,
    Segmentation,
}

impl Field {
    pub const ALL: [Field; 6] = [
        Field::Strips,
        Field::Spacing,
        Field::Length,
        Field::Pace,
        Field::Pattern,
        Field::Segmentation,
    ];
}

pub(super) fn setup_action(app: &mut App, action: Action) {
    let n = Field::ALL.len();
    match action {
        Action::Up => app.setup_field = (app.setup_field + n - 1) % n,
        Action::Down => app.setup_field = (app.setup_field + 1) % n,
        Action::Left => adjust(&mut app.setup, Field::ALL[app.setup_field], -1),
        Action::Right => adjust(&mut app.setup, Field::ALL[app.setup_field], 1),
        Action::Main => enter_walk(app),
        Action::Back => back_to_review_or_warmup(app),
        _ => {}
    }
}

/// One step of a setup field, kept in a sensible range.
fn adjust(form: &mut PlanForm, field: Field, dir: i32) {
    let d = dir as f64;
    let length_m = form.length_m();
    let p = &mut form.plan;
    match field {
        Field::Strips => {
            p.strips = (p.strips as i64 + dir as i64).clamp(1, 500) as usize;
        }
        Field::Spacing => p.spacing_m = (p.spacing_m + 0.25 * d).clamp(0.25, 10.0),
        Field::Length => p.length_m = Some((length_m + 1.0 * d).clamp(1.0, 500.0)),
        Field::Pace => p.speed_m_s = ((p.speed_m_s + 0.1 * d) * 10.0).round() / 10.0,
        Field::Pattern => {
            p.pattern = match p.pattern {
                Pattern::ZigZag => Pattern::Parallel,
                Pattern::Parallel => Pattern::ZigZag,
            }
        }
        Field::Segmentation => {
            let all = [
                SegmentMethod::Heading,
                SegmentMethod::Markers,
                SegmentMethod::Both,
            ];
            let i = all
                .iter()
                .position(|s| *s == form.segmentation)
                .unwrap_or(0);
            form.segmentation = all[(i as i32 + dir).rem_euclid(3) as usize];
        }
    }
    form.plan.speed_m_s = form.plan.speed_m_s.clamp(0.1, 3.0);
}
