//! Absolute orientation: the covariance pass of `align_points` against a pure read of the
//! same six arrays (the read roof, timed in the same group, on the same tier and threads),
//! and batched frames (`align_frames`) in frames per second.
//!
//! Groups: `align_covariance` (ids `roof_read/{1t,2t}` (prefetching as the covariance
//! pass), `roof_read_hw/{1t,2t}` (no software prefetch), `covariance/{tier}/{1t,2t}`,
//! `residual/{tier}/{1t,2t}` (the residual pass a close fit adds), `align_points/{1t,2t}`)
//! at N = 1k, 100k, 10M points (f32, a LiDAR-sized offset; at 10M also `f64/roof_read`,
//! `f64/roof_read_hw` and `f64/covariance/{best tier}` on the same points in f64); `align_frames` (ids
//! `F{frames}xM{points}/{1t,2t}` for `align_frames`, `F{frames}xM{points}/rmsd/{1t,2t}` for
//! `align_frames_rmsd`, throughput in frames) at F = 10⁴, 10⁵ and M = 100, 1000.
//! `ROTBATCH_BENCH_QUICK=1` runs the smallest sizes only.

mod common;
#[path = "align/frames.rs"]
mod frames;
#[path = "align/roof.rs"]
mod roof;

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use rotbatch::align::{AlignOptions, PAR_BLOCK, align_frames, align_frames_rmsd, align_points};
use rotbatch::kernel::covariance::PREFETCH_BYTES;
use rotbatch::kernel::residual::Residual;
use rotbatch::{SoaRef, Tier};

use common::{config, pool, quick, sampling_for};
use roof::{clouds, covariance, read_roof};

/// The residual pass alone (`align_points` on a close fit), split as `align_points` splits
/// it, with the rotation of [`clouds`].
fn residual(tier: Tier, a: [&[f32]; 6], parallel: bool) -> f64 {
    let n = a[0].len();
    let (s, c) = 0.3f32.sin_cos();
    let part = |b: usize| {
        let r = b * PAR_BLOCK..((b + 1) * PAR_BLOCK).min(n);
        let v = a.map(|v| &v[r.clone()]);
        let k = Residual {
            source: [v[0], v[1], v[2]],
            target: [v[3], v[4], v[5]],
            weights: None,
            shift_s: [a[0][0], a[1][0], a[2][0]],
            shift_t: [a[3][0], a[4][0], a[5][0]],
            matrix: [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0],
            offset: [0.0; 3],
        };
        rotbatch::dispatch::run(tier, k).unwrap()
    };
    let blocks = n.div_ceil(PAR_BLOCK);
    if parallel {
        (0..blocks).into_par_iter().map(part).collect::<Vec<_>>().iter().sum()
    } else {
        (0..blocks).map(part).sum()
    }
}

fn bench_covariance(c: &mut Criterion) {
    let mut g = c.benchmark_group("align_covariance");
    let two = pool(2);
    let one = pool(1);
    let sizes: &[usize] = if quick() { &[1_000, 100_000] } else { &[1_000, 100_000, 10_000_000] };
    let best = Tier::best();
    for &n in sizes {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let v = clouds(n);
        let a = [&v[0][..], &v[1], &v[2], &v[3], &v[4], &v[5]];
        let src = SoaRef::new(&v[0], &v[1], &v[2]).unwrap();
        let dst = SoaRef::new(&v[3], &v[4], &v[5]).unwrap();
        // A benchmark of wrong work is worthless: the fit is checked once, outside the timing.
        let fit = align_points(src, dst, &AlignOptions::default()).unwrap();
        // (f32 at y ≈ 5.3·10⁶ stores every coordinate to ±0.25: the angle to ~1e-4 at 1k.)
        assert!((fit.rotation.angle() - 0.3).abs() < 1e-3, "{}", fit.rotation.angle());
        // The roof before and after the methods brackets them (the report takes the best).
        // `roof_read` prefetches as the covariance pass does, `roof_read_hw` not at all.
        let pf = PREFETCH_BYTES;
        for (name, pool, ahead) in [
            ("roof_read/1t", &one, pf),
            ("roof_read/2t", &two, pf),
            ("roof_read_hw/1t", &one, 0),
            ("roof_read_hw/2t", &two, 0),
        ] {
            let par = name.ends_with("2t");
            g.bench_function(BenchmarkId::new(name, n), |b| {
                pool.install(|| b.iter(|| read_roof(best, black_box(a), par, ahead)))
            });
        }
        for tier in Tier::available() {
            // The narrower tiers at the in-cache and the largest size only.
            if tier != best && n == 100_000 {
                continue;
            }
            let opts = AlignOptions { tier: Some(tier), ..Default::default() };
            for (threads, pool) in [(1, &one), (2, &two)] {
                if tier != best && threads == 2 {
                    continue;
                }
                let id = BenchmarkId::new(format!("covariance/{tier}/{threads}t"), n);
                g.bench_function(id, |b| {
                    pool.install(|| b.iter(|| covariance(tier, black_box(a), threads == 2)))
                });
                let id = BenchmarkId::new(format!("residual/{tier}/{threads}t"), n);
                g.bench_function(id, |b| {
                    pool.install(|| b.iter(|| residual(tier, black_box(a), threads == 2)))
                });
                let id = BenchmarkId::new(format!("align_points/{tier}/{threads}t"), n);
                g.bench_function(id, |b| {
                    pool.install(|| {
                        b.iter(|| align_points(black_box(src), black_box(dst), &opts).unwrap())
                    })
                });
            }
        }
        for (name, pool) in [("roof_read_after/1t", &one), ("roof_read_after/2t", &two)] {
            let par = name.ends_with("2t");
            g.bench_function(BenchmarkId::new(name, n), |b| {
                pool.install(|| b.iter(|| read_roof(best, black_box(a), par, pf)))
            });
        }
        if n < 10_000_000 {
            continue;
        }
        // f64 input at the largest size: the two roofs and the pass on the best tier.
        let v64: Vec<Vec<f64>> =
            v.iter().map(|c| c.iter().map(|&x| f64::from(x)).collect()).collect();
        let a64 = [&v64[0][..], &v64[1], &v64[2], &v64[3], &v64[4], &v64[5]];
        for (name, pool, ahead) in [
            ("f64/roof_read/1t", &one, pf),
            ("f64/roof_read/2t", &two, pf),
            ("f64/roof_read_hw/1t", &one, 0),
            ("f64/roof_read_hw/2t", &two, 0),
        ] {
            let par = name.ends_with("2t");
            g.bench_function(BenchmarkId::new(name, n), |b| {
                pool.install(|| b.iter(|| read_roof(best, black_box(a64), par, ahead)))
            });
        }
        for (threads, pool) in [(1, &one), (2, &two)] {
            let id = BenchmarkId::new(format!("f64/covariance/{best}/{threads}t"), n);
            g.bench_function(id, |b| {
                pool.install(|| b.iter(|| covariance(best, black_box(a64), threads == 2)))
            });
        }
    }
    g.finish();
}

fn bench_frames(c: &mut Criterion) {
    let mut g = c.benchmark_group("align_frames");
    let two = pool(2);
    let one = pool(1);
    let cases: &[(usize, usize)] = if quick() {
        &[(10_000, 100)]
    } else {
        &[(10_000, 100), (100_000, 100), (10_000, 1000), (100_000, 1000)]
    };
    for &(f, m) in cases {
        g.throughput(Throughput::Elements(f as u64));
        sampling_for(&mut g, f * m);
        let d = frames::frames(f, m);
        let fr = SoaRef::new(&d.frames[0], &d.frames[1], &d.frames[2]).unwrap();
        let rf = SoaRef::new(&d.reference[0], &d.reference[1], &d.reference[2]).unwrap();
        let opts = AlignOptions::default();
        let fits = align_frames(fr, rf, &opts).unwrap();
        // Jitter of ±0.05 per coordinate: an RMSD of about 0.05·√(3/3) = 0.05 each frame.
        assert!(fits.rmsds().iter().all(|&r| r > 0.03 && r < 0.07));
        for (threads, pool) in [(1, &one), (2, &two)] {
            let id = BenchmarkId::new(format!("F{f}xM{m}/{threads}t"), f);
            g.bench_function(id, |b| {
                pool.install(|| b.iter(|| align_frames(black_box(fr), black_box(rf), &opts)))
            });
            let id = BenchmarkId::new(format!("F{f}xM{m}/rmsd/{threads}t"), f);
            g.bench_function(id, |b| {
                pool.install(|| b.iter(|| align_frames_rmsd(black_box(fr), black_box(rf), &opts)))
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench_covariance, bench_frames
}
criterion_main!(benches);
