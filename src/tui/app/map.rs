//! The map screen's actions, and the map's last build and the export handed to a worker.

use super::{Action, App, Step};
use crate::tui::ports::{EventKind, ExportError, SurveyLive, TargetRow};

pub(super) fn map_action(app: &mut App, action: Action) {
    let size = app.walk.survey.as_ref().and_then(|s| s.grid_size());
    let (c, r) = app.map.cursor;
    match (action, size) {
        (Action::Up, Some((_, rows))) => app.map.cursor.1 = (r + 1).min(rows.saturating_sub(1)),
        (Action::Down, Some(_)) => app.map.cursor.1 = r.saturating_sub(1),
        (Action::Left, Some(_)) => app.map.cursor.0 = c.saturating_sub(1),
        (Action::Right, Some((cols, _))) => app.map.cursor.0 = (c + 1).min(cols.saturating_sub(1)),
        (Action::NextTarget, Some((cols, rows))) => {
            let Some(survey) = app.walk.survey.as_ref() else {
                return;
            };
            let targets = survey.targets();
            if targets.is_empty() {
                return;
            }
            let i = app.map.target_index.map_or(0, |i| (i + 1) % targets.len());
            app.map.target_index = Some(i);
            app.map.cursor = nearest_cell(survey.as_ref(), &targets[i], cols, rows);
        }
        (Action::Main, _) => start_export(app),
        (Action::Back, _) => super::continue_walk(app),
        _ => {}
    }
}

/// Export on the map: the grid and targets are copied out and written by a worker.
pub(super) fn start_export(app: &mut App) {
    let now = app.link.now;
    if app.map.building_since.is_some() || app.map.exporting_since.is_some() {
        app.notice = map_job_notice(app, now);
        return;
    }
    let dir = app
        .recorder
        .path()
        .map(|p| p.to_path_buf())
        .unwrap_or_else(|| app.cfg.data_dir.clone());
    let job = match app.walk.survey.as_ref() {
        Some(s) => s.export_job(&dir),
        None => Err(ExportError::NoSurvey),
    };
    match job {
        Ok(job) => {
            app.jobs.push(crate::tui::event::Job::Export(Box::new(job)));
            app.map.exporting_since = Some(now);
            app.notice = map_job_notice(app, now);
        }
        Err(e) => exported(app, Err(e)),
    }
}

/// The export came back from the worker: logged and shown, a failure as much as the files.
pub(super) fn exported(app: &mut App, result: Result<Vec<std::path::PathBuf>, ExportError>) {
    if app.map.exporting_since.take().is_some() {
        app.notice = None;
    }
    let detail = match &result {
        Ok(files) => files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(" "),
        Err(e) => e.to_string(),
    };
    app.log_event(EventKind::Note, &format!("export {detail}"));
    app.map.exported = Some(result);
}

/// The map's last build came back from the worker: the survey shows it, the cursor goes to the
/// strongest target.
pub(super) fn map_built(app: &mut App, built: crate::tui::ports::MapBuilt) {
    let Some(s) = app.walk.survey.as_mut() else {
        return;
    };
    s.install_map(built);
    if app.map.building_since.take().is_some() && app.step == Step::Map {
        app.notice = None;
        app.map.target_index = None;
        map_action(app, Action::NextTarget);
    }
}

/// What the map screen says while its build or an export runs on the worker.
pub(super) fn map_job_notice(app: &App, now: f64) -> Option<String> {
    let (what, since) = match (app.map.building_since, app.map.exporting_since) {
        (Some(t), _) => ("Building the map", t),
        (None, Some(t)) => ("Exporting the map", t),
        (None, None) => return None,
    };
    Some(format!(
        "{what}, {:.0} s: the sensor keeps recording",
        (now - since).max(0.0)
    ))
}

/// The grid cell whose centre is nearest a target.
fn nearest_cell(
    survey: &dyn SurveyLive,
    t: &TargetRow,
    cols: usize,
    rows: usize,
) -> (usize, usize) {
    let mut best = (0, 0);
    let mut best_d = f64::INFINITY;
    for r in 0..rows {
        for c in 0..cols {
            if let Some(rd) = survey.reading(c, r) {
                let d = (rd.x_m - t.x_m).powi(2) + (rd.y_m - t.y_m).powi(2);
                if d < best_d {
                    best_d = d;
                    best = (c, r);
                }
            }
        }
    }
    best
}
