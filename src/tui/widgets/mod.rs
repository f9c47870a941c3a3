//! Widgets of the field screens. Each only reads what it is given.

pub mod bars;
pub mod gauge;
pub mod spark;
pub mod sphere;
