//! Engine kernels against the memory roof measured on the same arrays, per tier, size and
//! thread count. Quick settings (the machine is shared): quote ratios within one run.
//!
//! `cargo bench --bench engine -- 'l1/'` etc. for criterion;
//! `ENGINE_RATIOS=1 cargo bench --bench engine` (or `=f32`, `=f64`) for the roof ratios instead: every kernel and
//! its roof timed interleaved in one loop, best of 11 rounds (robust on a shared machine).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group};
use rotbatch::{Engine, PointCloud, SimdReal, StorePolicy, Tier};
use std::hint::black_box;
use std::time::{Duration, Instant};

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

/// Best-of-`rounds` seconds per call for each op, the ops interleaved round by round so a
/// noisy neighbour hits all of them alike.
fn interleaved(rounds: usize, ops: &mut [&mut dyn FnMut()]) -> Vec<f64> {
    let iters: Vec<usize> = ops
        .iter_mut()
        .map(|f| {
            let mut k = 1;
            loop {
                let t = Instant::now();
                for _ in 0..k {
                    f();
                }
                if t.elapsed().as_secs_f64() > 2e-3 {
                    break k;
                }
                k *= 2;
            }
        })
        .collect();
    let mut best = vec![f64::MAX; ops.len()];
    for _ in 0..rounds {
        for ((f, &k), b) in ops.iter_mut().zip(&iters).zip(best.iter_mut()) {
            let t = Instant::now();
            for _ in 0..k {
                f();
            }
            *b = b.min(t.elapsed().as_secs_f64() / k as f64);
        }
    }
    best
}

fn cloud_t<T: SimdReal>(n: usize) -> PointCloud<T> {
    let c = cloud(n);
    PointCloud::from_fn(n, |i| c.get(i).unwrap_or_default().map(|v| T::from_f64(v as f64)))
}

fn ratios<T: SimdReal>() {
    let e = Engine::best();
    let m = M.map(|v| T::from_f64(v as f64));
    let a = A.map(|v| T::from_f64(v as f64));
    let q = Q.map(|v| T::from_f64(v as f64));
    println!("tier {} ({}, Gpoints/s, best of 11 interleaved rounds)", e.tier(), T::NAME);
    println!("{:>9} {:>2}  {:<28} {:>7} {:>7} {:>6}", "n", "t", "op", "Gpts/s", "roof", "ratio");
    // ENGINE_RATIOS_N=1000000,10000000 restricts the sizes.
    let sizes: Vec<usize> = match std::env::var("ENGINE_RATIOS_N") {
        Ok(v) => v.split(',').filter_map(|s| s.trim().parse().ok()).collect(),
        Err(_) => vec![1_000, 100_000, 1_000_000, 10_000_000],
    };
    for n in sizes {
        let src = cloud_t::<T>(n);
        let mut d: Vec<PointCloud<T>> = (0..6).map(|_| PointCloud::zeros(n)).collect();
        let mut ip = src.clone();
        let mut ip2 = src.clone();
        let mut aos = src.to_aos();
        let mut serial = [0.0f64; 2];
        for t in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
            let ord = e.with_store_policy(StorePolicy::Ordinary);
            let st = e.with_store_policy(StorePolicy::Streaming);
            let [d0, d1, d2, d3, d4, d5] = &mut d[..] else { unreachable!() };
            let r = pool.install(|| {
                interleaved(
                    11,
                    &mut [
                        &mut || e.par_copy(&src, &mut *d0).unwrap(),
                        &mut || e.par_matrix(black_box(&m), &src, &mut *d1).unwrap(),
                        &mut || e.par_affine(black_box(&a), &src, &mut *d2).unwrap(),
                        &mut || e.par_quat(black_box(&q), &src, &mut *d3).unwrap(),
                        &mut || ord.par_copy(&src, &mut *d4).unwrap(),
                        &mut || st.par_copy(&src, &mut *d5).unwrap(),
                        &mut || e.par_touch_in_place(&mut ip).unwrap(),
                        &mut || e.par_matrix_in_place(black_box(&m), &mut ip2).unwrap(),
                        &mut || e.par_aos_matrix_in_place(black_box(&m), &mut aos[..]).unwrap(),
                    ],
                )
            });
            let g = |i: usize| n as f64 / r[i] / 1e9;
            let stores = if e.streams::<T>(n) { "stream" } else { "ordinary" };
            for (i, name) in [(1, "matrix"), (2, "affine"), (3, "quat")] {
                println!(
                    "{n:>9} {t:>2}  {:<28} {:>7.3} {:>7.3} {:>6.3}",
                    format!("{name} ({stores})"),
                    g(i),
                    g(0),
                    g(i) / g(0)
                );
            }
            println!(
                "{n:>9} {t:>2}  {:<28} {:>7.3} {:>7.3} {:>6.3}",
                "matrix in place",
                g(7),
                g(6),
                g(7) / g(6)
            );
            println!(
                "{n:>9} {t:>2}  {:<28} {:>7.3} {:>7.3} {:>6.3}",
                "aos matrix in place",
                g(8),
                g(6),
                g(8) / g(6)
            );
            println!(
                "{n:>9} {t:>2}  {:<28} {:>7.3} {:>7.3} {:>6.3}",
                "copy stream / ordinary",
                g(5),
                g(4),
                g(5) / g(4)
            );
            serial[t - 1] = g(1);
        }
        println!(
            "{n:>9}     {:<28} {:>7.3} {:>7.3} {:>6.3}",
            "matrix 2 threads / 1",
            serial[1],
            serial[0],
            serial[1] / serial[0]
        );
    }
}

criterion_group! { name = benches; config = config(); targets = l1, large }

fn main() {
    if let Some(v) = std::env::var_os("ENGINE_RATIOS") {
        if v != "f64" {
            ratios::<f32>();
        }
        if v != "f32" {
            ratios::<f64>();
        }
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
