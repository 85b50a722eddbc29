//! The fROM fitted to recordings (the maths are the `from` crate): one recording's model
//! as JSON and its grid as Parquet (`from fit`, `from grid`), and every user of a raw
//! study fitted (docs/from.md).

pub mod grid_parquet;
pub mod model;
pub mod study;
