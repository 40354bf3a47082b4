//! The measurement programs' shared helpers. The programs themselves are `src/bin/*.rs`
//! (`cargo run --release -p pamd-lab --bin NAME -- ...`); each says in its header what it
//! measures and how to run it. The product never depends on this crate.

pub mod offline;
pub mod seeds;
pub mod servos;
