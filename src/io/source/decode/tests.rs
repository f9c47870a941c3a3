//! The line decoder on streams cut anywhere, torn, stray and header lines among them.

use super::*;

fn decode(chunks: &[&[u8]], d: &mut LineDecoder) -> Vec<Sample> {
    let mut out = Vec::new();
    for c in chunks {
        d.push(c, 0.0, &mut out);
    }
    out
}

/// The samples of a whole stream, its end included.
fn decode_to_end(chunks: &[&[u8]], d: &mut LineDecoder) -> Vec<Sample> {
    let mut out = decode(chunks, d);
    d.end_of_stream(0.0, &mut out);
    out
}

/// The reasons and texts of the lines rejected so far.
fn rejected(d: &mut LineDecoder) -> Vec<(String, String)> {
    d.take_rejected()
        .into_iter()
        .map(|r| (r.reason, String::from_utf8_lossy(&r.line).into_owned()))
        .collect()
}

#[test]
fn lines_split_anywhere_are_joined() {
    let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
    let out = decode_to_end(&[b"1.25,2", b".5,3\n4,5", b",6\n7,8,9", b"\n"], &mut d);
    let raw: Vec<_> = out.iter().map(|s| s.raw).collect();
    assert_eq!(
        raw,
        vec![[1.25, 2.5, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
    );
    let t: Vec<_> = out.iter().map(|s| s.t).collect();
    assert_eq!(t, vec![0.0, 0.1, 0.2]);
    assert_eq!(d.counts().lines, 3);
}

#[test]
fn units_range_and_counts() {
    // uT in, range 100 uT
    let mut d = LineDecoder::new(1000.0, Some(100_000.0), None, 0.0);
    let text = b"t,x,y,z\n0.5,1,2,3\n0.6,100,0,0\n0.7,nan,1,1\n0.8,1,2\n0.9,a,b,c\n1.0,-4,5,6\n1.1,7,8\n1.2,7";
    let out = decode_to_end(&[text], &mut d);
    assert_eq!(out.len(), 2);
    assert_eq!(out[0], Sample::new(0.5, [1000.0, 2000.0, 3000.0]));
    assert_eq!(out[1], Sample::new(1.0, [-4000.0, 5000.0, 6000.0]));
    let c = d.counts();
    assert_eq!(
        c,
        LineCounts {
            lines: 8,
            malformed: 1,
            partial: 3,
            non_finite: 1,
            saturated: 1,
            headers: 1,
            before_open: 0,
        }
    );
    // Every line but the two samples and the header (the stream's layout, counted) is
    // kept, each as it came; a line of an odd layout is kept once the next line of numbers
    // has judged it (after any line of no numbers between them), each with its own
    // arrival time.
    let kept: Vec<String> = rejected(&mut d).into_iter().map(|(_, l)| l).collect();
    assert_eq!(
        kept,
        [
            "0.6,100,0,0",
            "0.7,nan,1,1",
            "0.9,a,b,c",
            "0.8,1,2",
            "1.2,7",
            "1.1,7,8"
        ]
    );
}

#[test]
fn volts_are_scaled_by_the_profile() {
    let text = "name = \"v\"\nmodel = \"analogue\"\nunits = \"V\"\nscaling_mv_per_ut = 50.0\nrange_nt = 200000.0\n";
    let profile = SensorProfile::from_toml_str(text, "v.toml").unwrap();
    let mut d = LineDecoder::for_profile(&profile, &SourceOptions::default()).unwrap();
    let mut out = Vec::new();
    // 50 mV/uT: 2.25 V is 45 uT; 10 V is 200 uT, the range.
    d.push(b"0,2.25,-0.5,0.05\n1,10,0,0\n", 0.0, &mut out);
    d.end_of_stream(0.0, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].raw, [45_000.0, -10_000.0, 1_000.0]);
    assert_eq!(d.counts().saturated, 1);
}

#[test]
fn overlong_junk_is_one_malformed_line() {
    let mut d = LineDecoder::new(1.0, None, None, 0.0);
    let junk = vec![0xAAu8; 5000];
    let out = decode_to_end(&[&junk, &junk, b"\n1,2,3\n"], &mut d);
    assert_eq!(out.len(), 1);
    assert_eq!(d.counts().malformed, 1);
    let kept = d.take_rejected();
    assert_eq!(kept.len(), 1);
    assert_eq!(kept[0].line, vec![0xAAu8; MAX_LINE_BYTES]);
    assert!(kept[0].reason.contains("overlong"), "{}", kept[0].reason);
}

#[test]
fn fragment_after_open_is_skipped_and_clock_jumps_the_gap() {
    let mut d = LineDecoder::new(1.0, None, Some(100.0), 5.0);
    d.skip_to_next_line();
    let out = decode_to_end(&[b"45.6,7,8\n1,2,3\n"], &mut d);
    assert_eq!(out, vec![Sample::new(5.0, [1.0, 2.0, 3.0])]);
    assert_eq!(d.counts().partial, 1);
    let kept = rejected(&mut d);
    assert_eq!(kept.len(), 1);
    assert_eq!(kept[0].1, "45.6,7,8");
    assert!(kept[0].0.starts_with("fragment"), "{kept:?}");
    d.resync_clock(2.0);
    let out = decode_to_end(&[b"1,2,3\n"], &mut d);
    assert_eq!(out[0].t, 5.0 + 2.0);
}

#[test]
fn arrival_time_without_rate() {
    let mut d = LineDecoder::new(1.0, None, None, 10.0);
    let mut out = Vec::new();
    d.push(b"1,2,3\n", 0.25, &mut out);
    d.end_of_stream(0.5, &mut out);
    assert_eq!(out[0].t, 10.25);
}

/// `n` lines `t,x,y,z` from `t0` (`with_time`) or `x,y,z`.
fn good_lines(n: usize, with_time: bool) -> String {
    (0..n)
        .map(|i| {
            let xyz = format!("{},-3000,40000", 20000 + i);
            if with_time {
                format!("{},{xyz}\n", i as f64 * 0.01)
            } else {
                format!("{xyz}\n")
            }
        })
        .collect()
}

#[test]
fn a_torn_first_line_of_three_fields_costs_only_itself() {
    let mut d = LineDecoder::new(1.0, None, None, 0.0);
    let text = format!("5.2,-20000.5,40000\n{}", good_lines(100, true));
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    assert_eq!(out.len(), 100);
    assert_eq!(out[0].t, 0.0);
    assert_eq!(d.counts().partial, 1);
    let kept = rejected(&mut d);
    assert_eq!(kept.len(), 1);
    assert_eq!(kept[0].1, "5.2,-20000.5,40000");
    assert!(kept[0].0.starts_with("torn line: 3 fields"), "{kept:?}");
}

#[test]
fn a_stray_first_line_of_four_fields_costs_only_itself() {
    let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
    let text = format!("1,2,3,4\n{}", good_lines(100, false));
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    assert_eq!(out.len(), 100);
    assert_eq!((out[0].t, out[99].t), (0.0, 0.99));
    assert_eq!(d.counts().malformed, 1);
    assert!(rejected(&mut d)[0].0.starts_with("stray line: 4 fields"));
}

#[test]
fn a_lone_odd_line_mid_stream_is_rejected_and_a_new_layout_is_taken() {
    let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
    // A t,x,y,z stream with one line that lost its first field, then two in x,y,z: the
    // device switched format.
    let text = b"0,1,2,3\n0.1,1,2,3\n1,2,3\n0.3,1,2,3\n4,5,6\n7,8,9\n";
    let out = decode_to_end(&[text], &mut d);
    let t: Vec<f64> = out.iter().map(|s| s.t).collect();
    assert_eq!(t, [0.0, 0.1, 0.3, 0.0, 0.1]);
    assert_eq!(rejected(&mut d)[0].1, "1,2,3");
    assert_eq!(d.counts().partial, 1);
}

#[test]
fn the_header_decides_the_layout() {
    let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
    let out = decode_to_end(&[b"x,y,z\n1,2,3\n0.1,1,2,3\n4,5,6\n"], &mut d);
    assert_eq!(out.len(), 2);
    let kept = rejected(&mut d);
    assert_eq!(kept.len(), 1, "the header is no reject: {kept:?}");
    assert_eq!(kept[0].1, "0.1,1,2,3");
    assert_eq!(d.counts().malformed, 1);
    assert_eq!(d.counts().headers, 1);
}

#[test]
fn a_header_like_line_mid_stream_costs_nothing_after_it() {
    // A t,x,y,z stream; someone's `x,y,z` (a restarted logger's header) in the middle.
    let mut text = String::new();
    for i in 0..50 {
        text.push_str(&format!("{}.0,1,2,3\n", i));
    }
    text.push_str("x,y,z\n");
    for i in 50..100 {
        text.push_str(&format!("{}.0,1,2,3\n", i));
    }
    let mut d = LineDecoder::new(1.0, None, None, 0.0);
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    assert_eq!(out.len(), 100, "every t,x,y,z line is a sample");
    let kept = rejected(&mut d);
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert_eq!(kept[0].1, "x,y,z");
    assert!(kept[0].0.contains("after the data began"), "{kept:?}");
    assert_eq!(d.counts().headers, 0);
}

#[test]
fn a_header_after_comments_or_a_fragment_is_the_streams() {
    for text in [
        &b"# logger v2
t,x,y,z
0,1,2,3
0.1,1,2,3
"[..],
        b"t,x,y,z
0,1,2,3
0.1,1,2,3
",
    ] {
        let mut d = LineDecoder::new(1.0, None, None, 0.0);
        assert_eq!(decode_to_end(&[text], &mut d).len(), 2);
        assert_eq!(d.counts().headers, 1);
        let kept = rejected(&mut d);
        assert!(kept.iter().all(|(_, l)| !l.contains("t,x,y,z")), "{kept:?}");
    }
    // A port opened mid-line: the fragment is kept, the header after it is the stream's.
    let mut d = LineDecoder::new(1.0, None, None, 0.0);
    d.skip_to_next_line();
    let out = decode_to_end(
        &[b"5,1,2,3
t,x,y,z
0,1,2,3
0.1,1,2,3
"],
        &mut d,
    );
    assert_eq!(out.len(), 2);
    assert_eq!(d.counts().headers, 1);
    assert_eq!(rejected(&mut d).len(), 1, "the fragment");
}

#[test]
fn after_a_reconnect_a_line_of_the_known_layout_is_taken_at_once() {
    let mut d = LineDecoder::new(1.0, None, None, 0.0);
    // Enough lines for the stream's shape to be learned: only the layout could hold the next.
    let mut text = good_lines(300, true);
    text.push_str("0.2,1");
    let mut out = decode(&[text.as_bytes()], &mut d);
    d.end_of_stream(0.0, &mut out);
    assert_eq!(out.len(), 300);
    d.push(b"3.1,20300,-3000,40000\n", 0.0, &mut out);
    assert_eq!(out.len(), 301, "held although it agrees with the stream");
    assert_eq!(rejected(&mut d)[0].1, "0.2,1");
}

/// A small deterministic generator (the tests need no rand).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        self.0 >> 33
    }

    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() as f64 / (1u64 << 31) as f64)
    }
}

/// `line` cut at a random place inside its last field, at least its first two bytes kept (a
/// lone `-` is no number at all, rejected anyway).
fn torn_in_last_field(line: &str, rng: &mut Lcg) -> String {
    let start = line.rfind(',').map_or(0, |c| c + 1);
    let keep = 2 + (rng.next() as usize) % (line.len() - start - 2);
    line[..start + keep].to_string()
}

/// Seen with a pty sensor sending `12.34567,20123.456,-3456.789,-24567.123`: a line that lost
/// its end inside the last field (`…,-3456.789,-24`) still has four numbers, and 17 of 2,000 such
/// lines became samples with z wrong by tens of thousands of nT. The stream's lines all carry
/// three decimals in z: one with fewer is torn, kept as a reject naming the field.
#[test]
fn a_line_torn_inside_its_last_field_is_a_reject_naming_the_field() {
    let mut rng = Lcg(15);
    let mut text = String::new();
    let mut good_z = Vec::new();
    let mut torn = Vec::new();
    for k in 0..4300 {
        let line = format!(
            "{:.5},{:.3},{:.3},{:.3}",
            k as f64 / 3000.0 + 12.0,
            rng.range(-30_000.0, 30_000.0),
            rng.range(-30_000.0, 30_000.0),
            rng.range(-30_000.0, 30_000.0)
        );
        good_z.push(line.rsplit(',').next().unwrap().parse::<f64>().unwrap());
        text.push_str(&line);
        text.push('\n');
        // Torn lines within the first 256 are learned from (see the next test); here the link
        // goes bad after them, and then badly: one line in three torn.
        if k >= 300 && k % 2 == 0 {
            let t = torn_in_last_field(&line, &mut rng);
            text.push_str(&t);
            text.push('\n');
            torn.push(t);
        }
    }
    assert_eq!(torn.len(), 2000);
    let mut d = LineDecoder::new(1.0, None, None, 0.0);
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    let z: Vec<f64> = out.iter().map(|s| s.raw[2]).collect();
    assert_eq!(out.len(), good_z.len(), "torn lines became samples");
    assert_eq!(z, good_z, "every sample is a line the sensor sent whole");
    let kept = rejected(&mut d);
    let kept_lines: Vec<&str> = kept.iter().map(|(_, l)| l.as_str()).collect();
    assert_eq!(kept_lines, torn, "every torn line is kept, in order");
    let by_shape = kept
        .iter()
        .filter(|(r, _)| r.starts_with("torn line: field z has"))
        .count();
    assert!(
        by_shape > 1500,
        "{by_shape} named by the rule; {:?}",
        &kept[..3]
    );
    assert!(
        kept.iter().any(|(r, _)| r
            == "torn line: field z has 0 decimals where this sensor's lines have 3"),
        "{:?}",
        &kept[..5]
    );
    assert_eq!(d.counts().partial + d.counts().malformed, 2000);
}

/// A sensor sending counts has no decimals to lose: a last field whose digits drop by two or
/// more while its value jumps far beyond the stream's steps is torn; a value that passes
/// through zero step by step is not.
#[test]
fn a_torn_count_is_a_reject_and_a_slow_zero_crossing_is_not() {
    let mut text = String::new();
    let mut sent = 0;
    for k in 0..700i64 {
        // z rises from -24567 by 50 counts a line: it passes through zero near line 491.
        let z = -24_567 + 50 * k;
        text.push_str(&format!("{},{},{z}\n", 20_123 + k % 7, -3_456 - k % 5));
        sent += 1;
        if k == 300 {
            // …,-9567 torn to …,-95.
            text.push_str(&format!("{},{},-95\n", 20_123 + k % 7, -3_456 - k % 5));
        }
    }
    let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    assert_eq!(out.len(), sent);
    let kept = rejected(&mut d);
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert!(
        kept[0]
            .0
            .starts_with("torn line: field z has 2 digits where the line before had 4"),
        "{kept:?}"
    );
}

/// A writer of the shortest round trip drops trailing zeros: its decimals vary from the start,
/// and no line of it is judged by its decimals.
#[test]
fn a_stream_whose_decimals_vary_is_not_judged_by_them() {
    let mut rng = Lcg(7);
    let mut text = String::new();
    for _ in 0..5000 {
        let v: Vec<f64> = (0..3)
            .map(|_| (rng.range(-50_000.0, 50_000.0) * 1000.0).round() / 1000.0)
            .collect();
        text.push_str(&format!("{},{},{}\n", v[0], v[1], v[2]));
    }
    let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    assert_eq!((out.len(), rejected(&mut d).len()), (5000, 0));
}

/// Such a writer whose first hundred lines all happened to carry three decimals: the shape is
/// learned from more lines than that, and none of its lines is judged.
#[test]
fn a_writer_that_looked_fixed_at_first_is_not_judged() {
    let mut rng = Lcg(9);
    let mut text = String::new();
    for k in 0..5000 {
        let mut millis = rng.range(-50_000_000.0, 50_000_000.0).round() as i64;
        if k < 100 && millis % 10 == 0 {
            millis += 1;
        }
        text.push_str(&format!("1.5,2.5,{}\n", millis as f64 / 1000.0));
    }
    let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    assert_eq!((out.len(), rejected(&mut d).len()), (5000, 0));
}

/// A few lines torn while the shape is learned do not hide it: the later ones are caught, and
/// so are they (held until the shape is learned, then judged by it).
#[test]
fn lines_torn_while_the_shape_is_learned_do_not_hide_it() {
    let mut text = String::new();
    for k in 0..1000 {
        let z = format!("{:.3}", -24_567.123 + k as f64 * 0.25);
        let torn = [0, 40, 90, 200, 600, 900].contains(&k);
        let z = if torn { &z[..3] } else { &z[..] };
        text.push_str(&format!("20123.456,-3456.789,{z}\n"));
    }
    let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    let kept = rejected(&mut d);
    assert_eq!(out.len(), 994, "{kept:?}");
    assert_eq!(kept.len(), 6);
    assert!(kept.iter().all(|(r, l)| l.ends_with(",-24")
        && r == "torn line: field z has 0 decimals where this sensor's lines have 3"));
    assert_eq!(d.counts().partial, 6);
    assert_eq!(
        (out[0].t, out[993].t),
        (0.0, 9.93),
        "stamped in order, none left out"
    );
}

/// A byte lost inside the integer part or the sign among a stream's first lines (its very
/// first included), seen before its steps are known: judged once they are, as later ones.
/// A stream that ends before 256 lines has its lines judged by what it showed.
#[test]
fn a_byte_lost_inside_a_field_among_the_first_lines_is_a_reject() {
    for (n, chunk) in [(600, 7), (600, 4096), (150, 100)] {
        let mut text = String::new();
        let mut sent = Vec::new();
        for k in 0..n {
            let z = -24_567.123 + 0.01 * (k % 7) as f64;
            let line = format!(
                "{:.3},{:.3},{z:.3}",
                20_123.4 - k as f64 * 0.5,
                0.7 - 0.01 * k as f64
            );
            let line = match k {
                0 => line.replacen(",-2456", ",-256", 1),
                3 => line.replacen(",-2456", ",2456", 1),
                60 => line.replacen("20", "2", 1),
                _ => {
                    sent.push(line.clone());
                    line
                }
            };
            text.push_str(&line);
            text.push('\n');
        }
        let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
        let chunks: Vec<&[u8]> = text.as_bytes().chunks(chunk).collect();
        let out = decode_to_end(&chunks, &mut d);
        let kept = rejected(&mut d);
        assert_eq!(out.len(), sent.len(), "{n} lines: {kept:?}");
        assert_eq!(kept.len(), 3, "{n} lines: {kept:?}");
        assert!(
            kept[0].0.starts_with("torn line: field z has 4 digits"),
            "{kept:?}"
        );
        assert!(
            kept[1]
                .0
                .starts_with("torn line: field z has the other sign"),
            "{kept:?}"
        );
        assert!(
            kept[2].0.starts_with("torn line: field x has 4 digits"),
            "{kept:?}"
        );
    }
}

/// A live stream that pauses while its shape is learned: the lines held are not held without
/// end; they come out (judged if enough came to judge by) when the pause is seen.
#[test]
fn lines_held_for_the_shape_come_out_when_the_stream_pauses() {
    let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
    let mut out = Vec::new();
    d.push(good_lines(20, false).as_bytes(), 0.0, &mut out);
    d.idle(0.1, &mut out);
    assert_eq!(out.len(), 0, "held while the stream flows");
    d.idle(1.0, &mut out);
    assert_eq!(out.len(), 20, "out once it paused");
    assert_eq!(out[19].t, 1.9);
}

/// A 10 Hz sensor that never pauses: its first 256 lines would be 25 s off the screen while
/// the shape is learned. They are held a second at most, then taken.
#[test]
fn a_slow_sensor_s_lines_are_held_a_second_at_most() {
    let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
    let mut out = Vec::new();
    let lines = good_lines(30, false);
    for (i, line) in lines.lines().enumerate() {
        d.push(format!("{line}\n").as_bytes(), i as f64 * 0.1, &mut out);
        if i == 5 {
            assert_eq!(out.len(), 0, "held for the shape within the second");
        }
    }
    assert!(out.len() >= 20, "{} of 30 lines out after 3 s", out.len());
}

/// A port opened with 3 lines and half a line waiting: the first (a fragment, most likely) and
/// the two whole ones after it are kept, the half-sent one is a sample, however the bytes come.
#[test]
fn lines_that_waited_in_the_port_are_kept_as_sent_before_the_open() {
    let waiting = b"1,2,3\n4,5,6\nx,y,z\n# note\n7,8,9\n10,1";
    let after = b"1,12\n13,14,15\n";
    for cut in [1, 7, waiting.len()] {
        let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
        d.set_aside_waiting(waiting.len());
        let mut stream = waiting.to_vec();
        stream.extend_from_slice(after);
        let (a, b) = stream.split_at(cut);
        let out = decode_to_end(&[a, b], &mut d);
        let raw: Vec<[f64; 3]> = out.iter().map(|s| s.raw).collect();
        assert_eq!(
            raw,
            [[10.0, 11.0, 12.0], [13.0, 14.0, 15.0]],
            "cut at {cut}"
        );
        let kept = rejected(&mut d);
        let lines: Vec<&str> = kept.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(lines, ["1,2,3", "4,5,6", "# note", "7,8,9"], "cut at {cut}");
        assert!(kept[0].0.starts_with("fragment"));
        assert!(
            kept[1].0.starts_with("waiting in the port when it opened"),
            "{kept:?}"
        );
        assert_eq!(kept[2].0, "comment line");
        assert_eq!(d.counts().before_open, 2);
        assert_eq!(d.counts().headers, 1);
    }
}

/// A sensor that starts to print fewer decimals (a setting changed) departs on every line: a
/// few are kept as rejects, then its lines are learned anew and are samples again.
#[test]
fn a_sensor_that_prints_anew_costs_a_few_lines_not_the_rest() {
    let mut text = String::new();
    for k in 0..2000 {
        let z = -24_567.123 + k as f64 * 0.25;
        let z = if k < 500 {
            format!("{z:.3}")
        } else {
            format!("{z:.1}")
        };
        text.push_str(&format!("20123.456,-3456.789,{z}\n"));
    }
    let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    let kept = rejected(&mut d);
    assert_eq!(kept.len(), 7, "{kept:?}");
    assert_eq!(out.len(), 1993);
    assert!(
        kept[0]
            .0
            .contains("field z has 1 decimal where this sensor's lines have 3")
    );
}

/// A UART overrun drops a byte anywhere, not only at the end: `-24567.123` standing as
/// `-2567.123` (an integer digit lost) or `24567.123` (the sign lost) keeps its decimals and
/// parsed as a sample 22,000 or 49,000 nT off. Seen with `record --source file:`. A field that
/// crosses 10000 (`10000.100` to `9999.900`) or zero step by step is no tear.
#[test]
fn a_byte_lost_inside_a_decimal_field_is_a_reject_and_a_slow_crossing_is_not() {
    let mut text = String::new();
    let mut sent = 0;
    for k in 0..600 {
        let x = 10_050.0 - 0.2 * k as f64; // through 10000 at k = 250..
        let y = 0.5 - 0.002 * k as f64; // through zero at k = 250
        let z = -24_567.123 + 0.01 * (k % 7) as f64;
        let line = format!("{:.2},{x:.3},{y:.3},{z:.3}", k as f64 * 0.01);
        let line = match k {
            400 => line.replacen(",-2456", ",-256", 1),
            410 => line.replacen(",-2456", ",2456", 1),
            _ => {
                sent += 1;
                line
            }
        };
        text.push_str(&line);
        text.push('\n');
    }
    let mut d = LineDecoder::new(1.0, None, None, 0.0);
    let out = decode_to_end(&[text.as_bytes()], &mut d);
    let kept = rejected(&mut d);
    assert_eq!(out.len(), sent, "{kept:?}");
    assert_eq!(kept.len(), 2, "{kept:?}");
    assert!(
        kept.iter()
            .all(|(r, _)| r.starts_with("torn line: field z")),
        "{kept:?}"
    );
}
