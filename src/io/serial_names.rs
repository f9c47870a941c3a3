//! Sensor serials as directory names, one to one: two serials never share a calibration
//! history, and no serial names `.`, `..`, a hidden directory or a path.
//!
//! Bytes outside `[A-Za-z0-9._-]` are percent-encoded (`SN/1` → `SN%2F1`, `SN 1` → `SN%201`),
//! and so is a leading `.` (`..` → `%2E.`), so `%` in a name always starts an escape. The empty
//! serial keeps its old name `no-serial`; a serial that is literally `no-serial` has its first
//! byte escaped so the two stay apart. A name too long for a path component keeps a readable
//! prefix and ends in `~` and a 64-bit FNV-1a hash of the whole serial (`~` is always escaped
//! otherwise, so hashed names cannot meet plain ones). FNV-1a is written out here, not taken
//! from `std`'s `DefaultHasher`, whose algorithm may change between Rust releases: a directory
//! name must come out the same in every build, or a history would be lost on an upgrade.

/// The directory of sensors without a serial.
pub const NO_SERIAL: &str = "no-serial";

/// Longest name kept whole, bytes: under eCryptfs's 143-byte limit on a component, the
/// smallest in common use (ext4 and most others allow 255).
const MAX_NAME_BYTES: usize = 120;

/// Bytes of the readable prefix of a hashed name.
const HASHED_PREFIX_BYTES: usize = 100;

/// The directory name of `serial`'s calibration history.
pub fn serial_dir_name(serial: &str) -> String {
    if serial.is_empty() {
        return NO_SERIAL.to_string();
    }
    let mut name = String::with_capacity(serial.len());
    for (k, &b) in serial.as_bytes().iter().enumerate() {
        let plain = b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.');
        let escape = !plain || (k == 0 && b == b'.') || (k == 0 && serial == NO_SERIAL);
        if escape {
            name.push_str(&format!("%{b:02X}"));
        } else {
            name.push(b as char);
        }
    }
    if name.len() <= MAX_NAME_BYTES {
        return name;
    }
    // Cut before an escape that would be split (the name is ASCII: any byte is a boundary).
    let mut cut = HASHED_PREFIX_BYTES;
    if let Some(p) = name[cut - 2..cut].find('%') {
        cut = cut - 2 + p;
    }
    format!("{}~{:016x}", &name[..cut], fnv1a_64(serial.as_bytes()))
}

/// The serial a directory name stands for (None for a hashed name, whose end is not kept, or a
/// name that is not an encoding).
pub fn serial_of_dir_name(name: &str) -> Option<String> {
    if name == NO_SERIAL {
        return Some(String::new());
    }
    if name.contains('~') {
        return None;
    }
    let bytes = name.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = name.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// 64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3): small, fixed by its
/// definition, the same in every build.
pub fn fnv1a_64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_known_answers() {
        // The published test vectors of FNV-1a 64.
        assert_eq!(fnv1a_64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a_64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a_64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn names_are_one_to_one_and_safe() {
        let serials = [
            "SN/1",
            "SN 1",
            "SN_1",
            "..",
            ".",
            "SN\n1",
            "",
            "no-serial",
            "%2F",
            ".hidden",
            "SN42",
            "Zürich-7",
        ];
        let names: Vec<String> = serials.iter().map(|s| serial_dir_name(s)).collect();
        let unique: std::collections::BTreeSet<&String> = names.iter().collect();
        assert_eq!(unique.len(), serials.len(), "{names:?}");
        for n in &names {
            assert!(
                !n.starts_with('.') && !n.contains('/') && !n.is_empty(),
                "{n}"
            );
        }
        assert_eq!(
            serial_dir_name("SN42"),
            "SN42",
            "a plain serial keeps its name"
        );
        assert_eq!(serial_dir_name("SN/1"), "SN%2F1");
        assert_eq!(serial_dir_name(".."), "%2E.");
        assert_eq!(serial_dir_name(""), "no-serial");
        for s in serials {
            assert_eq!(serial_of_dir_name(&serial_dir_name(s)).as_deref(), Some(s));
        }
    }

    #[test]
    fn long_serials_are_hashed_within_a_component() {
        let a = "S".repeat(300);
        let b = format!("{}T", "S".repeat(299));
        let (na, nb) = (serial_dir_name(&a), serial_dir_name(&b));
        assert!(
            na.len() <= MAX_NAME_BYTES && nb.len() <= MAX_NAME_BYTES,
            "{na}"
        );
        assert_ne!(na, nb);
        assert!(na.starts_with("SSSS") && na.contains('~'));
        assert_eq!(serial_of_dir_name(&na), None);
        // A cut never splits an escape.
        let spaced = " ".repeat(200);
        let n = serial_dir_name(&spaced);
        let prefix = &n[..n.find('~').unwrap()];
        assert!(
            prefix.len().is_multiple_of(3)
                && prefix.chars().filter(|&c| c == '%').count() == prefix.len() / 3
        );
    }
}
