//! Batched alignment of F frames of M points to one reference, timed on one thread and on
//! all: `rotbatch::align::align_frames` (rotation, translation, RMSD per frame) and
//! `align_frames_rmsd` (the RMSDs alone, as MDTraj's `md.rmsd`); optionally written out for
//! the Python peers (`scripts/align-peers.py`).
//!
//! ```text
//! cargo run --release --example align_frames -- [--frames F] [--points M] [--repeat R] [--out DIR]
//! ```
//!
//! The workload is the benchmark's (`benches/align/frames.rs`): a reference in a 3-unit box,
//! each frame the reference turned by a random rotation, moved, and jittered by ±0.05. With
//! `--out DIR` it writes `DIR/reference.npy` (M×3 f32), `DIR/frames.npy` (F×M×3 f32, MDTraj's
//! `xyz` layout) and `DIR/rmsd.npy` (F f64, rotbatch's RMSD of every frame), so the peers time
//! the same numbers and can be checked against these RMSDs.

#[path = "../benches/align/frames.rs"]
mod frames;

use std::path::PathBuf;
use std::time::Instant;

use rotbatch::SoaRef;
use rotbatch::align::{AlignOptions, align_frames, align_frames_rmsd};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1).cloned())
}

/// A NumPy `.npy` file (format 1.0): the header dictionary padded to 64 bytes, then the
/// little-endian values.
fn write_npy(path: &PathBuf, descr: &str, shape: &[usize], bytes: &[u8]) -> std::io::Result<()> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let shape =
        if dims.len() == 1 { format!("({},)", dims[0]) } else { format!("({})", dims.join(", ")) };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(bytes);
    std::fs::write(path, out)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let f: usize = arg(&args, "--frames").map_or(Ok(1000), |v| v.parse())?;
    let m: usize = arg(&args, "--points").map_or(Ok(100), |v| v.parse())?;
    let repeat: usize = arg(&args, "--repeat").map_or(Ok(3), |v| v.parse())?;
    let out = arg(&args, "--out").map(PathBuf::from);
    let d = frames::frames(f, m);
    let fr = SoaRef::new(&d.frames[0], &d.frames[1], &d.frames[2])?;
    let rf = SoaRef::new(&d.reference[0], &d.reference[1], &d.reference[2])?;
    let opts = AlignOptions::default();
    let fits = align_frames(fr, rf, &opts)?;
    let r = fits.rmsds();
    let only = align_frames_rmsd(fr, rf, &opts)?;
    // The two modes agree (the same λ₁ up to Newton's last step).
    let diff = r.iter().zip(&only).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("max |rmsd(align_frames) − align_frames_rmsd| = {diff:.1e}");
    for threads in [1, rayon::current_num_threads()] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        // The two modes interleaved, best of `repeat` each.
        let (mut full, mut rmsd) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeat.max(1) {
            let t = Instant::now();
            pool.install(|| align_frames(fr, rf, &opts))?;
            full = full.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            pool.install(|| align_frames_rmsd(fr, rf, &opts))?;
            rmsd = rmsd.min(t.elapsed().as_secs_f64());
        }
        for (name, best) in [("align_frames", full), ("align_frames_rmsd", rmsd)] {
            println!(
                "rotbatch {name} F={f} M={m} threads={threads}: {:.0} frames/s (best of {repeat}: {:.3} ms)",
                f as f64 / best,
                best * 1e3
            );
        }
    }
    let mean = r.iter().sum::<f64>() / r.len().max(1) as f64;
    println!("mean RMSD {mean:.6} over {} frames", r.len());
    if let Some(dir) = out {
        std::fs::create_dir_all(&dir)?;
        let aos = |c: &[Vec<f32>; 3]| -> Vec<u8> {
            (0..c[0].len())
                .flat_map(|i| [c[0][i], c[1][i], c[2][i]])
                .flat_map(f32::to_le_bytes)
                .collect()
        };
        write_npy(&dir.join("reference.npy"), "<f4", &[m, 3], &aos(&d.reference))?;
        write_npy(&dir.join("frames.npy"), "<f4", &[f, m, 3], &aos(&d.frames))?;
        let rb: Vec<u8> = r.iter().flat_map(|v| v.to_le_bytes()).collect();
        write_npy(&dir.join("rmsd.npy"), "<f8", &[f], &rb)?;
        println!("wrote {}", dir.display());
    }
    Ok(())
}
