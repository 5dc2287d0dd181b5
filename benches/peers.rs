//! Peers on the same workload as rotbatch (one fixed rotation applied out of place to N
//! f32 points), and the memory roof measured in the same run.
//!
//! Group `peers`: rotbatch (`Engine` on its widest tier, or the one `ROTBATCH_TIER` names,
//! matrix and quaternion kernels on a `PointCloud`), the plain scalar SoA loop, glam (`Mat3`, `Quat` on `Vec3`), nalgebra
//! (`Rotation3`, `UnitQuaternion` on `Point3`) and ultraviolet's wide types (`Mat3x8`,
//! `Rotor3x8` on `Vec3x8`), each in the layout its library is built for.
//! Group `roof`: a copy of the same x, y, z arrays (out of place: `copy_from_slice`, and the
//! engine's own copy with the store policy of its kernels, `copy_engine`) and a
//! read-modify-write of them (in place), on one and two threads: what the memory system allows.
//! Group `f64`: the same comparison in f64 (rotbatch's matrix, quaternion and affine kernels
//! on one and two threads, the plain loops, glam's `DMat3`/`DQuat`, nalgebra), with the f64
//! copy roof in the same group; ultraviolet is left out (its f64 types need a feature this
//! crate does not enable).

mod common;

use std::hint::black_box;

use common::{Soa, check, config, matrix, pool, quat, sampling_for, sizes};
use criterion::measurement::WallTime;
use criterion::{
    BenchmarkGroup, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main,
};

fn scalar_matrix(m: &[f32; 9], src: &Soa, dst: &mut Soa) {
    let out = dst.x.iter_mut().zip(dst.y.iter_mut()).zip(dst.z.iter_mut());
    let inp = src.x.iter().zip(&src.y).zip(&src.z);
    for (((ox, oy), oz), ((&x, &y), &z)) in out.zip(inp) {
        *ox = m[0] * x + m[1] * y + m[2] * z;
        *oy = m[3] * x + m[4] * y + m[5] * z;
        *oz = m[6] * x + m[7] * y + m[8] * z;
    }
}

/// p' = p + w·t + v×t with t = 2·(v×p): the usual 15-multiply form of q·p·q̄.
fn scalar_quat(q: &[f32; 4], src: &Soa, dst: &mut Soa) {
    let [w, qx, qy, qz] = *q;
    let out = dst.x.iter_mut().zip(dst.y.iter_mut()).zip(dst.z.iter_mut());
    let inp = src.x.iter().zip(&src.y).zip(&src.z);
    for (((ox, oy), oz), ((&x, &y), &z)) in out.zip(inp) {
        let tx = 2.0 * (qy * z - qz * y);
        let ty = 2.0 * (qz * x - qx * z);
        let tz = 2.0 * (qx * y - qy * x);
        *ox = x + w * tx + (qy * tz - qz * ty);
        *oy = y + w * ty + (qz * tx - qx * tz);
        *oz = z + w * tz + (qx * ty - qy * tx);
    }
}

fn rotbatch_at(g: &mut BenchmarkGroup<'_, WallTime>, n: usize) {
    let e = rotbatch::Engine::new().expect("ROTBATCH_TIER names a tier this CPU runs");
    let (m, q) = (matrix(), quat());
    let soa = Soa::points(n);
    let src = rotbatch::PointCloud::try_from_slices(&soa.x, &soa.y, &soa.z).unwrap();
    let mut dst = rotbatch::PointCloud::zeros(n);
    let back = |c: &rotbatch::PointCloud<f32>| Soa {
        x: c.x().to_vec(),
        y: c.y().to_vec(),
        z: c.z().to_vec(),
    };
    e.matrix(&m, &src, &mut dst).unwrap();
    check("rotbatch_matrix", &soa, &back(&dst));
    e.quat(&q, &src, &mut dst).unwrap();
    check("rotbatch_quat", &soa, &back(&dst));
    g.bench_function(BenchmarkId::new("rotbatch_matrix", n), |b| {
        b.iter(|| e.matrix(black_box(&m), &src, &mut dst).unwrap())
    });
    g.bench_function(BenchmarkId::new("rotbatch_quat", n), |b| {
        b.iter(|| e.quat(black_box(&q), &src, &mut dst).unwrap())
    });
}

fn scalar_at(g: &mut BenchmarkGroup<'_, WallTime>, n: usize) {
    let (m, q) = (matrix(), quat());
    let src = Soa::points(n);
    let mut dst = Soa::zeros(n);
    scalar_matrix(&m, &src, &mut dst);
    check("scalar_soa_matrix", &src, &dst);
    scalar_quat(&q, &src, &mut dst);
    check("scalar_soa_quat", &src, &dst);
    g.bench_function(BenchmarkId::new("scalar_soa_matrix", n), |b| {
        b.iter(|| scalar_matrix(black_box(&m), black_box(&src), &mut dst))
    });
    g.bench_function(BenchmarkId::new("scalar_soa_quat", n), |b| {
        b.iter(|| scalar_quat(black_box(&q), black_box(&src), &mut dst))
    });
}

fn to_glam(s: &Soa) -> Vec<glam::Vec3> {
    (0..s.len()).map(|i| glam::Vec3::from(s.get(i))).collect()
}

fn from_glam(v: &[glam::Vec3]) -> Soa {
    Soa {
        x: v.iter().map(|p| p.x).collect(),
        y: v.iter().map(|p| p.y).collect(),
        z: v.iter().map(|p| p.z).collect(),
    }
}

fn glam_at(g: &mut BenchmarkGroup<'_, WallTime>, n: usize) {
    // glam is column-major: transpose the row-major contract array.
    let m = glam::Mat3::from_cols_array(&matrix()).transpose();
    let [w, x, y, z] = quat();
    let q = glam::Quat::from_xyzw(x, y, z, w);
    let soa = Soa::points(n);
    let src = to_glam(&soa);
    let mut dst = vec![glam::Vec3::ZERO; n];
    let run_m = |m: glam::Mat3, src: &[glam::Vec3], dst: &mut [glam::Vec3]| {
        for (o, p) in dst.iter_mut().zip(src) {
            *o = m * *p;
        }
    };
    let run_q = |q: glam::Quat, src: &[glam::Vec3], dst: &mut [glam::Vec3]| {
        for (o, p) in dst.iter_mut().zip(src) {
            *o = q * *p;
        }
    };
    run_m(m, &src, &mut dst);
    check("glam_mat3", &soa, &from_glam(&dst));
    run_q(q, &src, &mut dst);
    check("glam_quat", &soa, &from_glam(&dst));
    g.bench_function(BenchmarkId::new("glam_mat3", n), |b| {
        b.iter(|| run_m(black_box(m), black_box(&src), &mut dst))
    });
    g.bench_function(BenchmarkId::new("glam_quat", n), |b| {
        b.iter(|| run_q(black_box(q), black_box(&src), &mut dst))
    });
}

fn nalgebra_at(g: &mut BenchmarkGroup<'_, WallTime>, n: usize) {
    use nalgebra::{Matrix3, Point3, Quaternion, Rotation3, UnitQuaternion};
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&matrix()));
    let [w, x, y, z] = quat();
    let q = UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z));
    let soa = Soa::points(n);
    let src: Vec<Point3<f32>> = (0..n).map(|i| Point3::from(soa.get(i))).collect();
    let mut dst = vec![Point3::origin(); n];
    let back = |v: &[Point3<f32>]| Soa {
        x: v.iter().map(|p| p.x).collect(),
        y: v.iter().map(|p| p.y).collect(),
        z: v.iter().map(|p| p.z).collect(),
    };
    let run_r = |r: &Rotation3<f32>, src: &[Point3<f32>], dst: &mut [Point3<f32>]| {
        for (o, p) in dst.iter_mut().zip(src) {
            *o = r * p;
        }
    };
    let run_q = |q: &UnitQuaternion<f32>, src: &[Point3<f32>], dst: &mut [Point3<f32>]| {
        for (o, p) in dst.iter_mut().zip(src) {
            *o = q * p;
        }
    };
    run_r(&r, &src, &mut dst);
    check("nalgebra_rotation3", &soa, &back(&dst));
    run_q(&q, &src, &mut dst);
    check("nalgebra_unit_quaternion", &soa, &back(&dst));
    g.bench_function(BenchmarkId::new("nalgebra_rotation3", n), |b| {
        b.iter(|| run_r(black_box(&r), black_box(&src), &mut dst))
    });
    g.bench_function(BenchmarkId::new("nalgebra_unit_quaternion", n), |b| {
        b.iter(|| run_q(black_box(&q), black_box(&src), &mut dst))
    });
}

fn ultraviolet_at(g: &mut BenchmarkGroup<'_, WallTime>, n: usize) {
    use ultraviolet::{Bivec3x8, Mat3x8, Rotor3x8, Vec3x8, f32x8};
    let a = matrix();
    // Columns of the row-major contract array.
    let col =
        |j: usize| Vec3x8::new(f32x8::splat(a[j]), f32x8::splat(a[3 + j]), f32x8::splat(a[6 + j]));
    let m = Mat3x8::new(col(0), col(1), col(2));
    // A rotor's bivector is the dual of the quaternion's vector part with the opposite sign
    // convention: xy ↔ -z, xz ↔ +y, yz ↔ -x (checked against the matrix below).
    let [w, x, y, z] = quat();
    let r = Rotor3x8::new(
        f32x8::splat(w),
        Bivec3x8::new(f32x8::splat(-z), f32x8::splat(y), f32x8::splat(-x)),
    );
    let soa = Soa::points(n);
    let lanes = |v: &[f32], i: usize| {
        let mut l = [0.0f32; 8];
        for (k, out) in l.iter_mut().enumerate() {
            *out = v.get(8 * i + k).copied().unwrap_or(0.0);
        }
        f32x8::from(l)
    };
    let blocks = n.div_ceil(8);
    let src: Vec<Vec3x8> = (0..blocks)
        .map(|i| Vec3x8::new(lanes(&soa.x, i), lanes(&soa.y, i), lanes(&soa.z, i)))
        .collect();
    let mut dst = vec![Vec3x8::zero(); blocks];
    let back = |v: &[Vec3x8]| {
        let mut s = Soa::zeros(n);
        for i in 0..n {
            let p = &v[i / 8];
            s.x[i] = p.x.as_array_ref()[i % 8];
            s.y[i] = p.y.as_array_ref()[i % 8];
            s.z[i] = p.z.as_array_ref()[i % 8];
        }
        s
    };
    let run_m = |m: Mat3x8, src: &[Vec3x8], dst: &mut [Vec3x8]| {
        for (o, p) in dst.iter_mut().zip(src) {
            *o = m * *p;
        }
    };
    let run_r = |r: Rotor3x8, src: &[Vec3x8], dst: &mut [Vec3x8]| {
        for (o, p) in dst.iter_mut().zip(src) {
            *o = r * *p;
        }
    };
    run_m(m, &src, &mut dst);
    check("ultraviolet_mat3x8", &soa, &back(&dst));
    run_r(r, &src, &mut dst);
    check("ultraviolet_rotor3x8", &soa, &back(&dst));
    g.bench_function(BenchmarkId::new("ultraviolet_mat3x8", n), |b| {
        b.iter(|| run_m(black_box(m), black_box(&src), &mut dst))
    });
    g.bench_function(BenchmarkId::new("ultraviolet_rotor3x8", n), |b| {
        b.iter(|| run_r(black_box(r), black_box(&src), &mut dst))
    });
}

fn copy(src: &Soa, dst: &mut Soa) {
    dst.x.copy_from_slice(&src.x);
    dst.y.copy_from_slice(&src.y);
    dst.z.copy_from_slice(&src.z);
}

/// Reads and writes every coordinate once; the factor comes through `black_box` so the
/// compiler cannot drop the work.
fn touch(s: &mut Soa, k: f32) {
    // Three plain loops: a chained iterator does not vectorize.
    for a in [&mut s.x, &mut s.y, &mut s.z] {
        for v in a.iter_mut() {
            *v *= k;
        }
    }
}

fn bench_roof(c: &mut Criterion) {
    let mut g = c.benchmark_group("roof");
    let two = pool(2);
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let src = Soa::points(n);
        let mut dst = Soa::zeros(n);
        g.bench_function(BenchmarkId::new("copy/1t", n), |b| {
            b.iter(|| copy(black_box(&src), &mut dst))
        });
        let e = rotbatch::Engine::new().expect("ROTBATCH_TIER names a tier this CPU runs");
        let esrc = rotbatch::PointCloud::try_from_slices(&src.x, &src.y, &src.z).unwrap();
        let mut edst = rotbatch::PointCloud::zeros(n);
        g.bench_function(BenchmarkId::new("copy_engine/1t", n), |b| {
            b.iter(|| e.copy(black_box(&esrc), &mut edst).unwrap())
        });
        g.bench_function(BenchmarkId::new("copy_engine/2t", n), |b| {
            two.install(|| b.iter(|| e.par_copy(black_box(&esrc), &mut edst).unwrap()))
        });
        let mid = n / 2;
        let (sa, sb) = split(&src, mid);
        let (mut da, mut db) = split(&dst, mid);
        g.bench_function(BenchmarkId::new("copy/2t", n), |b| {
            two.install(|| b.iter(|| rayon::join(|| copy(&sa, &mut da), || copy(&sb, &mut db))))
        });
        g.bench_function(BenchmarkId::new("in_place/1t", n), |b| {
            b.iter(|| touch(&mut dst, black_box(1.0)))
        });
        g.bench_function(BenchmarkId::new("in_place/2t", n), |b| {
            two.install(|| {
                b.iter(|| {
                    let k = black_box(1.0);
                    rayon::join(|| touch(&mut da, k), || touch(&mut db, k));
                })
            })
        });
    }
    g.finish();
}

/// Two owned halves. Only the timed copy and touch work on them, so owning separate
/// buffers instead of borrowed halves changes nothing measured.
fn split(s: &Soa, mid: usize) -> (Soa, Soa) {
    let half = |lo: usize, hi: usize| Soa {
        x: s.x[lo..hi].to_vec(),
        y: s.y[lo..hi].to_vec(),
        z: s.z[lo..hi].to_vec(),
    };
    (half(0, mid), half(mid, s.len()))
}

/// All peers at one size before the next size: methods compared with each other are timed
/// seconds apart, not minutes, so a change in the machine's load moves them together.
fn bench_peers(c: &mut Criterion) {
    let mut g = c.benchmark_group("peers");
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let soa = Soa::points(n);
        let src = rotbatch::PointCloud::try_from_slices(&soa.x, &soa.y, &soa.z).unwrap();
        let mut dst = rotbatch::PointCloud::zeros(n);
        common::roof_copy(&mut g, n, &src, &mut dst, None, "roof_copy");
        rotbatch_at(&mut g, n);
        scalar_at(&mut g, n);
        glam_at(&mut g, n);
        nalgebra_at(&mut g, n);
        ultraviolet_at(&mut g, n);
        common::roof_copy(&mut g, n, &src, &mut dst, None, "roof_copy_after");
    }
    g.finish();
}

/// Three f64 coordinate arrays: the benchmark points widened (exactly) to f64.
struct Soa64 {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl Soa64 {
    fn points(n: usize) -> Self {
        let s = Soa::points(n);
        let wide = |v: &[f32]| v.iter().map(|&c| f64::from(c)).collect();
        Self { x: wide(&s.x), y: wide(&s.y), z: wide(&s.z) }
    }

    fn zeros(n: usize) -> Self {
        Self { x: vec![0.0; n], y: vec![0.0; n], z: vec![0.0; n] }
    }

    fn get(&self, i: usize) -> [f64; 3] {
        [self.x[i], self.y[i], self.z[i]]
    }
}

/// `out(i)` must be the f64 benchmark rotation of point `i` to within f64 rounding.
fn check64(name: &str, input: &Soa64, out: impl Fn(usize) -> [f64; 3]) {
    let m = common::matrix_f64();
    let step = (input.x.len() / 97).max(1);
    for i in (0..input.x.len()).step_by(step) {
        let p = input.get(i);
        let want = [0, 3, 6].map(|r| m[r] * p[0] + m[r + 1] * p[1] + m[r + 2] * p[2]);
        let got = out(i);
        let err = (0..3).map(|k| (got[k] - want[k]).abs()).fold(0.0, f64::max);
        assert!(err < 1e-9, "{name}: point {i} is {got:?}, expected {want:?}");
    }
}

fn scalar_matrix64(m: &[f64; 9], src: &Soa64, dst: &mut Soa64) {
    let out = dst.x.iter_mut().zip(dst.y.iter_mut()).zip(dst.z.iter_mut());
    let inp = src.x.iter().zip(&src.y).zip(&src.z);
    for (((ox, oy), oz), ((&x, &y), &z)) in out.zip(inp) {
        *ox = m[0] * x + m[1] * y + m[2] * z;
        *oy = m[3] * x + m[4] * y + m[5] * z;
        *oz = m[6] * x + m[7] * y + m[8] * z;
    }
}

fn scalar_quat64(q: &[f64; 4], src: &Soa64, dst: &mut Soa64) {
    let [w, qx, qy, qz] = *q;
    let out = dst.x.iter_mut().zip(dst.y.iter_mut()).zip(dst.z.iter_mut());
    let inp = src.x.iter().zip(&src.y).zip(&src.z);
    for (((ox, oy), oz), ((&x, &y), &z)) in out.zip(inp) {
        let tx = 2.0 * (qy * z - qz * y);
        let ty = 2.0 * (qz * x - qx * z);
        let tz = 2.0 * (qx * y - qy * x);
        *ox = x + w * tx + (qy * tz - qz * ty);
        *oy = y + w * ty + (qz * tx - qx * tz);
        *oz = z + w * tz + (qx * ty - qy * tx);
    }
}

/// The benchmark rotation as a 3×4 affine with a translation (the fused kernel's full work).
fn affine64() -> [f64; 12] {
    let m = common::matrix_f64();
    [m[0], m[1], m[2], 1.5, m[3], m[4], m[5], -2.5, m[6], m[7], m[8], 0.75]
}

/// The same comparison in f64 on the widest tier (or the one `ROTBATCH_TIER` names):
/// rotbatch's matrix, quaternion and affine kernels on one and two threads (matrix and
/// quaternion also on the narrower tiers, one thread, at 1k and 1M), the plain loops,
/// glam's `DMat3`/`DQuat` and nalgebra in f64, between two copies of the same f64 arrays
/// (the f64 roof: twice the bytes per point of the f32 one).
fn bench_f64(c: &mut Criterion) {
    let mut g = c.benchmark_group("f64");
    let two = pool(2);
    let e = rotbatch::Engine::new().expect("ROTBATCH_TIER names a tier this CPU runs");
    let (m, q, a) = (common::matrix_f64(), common::quat_f64(), affine64());
    for &n in common::sizes_f64() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let soa = Soa64::points(n);
        let src = rotbatch::PointCloud::try_from_slices(&soa.x, &soa.y, &soa.z).unwrap();
        let mut dst = rotbatch::PointCloud::<f64>::zeros(n);
        let roof = |g: &mut BenchmarkGroup<'_, WallTime>,
                    dst: &mut rotbatch::PointCloud<f64>,
                    name: &str| {
            g.bench_function(BenchmarkId::new(format!("{name}/1t"), n), |b| {
                b.iter(|| e.copy(black_box(&src), &mut *dst).unwrap())
            });
            g.bench_function(BenchmarkId::new(format!("{name}/2t"), n), |b| {
                two.install(|| b.iter(|| e.par_copy(black_box(&src), &mut *dst).unwrap()))
            });
        };
        roof(&mut g, &mut dst, "roof_copy");
        e.matrix(&m, &src, &mut dst).unwrap();
        check64("rotbatch_matrix", &soa, |i| [dst.x()[i], dst.y()[i], dst.z()[i]]);
        e.quat(&q, &src, &mut dst).unwrap();
        check64("rotbatch_quat", &soa, |i| [dst.x()[i], dst.y()[i], dst.z()[i]]);
        e.affine(&a, &src, &mut dst).unwrap();
        check64("rotbatch_affine", &soa, |i| {
            [dst.x()[i] - a[3], dst.y()[i] - a[7], dst.z()[i] - a[11]]
        });
        g.bench_function(BenchmarkId::new("rotbatch_matrix", n), |b| {
            b.iter(|| e.matrix(black_box(&m), &src, &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new("rotbatch_quat", n), |b| {
            b.iter(|| e.quat(black_box(&q), &src, &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new("rotbatch_affine", n), |b| {
            b.iter(|| e.affine(black_box(&a), &src, &mut dst).unwrap())
        });
        // The narrower tiers, one thread, at the sizes they run at elsewhere (half the time).
        let narrower = rotbatch::Tier::available().into_iter().filter(|&t| t != e.tier());
        for tier in narrower.filter(|&t| common::tier_runs_at(t, n)) {
            common::timing_for(&mut g, tier);
            let et = rotbatch::Engine::with_tier(tier).expect("an available tier");
            let t = tier.name();
            g.bench_function(BenchmarkId::new(format!("rotbatch_matrix/{t}"), n), |b| {
                b.iter(|| et.matrix(black_box(&m), &src, &mut dst).unwrap())
            });
            g.bench_function(BenchmarkId::new(format!("rotbatch_quat/{t}"), n), |b| {
                b.iter(|| et.quat(black_box(&q), &src, &mut dst).unwrap())
            });
        }
        common::timing_for(&mut g, rotbatch::Tier::best());
        g.bench_function(BenchmarkId::new("rotbatch_matrix/2t", n), |b| {
            two.install(|| b.iter(|| e.par_matrix(black_box(&m), &src, &mut dst).unwrap()))
        });
        g.bench_function(BenchmarkId::new("rotbatch_quat/2t", n), |b| {
            two.install(|| b.iter(|| e.par_quat(black_box(&q), &src, &mut dst).unwrap()))
        });
        g.bench_function(BenchmarkId::new("rotbatch_affine/2t", n), |b| {
            two.install(|| b.iter(|| e.par_affine(black_box(&a), &src, &mut dst).unwrap()))
        });

        let mut out = Soa64::zeros(n);
        scalar_matrix64(&m, &soa, &mut out);
        check64("scalar_soa_matrix", &soa, |i| out.get(i));
        scalar_quat64(&q, &soa, &mut out);
        check64("scalar_soa_quat", &soa, |i| out.get(i));
        g.bench_function(BenchmarkId::new("scalar_soa_matrix", n), |b| {
            b.iter(|| scalar_matrix64(black_box(&m), black_box(&soa), &mut out))
        });
        g.bench_function(BenchmarkId::new("scalar_soa_quat", n), |b| {
            b.iter(|| scalar_quat64(black_box(&q), black_box(&soa), &mut out))
        });

        let gm = glam::DMat3::from_cols_array(&m).transpose();
        let gq = glam::DQuat::from_xyzw(q[1], q[2], q[3], q[0]);
        let gsrc: Vec<glam::DVec3> = (0..n).map(|i| glam::DVec3::from(soa.get(i))).collect();
        let mut gdst = vec![glam::DVec3::ZERO; n];
        let run_m = |m: glam::DMat3, src: &[glam::DVec3], dst: &mut [glam::DVec3]| {
            for (o, p) in dst.iter_mut().zip(src) {
                *o = m * *p;
            }
        };
        let run_q = |q: glam::DQuat, src: &[glam::DVec3], dst: &mut [glam::DVec3]| {
            for (o, p) in dst.iter_mut().zip(src) {
                *o = q * *p;
            }
        };
        run_m(gm, &gsrc, &mut gdst);
        check64("glam_dmat3", &soa, |i| gdst[i].to_array());
        run_q(gq, &gsrc, &mut gdst);
        check64("glam_dquat", &soa, |i| gdst[i].to_array());
        g.bench_function(BenchmarkId::new("glam_dmat3", n), |b| {
            b.iter(|| run_m(black_box(gm), black_box(&gsrc), &mut gdst))
        });
        g.bench_function(BenchmarkId::new("glam_dquat", n), |b| {
            b.iter(|| run_q(black_box(gq), black_box(&gsrc), &mut gdst))
        });

        use nalgebra::{Matrix3, Point3, Quaternion, Rotation3, UnitQuaternion};
        let nr = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&m));
        let nq = UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]));
        let nsrc: Vec<Point3<f64>> = (0..n).map(|i| Point3::from(soa.get(i))).collect();
        let mut ndst = vec![Point3::origin(); n];
        let run_r = |r: &Rotation3<f64>, src: &[Point3<f64>], dst: &mut [Point3<f64>]| {
            for (o, p) in dst.iter_mut().zip(src) {
                *o = r * p;
            }
        };
        let run_nq = |q: &UnitQuaternion<f64>, src: &[Point3<f64>], dst: &mut [Point3<f64>]| {
            for (o, p) in dst.iter_mut().zip(src) {
                *o = q * p;
            }
        };
        run_r(&nr, &nsrc, &mut ndst);
        check64("nalgebra_rotation3", &soa, |i| ndst[i].coords.into());
        run_nq(&nq, &nsrc, &mut ndst);
        check64("nalgebra_unit_quaternion", &soa, |i| ndst[i].coords.into());
        g.bench_function(BenchmarkId::new("nalgebra_rotation3", n), |b| {
            b.iter(|| run_r(black_box(&nr), black_box(&nsrc), &mut ndst))
        });
        g.bench_function(BenchmarkId::new("nalgebra_unit_quaternion", n), |b| {
            b.iter(|| run_nq(black_box(&nq), black_box(&nsrc), &mut ndst))
        });
        roof(&mut g, &mut dst, "roof_copy_after");
    }
    g.finish();
}

criterion_group! {
    name = peers;
    config = config();
    targets = bench_roof, bench_peers, bench_f64
}
criterion_main!(peers);
