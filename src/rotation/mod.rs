//! The scalar mathematics of the paper, f32 and f64, on glam types.
