//! The paper's comparison on the rotbatch engine: every figure of the matrix-versus-quaternion
//! question that needs our own kernels.
//!
//! Groups (function ids `method[/tier][/<n>t]`, parameter N points, f32, out of place unless
//! the method says `in_place`):
//! - `axis`: one axis rotation as the matrix of eq. (3) vs the quaternion operator of
//!   eq. (20) (about z), about y (eqs. 4, 21) and about x (eqs. 5, 22).
//! - `euler`: a general rotation from Z-Y-X Euler angles: three axis passes (eqs. 3–5, one
//!   pass each) vs the fused matrix T (eqs. 6–7, one pass) vs the compound-quaternion sandwich
//!   (eqs. 24–25) vs quaternion → matrix (eq. 26) then the matrix kernel. The conversion from
//!   the angles is inside the timing: it is part of what each method costs per call.
//! - `per_point`: N points, each with its own rotation (`rotbatch::batch`): the sandwich and
//!   the matrix built in registers on every tier, nine materialized matrix arrays (built
//!   inside the timing) on the widest; their own traffic roof (quaternion and point in, point
//!   out) timed before and after them.
//! - `layout`: SoA in place vs interleaved (AoS) in place (every tier, one and two threads)
//!   vs AoS converted to SoA and back (widest tier).
//! - `affine`: the fused 3×4 kernel (rotation + scale + translation in one pass) beside the
//!   matrix and quaternion kernels, every tier; and a chain of three axis rotations and a
//!   translation, composed into one 3×4 and applied in one pass vs applied as four passes.
//!
//! Tiers and threads: the widest tier runs at every size on one and two threads; the
//! narrower tiers run at the smallest size and at 1M only, with half the measurement time,
//! and on two threads at 1M (see `common::tier_runs_at`): the suite has a ten-minute budget.

mod common;

use std::hint::black_box;

use common::{
    ALPHA, BETA, GAMMA, Soa, SplitMix, check, config, pool, roof_copy, sampling_for, sizes,
    tier_runs_at, timing_for, two_threads_at,
};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rotbatch::batch::{
    QuatBatch, Validation, apply_matrices, matrix_in_register_per_point, par_apply_matrices,
    par_matrix_in_register_per_point, par_quat_roof, par_sandwich_per_point, rotate_points,
    sandwich_per_point,
};
use rotbatch::kernel::{Kernel, Simd};
use rotbatch::rotation::matrix::{rot_x, rot_y, rot_z};
use rotbatch::{Engine, EulerSeq, PointCloud, Rotation, Tier, Transform};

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

/// One axis rotation of `method` ("matrix" or "quaternion") about `axis`, one or two threads.
fn axis_method(
    e: &Engine,
    method: &str,
    axis: char,
    par: bool,
    src: &PointCloud<f32>,
    dst: &mut PointCloud<f32>,
) {
    let angle = black_box(match axis {
        'x' => ALPHA as f32,
        'y' => BETA as f32,
        _ => GAMMA as f32,
    });
    if method == "matrix" {
        let m = rows(match axis {
            'x' => rot_x(angle),
            'y' => rot_y(angle),
            _ => rot_z(angle),
        });
        if par { e.par_matrix(&m, src, dst) } else { e.matrix(&m, src, dst) }.unwrap()
    } else {
        let q = match axis {
            'x' => Rotation::from_rotation_x(angle),
            'y' => Rotation::from_rotation_y(angle),
            _ => Rotation::from_rotation_z(angle),
        }
        .to_quat_coeffs();
        if par { e.par_quat(&q, src, dst) } else { e.quat(&q, src, dst) }.unwrap()
    }
}

fn bench_axis(c: &mut Criterion) {
    let mut g = c.benchmark_group("axis");
    let two = pool(2);
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let src = cloud(&Soa::points(n));
        let mut dst = PointCloud::zeros(n);
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy");
        for tier in Tier::available().into_iter().filter(|&t| tier_runs_at(t, n)) {
            timing_for(&mut g, tier);
            let e = engine(tier);
            let t = tier.name();
            // About z (eqs. 3, 20), about y (eqs. 4, 21), about x (eqs. 5, 22).
            for (axis, suffix) in [('z', ""), ('x', "_about_x"), ('y', "_about_y")] {
                for method in ["matrix", "quaternion"] {
                    let id = format!("{method}{suffix}/{t}");
                    g.bench_function(BenchmarkId::new(&id, n), |b| {
                        b.iter(|| axis_method(&e, method, axis, false, &src, &mut dst))
                    });
                    // Two threads about x and y on the narrower tiers would repeat the z figures.
                    if two_threads_at(tier, n) && (axis == 'z' || tier == Tier::best()) {
                        // The timing loop runs inside the pool, as in a rayon program.
                        g.bench_function(BenchmarkId::new(format!("{id}/2t"), n), |b| {
                            two.install(|| {
                                b.iter(|| axis_method(&e, method, axis, true, &src, &mut dst))
                            })
                        });
                    }
                }
            }
        }
        timing_for(&mut g, Tier::best());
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
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let points = Soa::points(n);
        let src = cloud(&points);
        let mut dst = PointCloud::zeros(n);
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy");
        for tier in Tier::available().into_iter().filter(|&t| tier_runs_at(t, n)) {
            timing_for(&mut g, tier);
            let e = engine(tier);
            let t = tier.name();
            for method in EULER_METHODS {
                // Every method must do the benchmark rotation before it is timed.
                euler_method(&e, method, &src, &mut dst);
                check(method, &points, &soa(&dst));
                g.bench_function(BenchmarkId::new(format!("{method}/{t}"), n), |b| {
                    b.iter(|| euler_method(&e, black_box(method), &src, &mut dst))
                });
                if two_threads_at(tier, n) {
                    g.bench_function(BenchmarkId::new(format!("{method}/{t}/2t"), n), |b| {
                        two.install(|| {
                            b.iter(|| euler_method_par(&e, black_box(method), &src, &mut dst))
                        })
                    });
                }
            }
        }
        timing_for(&mut g, Tier::best());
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
    let (one, two) = (pool(1), pool(2));
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let src = cloud(&Soa::points(n));
        let mut dst = PointCloud::zeros(n);
        let q = random_quats(n);
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy");
        quat_traffic_roof(&mut g, n, &q, &src, &mut dst, [&one, &two], "roof_quat_traffic");
        for tier in Tier::available().into_iter().filter(|&t| tier_runs_at(t, n)) {
            timing_for(&mut g, tier);
            let e = engine(tier);
            let t = tier.name();
            g.bench_function(BenchmarkId::new(format!("sandwich/{t}"), n), |b| {
                b.iter(|| sandwich_per_point(&e, q.as_ref(), &src, &mut dst).unwrap())
            });
            g.bench_function(BenchmarkId::new(format!("matrix_in_register/{t}"), n), |b| {
                b.iter(|| matrix_in_register_per_point(&e, q.as_ref(), &src, &mut dst).unwrap())
            });
            if two_threads_at(tier, n) {
                g.bench_function(BenchmarkId::new(format!("sandwich/{t}/2t"), n), |b| {
                    two.install(|| {
                        b.iter(|| par_sandwich_per_point(&e, q.as_ref(), &src, &mut dst).unwrap())
                    })
                });
                g.bench_function(BenchmarkId::new(format!("matrix_in_register/{t}/2t"), n), |b| {
                    two.install(|| {
                        b.iter(|| {
                            par_matrix_in_register_per_point(&e, q.as_ref(), &src, &mut dst)
                                .unwrap()
                        })
                    })
                });
            }
        }
        timing_for(&mut g, Tier::best());
        let e = engine(Tier::best());
        let t = Tier::best().name();
        // What users get: the validated function under the default policy (`Strict`), beside
        // the raw sandwich above (it splits across the pool by itself from the threshold on).
        let policy = Validation::default();
        g.bench_function(BenchmarkId::new(format!("validated_default/{t}"), n), |b| {
            one.install(|| {
                b.iter(|| rotate_points(&e, q.as_ref(), &src, &mut dst, policy).unwrap())
            })
        });
        g.bench_function(BenchmarkId::new(format!("validated_default/{t}/2t"), n), |b| {
            two.install(|| {
                b.iter(|| rotate_points(&e, q.as_ref(), &src, &mut dst, policy).unwrap())
            })
        });
        // The nine matrix arrays are built inside the timing: that is the method's cost. At
        // 10M that is 360 MB a call, so only the widest tier runs it.
        g.bench_function(BenchmarkId::new(format!("materialized_matrices/{t}"), n), |b| {
            b.iter(|| apply_matrices(&e, &q.to_matrices(), &src, &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new(format!("materialized_matrices/{t}/2t"), n), |b| {
            two.install(|| {
                b.iter(|| par_apply_matrices(&e, &q.to_matrices(), &src, &mut dst).unwrap())
            })
        });
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy_after");
        quat_traffic_roof(&mut g, n, &q, &src, &mut dst, [&one, &two], "roof_quat_traffic_after");
    }
    g.finish();
}

/// The per-point methods' own memory roof: each point's quaternion and coordinates read,
/// the coordinates written back unchanged, with the loop, thread split and store policy of
/// the per-point kernels (`rotbatch::batch::par_quat_roof`), inside a one- and a two-thread
/// pool. Function ids `<name>/1t`, `<name>/2t`.
fn quat_traffic_roof(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    n: usize,
    q: &QuatBatch<f32>,
    src: &PointCloud<f32>,
    dst: &mut PointCloud<f32>,
    pools: [&rayon::ThreadPool; 2],
    name: &str,
) {
    let e = engine(Tier::best());
    for (threads, pool) in [1, 2].into_iter().zip(pools) {
        g.bench_function(BenchmarkId::new(format!("{name}/{threads}t"), n), |b| {
            pool.install(|| b.iter(|| par_quat_roof(&e, q.as_ref(), src, &mut *dst).unwrap()))
        });
    }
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
    let two = pool(2);
    let m = common::matrix();
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let s = Soa::points(n);
        let mut soa_cloud = cloud(&s);
        let mut aos: Vec<[f32; 3]> = (0..n).map(|i| s.get(i)).collect();
        let best = engine(Tier::best());
        // In place, the same data is rotated again on every iteration: a rotation keeps the
        // magnitudes, so the inputs stay representative.
        g.bench_function(BenchmarkId::new("roof_in_place/1t", n), |b| {
            b.iter(|| {
                let [x, y, z] = soa_cloud.as_soa_mut().into_slices();
                rotbatch::dispatch::run(best.tier(), Touch { k: black_box(1.0), v: [x, y, z] })
                    .unwrap()
            })
        });
        g.bench_function(BenchmarkId::new("roof_in_place/2t", n), |b| {
            two.install(|| b.iter(|| best.par_touch_in_place(&mut soa_cloud).unwrap()))
        });
        for tier in Tier::available().into_iter().filter(|&t| tier_runs_at(t, n)) {
            timing_for(&mut g, tier);
            let e = engine(tier);
            let t = tier.name();
            g.bench_function(BenchmarkId::new(format!("soa_in_place/{t}"), n), |b| {
                b.iter(|| e.matrix_in_place(black_box(&m), &mut soa_cloud).unwrap())
            });
            g.bench_function(BenchmarkId::new(format!("aos_in_place/{t}"), n), |b| {
                b.iter(|| e.aos_matrix_in_place(black_box(&m), aos.as_mut_slice()).unwrap())
            });
            if two_threads_at(tier, n) {
                g.bench_function(BenchmarkId::new(format!("soa_in_place/{t}/2t"), n), |b| {
                    two.install(|| {
                        b.iter(|| e.par_matrix_in_place(black_box(&m), &mut soa_cloud).unwrap())
                    })
                });
                g.bench_function(BenchmarkId::new(format!("aos_in_place/{t}/2t"), n), |b| {
                    two.install(|| {
                        b.iter(|| {
                            e.par_aos_matrix_in_place(black_box(&m), aos.as_mut_slice()).unwrap()
                        })
                    })
                });
            }
        }
        timing_for(&mut g, Tier::best());
        let t = Tier::best().name();
        g.bench_function(BenchmarkId::new(format!("aos_via_soa_in_place/{t}"), n), |b| {
            b.iter(|| {
                let mut c = PointCloud::from_aos(&aos);
                best.matrix_in_place(black_box(&m), &mut c).unwrap();
                aos = c.to_aos();
            })
        });
    }
    g.finish();
}

/// Rotation (the benchmark T), scale 1.25 and translation (1.5, −2.5, 0.75) as one 3×4.
fn benchmark_affine() -> [f32; 12] {
    let (a, b, g) = (ALPHA as f32, BETA as f32, GAMMA as f32);
    let r =
        Rotation::from_rotation_z(g) * Rotation::from_rotation_y(b) * Rotation::from_rotation_x(a);
    Transform::from_scale_rotation_translation(
        glam::Vec3::splat(1.25),
        r,
        glam::Vec3::new(1.5, -2.5, 0.75),
    )
    .to_affine_coeffs()
}

/// Issue 3's chain: rotate about x, then y, then z, then translate. `fused` composes the
/// four into one 3×4 (inside the timing: it is part of the cost) and makes one pass;
/// otherwise each step is its own pass over the cloud (three matrix passes, one 3×4
/// translation pass).
fn chain(e: &Engine, fused: bool, par: bool, src: &PointCloud<f32>, dst: &mut PointCloud<f32>) {
    let (a, b, g) = (black_box(ALPHA as f32), BETA as f32, GAMMA as f32);
    let t = glam::Vec3::new(1.5, -2.5, 0.75);
    if fused {
        let tr = Transform::from_rotation(Rotation::from_rotation_x(a))
            .then_rotate(Rotation::from_rotation_y(b))
            .then_rotate(Rotation::from_rotation_z(g))
            .then_translate(t)
            .to_affine_coeffs();
        if par { e.par_affine(&tr, src, dst) } else { e.affine(&tr, src, dst) }.unwrap();
        return;
    }
    let shift = Transform::from_translation(t).to_affine_coeffs();
    let (mx, my, mz) = (rows(rot_x(a)), rows(rot_y(b)), rows(rot_z(g)));
    if par {
        e.par_matrix(&mx, src, &mut *dst).unwrap();
        e.par_matrix_in_place(&my, &mut *dst).unwrap();
        e.par_matrix_in_place(&mz, &mut *dst).unwrap();
        e.par_affine_in_place(&shift, &mut *dst).unwrap();
    } else {
        e.matrix(&mx, src, &mut *dst).unwrap();
        e.matrix_in_place(&my, &mut *dst).unwrap();
        e.matrix_in_place(&mz, &mut *dst).unwrap();
        e.affine_in_place(&shift, &mut *dst).unwrap();
    }
}

/// The fused affine kernel (rotation + scale + translation, one pass) beside the matrix and
/// quaternion kernels, every tier; and the rotation chain fused vs one pass per step.
fn bench_affine(c: &mut Criterion) {
    let mut g = c.benchmark_group("affine");
    let two = pool(2);
    let (m, q, a) = (common::matrix(), common::quat(), benchmark_affine());
    for &n in sizes() {
        g.throughput(Throughput::Elements(n as u64));
        sampling_for(&mut g, n);
        let src = cloud(&Soa::points(n));
        let mut dst = PointCloud::zeros(n);
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy");
        for tier in Tier::available().into_iter().filter(|&t| tier_runs_at(t, n)) {
            timing_for(&mut g, tier);
            let e = engine(tier);
            let t = tier.name();
            let methods = ["rotbatch_matrix", "rotbatch_quat", "rotbatch_affine"];
            let threads: &[bool] = if two_threads_at(tier, n) { &[false, true] } else { &[false] };
            for (&par, method) in threads.iter().flat_map(|p| methods.map(|m| (p, m))) {
                let id = if par { format!("{method}/{t}/2t") } else { format!("{method}/{t}") };
                let run = |dst: &mut PointCloud<f32>| match (method, par) {
                    ("rotbatch_matrix", false) => e.matrix(black_box(&m), &src, dst),
                    ("rotbatch_matrix", true) => e.par_matrix(black_box(&m), &src, dst),
                    ("rotbatch_quat", false) => e.quat(black_box(&q), &src, dst),
                    ("rotbatch_quat", true) => e.par_quat(black_box(&q), &src, dst),
                    (_, false) => e.affine(black_box(&a), &src, dst),
                    (_, true) => e.par_affine(black_box(&a), &src, dst),
                };
                g.bench_function(BenchmarkId::new(id, n), |b| b.iter(|| run(&mut dst).unwrap()));
            }
        }
        timing_for(&mut g, Tier::best());
        let e = engine(Tier::best());
        let t = Tier::best().name();
        // Both chains must land on the same points before either is timed.
        let mut other = PointCloud::zeros(n);
        chain(&e, true, false, &src, &mut dst);
        chain(&e, false, false, &src, &mut other);
        let gap = [(dst.x(), other.x()), (dst.y(), other.y()), (dst.z(), other.z())]
            .iter()
            .flat_map(|(p, q)| p.iter().zip(q.iter()).map(|(a, b)| (a - b).abs()))
            .fold(0.0f32, f32::max);
        assert!(gap < 1e-3, "fused and four-pass chains differ by {gap}");
        for (fused, name) in [(true, "chain_fused"), (false, "chain_four_passes")] {
            g.bench_function(BenchmarkId::new(format!("{name}/{t}"), n), |b| {
                b.iter(|| chain(&e, fused, false, &src, &mut dst))
            });
            g.bench_function(BenchmarkId::new(format!("{name}/{t}/2t"), n), |b| {
                two.install(|| b.iter(|| chain(&e, fused, true, &src, &mut dst)))
            });
        }
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy_after");
    }
    g.finish();
}

criterion_group! {
    name = paper;
    config = config();
    targets = bench_axis, bench_euler, bench_per_point, bench_layout, bench_affine
}
criterion_main!(paper);
