//! What the paper's Section 4 argues about without numbers: the cost of composing rotations
//! as matrices (eq. 6) versus quaternions (eqs. 11, 23), of converting Euler angles to each
//! (eq. 7 versus eq. 25), of turning a quaternion into a matrix (eq. 26), and of
//! re-normalizing each after many compositions.
//!
//! Groups: `compose` (k = 2, 3, 10, 1000 rotations folded into one), `convert` (one call and
//! batches of Euler triples), `renormalize` (a batch of drifted rotations made exact again).
//! Throughput is counted in rotations, not points. rotbatch's own `Rotation` (a unit
//! quaternion that re-normalizes after every product) runs beside the plain forms.

mod common;

use std::hint::black_box;

use common::{SplitMix, config, quick};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

type M9 = [f32; 9];
type Q4 = [f32; 4];

/// Row-major 3×3 product a·b: 27 multiplies, 18 adds.
#[inline]
fn mat_mul(a: &M9, b: &M9) -> M9 {
    let mut r = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
        }
    }
    r
}

/// Hamilton product p·q of eq. (11), [w, x, y, z]: 16 multiplies, 12 adds.
#[inline]
fn quat_mul(p: &Q4, q: &Q4) -> Q4 {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] + p[2] * q[0] + p[3] * q[1] - p[1] * q[3],
        p[0] * q[3] + p[3] * q[0] + p[1] * q[2] - p[2] * q[1],
    ]
}

/// Eq. (7): T = Rz(γ)·Ry(β)·Rx(α), row-major.
#[inline]
fn euler_to_matrix(e: [f32; 3]) -> M9 {
    let [a, b, g] = e;
    let ((sa, ca), (sb, cb), (sg, cg)) = (a.sin_cos(), b.sin_cos(), g.sin_cos());
    [
        cb * cg,
        -ca * sg + sa * sb * cg,
        sa * sg + ca * sb * cg,
        cb * sg,
        ca * cg + sa * sb * sg,
        -sa * cg + ca * sb * sg,
        -sb,
        sa * cb,
        ca * cb,
    ]
}

/// Eq. (25): the compound quaternion q_z·q_y·q_x from half angles, [w, x, y, z].
#[inline]
fn euler_to_quat(e: [f32; 3]) -> Q4 {
    let [a, b, g] = e.map(|v| 0.5 * v);
    let ((sa, ca), (sb, cb), (sg, cg)) = (a.sin_cos(), b.sin_cos(), g.sin_cos());
    [
        ca * cb * cg + sa * sb * sg,
        sa * cb * cg - ca * sb * sg,
        ca * sb * cg + sa * cb * sg,
        ca * cb * sg - sa * sb * cg,
    ]
}

/// The matrix of a unit quaternion (eq. 26 written with w scalar), row-major.
#[inline]
fn quat_to_matrix(q: &Q4) -> M9 {
    let [w, x, y, z] = *q;
    let (x2, y2, z2) = (x + x, y + y, z + z);
    let (xx, yy, zz) = (x * x2, y * y2, z * z2);
    let (xy, xz, yz) = (x * y2, x * z2, y * z2);
    let (wx, wy, wz) = (w * x2, w * y2, w * z2);
    [
        1.0 - (yy + zz),
        xy - wz,
        xz + wy,
        xy + wz,
        1.0 - (xx + zz),
        yz - wx,
        xz - wy,
        yz + wx,
        1.0 - (xx + yy),
    ]
}

/// Unit norm again: one square root and four multiplies.
#[inline]
fn quat_normalize(q: &Q4) -> Q4 {
    let inv = 1.0 / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|v| v * inv)
}

/// Orthonormal again by Gram–Schmidt on the rows (the third row is the cross product of the
/// first two, so the result is a proper rotation).
#[inline]
fn mat_orthonormalize(m: &M9) -> M9 {
    let norm = |v: [f32; 3]| {
        let inv = 1.0 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c * inv)
    };
    let r0 = norm([m[0], m[1], m[2]]);
    let d = r0[0] * m[3] + r0[1] * m[4] + r0[2] * m[5];
    let r1 = norm([m[3] - d * r0[0], m[4] - d * r0[1], m[5] - d * r0[2]]);
    let r2 = [
        r0[1] * r1[2] - r0[2] * r1[1],
        r0[2] * r1[0] - r0[0] * r1[2],
        r0[0] * r1[1] - r0[1] * r1[0],
    ];
    [r0[0], r0[1], r0[2], r1[0], r1[1], r1[2], r2[0], r2[1], r2[2]]
}

fn small_eulers(count: usize, seed: u64, spread: f32) -> Vec<[f32; 3]> {
    let mut rng = SplitMix(seed);
    (0..count).map(|_| [0; 3].map(|_| (rng.unit() * 2.0 - 1.0) * spread)).collect()
}

fn bench_compose(c: &mut Criterion) {
    let mut g = c.benchmark_group("compose");
    for k in [2usize, 3, 10, 1000] {
        g.throughput(Throughput::Elements(k as u64));
        let e = small_eulers(k, 7 + k as u64, 0.5);
        let mats: Vec<M9> = e.iter().map(|&a| euler_to_matrix(a)).collect();
        let quats: Vec<Q4> = e.iter().map(|&a| euler_to_quat(a)).collect();
        let gm: Vec<glam::Mat3> =
            mats.iter().map(|m| glam::Mat3::from_cols_array(m).transpose()).collect();
        let gq: Vec<glam::Quat> =
            quats.iter().map(|q| glam::Quat::from_xyzw(q[1], q[2], q[3], q[0])).collect();
        // Both folds describe the same rotation: checked once, outside the timing.
        let fm = mats[1..].iter().fold(mats[0], |acc, m| mat_mul(&acc, m));
        let fq = quat_to_matrix(&quats[1..].iter().fold(quats[0], |acc, q| quat_mul(&acc, q)));
        let gap = fm.iter().zip(&fq).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(gap < 1e-3, "matrix and quaternion folds disagree by {gap}");

        g.bench_with_input(BenchmarkId::new("matrix_product", k), &mats, |b, v| {
            b.iter(|| black_box(v[1..].iter().fold(v[0], |acc, m| mat_mul(&acc, m))))
        });
        g.bench_with_input(BenchmarkId::new("quat_product", k), &quats, |b, v| {
            b.iter(|| black_box(v[1..].iter().fold(v[0], |acc, q| quat_mul(&acc, q))))
        });
        let rots: Vec<rotbatch::Rotation> = quats
            .iter()
            .map(|q| rotbatch::Rotation::try_from_quat_coeffs(*q).expect("unit quaternions"))
            .collect();
        g.bench_with_input(BenchmarkId::new("rotbatch_rotation", k), &rots, |b, v| {
            b.iter(|| black_box(v[1..].iter().fold(v[0], |acc, r| acc * *r)))
        });
        g.bench_with_input(BenchmarkId::new("glam_mat3", k), &gm, |b, v| {
            b.iter(|| black_box(v[1..].iter().fold(v[0], |acc, m| acc * *m)))
        });
        g.bench_with_input(BenchmarkId::new("glam_quat", k), &gq, |b, v| {
            b.iter(|| black_box(v[1..].iter().fold(v[0], |acc, q| acc * *q)))
        });
    }
    g.finish();
}

fn bench_convert(c: &mut Criterion) {
    let mut g = c.benchmark_group("convert");
    let counts: &[usize] = if quick() { &[1, 1000] } else { &[1, 1000, 64_000] };
    for &n in counts {
        g.throughput(Throughput::Elements(n as u64));
        let e = small_eulers(n, 11, 3.0);
        let q: Vec<Q4> = e.iter().map(|&a| euler_to_quat(a)).collect();
        let mut out9 = vec![[0.0f32; 9]; n];
        let mut out4 = vec![[0.0f32; 4]; n];
        g.bench_function(BenchmarkId::new("euler_to_matrix", n), |b| {
            b.iter(|| {
                for (o, &a) in out9.iter_mut().zip(black_box(&e)) {
                    *o = euler_to_matrix(a);
                }
            })
        });
        g.bench_function(BenchmarkId::new("euler_to_quat", n), |b| {
            b.iter(|| {
                for (o, &a) in out4.iter_mut().zip(black_box(&e)) {
                    *o = euler_to_quat(a);
                }
            })
        });
        let zyx: rotbatch::EulerSeq = "ZYX".parse().expect("a valid sequence");
        let mut out_r = vec![rotbatch::Rotation::IDENTITY; n];
        g.bench_function(BenchmarkId::new("rotbatch_from_euler", n), |b| {
            b.iter(|| {
                for (o, &[a, b, g]) in out_r.iter_mut().zip(black_box(&e)) {
                    // The paper's T is intrinsic Z-Y-X with the angles (γ, β, α).
                    *o = rotbatch::Rotation::from_euler(zyx, [g, b, a]).unwrap();
                }
            })
        });
        g.bench_function(BenchmarkId::new("quat_to_matrix_eq26", n), |b| {
            b.iter(|| {
                for (o, a) in out9.iter_mut().zip(black_box(&q)) {
                    *o = quat_to_matrix(a);
                }
            })
        });
    }
    g.finish();
}

fn bench_renormalize(c: &mut Criterion) {
    let mut g = c.benchmark_group("renormalize");
    let n = 1000;
    g.throughput(Throughput::Elements(n as u64));
    // Slightly drifted inputs, as after many compositions.
    let mut rng = SplitMix(23);
    let mut jitter = || 1.0 + (rng.unit() - 0.5) * 1e-4;
    let e = small_eulers(n, 29, 3.0);
    let mats: Vec<M9> = e.iter().map(|&a| euler_to_matrix(a).map(|v| v * jitter())).collect();
    let quats: Vec<Q4> = e.iter().map(|&a| euler_to_quat(a).map(|v| v * jitter())).collect();
    let exact9: Vec<M9> = e.iter().map(|&a| euler_to_matrix(a)).collect();
    let exact4: Vec<Q4> = e.iter().map(|&a| euler_to_quat(a)).collect();
    let mut out9 = exact9.clone();
    let mut out4 = exact4.clone();
    g.bench_function(BenchmarkId::new("matrix_gram_schmidt", n), |b| {
        b.iter(|| {
            for (o, m) in out9.iter_mut().zip(black_box(&mats)) {
                *o = mat_orthonormalize(m);
            }
        })
    });
    g.bench_function(BenchmarkId::new("quat_normalize", n), |b| {
        b.iter(|| {
            for (o, q) in out4.iter_mut().zip(black_box(&quats)) {
                *o = quat_normalize(q);
            }
        })
    });
    g.bench_function(BenchmarkId::new("matrix_compose_step", n), |b| {
        b.iter(|| {
            // Exact increments: the running products stay rotations however long this runs.
            for (o, m) in out9.iter_mut().zip(black_box(&exact9)) {
                *o = mat_mul(o, m);
            }
        })
    });
    g.bench_function(BenchmarkId::new("quat_compose_step", n), |b| {
        b.iter(|| {
            for (o, q) in out4.iter_mut().zip(black_box(&exact4)) {
                *o = quat_mul(o, q);
            }
        })
    });
    g.finish();
}

criterion_group! {
    name = compose;
    config = config();
    targets = bench_compose, bench_convert, bench_renormalize
}
criterion_main!(compose);
