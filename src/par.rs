//! The rayon driver over the sequential dispatched path.
