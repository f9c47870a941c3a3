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
