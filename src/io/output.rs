//! All-or-nothing output: data goes to a temporary file beside the target, which is renamed
//! over the target only once everything was written and flushed.

use crate::{Error, ErrorKind, Result};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A temporary file beside `target`; removed on drop unless [`AtomicOutput::commit`] ran.
#[derive(Debug)]
pub(crate) struct AtomicOutput {
    temp: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl AtomicOutput {
    /// Checks the target against the input and `force`, then creates the temporary file.
    pub(crate) fn create(input: &Path, target: &Path, force: bool) -> Result<(Self, File)> {
        check_target(input, target, force)?;
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        // Same directory, so the final rename cannot cross file systems.
        for attempt in 0..100u32 {
            let temp = dir.join(format!(".{name}.rotbatch-{}-{attempt}.tmp", std::process::id()));
            match OpenOptions::new().write(true).read(true).create_new(true).open(&temp) {
                Ok(f) => {
                    return Ok((Self { temp, target: target.to_path_buf(), committed: false }, f));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(Error::io(
                        format!("creating a temporary file in {}", dir.display()),
                        e,
                    ));
                }
            }
        }
        Err(Error::new(ErrorKind::Io, format!("no free temporary file name in {}", dir.display())))
    }

    /// Where the data is being written.
    pub(crate) fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// Moves the finished temporary file over the target.
    pub(crate) fn commit(mut self) -> Result<()> {
        std::fs::rename(&self.temp, &self.target).map_err(|e| {
            Error::io(format!("renaming {} to {}", self.temp.display(), self.target.display()), e)
        })?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for AtomicOutput {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Refuses OUTPUT == INPUT (after resolving links and `..`) and an existing OUTPUT without
/// `force`.
pub(crate) fn check_target(input: &Path, target: &Path, force: bool) -> Result<()> {
    let same = match (std::fs::canonicalize(input), canonical_target(target)) {
        (Ok(a), Some(b)) => a == b,
        _ => false,
    } || same_inode(input, target);
    if same {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("{}: output is the input file; refusing to overwrite it", target.display()),
        ));
    }
    if !force && std::fs::symlink_metadata(target).is_ok() {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("{}: output exists (use --force to replace it)", target.display()),
        ));
    }
    Ok(())
}

/// Hard links to one file have different canonical paths but one inode.
#[cfg(unix)]
fn same_inode(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_inode(_: &Path, _: &Path) -> bool {
    false
}

/// The canonical form of a path that may not exist yet (its parent must).
fn canonical_target(target: &Path) -> Option<PathBuf> {
    if let Ok(p) = std::fs::canonicalize(target) {
        return Some(p);
    }
    let parent = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Some(std::fs::canonicalize(parent).ok()?.join(target.file_name()?))
}

/// A buffered writer sized below a chunk's bytes, so chunk writes bypass the buffer copy
/// while small text writes are still batched.
pub(crate) fn buffered(f: File) -> BufWriter<File> {
    BufWriter::with_capacity(1 << 16, f)
}

/// Flushes the writer and syncs the file, mapping failures to an IO error naming `path`.
///
/// Synced before the rename so that a crash right after it cannot leave an empty or
/// partial file under the output's name (the old output, with `--force`, would be gone).
pub(crate) fn finish(mut w: BufWriter<File>, path: &Path) -> Result<()> {
    w.flush().map_err(|e| Error::io(format!("writing {}", path.display()), e))?;
    let f = w
        .into_inner()
        .map_err(|e| Error::io(format!("writing {}", path.display()), e.into_error()))?;
    f.sync_all().map_err(|e| Error::io(format!("syncing {}", path.display()), e))
}
