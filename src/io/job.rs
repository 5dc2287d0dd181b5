//! One job value handed through the formats: what to read, where to write, what to apply.

use super::transform::ChunkTransform;
use crate::{Error, ErrorKind, Result};
use std::fs::File;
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

/// Fixed-size records rewritten in place: `count` records of `len` bytes from byte `from`
/// of `input`, written to byte `to` of `output` (the records keep their size).
pub(crate) struct FixedRecords<'a> {
    pub(crate) input: &'a File,
    pub(crate) from: u64,
    pub(crate) output: &'a File,
    pub(crate) to: u64,
    pub(crate) len: u64,
    pub(crate) count: u64,
}

/// Whether [`Job::rewrite_fixed`] runs on this platform (positional reads and writes).
pub(crate) const POSITIONAL: bool = cfg!(any(unix, windows));

/// Bytes of records a worker of the positional pass takes at a time: its buffer stays in
/// its core's L2 cache (512 KiB on the Zen 3 this was measured on) from the read through
/// the transform to the write.
const PART_BYTES: u64 = 256 << 10;

impl Job<'_> {
    /// The positional pass over fixed-size records (uncompressed LAS, binary PLY): each
    /// worker claims the next part of the records, reads it at its offset (`pread`), hands
    /// it to `part` (with the worker's own `state` and the index of its first record) to be
    /// changed in its own buffer, and writes it at the same place in the output (`pwrite`).
    /// So reading, transforming and writing overlap across the workers with no hand-off
    /// between threads: on a loaded machine every wake-up of a pipeline stage waited
    /// milliseconds for a core, and on tmpfs the writes, which allocate the output's pages,
    /// are most of the time and are serialized by the file's lock anyway. Returns the
    /// workers' states. The error reported is the first in file order: a failed part stops
    /// the claiming of later parts, and the earlier ones, already claimed, finish and may
    /// report an error of their own first.
    pub(crate) fn rewrite_fixed<S: Send>(
        &self,
        r: &FixedRecords<'_>,
        state: impl Fn() -> S + Sync,
        part: impl Fn(&mut S, u64, &mut [u8]) -> Result<()> + Sync,
    ) -> Result<Vec<S>> {
        use rayon::prelude::*;
        use std::sync::Mutex;
        use std::sync::atomic::AtomicU64;
        let len = r.len.max(1);
        let per = (self.chunk.max(1) as u64).min((PART_BYTES / len).max(1));
        let parts = r.count.div_ceil(per);
        let (next, stop, done) = (AtomicU64::new(0), AtomicU64::new(u64::MAX), AtomicU64::new(0));
        let failed: Mutex<Option<(u64, Error)>> = Mutex::new(None);
        let threads = rayon::current_num_threads().max(1);
        let states: Vec<S> = (0..threads)
            .into_par_iter()
            .map(|_| {
                let mut s = state();
                let mut buf = Vec::new();
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= parts || k > stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let first = k * per;
                    let n = per.min(r.count - first);
                    let mut step = || -> Result<()> {
                        self.check_interrupted()?;
                        let at = r.from + first * r.len;
                        buf.resize((n * r.len) as usize, 0);
                        read_exact_at(r.input, &mut buf, at)?;
                        part(&mut s, first, &mut buf)?;
                        write_all_at(r.output, &buf, r.to + first * r.len)
                            .map_err(|e| Error::io(format!("writing {}", self.temp.display()), e))
                    };
                    match step() {
                        Ok(()) => (self.progress)(done.fetch_add(n, Ordering::Relaxed) + n),
                        Err(e) => {
                            let mut f = failed.lock().unwrap_or_else(|p| p.into_inner());
                            if f.as_ref().is_none_or(|(j, _)| k < *j) {
                                *f = Some((k, e));
                            }
                            stop.fetch_min(k, Ordering::Relaxed);
                            break;
                        }
                    }
                }
                s
            })
            .collect();
        match failed.into_inner().unwrap_or_else(|p| p.into_inner()) {
            Some((_, e)) => Err(e),
            None => Ok(states),
        }
    }
}

/// Fills `buf` from byte `at` of `f` without moving (on Windows: moving) its cursor; a
/// file that ends first is a parse error naming the byte.
pub(crate) fn read_exact_at(f: &File, buf: &mut [u8], at: u64) -> Result<()> {
    let len = buf.len();
    let mut got = 0;
    while got < len {
        match read_at(f, &mut buf[got..], at + got as u64) {
            Ok(0) => {
                return Err(Error::new(
                    ErrorKind::Parse,
                    format!(
                        "file ends at byte {}; {len} bytes expected from byte {at}",
                        at + got as u64
                    ),
                ));
            }
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::io(format!("reading {len} bytes at byte {at}"), e)),
        }
    }
    Ok(())
}

/// `pread`.
#[cfg(unix)]
fn read_at(f: &File, buf: &mut [u8], at: u64) -> std::io::Result<usize> {
    std::os::unix::fs::FileExt::read_at(f, buf, at)
}

/// `pwrite` of the whole buffer at `at`.
#[cfg(unix)]
fn write_all_at(f: &File, buf: &[u8], at: u64) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::write_all_at(f, buf, at)
}

#[cfg(windows)]
fn read_at(f: &File, buf: &mut [u8], at: u64) -> std::io::Result<usize> {
    std::os::windows::fs::FileExt::seek_read(f, buf, at)
}

#[cfg(windows)]
fn write_all_at(f: &File, mut buf: &[u8], mut at: u64) -> std::io::Result<()> {
    while !buf.is_empty() {
        match std::os::windows::fs::FileExt::seek_write(f, buf, at) {
            Ok(0) => return Err(std::io::ErrorKind::WriteZero.into()),
            Ok(k) => (buf, at) = (&buf[k..], at + k as u64),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

// Elsewhere the positional pass is not taken (`POSITIONAL` is false).
#[cfg(not(any(unix, windows)))]
fn read_at(_: &File, _: &mut [u8], _: u64) -> std::io::Result<usize> {
    Err(std::io::ErrorKind::Unsupported.into())
}

#[cfg(not(any(unix, windows)))]
fn write_all_at(_: &File, _: &[u8], _: u64) -> std::io::Result<()> {
    Err(std::io::ErrorKind::Unsupported.into())
}
