//! What every file target shares: the bytes become a file with the format's extension
//! (the io API takes paths), then `transform_file` rewrites it into the same format or,
//! chosen by the last byte, into another one, so the readers, the writers and the
//! conversion path all see the input.

#![allow(dead_code)]

use rotbatch::io::{AffineTransform, TransformOptions, read_info, transform_file};
use std::path::PathBuf;
use std::sync::OnceLock;

/// A private directory per fuzzing process (tmpfs when /dev/shm exists).
fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = if std::path::Path::new("/dev/shm").is_dir() {
            PathBuf::from("/dev/shm")
        } else {
            std::env::temp_dir()
        };
        remove_stale(&base);
        let d = base.join(format!("rotbatch-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

/// libFuzzer ends its process with `exit`, so no destructor removes the directory: each new
/// process removes those of processes that are gone (no `/proc/PID`).
fn remove_stale(base: &std::path::Path) {
    if !std::path::Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(base) else { return };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(|n| n.strip_prefix("rotbatch-fuzz-")) else {
            continue;
        };
        if pid.parse::<u32>().is_ok() && !std::path::Path::new("/proc").join(pid).exists() {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

const TARGETS: [&str; 6] = ["ply", "xyz", "csv", "las", "laz", "parquet"];

/// Writes `data` as `in.EXT`, then transforms it to the same format or to another one
/// (picked by the last byte), in small chunks so that chunk edges are crossed.
pub fn transform(ext: &str, data: &[u8]) {
    let d = dir();
    let input = d.join(format!("in.{ext}"));
    std::fs::write(&input, data).unwrap();
    // A rotation with translation: every coordinate changes, none overflows at 1e300.
    let t = AffineTransform::try_from_affine([
        0.0, -1.0, 0.0, 10.0, //
        1.0, 0.0, 0.0, -5.0, //
        0.0, 0.0, 1.0, 0.5,
    ])
    .unwrap();
    let pick = data.last().copied().unwrap_or(0) as usize;
    // Small chunks cross chunk edges on tiny inputs. Chunks under 7 points are left out: the
    // sequential LAZ reader pays a seek per call, and a 1065-point COPC file read 2 points at a
    // time took 3.5 s under AddressSanitizer (0.05 s in a release build).
    let chunk_points = [7, 13, 61, 1000, 4096][(pick / 5) % 5];
    // Text output lossless or rounded to a few decimals.
    let precision = [None, Some(0), Some(3), Some(17)][(pick / 25) % 4];
    let opts = TransformOptions { force: true, chunk_points, precision, ..Default::default() };
    // One output per input, the same format or another one. One input does one rewrite (and
    // `read_info` is left to the `info` target): a 1065-point COPC file spends ~3.4 s under
    // AddressSanitizer in each pass that builds the LAZ point-format-6 contexts of its chunks
    // (`IntegerCompressor::init` / `IntegerDecompressor::init`, 75% of its instructions in a
    // release build), and three passes exceeded `-timeout=10` on a loaded machine.
    let out_ext = if (pick / 100) % 2 == 0 { ext } else { TARGETS[pick % TARGETS.len()] };
    let output = d.join(format!("out.{out_ext}"));
    // Errors are fine (that is what bad input must give); panics and aborts are not.
    let r = transform_file(&input, &output, &t, &opts);
    if std::env::var_os("ROTBATCH_FUZZ_DEBUG").is_some() {
        eprintln!("{ext} -> {out_ext}: {r:?}");
    }
    let _ = std::fs::remove_file(&output);
}

/// Writes `data` as `in.EXT` and reads its summary.
pub fn info(ext: &str, data: &[u8]) {
    let input = dir().join(format!("info.{ext}"));
    std::fs::write(&input, data).unwrap();
    let _ = read_info(&input);
}
