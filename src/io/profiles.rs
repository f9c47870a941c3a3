//! Finding sensor profiles: the shipped ones by short name (embedded), or a TOML file by path.

use crate::profile::{ProfileError, SensorProfile};
use std::path::Path;

/// The profiles shipped in `profiles/`, embedded so the binary works from anywhere.
pub const SHIPPED: [(&str, &str); 3] = [
    (
        "mag649",
        include_str!("../../profiles/bartington-mag649.toml"),
    ),
    (
        "mag648",
        include_str!("../../profiles/bartington-mag648.toml"),
    ),
    ("generic", include_str!("../../profiles/generic.toml")),
];

/// A shipped profile by short name (`mag649`, `mag648`, `generic`).
pub fn shipped(name: &str) -> Option<SensorProfile> {
    SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .and_then(|(n, text)| SensorProfile::from_toml_str(text, n).ok())
}

/// A profile by short name or by path to a TOML file.
pub fn resolve_sensor(name_or_path: &str) -> Result<SensorProfile, ProfileError> {
    if let Some(p) = shipped(name_or_path) {
        return Ok(p);
    }
    let path = Path::new(name_or_path);
    if path.exists() {
        let text = std::fs::read_to_string(path).map_err(|e| ProfileError::Parse {
            source_name: name_or_path.to_string(),
            reason: e.to_string(),
        })?;
        return SensorProfile::from_toml_str(&text, name_or_path);
    }
    let names: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
    Err(ProfileError::Parse {
        source_name: name_or_path.to_string(),
        reason: format!(
            "no such sensor profile: use one of {} or a path to a .toml file",
            names.join(", ")
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_profiles_parse() {
        for (name, _) in SHIPPED {
            let p = shipped(name).unwrap_or_else(|| panic!("{name} does not parse"));
            assert_eq!(p.name, name);
        }
        assert_eq!(shipped("mag648").unwrap().bandwidth_hz, Some(30.0));
    }

    #[test]
    fn unknown_name_lists_the_shipped_ones() {
        let e = resolve_sensor("mag999").unwrap_err().to_string();
        assert!(e.contains("mag649") && e.contains("mag999"), "{e}");
    }
}
