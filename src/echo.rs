//! What an error message may show of the user's input: a short, printable piece of the line
//! at fault, never a whole file (a CR-only file is one 6 MB "line") and never a file that is
//! not the one being parsed (a symlink to `/etc/shadow` given as a profile).
//!
//! Pure: formatting only, used by the readers (`io`) and the profile parsers alike.

/// The most characters of input an error message echoes.
pub const ECHO_CHARS: usize = 80;

/// The UTF-8 byte order mark some Windows tools put before the first header field.
pub const BOM: &[u8] = b"\xEF\xBB\xBF";

/// `bytes` without a leading UTF-8 byte order mark.
pub fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(BOM).unwrap_or(bytes)
}

/// A piece of input fit for a message: invalid UTF-8 replaced, control characters escaped
/// (`\r`, `\t`, `\0`, `\u{1b}` …, so a message cannot move the cursor or hide itself), and cut
/// to [`ECHO_CHARS`] characters with `…` when longer.
pub fn echo(bytes: &[u8]) -> String {
    // Never decode more than the few bytes that can be shown (4 bytes per char at most).
    let head = &bytes[..bytes.len().min(4 * ECHO_CHARS + 4)];
    let text = String::from_utf8_lossy(head);
    let mut out = String::new();
    for (shown, c) in text.chars().enumerate() {
        if shown >= ECHO_CHARS {
            out.push('…');
            return out;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if head.len() < bytes.len() {
        out.push('…');
    }
    out
}

/// A number for a message, short whatever its size: as `f64`'s `Display` writes it (with the
/// precision asked, `{:.2}`) within a sane magnitude, in `{:e}` beyond it, so a `--cell 1e-300`
/// or a reading of 1e300 is echoed as `1e-300`, `1e300`, not as 300 digits on the user's screen.
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

/// At or above this magnitude a number is written `1e15` (f64's digits run out at ~1e16).
const LARGE: f64 = 1e15;

/// Below this magnitude a number without a precision is written `1e-5`.
const SMALL: f64 = 1e-4;

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        let a = v.abs();
        // With a precision a small number is short already (`0.00`); a large one never is.
        let fixed =
            !v.is_finite() || a == 0.0 || (a < LARGE && (a >= SMALL || f.precision().is_some()));
        if fixed {
            return std::fmt::Display::fmt(&v, f);
        }
        match f.precision() {
            Some(p) => write!(f, "{v:.p$e}"),
            None => write!(f, "{v:e}"),
        }
    }
}

/// A TOML parse error of `text` (the file being read as a profile), told without echoing the
/// file: line and column, the parser's message and at most [`ECHO_CHARS`] of the offending
/// line. A file that is plainly not TOML (no line of it looks like `key = value`, `[table]` or
/// a comment) is said to be so and nothing of it is shown: it may be any file a path or a
/// symlink led to.
pub fn toml_error(e: &toml::de::Error, text: &str) -> String {
    if !looks_like_toml(text) {
        return "not a TOML file (no `key = value` line): is this the right path?".into();
    }
    let message = e.message().trim_end();
    let Some(span) = e.span() else {
        return message.to_string();
    };
    let at = span.start.min(text.len());
    let before = text.as_bytes()[..at].iter().rposition(|&b| b == b'\n');
    let line_start = before.map_or(0, |i| i + 1);
    let line_no = text.as_bytes()[..at]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1;
    let line_end = text[line_start..]
        .find('\n')
        .map_or(text.len(), |i| line_start + i);
    let line = &text.as_bytes()[line_start..line_end];
    let column = at - line_start + 1;
    format!(
        "line {line_no}, column {column}: {message}: `{}`",
        echo(line)
    )
}

/// True when some line of `text` has the shape of TOML: `key = value`, `[table]` or `# …`.
fn looks_like_toml(text: &str) -> bool {
    text.lines().map(str::trim).any(|l| {
        l.starts_with('#')
            || (l.starts_with('[') && l.ends_with(']'))
            || l.split_once('=').is_some_and(|(key, _)| {
                let key = key.trim();
                !key.is_empty()
                    && key.chars().all(|c| {
                        c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '"' | ' ')
                    })
            })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn echo_escapes_controls_and_cuts_long_input() {
        assert_eq!(echo(b"t,x\r0,1\x1b[2J"), "t,x\\r0,1\\u{1b}[2J");
        let long = "7".repeat(10_000);
        let e = echo(long.as_bytes());
        assert_eq!(e.chars().count(), ECHO_CHARS + 1);
        assert!(e.ends_with('…'));
        assert_eq!(echo(b"\xff1"), "\u{fffd}1");
        assert_eq!(echo(b""), "");
    }

    #[test]
    fn a_number_is_echoed_short_at_any_size() {
        assert_eq!(Num(1e300).to_string(), "1e300");
        assert_eq!(Num(-1e-300).to_string(), "-1e-300");
        assert_eq!(format!("{:.1}", Num(3.9e300)), "3.9e300");
        assert_eq!(format!("{:.2}", Num(1e-300)), "0.00");
        assert_eq!(Num(0.25).to_string(), "0.25");
        assert_eq!(Num(45000.0).to_string(), "45000");
        assert_eq!(Num(f64::NAN).to_string(), "NaN");
        assert_eq!(format!("{:+.3}", Num(0.5)), "+0.500");
        for v in [f64::MAX, f64::MIN_POSITIVE, 1e-310, 123456789012345678.0] {
            assert!(Num(v).to_string().len() <= 24, "{v:e}");
        }
    }

    #[test]
    fn a_bom_is_stripped_once() {
        assert_eq!(strip_bom(b"\xEF\xBB\xBFt,x"), b"t,x");
        assert_eq!(strip_bom(b"t,x"), b"t,x");
    }

    fn err_of(text: &str) -> String {
        let e = toml::from_str::<toml::Table>(text).unwrap_err();
        toml_error(&e, text)
    }

    #[test]
    fn a_file_that_is_not_toml_is_not_echoed() {
        let m = err_of("root:$6$secrethash:19000:0:99999:7:::\n");
        assert!(
            !m.contains("secret") && m.contains("not a TOML file"),
            "{m}"
        );
    }

    #[test]
    fn a_toml_error_names_line_and_column_and_shows_a_short_piece() {
        let text = format!("a = 1\nb = [1, {}\n", "2, ".repeat(1000));
        let m = err_of(&text);
        assert!(m.starts_with("line 2, column"), "{m}");
        assert!(m.chars().count() < 200, "{m}");
        assert!(!m.contains('\n'), "{m}");
    }
}
