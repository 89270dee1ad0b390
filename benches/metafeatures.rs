//! Criterion bench (being written by its room owner).
fn main() {}
