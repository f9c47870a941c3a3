//! `fluxmap profiles list|show`: shipped and user sensor profiles, calibrations per serial with
//! their history, found through `--data-dir` or `FLUXMAP_DATA`.

use crate::support::cmd::{fluxmap, text};
use crate::support::fixtures;
use fluxmap::calib::{Calibration, Correction};
use fluxmap::io::store::{DataDir, save_calibration};
use std::path::Path;
use std::process::Output;

fn calibration(created: &str, field_nt: f64) -> Calibration {
    let c = Correction {
        matrix: Correction::IDENTITY.matrix,
        offset_nt: [10.0, 20.0, 30.0],
    };
    Calibration {
        samples_used: 100,
        coverage_pct: 90.0,
        condition_number: 1.5,
        ..fixtures::calibration("SN42", created, &c, field_nt)
    }
}

fn profiles(env_data: Option<&Path>, args: &[&str]) -> Output {
    let mut c = fluxmap(["profiles"]);
    c.args(args).env_remove("FLUXMAP_DATA");
    if let Some(d) = env_data {
        c.env("FLUXMAP_DATA", d);
    }
    c.output().unwrap()
}

#[test]
fn list_and_show_from_the_data_dir() {
    let tmp = tempfile::tempdir().unwrap();
    let data = DataDir::at(tmp.path());
    std::fs::create_dir_all(data.profiles_dir()).unwrap();
    std::fs::write(
        data.profiles_dir().join("fg3.toml"),
        "name = \"fg3\"\nmodel = \"Home-made FG-3\"\nunits = \"uT\"\n",
    )
    .unwrap();
    save_calibration(&data, &calibration("2026-12-12T10:00:00Z", 48_000.0)).unwrap();
    let newest = save_calibration(&data, &calibration("2026-12-13T10:00:00Z", 48_500.0)).unwrap();

    let o = profiles(Some(tmp.path()), &["list"]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    for want in [
        "mag649",
        "mag648",
        "generic",
        "fg3",
        "Home-made FG-3",
        "SN42",
        "2 calibration(s)",
        "2026-12-13T10:00:00Z",
    ] {
        assert!(out.contains(want), "missing {want}: {out}");
    }
    // No subcommand lists too; --data-dir beats the environment.
    let other = tempfile::tempdir().unwrap();
    let o = profiles(
        Some(tmp.path()),
        &["--data-dir", other.path().to_str().unwrap()],
    );
    let out = text(&o);
    assert!(
        o.status.success() && out.contains("none yet") && !out.contains("fg3"),
        "{out}"
    );

    let o = profiles(Some(tmp.path()), &["show", "SN42"]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains(&newest.display().to_string()) && out.contains("field_nt = 48500"),
        "{out}"
    );
    assert!(out.contains("2026-12-12T10:00:00Z"), "history: {out}");
    let shown: Calibration = toml::from_str(
        &out.lines()
            .filter(|l| !l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n"),
    )
    .unwrap();
    assert_eq!(shown.field_nt, 48_500.0);

    let o = profiles(Some(tmp.path()), &["show", "fg3"]);
    assert!(o.status.success() && text(&o).contains("Home-made FG-3"));
    let o = profiles(Some(tmp.path()), &["show", "mag648"]);
    assert!(o.status.success() && text(&o).contains("bandwidth_hz = 30.0"));
}

#[test]
fn bad_names_and_broken_files_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let data = DataDir::at(tmp.path());
    std::fs::create_dir_all(data.profiles_dir()).unwrap();
    std::fs::write(data.profiles_dir().join("bad.toml"), "name = \"bad\"\n").unwrap();
    let o = profiles(Some(tmp.path()), &["show", "nothing-like-this"]);
    let out = text(&o);
    assert!(!o.status.success());
    assert!(
        out.contains("nothing-like-this") && out.contains("mag649"),
        "{out}"
    );
    let o = profiles(Some(tmp.path()), &["list"]);
    let out = text(&o);
    assert!(o.status.success());
    assert!(
        out.contains("unreadable") && out.contains("bad.toml") && out.contains("model"),
        "{out}"
    );
}

#[test]
fn show_takes_a_path_to_a_calibration_file() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("cal.toml");
    let toml = calibration("2026-12-13T10:00:00Z", 48_500.0)
        .to_toml_string()
        .unwrap();
    std::fs::write(&file, &toml).unwrap();
    let o = profiles(Some(tmp.path()), &["show", file.to_str().unwrap()]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("# calibration ") && out.contains("offset_nt"),
        "{out}"
    );
}
