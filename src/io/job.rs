//! One job value handed through the formats: what to read, where to write, what to apply.

use super::transform::ChunkTransform;
use crate::{Error, Result};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Everything a format's rewrite needs besides the output file handle itself.
#[derive(Clone, Copy)]
pub(crate) struct Job<'a> {
    pub(crate) input: &'a Path,
    /// The hidden temporary the output goes to (for error messages).
    pub(crate) temp: &'a Path,
    pub(crate) t: &'a dyn ChunkTransform,
    /// Points per chunk (memory use is proportional to it).
    pub(crate) chunk: usize,
    /// Called after each chunk with the number of points done so far.
    pub(crate) progress: &'a (dyn Fn(u64) + Sync),
    /// Set (by a signal handler, say) to stop at the next chunk.
    pub(crate) interrupt: Option<&'a AtomicBool>,
    /// Decimal places of x y z in text output; `None` is lossless (shortest round trip).
    pub(crate) precision: Option<u8>,
}

impl Job<'_> {
    /// An error once the interrupt flag is set; checked once per chunk.
    pub(crate) fn check_interrupted(&self) -> Result<()> {
        match self.interrupt {
            Some(f) if f.load(Ordering::Relaxed) => Err(interrupted()),
            _ => Ok(()),
        }
    }
}

/// The interrupt check, placed on the one seam every chunk of every format goes through:
/// a [`ChunkTransform`] that fails once the flag is set, before touching the chunk.
pub(crate) struct Interruptible<'a> {
    pub(crate) inner: &'a dyn ChunkTransform,
    pub(crate) flag: &'a AtomicBool,
}

impl Interruptible<'_> {
    fn check(&self) -> Result<()> {
        if self.flag.load(Ordering::Relaxed) { Err(interrupted()) } else { Ok(()) }
    }
}

/// The error of a run stopped by its interrupt flag.
pub(crate) fn interrupted() -> Error {
    Error::io("stopped", std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted"))
}

impl ChunkTransform for Interruptible<'_> {
    fn apply_f32(&self, x: &mut [f32], y: &mut [f32], z: &mut [f32]) -> Result<()> {
        self.check()?;
        self.inner.apply_f32(x, y, z)
    }
    fn apply_f64(&self, x: &mut [f64], y: &mut [f64], z: &mut [f64]) -> Result<()> {
        self.check()?;
        self.inner.apply_f64(x, y, z)
    }
    fn apply_normals_f32(&self, x: &mut [f32], y: &mut [f32], z: &mut [f32]) -> Result<()> {
        self.check()?;
        self.inner.apply_normals_f32(x, y, z)
    }
    fn apply_normals_f64(&self, x: &mut [f64], y: &mut [f64], z: &mut [f64]) -> Result<()> {
        self.check()?;
        self.inner.apply_normals_f64(x, y, z)
    }
    fn affine(&self) -> [f64; 12] {
        self.inner.affine()
    }
    fn time_field(&self) -> Option<&str> {
        self.inner.time_field()
    }
    fn apply_timed_f64(
        &self,
        t: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
    ) -> Result<()> {
        self.check()?;
        self.inner.apply_timed_f64(t, x, y, z)
    }
    fn apply_timed_normals_f64(
        &self,
        t: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
    ) -> Result<()> {
        self.check()?;
        self.inner.apply_timed_normals_f64(t, x, y, z)
    }
}
