//! The first line of a session's CSV files (`samples.csv`, `events.csv`, `positions.csv`) as
//! every reader of them takes it: a UTF-8 byte order mark (a Windows editor saving the file)
//! and a CR ending are no part of it, so a file opened and saved there still reads.

/// `line` (one line, with or without its LF or CRLF) without a leading BOM and its ending.
pub fn header_text(line: &[u8]) -> &[u8] {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    crate::echo::strip_bom(line)
}

/// Whether `line` is the header `header`.
pub fn is_header(line: &[u8], header: &str) -> bool {
    header_text(line) == header.as_bytes()
}

/// `line` of a file's text without a leading BOM (for the first line, which may be a row).
pub fn without_bom(line: &str) -> &str {
    line.strip_prefix('\u{feff}').unwrap_or(line)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bom_and_a_crlf_are_no_part_of_the_header() {
        assert!(is_header(b"\xEF\xBB\xBFt,x,y,z\r\n", "t,x,y,z"));
        assert!(is_header(b"t,x,y,z\n", "t,x,y,z"));
        assert!(!is_header(b"t,x,y\n", "t,x,y,z"));
        assert_eq!(without_bom("\u{feff}t,utc_s"), "t,utc_s");
    }
}
