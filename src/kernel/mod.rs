//! Pure block kernels: no threads, no CPU detection, no unsafe.
