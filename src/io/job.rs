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
    #[allow(dead_code)]
    pub(crate) precision: Option<u8>,
}

impl Job<'_> {
    /// An error once the interrupt flag is set; checked once per chunk.
    pub(crate) fn check_interrupted(&self) -> Result<()> {
        match self.interrupt {
            Some(f) if f.load(Ordering::Relaxed) => Err(Error::io(
                "stopped",
                std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted"),
            )),
            _ => Ok(()),
        }
    }
}
