//! Not built yet: the `per_point` group of benches/paper.rs, written against the batch
//! module (`rotbatch::batch`), which is not on main. When it is, these two items move into
//! benches/paper.rs (with `bench_per_point` in its `criterion_group!` targets and the imports
//! below), and the report's `per_point` tables and per-point ratio fill in by themselves.
//! Cargo only builds `benches/*.rs` and `benches/*/main.rs`, so this file is inert.
//!
//! use common::SplitMix;
//! use rotbatch::batch::{
//!     QuatBatch, apply_matrices, matrix_in_register_per_point, par_sandwich_per_point,
//!     sandwich_per_point,
//! };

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
        let s = Soa::points(n);
        let q = random_quats(n);
        let mut d = Soa::zeros(n);
        let src = [&s.x[..], &s.y[..], &s.z[..]];
        g.bench_function(BenchmarkId::new("sandwich", n), |b| {
            b.iter(|| sandwich_per_point(q.as_ref(), src, [&mut d.x, &mut d.y, &mut d.z]).unwrap())
        });
        g.bench_function(BenchmarkId::new("matrix_in_register", n), |b| {
            b.iter(|| {
                matrix_in_register_per_point(q.as_ref(), src, [&mut d.x, &mut d.y, &mut d.z])
                    .unwrap()
            })
        });
        g.bench_function(BenchmarkId::new("materialized_matrices", n), |b| {
            b.iter(|| {
                let m = q.to_matrices();
                apply_matrices(&m, src, [&mut d.x, &mut d.y, &mut d.z]).unwrap()
            })
        });
        g.bench_function(BenchmarkId::new("sandwich/2t", n), |b| {
            b.iter(|| {
                two.install(|| {
                    par_sandwich_per_point(q.as_ref(), src, [&mut d.x, &mut d.y, &mut d.z])
                })
                .unwrap()
            })
        });
    }
    g.finish();
}

