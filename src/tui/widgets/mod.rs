//! Widgets of the field workflow. Each only reads what it is given.

pub mod ascii;
pub mod bars;
pub mod gauge;
pub mod map;
pub mod spark;
pub mod sphere;
