//! Batches of rotations: SoA quaternion batches, batch algebra, per-point application.
