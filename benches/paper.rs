//! The paper's comparison on the rotbatch engine: every figure of the matrix-versus-quaternion
//! question that needs our own kernels.
//!
//! Groups (function ids `method[/tier][/<n>t]`, parameter N points, f32, out of place unless
//! the method says `in_place`):
//! - `axis`: one axis rotation as the matrix of eq. (3) vs the quaternion operator of
//!   eq. (20) (about z), on every tier this host runs and on two threads on the widest tier;
//!   about x (eqs. 5, 22) and y (eqs. 4, 21) on the widest tier.
//! - `euler`: a general rotation from Z-Y-X Euler angles: three axis passes (eqs. 3–5, one
//!   pass each) vs the fused matrix T (eqs. 6–7, one pass) vs the compound-quaternion sandwich
//!   (eqs. 24–25) vs quaternion → matrix (eq. 26) then the matrix kernel. The conversion from
//!   the angles is inside the timing: it is part of what each method costs per call.
//! - `per_point`: N points, each with its own rotation (`rotbatch::batch`): the sandwich and
//!   the matrix built in registers on every tier, nine materialized matrix arrays (built
//!   inside the timing) on the widest; two threads on the widest tier.
//! - `layout`: SoA in place vs interleaved (AoS) in place vs AoS converted to SoA and back.

mod common;

use std::hint::black_box;

use common::{
    ALPHA, BETA, GAMMA, Soa, SplitMix, check, config, pool, roof_copy, sampling_for, sizes,
};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rotbatch::batch::{
    QuatBatch, apply_matrices, matrix_in_register_per_point, par_apply_matrices,
    par_matrix_in_register_per_point, par_sandwich_per_point, sandwich_per_point,
};
use rotbatch::kernel::{Kernel, Simd};
use rotbatch::rotation::matrix::{rot_x, rot_y, rot_z};
use rotbatch::{Engine, EulerSeq, PointCloud, Rotation, Tier};

fn cloud(s: &Soa) -> PointCloud<f32> {
    PointCloud::try_from_slices(&s.x, &s.y, &s.z).expect("equal lengths")
}

fn soa(c: &PointCloud<f32>) -> Soa {
    Soa { x: c.x().to_vec(), y: c.y().to_vec(), z: c.z().to_vec() }
}

/// Row-major coefficients of a glam matrix (glam stores columns).
fn rows(m: glam::Mat3) -> [f32; 9] {
    m.transpose().to_cols_array()
}

fn engine(tier: Tier) -> Engine {
    Engine::with_tier(tier).expect("an available tier")
}

fn bench_axis(c: &mut Criterion) {
    let mut g = c.benchmark_group("axis");
    let two = pool(2);
    let gamma = GAMMA as f32;
    let best = Tier::best();
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let src = cloud(&Soa::points(n));
        let mut dst = PointCloud::zeros(n);
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy");
        for tier in Tier::available() {
            let e = engine(tier);
            let t = tier.name();
            g.bench_function(BenchmarkId::new(format!("matrix/{t}"), n), |b| {
                b.iter(|| e.matrix(&rows(rot_z(black_box(gamma))), &src, &mut dst).unwrap())
            });
            g.bench_function(BenchmarkId::new(format!("quaternion/{t}"), n), |b| {
                b.iter(|| {
                    let q = Rotation::from_rotation_z(black_box(gamma)).to_quat_coeffs();
                    e.quat(&q, &src, &mut dst).unwrap()
                })
            });
        }
        let e = engine(best);
        let t = best.name();
        // The other two axes (eqs. 4–5 vs 21–22) on the widest tier: the kernels are the same,
        // so one tier shows that the axis does not matter.
        let (alpha, beta) = (ALPHA as f32, BETA as f32);
        g.bench_function(BenchmarkId::new(format!("matrix_about_x/{t}"), n), |b| {
            b.iter(|| e.matrix(&rows(rot_x(black_box(alpha))), &src, &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new(format!("quaternion_about_x/{t}"), n), |b| {
            b.iter(|| {
                let q = Rotation::from_rotation_x(black_box(alpha)).to_quat_coeffs();
                e.quat(&q, &src, &mut dst).unwrap()
            })
        });
        g.bench_function(BenchmarkId::new(format!("matrix_about_y/{t}"), n), |b| {
            b.iter(|| e.matrix(&rows(rot_y(black_box(beta))), &src, &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new(format!("quaternion_about_y/{t}"), n), |b| {
            b.iter(|| {
                let q = Rotation::from_rotation_y(black_box(beta)).to_quat_coeffs();
                e.quat(&q, &src, &mut dst).unwrap()
            })
        });
        // Two threads: the timing loop runs inside the pool, as in a rayon program.
        g.bench_function(BenchmarkId::new(format!("matrix/{t}/2t"), n), |b| {
            two.install(|| {
                b.iter(|| e.par_matrix(&rows(rot_z(black_box(gamma))), &src, &mut dst).unwrap())
            })
        });
        g.bench_function(BenchmarkId::new(format!("quaternion/{t}/2t"), n), |b| {
            two.install(|| {
                b.iter(|| {
                    let q = Rotation::from_rotation_z(black_box(gamma)).to_quat_coeffs();
                    e.par_quat(&q, &src, &mut dst).unwrap()
                })
            })
        });
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy_after");
    }
    g.finish();
}

/// The four ways of applying T = Rz(γ)·Ry(β)·Rx(α), each starting from the angles.
fn euler_method(e: &Engine, method: &str, src: &PointCloud<f32>, dst: &mut PointCloud<f32>) {
    let (a, b, g) = (ALPHA as f32, BETA as f32, GAMMA as f32);
    let zyx: EulerSeq = "ZYX".parse().expect("a valid sequence");
    match method {
        "three_axis_passes" => {
            e.matrix(&rows(rot_x(a)), src, &mut *dst).unwrap();
            e.matrix_in_place(&rows(rot_y(b)), &mut *dst).unwrap();
            e.matrix_in_place(&rows(rot_z(g)), &mut *dst).unwrap();
        }
        "fused_matrix" => {
            e.matrix(&rows(rot_z(g) * rot_y(b) * rot_x(a)), src, dst).unwrap();
        }
        "quat_sandwich" => {
            let q = Rotation::from_euler(zyx, [g, b, a]).unwrap().to_quat_coeffs();
            e.quat(&q, src, dst).unwrap();
        }
        "quat_to_matrix" => {
            let m = Rotation::from_euler(zyx, [g, b, a]).unwrap().to_matrix_coeffs();
            e.matrix(&m, src, dst).unwrap();
        }
        other => unreachable!("no Euler method {other}"),
    }
}

fn euler_method_par(e: &Engine, method: &str, src: &PointCloud<f32>, dst: &mut PointCloud<f32>) {
    let (a, b, g) = (ALPHA as f32, BETA as f32, GAMMA as f32);
    let zyx: EulerSeq = "ZYX".parse().expect("a valid sequence");
    match method {
        "three_axis_passes" => {
            e.par_matrix(&rows(rot_x(a)), src, &mut *dst).unwrap();
            e.par_matrix_in_place(&rows(rot_y(b)), &mut *dst).unwrap();
            e.par_matrix_in_place(&rows(rot_z(g)), &mut *dst).unwrap();
        }
        "fused_matrix" => {
            e.par_matrix(&rows(rot_z(g) * rot_y(b) * rot_x(a)), src, dst).unwrap();
        }
        "quat_sandwich" => {
            let q = Rotation::from_euler(zyx, [g, b, a]).unwrap().to_quat_coeffs();
            e.par_quat(&q, src, dst).unwrap();
        }
        "quat_to_matrix" => {
            let m = Rotation::from_euler(zyx, [g, b, a]).unwrap().to_matrix_coeffs();
            e.par_matrix(&m, src, dst).unwrap();
        }
        other => unreachable!("no Euler method {other}"),
    }
}

const EULER_METHODS: [&str; 4] =
    ["three_axis_passes", "fused_matrix", "quat_sandwich", "quat_to_matrix"];

fn bench_euler(c: &mut Criterion) {
    let mut g = c.benchmark_group("euler");
    let two = pool(2);
    let e = engine(Tier::best());
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let points = Soa::points(n);
        let src = cloud(&points);
        let mut dst = PointCloud::zeros(n);
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy");
        for method in EULER_METHODS {
            // Every method must do the benchmark rotation before it is timed.
            euler_method(&e, method, &src, &mut dst);
            check(method, &points, &soa(&dst));
            g.bench_function(BenchmarkId::new(method, n), |b| {
                b.iter(|| euler_method(&e, black_box(method), &src, &mut dst))
            });
            g.bench_function(BenchmarkId::new(format!("{method}/2t"), n), |b| {
                two.install(|| b.iter(|| euler_method_par(&e, black_box(method), &src, &mut dst)))
            });
        }
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy_after");
    }
    g.finish();
}

/// Deterministic unit quaternions, one per point, spread over all orientations.
fn random_quats(n: usize) -> QuatBatch<f32> {
    let mut rng = SplitMix(0x9e37);
    QuatBatch::from_fn(n, |_| {
        let v = [0; 4].map(|_| rng.unit() * 2.0 - 1.0);
        let len = v.iter().map(|c| c * c).sum::<f32>().sqrt().max(1e-3);
        v.map(|c| c / len)
    })
}

fn bench_per_point(c: &mut Criterion) {
    let mut g = c.benchmark_group("per_point");
    let two = pool(2);
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let src = cloud(&Soa::points(n));
        let mut dst = PointCloud::zeros(n);
        let q = random_quats(n);
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy");
        for tier in Tier::available() {
            let e = engine(tier);
            let t = tier.name();
            g.bench_function(BenchmarkId::new(format!("sandwich/{t}"), n), |b| {
                b.iter(|| sandwich_per_point(&e, q.as_ref(), &src, &mut dst).unwrap())
            });
            g.bench_function(BenchmarkId::new(format!("matrix_in_register/{t}"), n), |b| {
                b.iter(|| matrix_in_register_per_point(&e, q.as_ref(), &src, &mut dst).unwrap())
            });
        }
        let e = engine(Tier::best());
        let t = Tier::best().name();
        // The nine matrix arrays are built inside the timing: that is the method's cost. At
        // 10M that is 360 MB a call, so only the widest tier runs it.
        g.bench_function(BenchmarkId::new(format!("materialized_matrices/{t}"), n), |b| {
            b.iter(|| apply_matrices(&e, &q.to_matrices(), &src, &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new(format!("sandwich/{t}/2t"), n), |b| {
            two.install(|| {
                b.iter(|| par_sandwich_per_point(&e, q.as_ref(), &src, &mut dst).unwrap())
            })
        });
        g.bench_function(BenchmarkId::new(format!("matrix_in_register/{t}/2t"), n), |b| {
            two.install(|| {
                b.iter(|| par_matrix_in_register_per_point(&e, q.as_ref(), &src, &mut dst).unwrap())
            })
        });
        g.bench_function(BenchmarkId::new(format!("materialized_matrices/{t}/2t"), n), |b| {
            two.install(|| {
                b.iter(|| par_apply_matrices(&e, &q.to_matrices(), &src, &mut dst).unwrap())
            })
        });
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy_after");
    }
    g.finish();
}

/// The in-place memory roof on the engine's tier: every coordinate loaded, multiplied by a
/// factor the compiler cannot see (1.0) and stored, at full vector width. (An identity map
/// would not do: a store of the value just loaded from the same place can be optimized out.)
struct Touch<'a> {
    k: f32,
    v: [&'a mut [f32]; 3],
}

impl Kernel<f32> for Touch<'_> {
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<f32>>(self, s: S) {
        let k = s.splat(self.k);
        for v in self.v {
            let mut chunks = v.chunks_exact_mut(S::LANES);
            for c in &mut chunks {
                let r = s.mul(s.load(c), k);
                s.store(c, r);
            }
            for t in chunks.into_remainder() {
                *t *= self.k;
            }
        }
    }
}

fn bench_layout(c: &mut Criterion) {
    let mut g = c.benchmark_group("layout");
    let e = engine(Tier::best());
    let m = common::matrix();
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let s = Soa::points(n);
        let mut soa_cloud = cloud(&s);
        let mut aos: Vec<[f32; 3]> = (0..n).map(|i| s.get(i)).collect();
        // In place, the same data is rotated again on every iteration: a rotation keeps the
        // magnitudes, so the inputs stay representative.
        g.bench_function(BenchmarkId::new("roof_in_place/1t", n), |b| {
            b.iter(|| {
                let [x, y, z] = soa_cloud.as_soa_mut().into_slices();
                rotbatch::dispatch::run(e.tier(), Touch { k: black_box(1.0), v: [x, y, z] })
                    .unwrap()
            })
        });
        g.bench_function(BenchmarkId::new("soa_in_place", n), |b| {
            b.iter(|| e.matrix_in_place(black_box(&m), &mut soa_cloud).unwrap())
        });
        g.bench_function(BenchmarkId::new("aos_in_place", n), |b| {
            b.iter(|| e.aos_matrix_in_place(black_box(&m), aos.as_mut_slice()).unwrap())
        });
        g.bench_function(BenchmarkId::new("aos_via_soa_in_place", n), |b| {
            b.iter(|| {
                let mut c = PointCloud::from_aos(&aos);
                e.matrix_in_place(black_box(&m), &mut c).unwrap();
                aos = c.to_aos();
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = paper;
    config = config();
    targets = bench_axis, bench_euler, bench_per_point, bench_layout
}
criterion_main!(paper);
