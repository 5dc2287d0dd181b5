//! Engine kernels against the memory roof measured on the same arrays, per tier, size and
//! thread count. Quick settings (the machine is shared): quote ratios within one run.
//!
//! `cargo bench --bench engine -- 'l1/'` etc.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rotbatch::{Engine, PointCloud, StorePolicy, Tier};
use std::hint::black_box;
use std::time::Duration;

fn cloud(n: usize) -> PointCloud<f32> {
    // Deterministic, cheap, no RNG dependency: a scrambled lattice in [-1, 1).
    PointCloud::from_fn(n, |i| {
        let h = (i as u32).wrapping_mul(2654435761);
        let f = |s: u32| ((h.rotate_left(s) >> 8) as f32) / (1u32 << 23) as f32 - 1.0;
        [f(0), f(11), f(22)]
    })
}

const M: [f32; 9] = [0.36, 0.48, -0.8, -0.8, 0.6, 0.0, 0.48, 0.64, 0.6];
const A: [f32; 12] = [0.36, 0.48, -0.8, 1.0, -0.8, 0.6, 0.0, 2.0, 0.48, 0.64, 0.6, 3.0];
const Q: [f32; 4] = [0.8, 0.2, 0.4, 0.4];

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(1))
        .warm_up_time(Duration::from_millis(300))
        .configure_from_args()
}

fn l1(c: &mut Criterion) {
    let n = 1000;
    let src = cloud(n);
    let mut dst = PointCloud::zeros(n);
    let mut g = c.benchmark_group("l1");
    g.throughput(Throughput::Elements(n as u64));
    for tier in Tier::available() {
        let e = Engine::with_tier(tier).unwrap().with_store_policy(StorePolicy::Ordinary);
        g.bench_function(BenchmarkId::new("copy", tier), |b| {
            b.iter(|| e.copy(black_box(&src), &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new("matrix", tier), |b| {
            b.iter(|| e.matrix(black_box(&M), &src, &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new("affine", tier), |b| {
            b.iter(|| e.affine(black_box(&A), &src, &mut dst).unwrap())
        });
        g.bench_function(BenchmarkId::new("quat", tier), |b| {
            b.iter(|| e.quat(black_box(&Q), &src, &mut dst).unwrap())
        });
        let mut ip = src.clone();
        g.bench_function(BenchmarkId::new("matrix_in_place", tier), |b| {
            b.iter(|| e.matrix_in_place(black_box(&M), &mut ip).unwrap())
        });
        let mut aos = src.to_aos();
        g.bench_function(BenchmarkId::new("aos_matrix", tier), |b| {
            b.iter(|| e.aos_matrix_in_place(black_box(&M), &mut aos[..]).unwrap())
        });
    }
    let m = glam::Mat3::from_cols_array(&M).transpose();
    let mut v = src.to_vec3s();
    g.bench_function("glam_loop", |b| {
        b.iter(|| {
            let m = black_box(m);
            for p in v.iter_mut() {
                *p = m * *p;
            }
        })
    });
    g.finish();
}

fn large(c: &mut Criterion) {
    for n in [100_000usize, 1_000_000, 10_000_000] {
        let src = cloud(n);
        let mut dst = PointCloud::zeros(n);
        let mut ip = src.clone();
        let mut g = c.benchmark_group(format!("n{n}"));
        g.throughput(Throughput::Elements(n as u64));
        let best = Engine::best();
        let pools: Vec<(usize, rayon::ThreadPool)> = [1, 2]
            .into_iter()
            .map(|t| (t, rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap()))
            .collect();
        for (t, pool) in &pools {
            for (name, e) in [
                ("ordinary", best.with_store_policy(StorePolicy::Ordinary)),
                ("stream", best.with_store_policy(StorePolicy::Streaming)),
            ] {
                g.bench_function(format!("copy_{name}/t{t}"), |b| {
                    b.iter(|| pool.install(|| e.par_copy(&src, &mut dst).unwrap()))
                });
                g.bench_function(format!("matrix_{name}/t{t}"), |b| {
                    b.iter(|| pool.install(|| e.par_matrix(black_box(&M), &src, &mut dst).unwrap()))
                });
            }
            g.bench_function(format!("quat_stream/t{t}"), |b| {
                let e = best.with_store_policy(StorePolicy::Streaming);
                b.iter(|| pool.install(|| e.par_quat(black_box(&Q), &src, &mut dst).unwrap()))
            });
            g.bench_function(format!("matrix_auto/t{t}"), |b| {
                b.iter(|| pool.install(|| best.par_matrix(black_box(&M), &src, &mut dst).unwrap()))
            });
            g.bench_function(format!("touch_in_place/t{t}"), |b| {
                b.iter(|| pool.install(|| best.par_touch_in_place(&mut ip).unwrap()))
            });
            g.bench_function(format!("matrix_in_place/t{t}"), |b| {
                b.iter(|| {
                    pool.install(|| best.par_matrix_in_place(black_box(&M), &mut ip).unwrap())
                })
            });
        }
        g.finish();
    }
}

criterion_group! { name = benches; config = config(); targets = l1, large }
criterion_main!(benches);
