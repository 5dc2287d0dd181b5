//! SIMD tier detection (once, cached) and the `#[target_feature]` entry points.
