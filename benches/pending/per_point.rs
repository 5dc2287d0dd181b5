//! Not built yet: the `per_point` group of benches/paper.rs, written against the batch
//! module (`rotbatch::batch`), which is not on main. When it is, the items below move into
//! benches/paper.rs (with `bench_per_point` in its `criterion_group!` targets and these
//! imports), and the report's `per_point` tables, plot and ratios fill in by themselves.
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
        roof_copy(&mut g, n, &src, &mut dst, Some(&two), "roof_copy_after");
    }
    g.finish();
}
