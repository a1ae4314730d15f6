//! Criterion benchmarks of prehension-core live in `benches/benches/` (`cargo bench`).
