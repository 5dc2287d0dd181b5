//! Haar-uniform sampling, and a test that would catch "uniform axis, uniform angle".
//!
//! For a Haar-random rotation the angle θ has density (1 − cos θ)/π on [0, π], so
//! F(θ) = (θ − sin θ)/π; the trace 1 + 2cos θ has mean 0 and variance 1, and every matrix
//! entry has mean 0 and variance 1/3. With a uniform angle instead, the CDF differs from F by
//! sin θ/π (up to 1/π ≈ 0.32 at θ = π/2) and the mean trace is 1.
//!
//! Thresholds, for N = 20 000 samples at a fixed seed (so the test is deterministic; the
//! margins say it would also pass for almost every other seed):
//! - Kolmogorov–Smirnov: D < 0.02. Under the null P(D > 0.02) ≈ 2·exp(−2N·0.02²) ≈ 2e-7; a
//!   uniform angle gives D ≈ 0.32.
//! - mean trace: |mean| < 0.05 = 7 standard errors (σ/√N = 0.0071); a uniform angle gives 1.
//! - mean of each entry: |mean| < 0.03 = 7 standard errors (0.0041).

use rotbatch::batch::{QuatBatch, Xoshiro256};
use std::f64::consts::PI;

const N: usize = 20_000;

fn angle(q: [f64; 4]) -> f64 {
    let v = (q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    2.0 * v.atan2(q[0].abs())
}

fn ks_haar(angles: &mut [f64]) -> f64 {
    angles.sort_by(f64::total_cmp);
    let n = angles.len() as f64;
    let mut d: f64 = 0.0;
    for (i, &t) in angles.iter().enumerate() {
        let f = (t - t.sin()) / PI;
        d = d.max((f - i as f64 / n).abs()).max(((i + 1) as f64 / n - f).abs());
    }
    d
}

struct Stats {
    ks: f64,
    mean_trace: f64,
    max_mean_entry: f64,
}

fn stats(q: &[[f64; 4]]) -> Stats {
    let mut angles: Vec<f64> = q.iter().map(|&q| angle(q)).collect();
    let mut trace = 0.0;
    let mut entries = [[0.0; 3]; 3];
    for &q in q {
        let m = super::quat_mat64(q);
        trace += m[0][0] + m[1][1] + m[2][2];
        for i in 0..3 {
            for j in 0..3 {
                entries[i][j] += m[i][j];
            }
        }
    }
    let n = q.len() as f64;
    let max_mean_entry = entries.iter().flatten().fold(0.0f64, |m, e| m.max((e / n).abs()));
    Stats { ks: ks_haar(&mut angles), mean_trace: trace / n, max_mean_entry }
}

fn passes(s: &Stats) -> bool {
    s.ks < 0.02 && s.mean_trace.abs() < 0.05 && s.max_mean_entry < 0.03
}

#[test]
fn random_rotations_are_haar_uniform() {
    for seed in [1u64, 2] {
        let q64 = QuatBatch::<f64>::random(N, seed).to_wxyz();
        let s = stats(&q64);
        assert!(
            passes(&s),
            "seed {seed}: D = {}, trace {}, entry {}",
            s.ks,
            s.mean_trace,
            s.max_mean_entry
        );
        let q32: Vec<[f64; 4]> =
            QuatBatch::<f32>::random(N, seed).to_wxyz().iter().map(|q| q.map(f64::from)).collect();
        assert!(passes(&stats(&q32)), "f32, seed {seed}");
        for q in &q32 {
            assert!((q.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 1e-6);
        }
    }
}

#[test]
fn the_test_rejects_uniform_axis_uniform_angle() {
    let mut r = Xoshiro256::from_seed(9);
    let wrong: Vec<[f64; 4]> = (0..N)
        .map(|_| {
            // Uniform axis (normalized Gaussian) with a uniform angle in [0, π].
            let g: Vec<f64> = (0..3)
                .map(|_| {
                    let (u, v) = (1.0 - r.next_f64(), r.next_f64());
                    (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
                })
                .collect();
            let n = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
            let (s, c) = (PI * r.next_f64() / 2.0).sin_cos();
            [c, g[0] / n * s, g[1] / n * s, g[2] / n * s]
        })
        .collect();
    let s = stats(&wrong);
    assert!(s.ks > 0.25, "D = {}", s.ks);
    assert!(s.mean_trace > 0.8, "trace {}", s.mean_trace);
    assert!(!passes(&s));
}

#[test]
fn seeds_are_reproducible_and_distinct() {
    let a = QuatBatch::<f64>::random(100, 5).to_wxyz();
    assert_eq!(a, QuatBatch::<f64>::random(100, 5).to_wxyz());
    assert_ne!(a, QuatBatch::<f64>::random(100, 6).to_wxyz());
    // A prefix of a longer batch is the shorter batch.
    assert_eq!(QuatBatch::<f64>::random(1000, 5).to_wxyz()[..100], a[..]);
    assert!(QuatBatch::<f32>::random(0, 5).is_empty());
}
