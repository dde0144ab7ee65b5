//! The fuzz targets of fuzz/fuzz_targets/*.rs; their bodies are in `targets.rs`, which
//! tests/fuzz.rs also compiles to replay the committed seeds and findings on stable.

mod targets;

pub use targets::{predict, read_ngsim, reader};
