//! Pure physical simulator: motion paths, field and dipoles, sensor model, signal chain.
//! Seeded and deterministic; no files, clocks or terminal.
