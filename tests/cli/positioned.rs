//! `fluxmap map`/`grid` on positioned surveys written by `simulate survey --positioned`, and
//! the georeferenced outputs (checked with GDAL's `gdalinfo` where it is installed, and always
//! against the WKT reader in `support::positioned`).

use crate::support::cmd::{assert_fails_saying, json, run_no_color as run, text};
use crate::support::positioned::{THREE, Wkt, as_csv, as_semicolon_csv, simulate_args};
use crate::support::tmp::{arg, full_disk_device, tmp};
use fluxmap::survey::geo::{Placement, UtmZone};
use serde_json::Value;
use std::path::Path;

fn simulate(layout: &str, targets: &[(f64, f64, f64, f64)], stagger: f64, seed: u64, out: &str) {
    let o = run(&simulate_args(layout, targets, stagger, seed, out));
    assert!(o.status.success(), "{}", text(&o));
}

fn targets_xy(report: &Value) -> Vec<(f64, f64, f64)> {
    report["targets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            (
                t["x"].as_f64().unwrap(),
                t["y"].as_f64().unwrap(),
                t["amplitude_nt"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// Exactly one target within 0.15 m of each truth, positive, and nothing else.
fn assert_exactly(report: &Value, truth: &[(f64, f64)]) {
    let found = targets_xy(report);
    assert_eq!(found.len(), truth.len(), "{report:#}");
    for &(x, y) in truth {
        let n = found
            .iter()
            .filter(|t| (t.0 - x).hypot(t.1 - y) < 0.15)
            .count();
        assert_eq!(n, 1, "({x}, {y}): {found:?}");
    }
    assert!(
        found.iter().all(|t| t.2 > 0.0),
        "a negative lobe listed: {found:?}"
    );
}

#[test]
fn a_geometrics_export_maps_with_no_column_flags() {
    let d = tmp();
    let f = arg(&d, "site.dat");
    simulate("geometrics", &THREE, 0.3, 1, &f);
    let raw = std::fs::read(&f).unwrap();
    assert!(
        raw.starts_with(b"\xEF\xBB\xBFX\tY\tTOP_RDG\tBOT_RDG\tVRT_GRAD\tLINE"),
        "the layout"
    );
    let o = run(&["map", &f, "--sensor-height", "0.8", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["columns"]["x"], "X");
    assert_eq!(r["columns"]["value"], "TOP_RDG");
    assert_eq!(r["columns"]["line"], "LINE");
    assert_eq!(r["lines"], 21);
    assert_eq!(r["background"]["absolute"], true);
    let e = r["stagger_m"].as_f64().unwrap();
    println!("geometrics: stagger 0.3 m measured {e:+.3} m");
    assert!((e - 0.3).abs() <= 0.05, "{e}");
    assert_eq!(r["targets_outside_hull"], 0);
    assert_exactly(&r, &THREE.map(|t| (t.0, t.1)));
    for t in r["targets"].as_array().unwrap() {
        assert!(
            t["sigma_x_m"].as_f64().unwrap() < 0.05 && t["sigma_depth_m"].as_f64().unwrap() < 0.1,
            "{t}"
        );
    }
    // The text report says what it chose and did.
    let o = run(&["map", &f]);
    let t = text(&o);
    for want in [
        "columns: x = X, y = Y, value = TOP_RDG (total field)",
        "lines from LINE",
        "reduced to an anomaly",
        "stagger: +0.",
        "3 targets",
    ] {
        assert!(t.contains(want), "{want}: {t}");
    }
}

#[test]
fn a_geosoft_xyz_with_line_headers_maps() {
    let d = tmp();
    let f = arg(&d, "site.xyz");
    simulate("geosoft", &THREE, 0.3, 2, &f);
    assert!(std::fs::read_to_string(&f).unwrap().contains("\nLine 20\n"));
    let o = run(&["map", &f, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["columns"]["value"], "TF");
    assert_eq!(r["columns"]["lines_from"], "headers");
    assert_eq!(r["lines"], 21);
    assert!(
        (r["stagger_m"].as_f64().unwrap() - 0.3).abs() <= 0.05,
        "{r:#}"
    );
    assert_exactly(&r, &THREE.map(|t| (t.0, t.1)));
}

#[test]
fn the_gradient_and_grid_find_the_same_sources_and_quiet_sites_none() {
    let d = tmp();
    let f = arg(&d, "site.dat");
    simulate("geometrics", &THREE, 0.0, 3, &f);
    let o = run(&["map", &f, "--value", "vrt_grad", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["columns"]["value_kind"], "gradient");
    assert_exactly(&r, &THREE.map(|t| (t.0, t.1)));
    // grid with columns found by name: the raw field's background is removed, not mapped.
    let o = run(&["grid", &f, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert!(
        r["background"]["how"]
            .as_str()
            .unwrap()
            .contains("reduced to an anomaly"),
        "{r:#}"
    );
    let found = targets_xy(&r);
    assert!(
        found.iter().all(|t| t.2.abs() < 1000.0),
        "the Earth's field as targets: {found:?}"
    );
    // grid with the columns named (any case) does the same.
    let o = run(&["grid", &f, "--x", "X", "--y", "Y", "--value", "TOP_RDG"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("reduced to an anomaly"), "{}", text(&o));
    for seed in 1..=3 {
        let q = arg(&d, &format!("quiet{seed}.dat"));
        simulate("geometrics", &[], 0.3, seed, &q);
        let r = json(&run(&["map", &q, "--json"]));
        assert_eq!(
            r["targets"].as_array().unwrap().len(),
            0,
            "seed {seed}: {r:#}"
        );
    }
}

#[test]
fn columns_can_be_named_and_a_missing_one_is_said() {
    let d = tmp();
    let f = arg(&d, "odd.txt");
    std::fs::write(&f, "\u{feff}a b c d\n0 0 1 1\n0 1 2 1\n1 1 3 2\n1 0 4 2\n").unwrap();
    let o = run(&[
        "map", &f, "--x", "a", "--y", "b", "--value", "C", "--line", "4", "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&o)["lines"], 2);
    let o = run(&["map", &f, "--x", "a", "--y", "b", "--value", "nope"]);
    assert_fails_saying(&o, "no column 'nope' (columns: a, b, c, d)");
}

#[test]
fn the_base_station_removes_the_diurnal_drift() {
    let d = tmp();
    let f = arg(&d, "drift.dat");
    let mut a = simulate_args("geometrics", &THREE, 0.0, 4, &f);
    a.extend(["--drift".into(), "120".into()]);
    assert!(run(&a).status.success());
    // The base station saw the same drift: 45,460 nT + 120 nT/h.
    let mut base = String::from("t,total\n");
    for k in 0..=200 {
        let t = k as f64 * 10.0;
        base.push_str(&format!("{t},{}\n", 45_460.0 + 120.0 * t / 3600.0));
    }
    let b = arg(&d, "base.csv");
    std::fs::write(&b, base).unwrap();
    // Whole and in bounded memory (the base station applied row by row in both passes).
    for mode in ["--in-memory", "--bounded"] {
        let o = run(&["map", &f, "--base", &b, "--level", "none", "--json", mode]);
        assert!(o.status.success(), "{}", text(&o));
        let r = json(&o);
        let range = r["diurnal_range_nt"].as_f64().unwrap();
        // 21 lines of 34 s: about 700 s of drift, 23 nT.
        assert!(
            (range - 120.0 * 710.0 / 3600.0).abs() < 3.0,
            "{mode}: {range}"
        );
        assert_exactly(&r, &THREE.map(|t| (t.0, t.1)));
    }
}

#[test]
fn a_placed_survey_writes_a_grid_gdal_reads_with_its_prj_world_file_and_geojson() {
    let d = tmp();
    let f = arg(&d, "site.dat");
    simulate("geometrics", &THREE, 0.3, 1, &f);
    let (asc, png, csv, gj) = (
        arg(&d, "m.asc"),
        arg(&d, "m.png"),
        arg(&d, "t.csv"),
        arg(&d, "t.geojson"),
    );
    let o = run(&[
        "map",
        &f,
        "--origin",
        "500000,5000000",
        "--azimuth",
        "30",
        "--utm-zone",
        "33N",
        "--grid-out",
        &asc,
        "--png",
        &png,
        "--targets-out",
        &csv,
        "--targets-geojson",
        &gj,
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["frame"], "WGS 84 / UTM zone 33N (EPSG:32633)");
    // The targets are where the sources are, placed.
    let place = Placement {
        origin_e_m: 500_000.0,
        origin_n_m: 5_000_000.0,
        azimuth_deg: 30.0,
    };
    assert_exactly(&r, &THREE.map(|t| place.place(t.0, t.1)));
    // The .prj: WGS 84 / UTM 33N, read by our WKT reader…
    let prj = std::fs::read_to_string(arg(&d, "m.prj")).unwrap();
    let w = Wkt::parse(&prj);
    assert_eq!(w.name(), "PROJCS");
    assert_eq!(w.text(0), Some("WGS 84 / UTM zone 33N"));
    assert_eq!(w.parameter("central_meridian"), Some(15.0));
    assert_eq!(w.parameter("scale_factor"), Some(0.9996));
    assert_eq!(w.parameter("false_easting"), Some(500_000.0));
    assert_eq!(w.find("SPHEROID").and_then(|s| s.text(0)), Some("WGS 84"));
    // …the grid's corner in the placed frame…
    let head: Vec<(String, f64)> = std::fs::read_to_string(&asc)
        .unwrap()
        .lines()
        .take(5)
        .map(|l| {
            let mut it = l.split_whitespace();
            (
                it.next().unwrap().to_string(),
                it.next().unwrap().parse().unwrap(),
            )
        })
        .collect();
    let get = |k: &str| head.iter().find(|(n, _)| n == k).unwrap().1;
    let (xll, yll) = (get("xllcorner"), get("yllcorner"));
    // The placed site's south-west corner: x = 0 … 20 m, y = 0 … 30 m turned 30° clockwise.
    assert!(
        (xll - 500_000.0).abs() < 1.0 && (yll - (5_000_000.0 - 20.0 * 0.5)).abs() < 1.0,
        "{xll} {yll}"
    );
    // …the world file: six numbers, pixels square and north up, the upper left above the grid.
    let pgw: Vec<f64> = std::fs::read_to_string(arg(&d, "m.pgw"))
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(pgw.len(), 6);
    assert!(pgw[0] > 0.0 && pgw[1] == 0.0 && pgw[2] == 0.0 && pgw[3] == -pgw[0]);
    assert!(pgw[4] < xll && pgw[5] > yll + get("nrows") * get("cellsize"));
    // …and GDAL, where it is installed, reads the projection and the corners.
    match std::process::Command::new("gdalinfo").arg(&asc).output() {
        Ok(g) if g.status.success() => {
            let info = String::from_utf8_lossy(&g.stdout);
            assert!(
                info.contains("ID[\"EPSG\",32633]") || info.contains("\"EPSG\",\"32633\""),
                "{info}"
            );
            let want = format!("Lower Left  (  {xll:.3}, {yll:.3})");
            assert!(info.contains(&want), "{want}: {info}");
            println!("gdalinfo read {asc}: EPSG:32633, {want}");
        }
        _ => println!(
            "gdalinfo is not installed: the .prj was checked by the test's own WKT reader only"
        ),
    }
    // The targets: projected and lat/lon, which invert to each other.
    let z = UtmZone {
        zone: 33,
        north: true,
    }
    .projection();
    let text_csv = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text_csv.lines();
    assert!(lines.next().unwrap().starts_with(
        "x,y,amplitude_nt,depth_m,moment_am2,quality,easting,northing,lat,lon,sigma_x_m"
    ));
    for l in lines {
        let c: Vec<f64> = l.split(',').take(10).map(|v| v.parse().unwrap()).collect();
        let (e, n) = z.forward(c[8], c[9]);
        assert!((e - c[6]).abs() < 0.01 && (n - c[7]).abs() < 0.01, "{l}");
    }
    let g: Value = serde_json::from_str(&std::fs::read_to_string(&gj).unwrap()).unwrap();
    assert_eq!(g["type"], "FeatureCollection");
    let feats = g["features"].as_array().unwrap();
    assert_eq!(feats.len(), 3);
    for ft in feats {
        let c = &ft["geometry"]["coordinates"];
        let (e, n) = z.forward(c[1].as_f64().unwrap(), c[0].as_f64().unwrap());
        assert!((e - ft["properties"]["easting"].as_f64().unwrap()).abs() < 0.01);
        assert!((n - ft["properties"]["northing"].as_f64().unwrap()).abs() < 0.01);
    }
}

#[test]
fn a_local_survey_keeps_its_metres_and_says_so() {
    let d = tmp();
    let f = arg(&d, "site.dat");
    simulate("geometrics", &THREE, 0.0, 1, &f);
    let (asc, gj) = (arg(&d, "m.asc"), arg(&d, "t.geojson"));
    let o = run(&[
        "map",
        &f,
        "--grid-out",
        &asc,
        "--targets-geojson",
        &gj,
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(json(&o)["frame"].is_null());
    assert!(
        !d.path().join("m.prj").exists(),
        "no .prj for a local frame"
    );
    let g: Value = serde_json::from_str(&std::fs::read_to_string(&gj).unwrap()).unwrap();
    assert!(g["crs_note"].as_str().unwrap().contains("--origin"));
}

#[test]
fn a_time_positioned_survey_is_placed_through_its_points() {
    let d = tmp();
    let pts = arg(&d, "pts.csv");
    // Points as `map --points-out` writes them: x,y,value_nt,strip,t.
    let mut s = String::from("x,y,value_nt,strip,t\n");
    for i in 0..20 {
        for k in 0..40 {
            let (x, y) = (i as f64 * 0.5, k as f64 * 0.25);
            let v = 30.0 * (-((x - 4.0).powi(2) + (y - 5.0).powi(2)) / 0.5).exp();
            s.push_str(&format!("{x},{y},{v},{i},{}\n", i * 40 + k));
        }
    }
    std::fs::write(&pts, s).unwrap();
    let o = run(&["map", &pts, "--origin", "1,2"]);
    assert!(
        o.status.success(),
        "a points file is positioned: {}",
        text(&o)
    );
    let raw = arg(&d, "raw.csv");
    std::fs::write(&raw, "t,x,y,z\n0,1,2,3\n").unwrap();
    let o = run(&["map", &raw, "--uncalibrated", "--origin", "1,2"]);
    assert_fails_saying(&o, "--points-out");
    let asc = arg(&d, "g.asc");
    let o = run(&[
        "grid",
        &pts,
        "--origin",
        "600000,4000000",
        "--epsg",
        "32632",
        "--grid-out",
        &asc,
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(d.path().join("g.prj").exists());
    assert_eq!(json(&o)["frame"], "WGS 84 / UTM zone 32N (EPSG:32632)");
}

/// The largest distance from a target of `a` to its nearest in `b`, m.
fn worst_move_m(a: &[(f64, f64, f64)], b: &[(f64, f64, f64)]) -> f64 {
    a.iter()
        .map(|p| {
            b.iter()
                .map(|q| (q.0 - p.0).hypot(q.1 - p.1))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_positioned_file_read_in_bounded_memory_gives_the_whole_reads_targets() {
    let d = tmp();
    for (layout, name, stagger) in [
        ("geometrics", "site.dat", 0.3),
        ("geosoft", "site.xyz", 0.0),
        ("turns", "site.csv", 0.3),
    ] {
        let f = arg(&d, name);
        if layout == "turns" {
            // No line column: the lines are found from the track's turns.
            let g = arg(&d, "for_turns.dat");
            simulate("geometrics", &THREE, stagger, 4, &g);
            let text = std::fs::read_to_string(&g).unwrap();
            let csv: String = text
                .trim_start_matches('\u{feff}')
                .lines()
                .map(|l| l.split('\t').take(3).collect::<Vec<_>>().join(",") + "\n")
                .collect();
            std::fs::write(&f, csv).unwrap();
        } else {
            simulate(layout, &THREE, stagger, 4, &f);
        }
        for (command, extra) in [
            ("map", "--sensor-height 0.8"),
            ("grid", ""),
            ("map", "--level trend"),
            ("map", "--level none --no-despike"),
        ] {
            let report = |mode: &str| {
                let mut a = vec![command, f.as_str(), "--json", mode];
                a.extend(extra.split_whitespace());
                let o = run(&a);
                assert!(o.status.success(), "{a:?}: {}", text(&o));
                json(&o)
            };
            let (whole, bounded) = (report("--in-memory"), report("--bounded"));
            let (a, b) = (targets_xy(&whole), targets_xy(&bounded));
            let worst = worst_move_m(&a, &b).max(worst_move_m(&b, &a));
            println!(
                "{layout} {command} {extra}: {} targets, worst move {worst:.4} m",
                a.len()
            );
            assert_eq!(a.len(), b.len(), "{command} {extra}: {a:?} vs {b:?}");
            assert!(worst <= 0.05, "{command} {extra}: {a:?} vs {b:?}");
            for key in ["samples", "lines", "rows_left_out", "columns"] {
                assert_eq!(whole[key], bounded[key], "{command} {extra}: {key}");
            }
            if let (Some(s), Some(t)) = (whole["stagger_m"].as_f64(), bounded["stagger_m"].as_f64())
            {
                assert!((s - t).abs() <= 0.02, "stagger {s} vs {t}");
            }
        }
    }
}

/// The simulator's Geometrics export of one target, rewritten by `edit` (its header kept).
fn edited_site(d: &tempfile::TempDir, name: &str, edit: impl Fn(&str) -> String) -> String {
    let src = arg(d, "site.dat");
    simulate("geometrics", &THREE[..1], 0.0, 5, &src);
    let text = std::fs::read_to_string(&src).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for l in lines {
        out.push_str(&edit(l));
        out.push('\n');
    }
    let f = arg(d, name);
    std::fs::write(&f, out).unwrap();
    f
}

#[test]
fn decimal_commas_in_a_tab_separated_export_are_read() {
    let d = tmp();
    // A European locale's export: tabs between fields, commas in the numbers.
    let f = edited_site(&d, "comma.dat", |l| l.replace('.', ","));
    let o = run(&["map", &f, "--sensor-height", "0.8", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["lines"], 21, "{r:#}");
    assert_exactly(&r, &[(THREE[0].0, THREE[0].1)]);
}

/// The simulated three-target site written with points and as `export` writes it (its
/// second line starting `first_row`): mapped whole and bounded, and gridded, both give the
/// same survey, the same targets, the same grid.
fn maps_as_points_do(export: fn(&str) -> String, first_row: &str) {
    let d = tmp();
    let src = arg(&d, "site.dat");
    simulate("geometrics", &THREE, 0.3, 1, &src);
    let tabs = std::fs::read_to_string(&src).unwrap();
    let (points, other) = (arg(&d, "points.csv"), arg(&d, "other.csv"));
    std::fs::write(&points, as_csv(&tabs, false)).unwrap();
    std::fs::write(&other, export(&tabs)).unwrap();
    let second = std::fs::read_to_string(&other).unwrap();
    let second = second.lines().nth(1).unwrap_or_default();
    assert!(second.starts_with(first_row), "the layout: {second}");
    for mode in ["--in-memory", "--bounded"] {
        let report = |f: &str| {
            let o = run(&["map", f, "--sensor-height", "0.8", "--json", mode]);
            assert!(o.status.success(), "{f} {mode}: {}", text(&o));
            json(&o)
        };
        let (a, b) = (report(&points), report(&other));
        for key in ["samples", "lines", "rows_left_out", "columns", "stagger_m"] {
            assert_eq!(a[key], b[key], "{mode}: {key}");
        }
        assert_eq!(b["lines"], 21, "{mode}: {b:#}");
        assert_eq!(b["rows_left_out"], 0, "{mode}: {b:#}");
        assert_eq!(targets_xy(&a), targets_xy(&b), "{mode}");
        assert_exactly(&b, &THREE.map(|t| (t.0, t.1)));
    }
    let grid = |f: &str| {
        let o = run(&["grid", f, "--json"]);
        assert!(o.status.success(), "grid {f}: {}", text(&o));
        json(&o)
    };
    assert_eq!(grid(&points)["grid"], grid(&other)["grid"]);
}

/// Seen: a European spreadsheet's CSV (`,` between fields, `"45460,745"` in them) was split
/// at every comma, quoted or not: "6321 points on 6287 lines", a grid 81 × 1, 0 targets, and no
/// word of anything wrong.
#[test]
fn quoted_decimal_commas_in_a_comma_separated_file_map_as_points_do() {
    maps_as_points_do(|t| as_csv(t, true), "\"0,000\",\"0,300\",\"45460,");
}

/// Seen: the other European export, `;` between the fields and bare decimal commas
/// (`X;Y;TOP_RDG`), was not taken for a positioned survey: `map` asked for `--calibration`,
/// `grid` found no x column in "X;Y;TOP_RDG;…". It maps and grids as the points do.
#[test]
fn a_semicolon_separated_file_with_decimal_commas_maps_as_points_do() {
    maps_as_points_do(as_semicolon_csv, "0,000;0,300;45460,");
}

/// A quoted field that is no number (a unit written into the cell) is no position: the row is
/// left out naming its line and column, and a file of nothing else is refused saying so.
#[test]
fn quoted_fields_that_are_not_numbers_are_refused_naming_the_line_and_column() {
    let d = tmp();
    let f = arg(&d, "units.csv");
    let mut csv = String::from("X,Y,MAG\n");
    for k in 0..40 {
        csv.push_str(&format!(
            "\"{},5 m\",\"{},0\",\"45460,{k}\"\n",
            k / 8,
            k % 8
        ));
    }
    std::fs::write(&f, &csv).unwrap();
    for mode in ["--in-memory", "--bounded"] {
        let o = run(&["map", &f, mode]);
        assert_fails_saying(
            &o,
            "no rows with finite position and value; line 2: no finite position: column 1 (X) holds \"0,5 m\", not a number",
        );
    }
    // One such row among good ones is left out, and said so by its line and column.
    let good = |k: usize| format!("\"{},5\",\"{},0\",\"45460,{k}\"\n", k / 8, k % 8);
    let mut csv = String::from("X,Y,MAG\n");
    for k in 0..40 {
        csv.push_str(&good(k));
    }
    csv.push_str("\"1,0\",\"2,5\",\"45 460,3\"\n");
    std::fs::write(&f, &csv).unwrap();
    let o = run(&["map", &f]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(
            "units.csv:42: no finite value: column 3 (MAG) holds \"45 460,3\", not a number"
        ),
        "{}",
        text(&o)
    );
}

/// The numbers of a text report that are a zero written with a minus (`-0.00`, `-0.0`).
fn negative_zeros(report: &str) -> Vec<&str> {
    report
        .split(|c: char| c.is_whitespace() || "(),…;:".contains(c))
        .filter(|w| {
            w.strip_prefix('-')
                .is_some_and(|n| n.contains('0') && n.chars().all(|c| c == '0' || c == '.'))
        })
        .collect()
}

/// Seen: a survey whose first position is a millimetre below zero was reported with its grid
/// "from (-0.00, -0.00) m" (`map` and `grid`, whole and bounded).
#[test]
fn an_origin_that_rounds_to_zero_is_reported_without_a_minus() {
    let d = tmp();
    let f = edited_site(&d, "neg.dat", |l| {
        let mut fields: Vec<String> = l.split('\t').map(String::from).collect();
        for v in &mut fields[..2] {
            *v = format!("{:.3}", v.parse::<f64>().unwrap() - 0.001);
        }
        fields.join("\t")
    });
    assert!(
        std::fs::read_to_string(&f)
            .unwrap()
            .contains("\n-0.001\t-0.001\t")
    );
    for a in [
        vec!["grid", &f],
        vec!["grid", &f, "--bounded"],
        vec!["map", &f, "--sensor-height", "0.8"],
        vec!["map", &f, "--sensor-height", "0.8", "--bounded"],
    ] {
        let o = run(&a);
        assert!(o.status.success(), "{a:?}: {}", text(&o));
        let t = text(&o);
        assert!(t.contains(" m from (0.00, 0.00) m, "), "{a:?}: {t}");
        assert_eq!(negative_zeros(&t), Vec::<&str>::new(), "{a:?}: {t}");
    }
}

#[test]
fn rows_all_left_out_are_refused_with_the_first_reason() {
    let d = tmp();
    let f = edited_site(&d, "bad.dat", |_| "a\tb\tc\td\te\t1\t00:00:00".into());
    let o = run(&["map", &f]);
    assert_fails_saying(
        &o,
        "no rows with finite position and value; line 2: no finite position",
    );
}

#[test]
fn a_survey_missing_its_y_column_is_refused_naming_it() {
    let d = tmp();
    let f = arg(&d, "noy.dat");
    std::fs::write(&f, "\u{feff}X\tTOP_RDG\tLINE\n0\t45460\t1\n0.1\t45461\t1\n").unwrap();
    // Not taken for a `t,x,y,z` recording (that asked for a calibration, then for a 'y').
    let o = run(&["map", &f]);
    assert_fails_saying(
        &o,
        "no y/northing column (columns: X, TOP_RDG, LINE); name it with --y",
    );
}

#[test]
fn a_sidecar_that_is_a_directory_refuses_the_run_before_anything_is_written() {
    let d = tmp();
    let f = arg(&d, "site.dat");
    simulate("geometrics", &THREE[..1], 0.0, 5, &f);
    std::fs::create_dir(d.path().join("map.pgw")).unwrap();
    let (grid, png) = (arg(&d, "g.asc"), arg(&d, "map.png"));
    let o = run(&["map", &f, "--grid-out", &grid, "--png", &png]);
    // Refused by the outputs' check before anything is read (or, were that check to miss
    // it, by `refuse_directories`, which says "nothing was written" too).
    assert_fails_saying(&o, "map.pgw: is a directory, not a file");
    assert!(
        !Path::new(&grid).exists(),
        "the grid was written by a refused run"
    );
    assert!(
        !Path::new(&png).exists(),
        "the PNG was written by a refused run"
    );
}

#[test]
fn a_latitude_or_longitude_out_of_range_is_a_row_left_out() {
    let d = tmp();
    let f = arg(&d, "ll.csv");
    let mut csv = String::from("Lat,Lon,MAG\n91,17,45000\n");
    for k in 0..40 {
        let (i, j) = (k / 8, k % 8);
        csv.push_str(&format!(
            "{:.7},{:.7},{}\n",
            59.85 + j as f64 * 1e-5,
            17.63 + i as f64 * 2e-5,
            45_000 + k
        ));
    }
    csv.push_str("59.85,200,45000\n");
    std::fs::write(&f, csv).unwrap();
    // It projected them: "a 606420693 × 84446871 grid is too large".
    let o = run(&["map", &f, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&o)["rows_left_out"], 2, "{}", text(&o));
    assert!(
        text(&o).contains("ll.csv:2: latitude or longitude out of range"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_name_two_columns_share_is_reported_with_the_columns_number() {
    let d = tmp();
    let f = arg(&d, "dup.csv");
    std::fs::write(&f, "X,Y,MAG,MAG\n0,0,1,5\n0,1,2,6\n1,1,3,7\n1,0,4,8\n").unwrap();
    // It said "value = MAG", not which of the two.
    let o = run(&["map", &f]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("value = MAG (column 3; 2 columns so named)"),
        "{}",
        text(&o)
    );
}

#[test]
fn an_empty_file_or_a_bom_alone_is_said_to_be_empty() {
    let d = tmp();
    for (name, bytes) in [("empty.dat", &b""[..]), ("bom.dat", &b"\xEF\xBB\xBF\n"[..])] {
        let f = arg(&d, name);
        std::fs::write(&f, bytes).unwrap();
        // It said "map needs --calibration CAL.toml …".
        let o = run(&["map", &f]);
        assert_fails_saying(&o, &format!("{name}: the file is empty"));
        let o = run(&["map", &f, "--bounded"]);
        assert_fails_saying(&o, &format!("{name}: the file is empty"));
    }
}

#[test]
fn a_survey_file_that_is_not_there_is_named_before_any_calibration_is_asked() {
    let d = tmp();
    let f = arg(&d, "typo.dat");
    // It said "map needs --calibration CAL.toml …" for a file that does not exist.
    let o = run(&["map", &f]);
    assert_fails_saying(&o, "typo.dat: No such file or directory");
}

/// Two strips under one line label (the logger's line button not pressed at a turn) go out
/// and back as one line: mapped, but said, not passed as one line without a word.
#[test]
fn two_strips_under_one_line_label_are_warned_of() {
    let d = tmp();
    let f = edited_site(&d, "one-label.dat", |l| {
        let mut fields: Vec<&str> = l.split('\t').collect();
        // The first two strips both labelled 1 (the labels run 1, 2, 3, …).
        if fields.get(5) == Some(&"2") {
            fields[5] = "1";
        }
        fields.join("\t")
    });
    // Held or streamed, it is said alike.
    for how in ["--in-memory", "--bounded"] {
        let o = run(&["map", &f, "--sensor-height", "0.8", how]);
        assert!(o.status.success(), "{how}: {}", text(&o));
        assert!(
            text(&o).contains("warning: line(s) 1 turn back on themselves"),
            "{how}: {}",
            text(&o)
        );
    }
    // The site as written is not.
    let o = run(&["map", &arg(&d, "site.dat"), "--sensor-height", "0.8"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!text(&o).contains("turn back"), "{}", text(&o));
}

#[test]
fn a_placed_map_whose_last_sidecar_fails_writes_none_of_its_files() {
    let d = tmp();
    let f = arg(&d, "site.dat");
    simulate("geometrics", &THREE, 0.0, 1, &f);
    let asc = arg(&d, "m.asc");
    std::fs::write(&asc, "yesterday's grid").unwrap();
    // The GeoJSON goes to a full disk, found only when writing it, after the grid and PNG.
    let Some(full) = full_disk_device(&d, "t.geojson") else {
        println!("cannot make a device node here: the full-disk case is not tried");
        return;
    };
    let o = run(&[
        "map",
        &f,
        "--origin",
        "500000,5000000",
        "--utm-zone",
        "33N",
        "--grid-out",
        &asc,
        "--png",
        &arg(&d, "m.png"),
        "--targets-geojson",
        full.to_str().unwrap(),
    ]);
    assert_fails_saying(&o, &format!("cannot write {}", full.display()));
    let grid_now = std::fs::read_to_string(&asc).unwrap();
    assert!(
        grid_now == "yesterday's grid",
        "a refused run replaced the grid"
    );
    for name in ["m.png", "m.prj", "m.pgw"] {
        assert!(!d.path().join(name).exists(), "a refused run wrote {name}");
    }
}
