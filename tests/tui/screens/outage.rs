//! The source lost mid-strip on a walk by markers, the operator keeping still as the screen
//! says: the pace along the strip does not count the outage.

use super::*;
use fluxmap::tui::event::Event;
use fluxmap::tui::ports::SegmentMethod;

/// Seen: on a walk by markers (no GNSS), the sensor lost 6 s 8 m into strip 3; the operator
/// kept still as the screen said. The pace counted the 6 s as walked: the screen said "at the
/// strip's end" 6 m early, the samples after the outage lay 6 m too far on (stretched, 4.6 m),
/// and the map said strip 3 had no samples for 4.6 m — sending the operator back over ground
/// walked. The span held still advances neither the pace on the screen nor the strip's
/// positions, and the screen says so.
#[test]
fn an_outage_held_still_does_not_move_the_strip_on() {
    let (mut app, _log) = honest_screens::app_at_setup_logged();
    app.setup.segmentation = SegmentMethod::Markers;
    key(&mut app, KeyCode::Enter, 2.1);
    assert_eq!(app.step, Step::Walk);
    let t = stand(&mut app, 2.0, 2.0, 0, 0.0, None);
    let t = walk_by_markers(&mut app, t, 0..2, None);
    // Strip 3: 8 m, then the source is lost for 6 s.
    let t = walk_into_strip(&mut app, t, 2, 8.0, None);
    send(&mut app, Event::SourceLost("unplugged".into()).into(), t);
    for k in 0..30 {
        tick(&mut app, t + 0.2 * k as f64);
    }
    assert!(draw(&app, 80, 24).contains("SOURCE LOST"));
    let back = t + 6.0;
    send(&mut app, Event::SourceBack.into(), back);
    // One second on: 9 m walked of 20, 11 to go (the pace once said 3).
    let t = stand(&mut app, back, 1.0, 2, 9.0, None);
    let screen = draw(&app, 80, 24);
    assert!(screen.contains("about 11 m to go"), "{screen}");
    assert!(
        screen_words(&screen).contains("not counted as walked along strip 3"),
        "{screen}"
    );
    // Ten seconds more: 19 m, not yet at the end.
    let t = stand(&mut app, t, 10.0, 2, 19.0, None);
    let (p1, _) = fluxmap::tui::screens::walk::prompts(&app);
    assert!(!p1.contains("press Space to end"), "{p1}");
    let t = stand(&mut app, t, 1.0, 2, 20.0, None);
    let (p1, _) = fluxmap::tui::screens::walk::prompts(&app);
    assert!(p1.contains("press Space to end"), "{p1}");
    ch(&mut app, ' ', t);
    let notice = app.notice.clone().unwrap_or_default();
    assert!(
        notice.contains("Strip 3: the 6.0 s the source was lost are not counted as walked"),
        "{notice}"
    );
    stand(&mut app, t, 3.0, 2, 20.0, None);
    let heed = app.walk.survey.as_ref().unwrap().heed().join("\n");
    assert!(!heed.contains("has no samples"), "a hole made up: {heed}");
    assert!(
        heed.contains("strip 3: the 6.0 s the source was lost are not counted as walked"),
        "{heed}"
    );
}
