//! Property tests of what reads bytes from outside: the line parser, the stream decoder and the
//! recording readers (LabVIEW .lvm and CSV). Arbitrary bytes never panic; good lines read back
//! with every digit.

use fluxmap::io::line::{LineError, parse_line};
use fluxmap::io::readers::{ReadOptions, parse_recording};
use fluxmap::io::source::LineDecoder;
use proptest::prelude::*;
use std::path::Path;

const LVM_HEAD: &str = "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n\
Decimal_Separator\t.\nMultiple_Headers\tYes\nX_Columns\tOne\nTime_Pref\tRelative\n***End_of_Header***\t\n\n\
Channels\t3\t\t\t\nSamples\t100\t100\t100\t\nDelta_X\t0.001\t0.001\t0.001\t\n***End_of_Header***\t\t\t\t\n\
X_Value\tUntitled\tUntitled 1\tUntitled 2\tComment\n";

fn finite() -> impl Strategy<Value = f64> {
    prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO
}

proptest! {
    #![proptest_config(crate::support::props::cases(2000))]

    #[test]
    fn line_parser_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let _ = parse_line(&bytes);
    }

    #[test]
    fn line_parser_never_panics_on_number_like_text(
        text in "[0-9eE+.,; \\t-]{0,60}|[0-9a-zA-Z.,\\t #-]{0,60}"
    ) {
        if let Ok(p) = parse_line(text.as_bytes()) {
            prop_assert!(p.values.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn every_digit_survives(values in prop::array::uniform4(finite()), sep in 0usize..4, with_t: bool) {
        let seps = [",", " ", "\t", " , "];
        let fields: Vec<String> = values.iter().map(|v| v.to_string()).collect();
        let line = if with_t { fields.join(seps[sep]) } else { fields[1..].join(seps[sep]) };
        let p = parse_line(line.as_bytes()).unwrap();
        prop_assert_eq!(p.values, [values[1], values[2], values[3]]);
        prop_assert_eq!(p.t, with_t.then_some(values[0]));
    }

}

proptest! {
    // Whole streams and files: fewer, longer cases.
    #![proptest_config(crate::support::props::cases(600))]

    #[test]
    fn decoder_never_panics_and_cuts_do_not_matter(
        bytes in prop::collection::vec(
            prop_oneof![any::<u8>(), Just(b'\n'), Just(b','), Just(b'1'), Just(b'.')], 0..3000),
        cuts in prop::collection::vec(0usize..3000, 0..20),
    ) {
        let mut whole = LineDecoder::new(1.0, Some(1e5), Some(100.0), 0.0);
        let mut a = Vec::new();
        whole.push(&bytes, 0.0, &mut a);
        whole.end_of_stream(0.0, &mut a);

        let mut pieces = LineDecoder::new(1.0, Some(1e5), Some(100.0), 0.0);
        let mut b = Vec::new();
        let mut cuts: Vec<usize> = cuts.into_iter().filter(|&c| c <= bytes.len()).collect();
        cuts.sort_unstable();
        let mut start = 0;
        for c in cuts.into_iter().chain([bytes.len()]) {
            pieces.push(&bytes[start..c], 0.0, &mut b);
            start = c;
        }
        pieces.end_of_stream(0.0, &mut b);
        prop_assert_eq!(a, b);
        prop_assert_eq!(whole.counts(), pieces.counts());
    }


    #[test]
    fn lvm_reader_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        let _ = parse_recording(&bytes, Path::new("fuzz.lvm"), &ReadOptions::default());
    }

    #[test]
    fn lvm_reader_never_panics_after_a_real_header(
        tail in prop::collection::vec(
            prop_oneof![any::<u8>(), Just(b'\t'), Just(b'\n'), Just(b'0'), Just(b'.'), Just(b'-')],
            0..2000),
        cut in 0usize..900,
    ) {
        let mut bytes = LVM_HEAD.as_bytes()[..cut.min(LVM_HEAD.len())].to_vec();
        bytes.extend_from_slice(&tail);
        let _ = parse_recording(&bytes, Path::new("fuzz.lvm"), &ReadOptions::default());
        let mut whole = LVM_HEAD.as_bytes().to_vec();
        whole.extend_from_slice(&tail);
        if let Ok(r) = parse_recording(&whole, Path::new("fuzz.lvm"), &ReadOptions::default()) {
            prop_assert!(r.samples.iter().all(|s| s.is_finite()));
        }
    }

    #[test]
    fn csv_reader_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..2000), header: bool) {
        let mut input = if header { b"t,x,y,z,marker\n".to_vec() } else { Vec::new() };
        input.extend_from_slice(&bytes);
        let _ = parse_recording(&input, Path::new("fuzz.csv"), &ReadOptions::default());
    }
}

#[test]
fn a_real_lvm_header_reads() {
    let mut text = LVM_HEAD.to_string();
    for i in 0..10 {
        text.push_str(&format!("{}\t{}.5\t-2\t3\t\n", i as f64 * 0.001, i));
    }
    let r = parse_recording(text.as_bytes(), Path::new("a.lvm"), &ReadOptions::default()).unwrap();
    assert_eq!(r.samples.len(), 10);
    assert_eq!(r.samples[9].raw, [9.5, -2.0, 3.0]);
}

#[test]
fn error_kinds_for_the_counters() {
    assert!(matches!(parse_line(b"1,2"), Err(LineError::Partial { .. })));
    assert!(matches!(
        parse_line(b"inf,2,3"),
        Err(LineError::NonFinite { .. })
    ));
}
