//! Property-test settings shared by the binaries.

use proptest::test_runner::{Config, FileFailurePersistence};

/// A property run over `cases` cases whose failures are kept beside the test's source file
/// (`never_panics.rs` → `never_panics.proptest-regressions`) and re-run first next time. Stated
/// because proptest's default looks for a `main.rs` above the source, which a module of a
/// `tests/<binary>/main.rs` now has, and would move the kept seeds to another folder.
pub fn cases(cases: u32) -> Config {
    Config {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..Config::with_cases(cases)
    }
}
